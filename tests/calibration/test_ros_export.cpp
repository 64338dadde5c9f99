#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "svnav/calibration.hpp"
#include "svnav/error.hpp"
#include "test_util.hpp"

using namespace svnav;

namespace {

void write_text(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
}

void check_matrix(const nlohmann::json& values, const cv::Mat& m) {
  REQUIRE(values.size() == m.total());
  for (int r = 0; r < m.rows; ++r)
    for (int c = 0; c < m.cols; ++c)
      CHECK(values[static_cast<size_t>(r * m.cols + c)].get<double>() ==
            Approx(m.at<double>(r, c)).epsilon(1e-15).margin(1e-300));
}

}  // namespace

TEST_CASE("ROS camera_info export", "[ros_export][badarg]") {
  SECTION("ROS camera_info files read back with ROS's camera_calibration_parsers") {
    const std::string python = SVNAV_PYTHON3;
    const std::string probe = python + " -c 'import camera_calibration_parsers' 2>/dev/null";
    if (python.empty() || std::system(probe.c_str()) != 0) {
      const std::string why = "'" + python +
                              "' cannot import camera_calibration_parsers (Debian package "
                              "python3-camera-calibration-parsers): ROS read-back not tested";
      // The full suite (SVNAV_FULL_SUITE=ON, the default) requires it; only a reduced suite,
      // asked for explicitly, lets this part pass untested.
      if (SVNAV_FULL_SUITE) FAIL("full suite: " << why);
      WARN("SKIPPED (reduced suite): " << why);
      return;
    }
    const StereoRig& rig = test::opencv_calibration().rig;
    const std::string dir = test::fresh_dir("ros_export");
    write_text(dir + "/left.yaml", ros_camera_info_yaml(rig, false, "stereo/left"));
    write_text(dir + "/right.yaml", ros_camera_info_yaml(rig, true, "stereo/right"));
    const std::string cmd = python +
                            " " SVNAV_SOURCE_DIR "/tests/calibration/read_camera_info.py " + dir +
                            "/left.yaml " + dir + "/right.yaml > " + dir + "/parsed.json";
    REQUIRE(std::system(cmd.c_str()) == 0);
    const auto j = nlohmann::json::parse(test::read_text(dir + "/parsed.json"));
    REQUIRE(j.size() == 2);
    const cv::Mat* K[2] = {&rig.K1, &rig.K2};
    const cv::Mat* D[2] = {&rig.D1, &rig.D2};
    const cv::Mat* R[2] = {&rig.R1, &rig.R2};
    const cv::Mat* P[2] = {&rig.P1, &rig.P2};
    for (int i = 0; i < 2; ++i) {
      const auto& cam = j[static_cast<size_t>(i)];
      CHECK(cam["camera_name"] == (i ? "stereo/right" : "stereo/left"));
      CHECK(cam["width"] == 640);
      CHECK(cam["height"] == 480);
      CHECK(cam["distortion_model"] == "plumb_bob");
      check_matrix(cam["K"], *K[i]);
      check_matrix(cam["D"], *D[i]);
      check_matrix(cam["R"], *R[i]);
      check_matrix(cam["P"], *P[i]);
    }
    // ROS's convention for the right camera: P[3] = Tx = -fx' * baseline (OpenCV's P2(0,3)).
    const double fx = j[1]["P"][0].get<double>(), tx = j[1]["P"][3].get<double>();
    CHECK(-tx / fx == Approx(rig.baseline_m).epsilon(1e-3));
    CHECK(j[0]["P"][3].get<double>() == 0.0);
  }
  SECTION("ROS export of the rational model, and distortion vectors ROS cannot hold") {
    StereoRig rig = StereoRig::ideal({320, 240}, 300.0, 0.06);
    rig.D1 = cv::Mat::zeros(1, 8, CV_64F);
    rig.D1.at<double>(5) = 0.01;
    const std::string yaml = ros_camera_info_yaml(rig, false, "cam");
    CHECK_THAT(yaml, Catch::Contains("distortion_model: rational_polynomial"));
    CHECK_THAT(yaml, Catch::Contains("cols: 8"));
    CHECK_THAT(ros_camera_info_yaml(rig, true, "cam"), Catch::Contains("plumb_bob"));
    rig.D2 = cv::Mat::zeros(1, 14, CV_64F);
    CHECK_THROWS_WITH(ros_camera_info_yaml(rig, true, "cam"),
                      Catch::Contains("14 distortion coefficients"));
    CHECK_THROWS_WITH(ros_camera_info_yaml(rig, false, ""), Catch::Contains("camera_name"));
    rig.K1 = cv::Mat();
    CHECK_THROWS_WITH(ros_camera_info_yaml(rig, false, "cam"), Catch::Contains("StereoRig.K1"));
  }
}
