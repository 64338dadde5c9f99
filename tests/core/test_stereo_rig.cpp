#include <catch2/catch.hpp>

#include <opencv2/core.hpp>

#include "svnav/error.hpp"
#include "svnav/stereo_rig.hpp"

using namespace svnav;

TEST_CASE("ideal rig: Q reprojects a disparity to the triangulated point", "[stereo_rig]") {
  const StereoRig rig = StereoRig::ideal({640, 480}, 550.0, 0.063);
  CHECK(rig.focal_px() == Approx(550.0));
  CHECK(rig.principal_point_px().x == Approx(319.5));
  CHECK_FALSE(rig.rectify);

  // A point 0.8 m ahead, 0.1 m right and 0.05 m up of the left camera.
  const cv::Vec3d p(0.1, -0.05, 0.8);
  const double f = 550.0, cx = 319.5, cy = 239.5;
  const double xl = f * p[0] / p[2] + cx, y = f * p[1] / p[2] + cy;
  const double xr = f * (p[0] - 0.063) / p[2] + cx;
  const cv::Mat h = rig.Q * (cv::Mat_<double>(4, 1) << xl, y, xl - xr, 1.0);
  const double w = h.at<double>(3);
  CHECK(h.at<double>(0) / w == Approx(p[0]));
  CHECK(h.at<double>(1) / w == Approx(p[1]));
  CHECK(h.at<double>(2) / w == Approx(p[2]));

  // The right projection maps the same point to xr.
  const cv::Mat q = rig.P2 * (cv::Mat_<double>(4, 1) << p[0], p[1], p[2], 1.0);
  CHECK(q.at<double>(0) / q.at<double>(2) == Approx(xr));
}

TEST_CASE("ideal rig: epipolar constraint x_r^T F x_l = 0", "[stereo_rig]") {
  const StereoRig rig = StereoRig::ideal({640, 480}, 500.0, 0.06);
  const cv::Mat xl = (cv::Mat_<double>(3, 1) << 100.0, 200.0, 1.0);
  const cv::Mat xr = (cv::Mat_<double>(3, 1) << 60.0, 200.0, 1.0);
  CHECK(cv::Mat(xr.t() * rig.F * xl).at<double>(0) == Approx(0.0).margin(1e-12));
  const cv::Mat off = (cv::Mat_<double>(3, 1) << 60.0, 210.0, 1.0);
  CHECK(std::abs(cv::Mat(off.t() * rig.F * xl).at<double>(0)) > 1e-6);
}

TEST_CASE("ideal rig rejects bad arguments", "[stereo_rig][badarg]") {
  CHECK_THROWS_AS(StereoRig::ideal({0, 480}, 550.0, 0.063), Error);
  CHECK_THROWS_AS(StereoRig::ideal({640, 480}, -1.0, 0.063), Error);
  CHECK_THROWS_WITH(StereoRig::ideal({640, 480}, 550.0, 0.0), Catch::Contains("baseline_m"));
}

#include <cstdio>
#include <fstream>
#include <string>

namespace {

std::string temp_path(const std::string& name) {
  return std::string(SVNAV_BINARY_DIR) + "/tests/core/" + name;
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
}

}  // namespace

TEST_CASE("rig YAML round trip keeps every field", "[stereo_rig]") {
  StereoRig rig = StereoRig::ideal({640, 480}, 548.25, 0.0631, {321.0, 238.5});
  rig.D1.at<double>(0) = -0.12;
  rig.rectify = true;
  rig.T_robot_cam = camera_mount(0.31, 0.1, 0.05);
  const std::string path = temp_path("rig_roundtrip.yaml");
  save_stereo_rig(rig, path);
  const StereoRig back = load_stereo_rig(path);
  CHECK(back.image_size == rig.image_size);
  CHECK(cv::norm(back.K1, rig.K1) == 0.0);
  CHECK(cv::norm(back.D1, rig.D1) == 0.0);
  CHECK(cv::norm(back.Q, rig.Q) == 0.0);
  CHECK(cv::norm(back.P2, rig.P2) == 0.0);
  CHECK(back.baseline_m == rig.baseline_m);
  CHECK(back.rectify);
  CHECK(back.T_robot_cam.isApprox(rig.T_robot_cam, 1e-15));

  const StereoRig mem = stereo_rig_from_yaml(stereo_rig_to_yaml(rig));
  CHECK(cv::norm(mem.F, rig.F) == 0.0);
}

TEST_CASE("loading a rig with a missing or malformed field names the field",
          "[stereo_rig][badarg]") {
  const StereoRig rig = StereoRig::ideal({640, 480}, 550.0, 0.063);
  const std::string yaml = stereo_rig_to_yaml(rig);

  // Drop the Q matrix block entirely.
  std::string no_q = yaml;
  const auto q = no_q.find("Q: !!opencv-matrix");
  REQUIRE(q != std::string::npos);
  const auto next = no_q.find("baseline_m", q);
  no_q.erase(q, next - q);
  CHECK_THROWS_WITH(stereo_rig_from_yaml(no_q, "x.yaml"), "x.yaml: field 'Q' is missing");

  std::string bad_baseline = yaml;
  const auto b = bad_baseline.find("baseline_m:");
  bad_baseline.replace(b, bad_baseline.find('\n', b) - b, "baseline_m: -1.0");
  CHECK_THROWS_WITH(stereo_rig_from_yaml(bad_baseline, "x.yaml"),
                    "x.yaml: field 'baseline_m' must be > 0");

  std::string newer = yaml;
  const auto v = newer.find("format_version:");
  newer.replace(v, newer.find('\n', v) - v, "format_version: 99");
  CHECK_THROWS_WITH(stereo_rig_from_yaml(newer, "x.yaml"),
                    Catch::Contains("format_version") && Catch::Contains("newer"));

  const std::string path = temp_path("rig_bad_shape.yaml");
  std::string bad_shape = yaml;
  const auto k = bad_shape.find("K1: !!opencv-matrix");
  const auto rows = bad_shape.find("rows: 3", k);
  bad_shape.replace(rows, 7, "rows: 2");
  const auto data = bad_shape.find("data: [", k);
  const auto end = bad_shape.find(']', data);
  bad_shape.replace(data, end - data + 1, "data: [ 1., 0., 0., 0., 1., 0. ]");
  write_text(path, bad_shape);
  CHECK_THROWS_WITH(load_stereo_rig(path), path + ": field 'K1' must be a 3x3 matrix");

  CHECK_THROWS_WITH(load_stereo_rig(temp_path("does_not_exist.yaml")),
                    Catch::Contains("cannot open rig file"));
  write_text(temp_path("garbage.yaml"), "this: [is not: a rig");
  CHECK_THROWS_AS(load_stereo_rig(temp_path("garbage.yaml")), Error);
}
