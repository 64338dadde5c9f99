// svnav-calibrate end to end: outputs of a file run, a check run, and every error it reports.
#include <catch2/catch.hpp>

#ifdef SVNAV_CALIBRATE_EXE

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <sys/wait.h>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "svnav/calibration.hpp"
#include "svnav/camera.hpp"
#include "svnav/stereo_rig.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;
using namespace svnav;

namespace {

struct Run {
  int code = -1;
  std::string out, err;
};

// Runs svnav-calibrate with `args` (shell syntax) in `dir`.
Run calibrate(const std::string& dir, const std::string& args) {
  const std::string cmd = "cd '" + dir +
                          "' && env -u DISPLAY -u WAYLAND_DISPLAY '" SVNAV_CALIBRATE_EXE "' " +
                          args + " > out.txt 2> err.txt < /dev/null";
  const int status = std::system(cmd.c_str());
  Run r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = test::read_text(dir + "/out.txt");
  r.err = test::read_text(dir + "/err.txt");
  return r;
}

const std::string kData = SVNAV_OPENCV_DATA_DIR;
const std::string kPairs =
    "--left '" + kData + "/left%02d.jpg' --right '" + kData + "/right%02d.jpg'";

}  // namespace

TEST_CASE("svnav-calibrate on the OpenCV pairs writes the rig, report, ROS files and preview",
          "[calibrate_app]") {
  const std::string dir = test::fresh_dir("app_files");
  const Run r = calibrate(dir, kPairs +
                                   " --board 9x6 --square 0.025 --output out/rig.yaml "
                                   "--report report.json --ros-dir ros --preview rect.png");
  INFO(r.err);
  REQUIRE(r.code == 0);
  CHECK(r.err.empty());
  CHECK_THAT(r.out, Catch::Contains("Calibrated from 13 of 13 pairs"));
  CHECK_THAT(r.out, Catch::Contains("What to do next"));
  CHECK_THAT(r.out, Catch::Contains("y coverage"));
  const StereoRig rig = load_stereo_rig(dir + "/out/rig.yaml");
  CHECK(rig.rectify);
  CHECK(rig.T_robot_cam.isApprox(camera_mount(0.20, 0.0, 0.10)));
  const auto j = nlohmann::json::parse(test::read_text(dir + "/report.json"));
  for (const char* key :
       {"pairs_detected", "pairs_used", "rms_px", "epipolar_rms_px", "baseline_m", "left", "right",
        "coverage", "vertical_misalignment_px", "rectify", "seconds"})
    CHECK(j.contains(key));
  CHECK(j["pairs_used"] == 13);
  CHECK(j["rms_px"].get<double>() <= 0.45);
  CHECK(j["epipolar_rms_px"].get<double>() <= 0.22);
  CHECK(j["seconds"].get<double>() > 0.0);
  CHECK(j["baseline_m"].get<double>() == Approx(rig.baseline_m));
  CHECK_THAT(test::read_text(dir + "/ros/left.yaml"), Catch::Contains("camera_name: stereo/left"));
  CHECK_THAT(test::read_text(dir + "/ros/right.yaml"), Catch::Contains("projection_matrix"));
  const cv::Mat preview = cv::imread(dir + "/rect.png");
  CHECK(preview.size() == cv::Size(1280, 480));
  // Nothing temporary is left behind.
  for (const auto& e : fs::recursive_directory_iterator(dir))
    CHECK(e.path().filename().string().find(".tmp") == std::string::npos);

  // --check on the same pairs evaluates the rig without recalibrating.
  const Run c = calibrate(dir, kPairs + " --check out/rig.yaml --report check.json");
  INFO(c.err);
  REQUIRE(c.code == 0);
  CHECK_THAT(c.out, Catch::Contains("Checked the rig on 13 of 13 pairs"));
  const auto k = nlohmann::json::parse(test::read_text(dir + "/check.json"));
  CHECK(k["epipolar_rms_px"].get<double>() == Approx(j["epipolar_rms_px"].get<double>()));
  CHECK(k["rectify"] == true);
}

TEST_CASE("svnav-calibrate: options, directories and list files", "[calibrate_app]") {
  const std::string dir = test::fresh_dir("app_lists");
  fs::create_directories(dir + "/L");
  fs::create_directories(dir + "/R");
  std::ofstream list(dir + "/right.txt");
  list << "# right images\n";
  for (int id : test::opencv_pair_ids()) {
    fs::copy_file(test::opencv_image("left", id), dir + "/L/" + std::to_string(id) + ".jpg");
    list << test::opencv_image("right", id) << "\n";
  }
  list.close();
  const Run r = calibrate(dir,
                          "--left L --right right.txt --alpha 1 --rectify never "
                          "--mount-height 0.3 --mount-tilt-deg 10");
  INFO(r.err);
  REQUIRE(r.code == 0);
  CHECK_THAT(r.out, Catch::Contains("forced off"));
  const StereoRig rig = load_stereo_rig(dir + "/rig.yaml");
  CHECK_FALSE(rig.rectify);
  CHECK(rig.T_robot_cam.isApprox(camera_mount(0.3, deg_to_rad(10.0), 0.10)));

  // A printable 7x5 board with 30 mm squares at 100 dpi: 118 px squares.
  const Run b = calibrate(dir, "--make-board board.png --board 7x5 --square 0.03 --dpi 100");
  REQUIRE(b.code == 0);
  CHECK_THAT(b.out, Catch::Contains("squares of 118 px = 29.97 mm at 100 dpi"));
  const cv::Mat board = cv::imread(dir + "/board.png", cv::IMREAD_GRAYSCALE);
  CHECK(board.size() == cv::Size(8 * 118 + 2 * 59, 6 * 118 + 2 * 59));
  ChessboardParams seven_by_five;
  seven_by_five.inner_corners = {7, 5};
  ChessboardDetector detector(seven_by_five);
  std::vector<cv::Point2f> corners;
  CHECK(detector.detect(board, corners));
}

// Runs svnav-calibrate in `dir` expecting failure with `message` on stderr; an existing
// rig.yaml there must survive.
TEST_CASE("svnav-calibrate live mode on two recorded videos", "[calibrate_app]") {
  // The --camera code path with video files as the source: each pair held for 2 frames.
  const std::string dir = test::fresh_dir("app_live_video");
  const int fourcc = cv::VideoWriter::fourcc('M', 'J', 'P', 'G');
  cv::VideoWriter wl(dir + "/l.avi", fourcc, 10.0, {640, 480});
  cv::VideoWriter wr(dir + "/r.avi", fourcc, 10.0, {640, 480});
  REQUIRE(wl.isOpened());
  for (int id : {1, 2, 3, 4, 6, 7, 12, 13}) {
    const cv::Mat l = cv::imread(test::opencv_image("left", id));
    const cv::Mat r = cv::imread(test::opencv_image("right", id));
    for (int k = 0; k < 2; ++k) {
      wl.write(l);
      wr.write(r);
    }
  }
  wl.release();
  wr.release();
  const Run r = calibrate(dir,
                          "--video l.avi,r.avi --save-dir pairs --report report.json "
                          "--preview p.png");
  INFO(r.out << r.err);
  REQUIRE(r.code == 0);
  CHECK_THAT(r.out, Catch::Contains("accepted pair 1 (frame "));
  CHECK_THAT(r.out, Catch::Contains("The stream ended with"));
  CHECK_THAT(r.out, Catch::Contains("--left 'pairs/left_*.png' --right 'pairs/right_*.png'"));
  const auto j = nlohmann::json::parse(test::read_text(dir + "/report.json"));
  const int used = j["pairs_used"].get<int>();
  CHECK(used >= 4);
  CHECK(expand_image_paths(dir + "/pairs/left_*.png").size() == static_cast<size_t>(used));
  CHECK(j["rms_px"].get<double>() <= 0.45);
  CHECK(fs::exists(dir + "/p.png"));
  CHECK_NOTHROW(load_stereo_rig(dir + "/rig.yaml"));
}

static void fails(const std::string& dir, const std::string& args, const std::string& message) {
  std::ofstream(dir + "/rig.yaml") << "previous";
  const Run r = calibrate(dir, args);
  INFO("svnav-calibrate " << args << "\nstderr: " << r.err);
  CHECK(r.code != 0);
  CHECK_THAT(r.err, Catch::Contains(message));
  CHECK(test::read_text(dir + "/rig.yaml") == "previous");
}

TEST_CASE("svnav-calibrate input errors: no files, counts, unreadable, sizes, too few boards",
          "[calibrate_app][badarg]") {
  const std::string dir = test::fresh_dir("app_input_errors");
  fails(dir, "--left '/nonexistent/left*.jpg' --right '/nonexistent/right*.jpg'",
        "--left: '/nonexistent/left*.jpg': no image files match");
  fails(dir, "--left '" + kData + "/left%02d.jpg' --right '" + kData + "/right0*.jpg'",
        "13 left images but 9 right images");

  std::ofstream(dir + "/fake.jpg") << "not an image";
  std::ofstream(dir + "/left.txt") << test::opencv_image("left", 1) << "\n"
                                   << test::opencv_image("left", 2) << "\n";
  std::ofstream(dir + "/right.txt") << test::opencv_image("right", 1) << "\nfake.jpg\n";
  fails(dir, "--left left.txt --right right.txt", "fake.jpg': cannot read the image");

  cv::Mat small;
  cv::resize(cv::imread(test::opencv_image("right", 2)), small, {320, 240});
  cv::imwrite(dir + "/small.png", small);
  std::ofstream(dir + "/right2.txt") << test::opencv_image("right", 1) << "\nsmall.png\n";
  fails(dir, "--left left.txt --right right2.txt", "small.png' is 320x240");

  const cv::Mat blank(480, 640, CV_8UC1, cv::Scalar(128));
  cv::imwrite(dir + "/blank.png", blank);
  std::ofstream(dir + "/left3.txt") << test::opencv_image("left", 1) << "\nblank.png\n"
                                    << test::opencv_image("left", 3) << "\n";
  std::ofstream(dir + "/right3.txt") << test::opencv_image("right", 1) << "\n"
                                     << test::opencv_image("right", 2) << "\nblank.png\n";
  const Run r = calibrate(dir, "--left left3.txt --right right3.txt");
  CHECK(r.code == 1);
  CHECK_THAT(r.err, Catch::Contains("only 1 of 3 pairs"));
  CHECK_THAT(r.err, Catch::Contains("blank.png / right02.jpg: board not found in the left image"));
  CHECK_THAT(r.err, Catch::Contains("left03.jpg / blank.png: board not found in the right image"));
}

TEST_CASE("svnav-calibrate option and mode errors", "[calibrate_app][badarg]") {
  const std::string dir = test::fresh_dir("app_option_errors");
  fails(dir, kPairs + " --board 9by6", "--board must look like WIDTHxHEIGHT");
  fails(dir, kPairs + " --alpha 2", "CalibrationParams.alpha");
  fails(dir, "--make-board b.png --dpi 10", "--dpi must be in 50..2400");
  fails(dir, "", "give both --left and --right");
  fails(dir, "--camera 0,1 " + kPairs, "cannot be combined");
  fails(dir, "--camera 0", "--camera must be two devices");
  fails(dir, "--video a.avi,b.avi", "video 'a.avi': no such file");
  fails(dir, "--video a.avi,b.avi --show", "--show needs a display");
  fails(dir, "--video a.avi,b.avi --camera 0,1", "cannot be combined");
  fails(dir, "--camera /dev/video98,/dev/video99", "camera '/dev/video98': no such device");
  fails(dir, kPairs + " --check missing.yaml", "missing.yaml: cannot open rig file");
  // Output errors come after the work: a small set keeps this quick.
  std::ofstream list_l(dir + "/l.txt"), list_r(dir + "/r.txt");
  for (int id : {1, 2, 3, 4}) {
    list_l << test::opencv_image("left", id) << "\n";
    list_r << test::opencv_image("right", id) << "\n";
  }
  list_l.close();
  list_r.close();
  fails(dir, "--left l.txt --right r.txt --output /proc/no/such/dir/rig.yaml", "cannot write");
}

#endif  // SVNAV_CALIBRATE_EXE
