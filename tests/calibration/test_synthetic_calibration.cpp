// Synthetic calibration: svnav-calibrate on chessboard pairs rendered through the simulated
// rig (lens distortion, a misaligned right camera, sensor noise), whose true calibration is
// known exactly, recovers the focal lengths within 0.5 % and the baseline within 1 %.
#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include <sys/wait.h>
#include <cmath>
#include <cstdlib>
#include <string>

#include "svnav/sim/chessboard.hpp"
#include "svnav/stereo_rig.hpp"
#include "test_util.hpp"

using namespace svnav;

namespace {

/// A cheap webcam pair: barrel distortion, the right camera a few tenths of a degree off and
/// 1 mm off its nominal place, noisy sensors.
sim::SimCameraParams webcam_rig() {
  sim::SimCameraParams c;
  c.focal_px = 560.0;
  c.distortion_left = {-0.12, 0.03, 0.0, 0.0, 0.0};
  c.distortion_right = {-0.10, 0.02, 0.0, 0.0, 0.0};
  c.right_rotation_deg = {0.3, -0.4, 0.2};
  c.right_offset_m = {0.0, 0.001, 0.0};
  c.noise_sigma = 1.5;
  return c;
}

/// Runs the built svnav-calibrate with `args` (shell syntax) in `dir`; returns its exit code.
int run_calibrate(const std::string& dir, const std::string& args) {
  const std::string cmd = "cd '" + dir + "' && env -u DISPLAY -u WAYLAND_DISPLAY '" +
                          SVNAV_CALIBRATE_EXE + "' " + args + " > out.txt 2> err.txt < /dev/null";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

double rel_error(double measured, double truth) {
  return std::abs(measured - truth) / std::abs(truth);
}

}  // namespace

TEST_CASE("svnav-calibrate on rendered chessboard pairs recovers the simulated rig",
          "[synthetic_calibration]") {
  const std::string dir = test::fresh_dir("synthetic_calibration");
  const sim::SimCameraParams cam = webcam_rig();
  const sim::ChessboardParams board;  // 9x6 inner corners, 25 mm squares
  const int pairs = 14;
  const StereoRig truth = sim::write_chessboard_set(dir, cam, board, pairs, 11);

  const int code = run_calibrate(dir,
                                 "--left left%02d.png --right right%02d.png --board 9x6 "
                                 "--square 0.025 --output rig.yaml --report report.json");
  INFO("stderr: " << test::read_text(dir + "/err.txt"));
  REQUIRE(code == 0);
  const StereoRig rig = load_stereo_rig(dir + "/rig.yaml");
  const auto report = nlohmann::json::parse(test::read_text(dir + "/report.json"));
  CHECK(report["pairs_used"].get<int>() >= pairs - 2);
  CHECK(report["rms_px"].get<double>() < 0.3);

  const double fx1 = rel_error(rig.K1.at<double>(0, 0), truth.K1.at<double>(0, 0));
  const double fy1 = rel_error(rig.K1.at<double>(1, 1), truth.K1.at<double>(1, 1));
  const double fx2 = rel_error(rig.K2.at<double>(0, 0), truth.K2.at<double>(0, 0));
  const double fy2 = rel_error(rig.K2.at<double>(1, 1), truth.K2.at<double>(1, 1));
  const double baseline = rel_error(rig.baseline_m, truth.baseline_m);
  const double cx1_px = std::abs(rig.K1.at<double>(0, 2) - truth.K1.at<double>(0, 2));
  const double cy1_px = std::abs(rig.K1.at<double>(1, 2) - truth.K1.at<double>(1, 2));
  INFO("pairs used " << report["pairs_used"] << ", rms " << report["rms_px"]
                     << " px; relative errors: left fx " << fx1 << " fy " << fy1 << ", right fx "
                     << fx2 << " fy " << fy2 << ", baseline " << baseline << " ("
                     << rig.baseline_m * 1000 << " mm, true " << truth.baseline_m * 1000
                     << " mm); left principal point off by " << cx1_px << ", " << cy1_px
                     << " px; left k1 " << rig.D1.at<double>(0) << " (true -0.12)");
  CHECK(fx1 < 0.005);
  CHECK(fy1 < 0.005);
  CHECK(fx2 < 0.005);
  CHECK(fy2 < 0.005);
  CHECK(baseline < 0.01);
  CHECK(cx1_px < 3.0);
  CHECK(cy1_px < 3.0);
  CHECK(rig.D1.at<double>(0) == Approx(-0.12).margin(0.01));
  // The rig is misaligned, so the tool rectifies.
  CHECK(rig.rectify);
}
