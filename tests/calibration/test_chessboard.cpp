#include <catch2/catch.hpp>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>

#include "svnav/calibration.hpp"
#include "svnav/error.hpp"
#include "synthetic_board.hpp"
#include "test_util.hpp"

using namespace svnav;
using svnav::test::BoardPose;

namespace {

// A board tilted 20 degrees about x and 15 about y, 0.5 m ahead, in a 640x480 camera.
struct Scene {
  StereoRig rig = StereoRig::ideal({640, 480}, 560.0, 0.063);
  cv::Size inner{9, 6};
  double square = 0.025;
  BoardPose pose{{0.35, 0.26, 0.05}, {-0.09, -0.05, 0.5}};
};

// Detects the board in `img` and returns the mean distance to `truth` (the detector's canonical
// order may be the reverse of the rendering's); -1 when not found.
double detection_error(ChessboardDetector& detector, const cv::Mat& img,
                       const std::vector<cv::Point2f>& truth) {
  std::vector<cv::Point2f> found;
  if (!detector.detect(img, found) || found.size() != truth.size()) return -1.0;
  if (cv::norm(found.front() - truth.front()) > cv::norm(found.front() - truth.back()))
    std::reverse(found.begin(), found.end());
  return test::mean_error_px(found, truth);
}

}  // namespace

TEST_CASE("chessboard parameters, object points and printable boards", "[chessboard][badarg]") {
  SECTION("ChessboardParams.validate names the broken field") {
    ChessboardParams p;
    CHECK_NOTHROW(p.validate());
    p.inner_corners = {2, 6};
    CHECK_THROWS_WITH(p.validate(), Catch::Contains("ChessboardParams.inner_corners"));
    p = {};
    p.square_m = 0.0;
    CHECK_THROWS_WITH(p.validate(), Catch::Contains("ChessboardParams.square_m"));
    p = {};
    p.refine_window_fraction = 0.55;
    CHECK_THROWS_WITH(p.validate(), Catch::Contains("ChessboardParams.refine_window_fraction"));
    p = {};
    p.detection_area_px = 100;
    CHECK_THROWS_WITH(p.validate(), Catch::Contains("ChessboardParams.detection_area_px"));
    p = {};
    p.min_border_px = -1;
    CHECK_THROWS_WITH(p.validate(), Catch::Contains("ChessboardParams.min_border_px"));
    CHECK_THROWS_AS(ChessboardDetector(p), Error);
  }
  SECTION("object points are row-major with the square size") {
    ChessboardParams p;
    p.inner_corners = {4, 3};
    p.square_m = 0.03;
    const auto pts = p.object_points();
    REQUIRE(pts.size() == 12);
    CHECK(pts[1].x == Approx(0.03));
    CHECK(pts[4].y == Approx(0.03));
    CHECK(pts[11].x == Approx(0.09));
    CHECK(pts[11].z == 0.0f);
  }
  SECTION("a rendered printable board is found by the detector") {
    // Half a square of margin, as svnav-calibrate --make-board prints it.
    const cv::Mat board = render_chessboard({9, 6}, 30, 15);
    CHECK(board.size() == cv::Size(10 * 30 + 30, 7 * 30 + 30));
    CHECK(board.at<uchar>(15 + 5, 15 + 5) == 0);     // top-left square black
    CHECK(board.at<uchar>(15 + 5, 15 + 35) == 255);  // its neighbour white
    CHECK(board.at<uchar>(5, 5) == 255);             // margin
    ChessboardDetector detector;
    std::vector<cv::Point2f> found;
    REQUIRE(detector.detect(board, found));
    // The first inner corner sits one square in from the pattern's corner (pixel edges at -0.5).
    CHECK(found.front().x == Approx(15 + 30 - 0.5).margin(0.1));
    CHECK(found.front().y == Approx(15 + 30 - 0.5).margin(0.1));
    CHECK_THROWS_WITH(render_chessboard({9, 2}, 30, 10), Catch::Contains("inner_corners"));
    CHECK_THROWS_WITH(render_chessboard({9, 6}, 3, 10), Catch::Contains("square_px"));
    CHECK_THROWS_WITH(render_chessboard({9, 6}, 30, -1), Catch::Contains("margin_px"));
  }
}

TEST_CASE("chessboard detector on rendered boards", "[chessboard]") {
  SECTION("classic detector finds the synthetic corners to a few hundredths of a pixel") {
    const Scene s;
    std::vector<cv::Point2f> truth;
    const cv::Mat img =
        test::render_board(s.rig.K1, s.rig.image_size, s.inner, s.square, s.pose, truth);
    ChessboardDetector detector;
    const double err = detection_error(detector, img, truth);
    CHECK(err >= 0.0);
    CHECK(err < 0.05);

    // The sector-based detector also finds it (docs/calibration.md compares the two).
    ChessboardParams sb;
    sb.detector = CornerDetector::kSectorBased;
    ChessboardDetector sb_detector(sb);
    const double sb_err = detection_error(sb_detector, img, truth);
    CHECK(sb_err >= 0.0);
    CHECK(sb_err < 0.2);
  }
  SECTION("first corner is the upper end of the board's diagonal") {
    const Scene s;
    std::vector<cv::Point2f> truth, found;
    // Rotated 180 degrees in the image plane: the detector's raw order would start at the bottom.
    BoardPose upside_down = s.pose;
    upside_down.rvec = {0.0, 0.0, kPi};
    upside_down.tvec = {0.1, 0.06, 0.55};
    const cv::Mat img =
        test::render_board(s.rig.K1, s.rig.image_size, s.inner, s.square, upside_down, truth);
    ChessboardDetector detector;
    REQUIRE(detector.detect(img, found));
    CHECK(found.front().y < found.back().y);
    const cv::Mat img2 =
        test::render_board(s.rig.K1, s.rig.image_size, s.inner, s.square, s.pose, truth);
    REQUIRE(detector.detect(img2, found));
    CHECK(found.front().y < found.back().y);
  }
  SECTION("large images are detected downscaled and refined at full resolution") {
    // 1600x1200 camera with the same field of view as the 640x480 scene.
    const Scene s;
    const double k = 2.5;
    cv::Mat K = s.rig.K1.clone();
    K.at<double>(0, 0) *= k;
    K.at<double>(1, 1) *= k;
    K.at<double>(0, 2) = (K.at<double>(0, 2) + 0.5) * k - 0.5;
    K.at<double>(1, 2) = (K.at<double>(1, 2) + 0.5) * k - 0.5;
    std::vector<cv::Point2f> truth;
    const cv::Mat img = test::render_board(K, {1600, 1200}, s.inner, s.square, s.pose, truth, 1.2);
    ChessboardDetector detector;
    const double err = detection_error(detector, img, truth);
    CHECK(err >= 0.0);
    CHECK(err < 0.08);
  }
  SECTION("boards too close to the image border and images without a board are rejected") {
    const Scene s;
    std::vector<cv::Point2f> truth, found;
    const cv::Mat img =
        test::render_board(s.rig.K1, s.rig.image_size, s.inner, s.square, s.pose, truth);
    float edge = 1e9f;  // closest distance of a corner to the image border
    for (const cv::Point2f& p : truth)
      edge = std::min({edge, p.x, p.y, 639.0f - p.x, 479.0f - p.y});
    ChessboardParams near;
    near.min_border_px = static_cast<int>(edge) - 2;
    ChessboardDetector accepts(near);
    CHECK(accepts.detect(img, found));
    near.min_border_px = static_cast<int>(edge) + 2;
    ChessboardDetector rejects(near);
    CHECK_FALSE(rejects.detect(img, found));
    CHECK(found.empty());

    ChessboardDetector detector;
    const cv::Mat blank(480, 640, CV_8UC1, cv::Scalar(128));
    CHECK_FALSE(detector.detect(blank, found));
    ChessboardParams fast;
    fast.fast_check = true;
    ChessboardDetector fast_detector(fast);
    CHECK_FALSE(fast_detector.detect(blank, found));
    CHECK(fast_detector.detect(img, found));
  }
}

TEST_CASE("classic detector is more accurate than the sector-based one on synthetic views",
          "[chessboard][slow]") {
  // The measurement behind the default detector (docs/calibration.md); -s prints the errors.
  const Scene s;
  const auto poses = test::random_poses(s.rig, s.inner, s.square, 8, 40.0, 5);
  REQUIRE(poses.size() == 8);
  ChessboardParams sb;
  sb.detector = CornerDetector::kSectorBased;
  ChessboardDetector classic_detector, sb_detector(sb);
  double classic_sq = 0.0, sb_sq = 0.0;
  for (size_t i = 0; i < poses.size(); ++i) {
    std::vector<cv::Point2f> truth;
    const cv::Mat img = test::render_board(s.rig.K1, s.rig.image_size, s.inner, s.square, poses[i],
                                           truth, 0.8, 2.0, static_cast<unsigned>(i + 1));
    const double c = detection_error(classic_detector, img, truth);
    const double b = detection_error(sb_detector, img, truth);
    REQUIRE(c >= 0.0);
    REQUIRE(b >= 0.0);
    classic_sq += c * c;
    sb_sq += b * b;
  }
  const double classic_px = std::sqrt(classic_sq / 8), sb_px = std::sqrt(sb_sq / 8);
  CHECK(classic_px < 0.05);
  CHECK(sb_px > 2.0 * classic_px);
}

TEST_CASE("detect_stereo_views on the OpenCV pairs and on bad files", "[chessboard][badarg]") {
  SECTION("all 26 OpenCV chessboard images are detected with their left-right order") {
    const DetectedViews d = test::opencv_views();
    CHECK(d.image_size == cv::Size(640, 480));
    REQUIRE(d.views.size() == 13);
    for (const StereoView& v : d.views) {
      INFO(v.name);
      REQUIRE(v.found());
      CHECK(v.left_px.size() == 54);
      // Matching corners: same row order, and the right image is shifted left by the disparity.
      CHECK(v.left_px.front().y < v.left_px.back().y);
      for (size_t k = 0; k < v.left_px.size(); ++k) CHECK(v.left_px[k].x > v.right_px[k].x);
    }
    CHECK(d.views[0].name == "left01.jpg / right01.jpg");
  }
  SECTION("detect_stereo_views reports bad inputs by file") {
    const std::string dir = test::fresh_dir("detect_badarg");
    const auto left = test::opencv_images("left");
    const auto right = test::opencv_images("right");
    ChessboardParams board;
    CHECK_THROWS_WITH(detect_stereo_views({}, {}, board), Catch::Contains("no image pairs"));
    CHECK_THROWS_WITH(detect_stereo_views(left, {right.begin(), right.end() - 1}, board),
                      Catch::Contains("13 left images but 12 right images"));

    const std::string not_image = dir + "/broken.jpg";
    std::ofstream(not_image) << "not a jpeg";
    CHECK_THROWS_WITH(detect_stereo_views({left[0], left[1]}, {right[0], not_image}, board),
                      Catch::Contains("broken.jpg") && Catch::Contains("cannot read"));

    cv::Mat small;
    cv::resize(cv::imread(right[1]), small, {320, 240});
    const std::string small_path = dir + "/small.png";
    cv::imwrite(small_path, small);
    CHECK_THROWS_WITH(detect_stereo_views({left[0], left[1]}, {right[0], small_path}, board),
                      Catch::Contains("small.png' is 320x240") && Catch::Contains("same size"));
  }
}

TEST_CASE("corner order and ROS view parameters", "[chessboard]") {
  SECTION("align_corner_order undoes reversals and quarter turns") {
    std::vector<cv::Point2f> grid;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c)
        grid.emplace_back(100.0f + 20.0f * c + 3.0f * r, 50.0f + 20.0f * r);
    // Reversed: a half turn of the order.
    std::vector<cv::Point2f> other(grid.rbegin(), grid.rend());
    for (auto& p : other) p.x -= 30.0f;  // the right camera sees it shifted
    align_corner_order(grid, {4, 4}, other);
    for (size_t k = 0; k < grid.size(); ++k) CHECK(other[k].x == Approx(grid[k].x - 30.0f));
    // A quarter turn (square board): new[r][c] = old[c][3 - r].
    std::vector<cv::Point2f> turned(16);
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) turned[r * 4 + c] = grid[static_cast<size_t>(c * 4 + (3 - r))];
    align_corner_order(grid, {4, 4}, turned);
    for (size_t k = 0; k < grid.size(); ++k) CHECK(turned[k] == grid[k]);
  }
  SECTION("view parameters and coverage follow ROS camera_calibration") {
    // An axis-aligned 4x3 board, 300x200 px, centred in a 640x480 image.
    std::vector<cv::Point2f> c;
    for (int r = 0; r < 3; ++r)
      for (int col = 0; col < 4; ++col) c.emplace_back(170.0f + 100.0f * col, 140.0f + 100.0f * r);
    const ViewParams v = view_params(c, {4, 3}, {640, 480});
    const double area = 300.0 * 200.0, border = std::sqrt(area);
    CHECK(v.size == Approx(std::sqrt(area / (640.0 * 480.0))));
    CHECK(v.skew == Approx(0.0).margin(1e-12));
    CHECK(v.x == Approx((320.0 - border / 2) / (640.0 - border)));
    CHECK(v.y == Approx((240.0 - border / 2) / (480.0 - border)));

    // Shearing the right column by 30 px raises the skew: 2 * |90deg - angle|.
    std::vector<cv::Point2f> sheared = c;
    sheared[3].x += 0;
    sheared[11].x += 30.0f;
    sheared[7].x += 15.0f;
    const double angle =
        std::acos(cv::Vec2d(-300, 0).dot(cv::Vec2d(30, 200)) / (300.0 * std::hypot(30.0, 200.0)));
    CHECK(view_params(sheared, {4, 3}, {640, 480}).skew == Approx(2.0 * std::abs(kPi / 2 - angle)));

    CHECK(view_distance(v, v) == 0.0);
    ViewParams a, b;
    a.x = 0.1;
    b.x = 0.5;
    b.size = 0.3;
    a.skew = 0.2;
    CHECK(view_distance(a, b) == Approx(0.4 + 0.3 + 0.2));
    const Coverage cov = coverage({a, b});
    CHECK(cov.x == Approx(0.4 / 0.4));
    CHECK(cov.y == Approx(0.0));
    CHECK(cov.size == Approx(0.3 / 0.4));
    CHECK(cov.skew == Approx(0.2 / 0.5));
    CHECK_FALSE(cov.complete());
    CHECK(coverage({}).x == 0.0);
    CoverageRanges bad;
    bad.skew = 0.0;
    CHECK_THROWS_WITH(bad.validate(), Catch::Contains("CoverageRanges.skew"));
  }
}

TEST_CASE("chessboard functions reject bad input in every build type", "[chessboard][badarg]") {
  ChessboardDetector detector;
  std::vector<cv::Point2f> corners;
  CHECK_THROWS_WITH(detector.detect(cv::Mat(), corners), Catch::Contains("an empty one"));
  CHECK_THROWS_WITH(detector.detect(cv::Mat(100, 100, CV_16UC1, cv::Scalar(0)), corners),
                    Catch::Contains("CV_16UC1"));
  const cv::Size inner(9, 6);
  const std::vector<cv::Point2f> board(54, cv::Point2f(1, 1)), short_board(53);
  std::vector<cv::Point2f> other = short_board;
  CHECK_THROWS_WITH(align_corner_order(board, inner, other), Catch::Contains("54"));
  CHECK_THROWS_WITH(view_params(short_board, inner, {640, 480}), Catch::Contains("got 53"));
  StereoView view;
  CHECK_THROWS_WITH(detect_stereo_view(detector, cv::Mat(480, 640, CV_8UC1, cv::Scalar(0)),
                                       cv::Mat(240, 320, CV_8UC1, cv::Scalar(0)), view),
                    Catch::Contains("differ in size"));
}
