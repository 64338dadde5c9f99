#include <catch2/catch.hpp>

#include <Eigen/Core>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <filesystem>

#include "sim_test_util.hpp"
#include "svnav/error.hpp"

using namespace svnav;
using namespace svnav::sim;

namespace {

SimCameraParams distorted_rig() {
  SimCameraParams c;
  c.distortion_left = {-0.2, 0.05, 0.0008, -0.0005, 0.0};
  c.distortion_right = {-0.18, 0.04, -0.0006, 0.0007, 0.0};
  c.right_rotation_deg = {0.3, -0.4, 0.2};
  c.noise_sigma = 1.0;
  return c;
}

bool detect(const cv::Mat& img, const ChessboardParams& b, std::vector<cv::Point2f>& corners) {
  const cv::Size pattern(b.inner_corners_x, b.inner_corners_y);
  if (!cv::findChessboardCorners(img, pattern, corners,
                                 cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE))
    return false;
  cv::cornerSubPix(img, corners, cv::Size(5, 5), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 50, 1e-4));
  return true;
}

/// Largest distance between detected and true corners (either corner order).
double worst_error(const std::vector<cv::Point2f>& detected,
                   const std::vector<cv::Point2f>& truth) {
  double fwd = 0, rev = 0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    fwd = std::max(fwd, cv::norm(detected[i] - truth[i]));
    rev = std::max(rev, cv::norm(detected[truth.size() - 1 - i] - truth[i]));
  }
  return std::min(fwd, rev);
}

std::vector<cv::Point2f> project(const std::vector<cv::Point3f>& pts, const Eigen::Isometry3d& T,
                                 const cv::Mat& K, const cv::Mat& D) {
  cv::Mat R, rvec, tvec;
  cv::eigen2cv(Eigen::Matrix3d(T.linear()), R);
  cv::Rodrigues(R, rvec);
  cv::eigen2cv(Eigen::Vector3d(T.translation()), tvec);
  std::vector<cv::Point2f> out;
  cv::projectPoints(pts, rvec, tvec, K, D, out);
  return out;
}

}  // namespace

TEST_CASE("chessboard: rendered corners are where the true calibration projects them",
          "[chessboard]") {
  const SimCameraParams cam = distorted_rig();
  const ChessboardParams board;
  const StereoRig rig = true_rig(cam);
  const auto poses = chessboard_poses(cam, board, 3, 5);
  REQUIRE(poses.size() == 3);
  const auto corners3d = chessboard_corners(board);
  REQUIRE(corners3d.size() == 54);
  const Eigen::Isometry3d T_right_left = right_in_left(cam).inverse();
  const ChessboardRenderer renderer(cam, board);
  for (const auto& T : poses) {
    cv::Mat left, right;
    renderer.render(T, 9, left, right);
    REQUIRE(left.type() == CV_8UC1);
    std::vector<cv::Point2f> dl, dr;
    REQUIRE(detect(left, board, dl));
    REQUIRE(detect(right, board, dr));
    CHECK(worst_error(dl, project(corners3d, T, rig.K1, rig.D1)) < 0.15);
    CHECK(worst_error(dr, project(corners3d, T_right_left * T, rig.K2, rig.D2)) < 0.15);
  }
}

TEST_CASE("chessboard: OpenCV stereo calibration on the rendered set recovers the true rig",
          "[chessboard][slow]") {
  SimCameraParams cam = distorted_rig();
  cam.distortion_left = {-0.12, 0.03, 0.0, 0.0, 0.0};
  cam.distortion_right = {-0.1, 0.02, 0.0, 0.0, 0.0};
  const ChessboardParams board;
  const auto dir = std::filesystem::path(SVNAV_BINARY_DIR) / "tests" / "sim" / "chessboards";
  std::filesystem::remove_all(dir);
  const StereoRig truth = write_chessboard_set(dir.string(), cam, board, 14, 3);
  CHECK(std::filesystem::exists(dir / "left01.png"));
  CHECK(std::filesystem::exists(dir / "right14.png"));
  CHECK_FALSE(std::filesystem::exists(dir / "left15.png"));
  const StereoRig loaded = load_stereo_rig((dir / "true_rig.yaml").string());
  CHECK(cv::norm(loaded.K1, truth.K1) < 1e-9);
  CHECK(loaded.baseline_m == Approx(truth.baseline_m));

  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> il, ir;
  for (int i = 1; i <= 14; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%02d.png", i);
    const cv::Mat l =
        cv::imread((dir / (std::string("left") + name)).string(), cv::IMREAD_GRAYSCALE);
    const cv::Mat r =
        cv::imread((dir / (std::string("right") + name)).string(), cv::IMREAD_GRAYSCALE);
    std::vector<cv::Point2f> cl, cr;
    if (!detect(l, board, cl) || !detect(r, board, cr)) continue;
    il.push_back(cl);
    ir.push_back(cr);
    object.push_back(chessboard_corners(board));
  }
  REQUIRE(il.size() >= 12);
  cv::Mat K1 = cv::initCameraMatrix2D(object, il, truth.image_size);
  cv::Mat K2 = cv::initCameraMatrix2D(object, ir, truth.image_size);
  cv::Mat D1, D2, R, T, E, F;
  const double rms = cv::stereoCalibrate(object, il, ir, K1, D1, K2, D2, truth.image_size, R, T, E,
                                         F, cv::CALIB_USE_INTRINSIC_GUESS | cv::CALIB_FIX_K3);
  CHECK(rms < 0.2);
  CHECK(K1.at<double>(0, 0) == Approx(truth.K1.at<double>(0, 0)).epsilon(0.005));
  CHECK(K2.at<double>(1, 1) == Approx(truth.K2.at<double>(1, 1)).epsilon(0.005));
  CHECK(cv::norm(T) == Approx(truth.baseline_m).epsilon(0.01));
  CHECK(D1.at<double>(0) == Approx(-0.12).margin(0.01));
}

TEST_CASE("chessboard: bad arguments", "[chessboard][badarg]") {
  ChessboardParams big;
  big.square_m = 0.2;  // 2 m wide: cannot fit at 0.35..0.9 m
  CHECK_THROWS_AS(chessboard_poses(SimCameraParams{}, big, 2, 1), Error);
  CHECK_THROWS_AS(
      write_chessboard_set("/proc/cannot/write/here", SimCameraParams{}, ChessboardParams{}, 2, 1),
      Error);
}
