#include <catch2/catch.hpp>

#include <opencv2/core.hpp>

#include <cmath>
#include <random>

#include "svnav/error.hpp"
#include "svnav/geometry.hpp"
#include "svnav/segmenter.hpp"
#include "svnav/triangulation.hpp"

using namespace svnav;

namespace {

constexpr double kFocal = 550.0;
constexpr double kBaseline = 0.063;

StereoRig level_rig() {
  StereoRig rig = StereoRig::ideal({640, 480}, kFocal, kBaseline);
  rig.T_robot_cam = camera_mount(0.20, 0.0, 0.10);
  return rig;
}

int16_t px16_at_depth(double depth_m) {
  return static_cast<int16_t>(
      std::lround(kDisparityScale * disparity_from_depth(kFocal, kBaseline, depth_m)));
}

cv::Mat empty_map(cv::Size size = {640, 480}) {
  return cv::Mat(size, CV_16S, cv::Scalar(kInvalidDisparity16));
}

void paint(cv::Mat& disparity, const cv::Rect& r, double depth_m) {
  disparity(r).setTo(cv::Scalar(px16_at_depth(depth_m)));
}

SegmenterParams params_without_floor() {
  SegmenterParams p;
  p.reject_floor = false;
  return p;
}

}  // namespace

TEST_CASE("segmenter: blob right of centre has its box, area, centre and median depth",
          "[segmenter]") {
  Segmenter seg(level_rig());
  cv::Mat d = empty_map();
  d.setTo(cv::Scalar(px16_at_depth(2.0)));  // background far away, outside the band
  const cv::Rect r(400, 150, 60, 80);
  paint(d, r, 0.30);
  const auto& blobs = seg.segment(d);
  REQUIRE(blobs.size() == 1);
  const Blob& b = blobs[0];
  CHECK(b.side == ImageSide::Right);
  CHECK(b.area_px == 60 * 80);
  CHECK(b.filled_area_px == 62 * 82);  // 3x3 dilation grows the box by one pixel each side
  CHECK(b.bbox_px == cv::Rect(399, 149, 62, 82));
  CHECK(b.centre_px.x == Approx(400 + 29.5));
  CHECK(b.centre_px.y == Approx(150 + 39.5));
  // Depth quantised to 1/16 px of disparity (~0.1 mm here).
  CHECK(b.median_depth_m == Approx(0.30).margin(0.0005));
  CHECK(b.min_depth_m == Approx(0.30).margin(0.0005));
  // Robot frame: camera 0.10 m ahead, 0.20 m high; the centre is right of the axis (y < 0).
  const double x_cam = (429.5 - 319.5) * 0.30 / kFocal;
  CHECK(b.position_robot_m.x() == Approx(0.40).margin(0.001));
  CHECK(b.position_robot_m.y() == Approx(-x_cam).margin(0.001));
  CHECK(b.position_robot_m.z() == Approx(0.20 - (189.5 - 239.5) * 0.30 / kFocal).margin(0.001));
  CHECK(seg.labels().at<int>(200, 430) == b.label);
}

TEST_CASE("segmenter: blob left of centre is on the left side", "[segmenter]") {
  Segmenter seg(level_rig());
  cv::Mat d = empty_map();
  paint(d, {100, 200, 50, 50}, 0.35);
  const auto& blobs = seg.segment(d);
  REQUIRE(blobs.size() == 1);
  CHECK(blobs[0].side == ImageSide::Left);
  CHECK(blobs[0].position_robot_m.y() > 0.0);
  CHECK(blobs[0].median_depth_m == Approx(0.35).margin(0.0005));
}

TEST_CASE("segmenter: split column decides the side of a centred blob", "[segmenter]") {
  cv::Mat d = empty_map();
  paint(d, {300, 200, 30, 30}, 0.30);  // centre column 314.5
  Segmenter middle(level_rig());       // split at 320
  REQUIRE(middle.segment(d).size() == 1);
  CHECK(middle.blobs()[0].side == ImageSide::Left);
  SegmenterParams p;
  p.split_column_px = 310.0;
  Segmenter shifted(level_rig(), p);
  REQUIRE(shifted.segment(d).size() == 1);
  CHECK(shifted.blobs()[0].side == ImageSide::Right);
}

TEST_CASE("segmenter: band edges are inclusive to 1/16 px", "[segmenter]") {
  Segmenter seg(level_rig(), params_without_floor());
  const int lo = seg.band_min_disparity_px16(), hi = seg.band_max_disparity_px16();
  CHECK(lo == 1386);  // 16 * 550 * 0.063 / 0.40, exactly
  CHECK(hi == 2772);  // 16 * 550 * 0.063 / 0.20, exactly
  struct Case {
    int px16;
    bool in_band;
  };
  for (const Case c : {Case{lo - 1, false}, Case{lo, true}, Case{hi, true}, Case{hi + 1, false}}) {
    cv::Mat d = empty_map();
    d(cv::Rect(200, 200, 40, 40)).setTo(cv::Scalar(c.px16));
    CAPTURE(c.px16);
    CHECK(seg.segment(d).size() == (c.in_band ? 1u : 0u));
  }
  // Depths just inside and outside the band.
  for (double depth : {0.199, 0.401}) {
    cv::Mat d = empty_map();
    paint(d, {200, 200, 40, 40}, depth);
    CAPTURE(depth);
    CHECK(seg.segment(d).empty());
  }
  for (double depth : {0.201, 0.399}) {
    cv::Mat d = empty_map();
    paint(d, {200, 200, 40, 40}, depth);
    CAPTURE(depth);
    CHECK(seg.segment(d).size() == 1);
  }
}

TEST_CASE("segmenter: custom depth band", "[segmenter]") {
  SegmenterParams p = params_without_floor();
  p.min_depth_m = 0.5;
  p.max_depth_m = 1.0;
  Segmenter seg(level_rig(), p);
  cv::Mat d = empty_map();
  paint(d, {50, 50, 40, 40}, 0.30);   // nearer than the band
  paint(d, {300, 50, 40, 40}, 0.75);  // in the band
  const auto& blobs = seg.segment(d);
  REQUIRE(blobs.size() == 1);
  CHECK(blobs[0].median_depth_m == Approx(0.75).margin(0.002));
}

TEST_CASE("segmenter: 3x3 dilation merges gaps up to 2 px, not 3 px", "[segmenter]") {
  auto count_blobs = [](int gap_px, int dilation) {
    SegmenterParams p = params_without_floor();
    p.dilation_size_px = dilation;
    Segmenter seg(level_rig(), p);
    cv::Mat d = empty_map();
    paint(d, {100, 100, 40, 40}, 0.30);
    paint(d, {140 + gap_px, 100, 40, 40}, 0.30);
    return seg.segment(d).size();
  };
  CHECK(count_blobs(1, 3) == 1);
  CHECK(count_blobs(2, 3) == 1);
  CHECK(count_blobs(3, 3) == 2);
  CHECK(count_blobs(1, 1) == 2);  // no dilation: any gap separates
  CHECK(count_blobs(4, 5) == 1);  // 5x5 grows by 2 px each side
  CHECK(count_blobs(5, 5) == 2);
}

TEST_CASE("segmenter: merged blob reports the area of its in-band pixels only", "[segmenter]") {
  Segmenter seg(level_rig(), params_without_floor());
  cv::Mat d = empty_map();
  paint(d, {100, 100, 40, 40}, 0.30);
  paint(d, {142, 100, 40, 40}, 0.36);
  const auto& blobs = seg.segment(d);
  REQUIRE(blobs.size() == 1);
  CHECK(blobs[0].area_px == 2 * 40 * 40);
  CHECK(blobs[0].filled_area_px == 84 * 42);
  CHECK(blobs[0].min_depth_m == Approx(0.30).margin(0.0005));
  // Equal halves: the median is the upper-middle disparity, the nearer depth.
  CHECK(blobs[0].median_depth_m == Approx(0.30).margin(0.0005));
}

TEST_CASE("segmenter: median depth of a mixed blob", "[segmenter]") {
  Segmenter seg(level_rig(), params_without_floor());
  cv::Mat d = empty_map();
  paint(d, {200, 100, 60, 70}, 0.25);  // 70 % of the rows
  paint(d, {200, 170, 60, 30}, 0.38);
  const auto& blobs = seg.segment(d);
  REQUIRE(blobs.size() == 1);
  CHECK(blobs[0].median_depth_m == Approx(0.25).margin(0.0005));
  CHECK(blobs[0].min_depth_m == Approx(0.25).margin(0.0005));
}

TEST_CASE("segmenter: components below the minimum area are rejected", "[segmenter]") {
  SegmenterParams p = params_without_floor();
  p.min_area_px = 400;
  Segmenter seg(level_rig(), p);
  cv::Mat d = empty_map();
  paint(d, {100, 100, 19, 20}, 0.30);  // 380 px; 21x22 = 462 px after dilation
  CHECK(seg.segment(d).empty());
  CHECK(seg.rejected_components() == 1);
  paint(d, {300, 100, 20, 20}, 0.30);  // 400 px
  const auto& blobs = seg.segment(d);
  REQUIRE(blobs.size() == 1);
  CHECK(blobs[0].area_px == 400);
  CHECK(seg.rejected_components() == 1);
}

TEST_CASE("segmenter: blobs are sorted by area, largest first", "[segmenter]") {
  Segmenter seg(level_rig(), params_without_floor());
  cv::Mat d = empty_map();
  paint(d, {10, 10, 30, 30}, 0.30);
  paint(d, {300, 300, 60, 60}, 0.30);
  paint(d, {500, 50, 40, 40}, 0.30);
  const auto& blobs = seg.segment(d);
  REQUIRE(blobs.size() == 3);
  CHECK(blobs[0].area_px == 3600);
  CHECK(blobs[1].area_px == 1600);
  CHECK(blobs[2].area_px == 900);
}

TEST_CASE("segmenter: invalid pixels are ignored and small holes are filled", "[segmenter]") {
  Segmenter seg(level_rig(), params_without_floor());
  CHECK(seg.segment(empty_map()).empty());
  cv::Mat d = empty_map();
  const cv::Rect r(200, 200, 60, 60);
  paint(d, r, 0.30);
  // Every third pixel of the blob has no match (a typical low-texture pattern).
  int holes = 0;
  for (int v = r.y; v < r.br().y; ++v) {
    for (int u = r.x; u < r.br().x; ++u) {
      if ((u + v) % 3 == 0) {
        d.at<int16_t>(v, u) = kInvalidDisparity16;
        ++holes;
      }
    }
  }
  const auto& blobs = seg.segment(d);
  REQUIRE(blobs.size() == 1);
  CHECK(blobs[0].area_px == 3600 - holes);
  CHECK(blobs[0].median_depth_m == Approx(0.30).margin(0.0005));
  // Without dilation and with 4-connectivity the same blob falls apart into diagonal strips.
  SegmenterParams p = params_without_floor();
  p.dilation_size_px = 1;
  p.connectivity = 4;
  p.min_area_px = 1;
  Segmenter raw(level_rig(), p);
  CHECK(raw.segment(d).size() > 10);
  // An empty frame after a busy one leaves no stale labels behind.
  CHECK(raw.segment(empty_map()).empty());
  CHECK(raw.rejected_components() == 0);
  CHECK(cv::countNonZero(raw.labels()) == 0);
}

TEST_CASE("segmenter: negative and zero disparities are not obstacles", "[segmenter]") {
  Segmenter seg(level_rig(), params_without_floor());
  cv::Mat d(480, 640, CV_16S, cv::Scalar(0));
  d(cv::Rect(0, 0, 320, 480)).setTo(cv::Scalar(-32000));
  CHECK(seg.segment(d).empty());
}

namespace {

// Disparity of the floor for every pixel of a camera at T_robot_cam (robot z = 0 is the floor);
// rays that do not hit the floor get kInvalidDisparity16. Optional uniform noise (px).
cv::Mat floor_disparity(const StereoRig& rig, double noise_px, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> noise(-noise_px, noise_px);
  cv::Mat d = empty_map(rig.image_size);
  const Eigen::Vector3d g = rig.T_robot_cam.linear().row(2).transpose();
  const double h = rig.T_robot_cam.translation().z();
  const cv::Point2d c = rig.principal_point_px();
  for (int v = 0; v < d.rows; ++v) {
    for (int u = 0; u < d.cols; ++u) {
      const double gz = g.dot(Eigen::Vector3d(u - c.x, v - c.y, rig.focal_px()));
      if (gz >= 0.0) continue;
      const double disparity_px = -rig.baseline_m * gz / h + noise(rng);  // d = B / s
      d.at<int16_t>(v, u) = static_cast<int16_t>(std::lround(disparity_px * kDisparityScale));
    }
  }
  return d;
}

}  // namespace

TEST_CASE("segmenter: floor rejection with a camera tilted down", "[segmenter]") {
  StereoRig rig = level_rig();
  rig.T_robot_cam = camera_mount(0.20, deg_to_rad(30.0), 0.10);
  cv::Mat d = floor_disparity(rig, 1.0, 7);

  SegmenterParams keep_floor = params_without_floor();
  Segmenter naive(rig, keep_floor);
  const auto& floor_blobs = naive.segment(d);
  REQUIRE(!floor_blobs.empty());  // the floor at 0.2-0.4 m fills the lower image
  CHECK(floor_blobs[0].area_px > 20000);

  Segmenter seg(rig);  // floor rejection is on by default
  CHECK(seg.segment(d).empty());
  CHECK(cv::countNonZero(seg.band_mask()) == 0);

  // A fronto-parallel face 0.30 m from the camera, in front of the floor and at least 4.5 cm
  // above it over rows 150..249, stays an obstacle.
  const cv::Rect box(280, 150, 80, 100);
  paint(d, box, 0.30);
  const auto& blobs = seg.segment(d);
  REQUIRE(blobs.size() == 1);
  CHECK(blobs[0].area_px >= box.area() * 0.95);
  CHECK(blobs[0].position_robot_m.z() > 0.03);
}

TEST_CASE("segmenter: level camera sees no floor in the band, rejection changes nothing",
          "[segmenter]") {
  const StereoRig rig = level_rig();
  cv::Mat d = floor_disparity(rig, 0.0, 1);
  paint(d, {100, 150, 50, 50}, 0.30);
  Segmenter with_rule(rig);
  Segmenter without_rule(rig, params_without_floor());
  REQUIRE(with_rule.segment(d).size() == 1);
  REQUIRE(without_rule.segment(d).size() == 1);
  CHECK(with_rule.blobs()[0].area_px == without_rule.blobs()[0].area_px);
  CHECK(cv::countNonZero(with_rule.band_mask() != without_rule.band_mask()) == 0);
}

TEST_CASE("segmenter: points above max_height_m are dropped", "[segmenter]") {
  SegmenterParams p;
  p.max_height_m = 0.30;
  Segmenter seg(level_rig(), p);
  cv::Mat d = empty_map();
  // Camera at 0.20 m: at 0.30 m depth, row v is at height 0.20 + (239.5 - v) * 0.30 / 550.
  // Rows above v = 56 are higher than 0.30 m.
  paint(d, {300, 0, 40, 150}, 0.30);
  const auto& blobs = seg.segment(d);
  REQUIRE(blobs.size() == 1);
  const int cut = static_cast<int>(std::ceil(239.5 - 0.10 * kFocal / 0.30));
  CHECK(blobs[0].bbox_px.y == Approx(cut - 1).margin(1));
  CHECK(blobs[0].area_px == Approx(40 * (150 - cut)).margin(40));
}

TEST_CASE("segmenter: robot-centreline side rule for a camera mounted off-centre", "[segmenter]") {
  StereoRig rig = level_rig();
  rig.T_robot_cam = camera_mount(0.20, 0.0, 0.10, 0.05);  // left camera 5 cm left of the axis
  // An obstacle 2 cm left of the robot axis, 0.30 m from the camera: 3 cm right of the camera.
  const double u = 319.5 + kFocal * 0.03 / 0.30;
  cv::Mat d = empty_map();
  paint(d, {static_cast<int>(u) - 15, 200, 31, 40}, 0.30);
  Segmenter image_half(rig);
  SegmenterParams p;
  p.side_rule = SideRule::RobotCentreline;
  Segmenter centreline(rig, p);
  REQUIRE(image_half.segment(d).size() == 1);
  REQUIRE(centreline.segment(d).size() == 1);
  CHECK(image_half.blobs()[0].side == ImageSide::Right);
  CHECK(centreline.blobs()[0].side == ImageSide::Left);
  CHECK(centreline.blobs()[0].position_robot_m.y() == Approx(0.02).margin(0.002));
}

TEST_CASE("segmenter: buffers are reused across frames", "[segmenter]") {
  Segmenter seg(level_rig());
  cv::Mat a = empty_map(), b = empty_map();
  paint(a, {100, 100, 50, 50}, 0.30);
  paint(a, {400, 100, 50, 50}, 0.30);
  paint(b, {200, 300, 80, 40}, 0.25);
  seg.segment(a);  // warm-up
  const uchar* mask = seg.band_mask().data;
  const uchar* labels = seg.labels().data;
  const Blob* blobs = seg.blobs().data();
  for (int i = 0; i < 5; ++i) {
    seg.segment(i % 2 ? a : b);
    CHECK(seg.band_mask().data == mask);
    CHECK(seg.labels().data == labels);
    CHECK(seg.blobs().data() == blobs);  // capacity from the warm-up frame (2 blobs) suffices
  }
  CHECK(seg.blobs().size() == 1);
}

TEST_CASE("segmenter rejects bad parameters", "[segmenter][badarg]") {
  auto fails_with = [](void (*edit)(SegmenterParams&), const char* text) {
    SegmenterParams p;
    edit(p);
    CHECK_THROWS_WITH(p.validate(), Catch::Contains(text));
    CHECK_THROWS_AS(Segmenter(level_rig(), p), Error);
  };
  fails_with([](SegmenterParams& p) { p.min_depth_m = 0.0; }, "SegmenterParams.min_depth_m");
  fails_with([](SegmenterParams& p) { p.max_depth_m = 0.1; }, "SegmenterParams.max_depth_m");
  fails_with([](SegmenterParams& p) { p.max_depth_m = INFINITY; }, "SegmenterParams.max_depth_m");
  fails_with([](SegmenterParams& p) { p.dilation_size_px = 4; },
             "SegmenterParams.dilation_size_px must be odd and in 1..15, got 4");
  fails_with([](SegmenterParams& p) { p.dilation_size_px = 17; }, "dilation_size_px");
  fails_with([](SegmenterParams& p) { p.connectivity = 6; }, "SegmenterParams.connectivity");
  fails_with([](SegmenterParams& p) { p.min_area_px = 0; }, "SegmenterParams.min_area_px");
  fails_with([](SegmenterParams& p) { p.floor_margin_m = -0.01; },
             "SegmenterParams.floor_margin_m");
  fails_with([](SegmenterParams& p) { p.max_height_m = -1.0; }, "SegmenterParams.max_height_m");
  fails_with([](SegmenterParams& p) { p.max_height_m = 0.02; }, "SegmenterParams.max_height_m");
  fails_with([](SegmenterParams& p) { p.split_column_px = NAN; },
             "SegmenterParams.split_column_px");
  fails_with([](SegmenterParams& p) { p.min_support = 1.5; }, "SegmenterParams.min_support");
  fails_with([](SegmenterParams& p) { p.support_window_px = 8; },
             "SegmenterParams.support_window_px must be odd and in 3..31, got 8");
  fails_with([](SegmenterParams& p) { p.coverage_cell_px = 1; },
             "SegmenterParams.coverage_cell_px");
  fails_with([](SegmenterParams& p) { p.coverage_min_valid = 0.0; },
             "SegmenterParams.coverage_min_valid");
  fails_with([](SegmenterParams& p) { p.coverage_strips = 0; },
             "SegmenterParams.coverage_strips must be in 1..16, got 0");
  fails_with([](SegmenterParams& p) { p.coverage_strips = 17; }, "SegmenterParams.coverage_strips");
  CHECK_NOTHROW(SegmenterParams{}.validate());
}

TEST_CASE("segmenter rejects bad rigs and disparity maps", "[segmenter][badarg]") {
  StereoRig no_p1 = level_rig();
  no_p1.P1 = cv::Mat();
  CHECK_THROWS_WITH(Segmenter(no_p1), Catch::Contains("P1"));
  StereoRig no_baseline = level_rig();
  no_baseline.baseline_m = 0.0;
  CHECK_THROWS_WITH(Segmenter(no_baseline), Catch::Contains("baseline_m"));
  // Band disparity beyond int16 (depth 1 mm).
  SegmenterParams near;
  near.min_depth_m = 0.001;
  CHECK_THROWS_WITH(Segmenter(level_rig(), near), Catch::Contains("min_depth_m"));
  // Camera below the floor margin / above the height limit.
  StereoRig low = level_rig();
  low.T_robot_cam = camera_mount(0.02, 0.0);
  CHECK_THROWS_WITH(Segmenter(low), Catch::Contains("floor_margin_m"));
  SegmenterParams limit;
  limit.max_height_m = 0.15;
  CHECK_THROWS_WITH(Segmenter(level_rig(), limit), Catch::Contains("max_height_m"));

  Segmenter seg(level_rig());
  cv::Mat wrong_type(480, 640, CV_32F, cv::Scalar(0));
  CHECK_THROWS_WITH(seg.segment(wrong_type), Catch::Contains("CV_16S"));
  cv::Mat wrong_size(240, 320, CV_16S, cv::Scalar(0));
  CHECK_THROWS_WITH(seg.segment(wrong_size), Catch::Contains("320x240"));
}

TEST_CASE("segmenter: coverage is the share of valid-disparity pixels in each image half",
          "[segmenter]") {
  Segmenter seg(level_rig());
  cv::Mat d = empty_map();
  seg.segment(d);
  CHECK(seg.coverage().left_fraction == 0.0);
  CHECK(seg.coverage().right_fraction == 0.0);
  paint(d, {0, 0, 160, 480}, 2.0);    // a quarter of the image, all in the left half: far
  paint(d, {320, 0, 32, 240}, 0.30);  // 1/20 of the right half, in the band
  seg.segment(d);
  CHECK(seg.coverage().left_fraction == Approx(0.5));
  CHECK(seg.coverage().right_fraction == Approx(0.05));
  SegmenterParams p;
  p.split_column_px = 160.0;  // the split moves the halves
  Segmenter shifted(level_rig(), p);
  shifted.segment(d);
  CHECK(shifted.coverage().left_fraction == Approx(1.0));
  CHECK(shifted.coverage().right_fraction == Approx(32.0 * 240 / (480.0 * 480)));
}

TEST_CASE("segmenter: with strips, a half's coverage is that of its least confident strip",
          "[segmenter]") {
  // Left half: its outer two thirds seen (textured floor and walls), its inner third unseen
  // (a plain box). Right half: all seen.
  cv::Mat d = empty_map();
  paint(d, {0, 0, 208, 480}, 2.0);
  paint(d, {320, 0, 320, 480}, 2.0);
  Segmenter whole(level_rig());
  whole.segment(d);
  CHECK(whole.coverage().left_fraction == Approx(208.0 / 320.0).epsilon(0.03));
  CHECK(whole.coverage().right_fraction == Approx(1.0));
  SegmenterParams p;
  p.coverage_strips = 3;
  Segmenter strips(level_rig(), p);
  strips.segment(d);
  CHECK(strips.coverage().left_fraction < 0.1);  // the unseen inner strip
  CHECK(strips.coverage().right_fraction == Approx(1.0));
  // Half of the inner strip seen: the left half's fraction is that strip's.
  paint(d, {216, 0, 104, 240}, 2.0);
  strips.segment(d);
  CHECK(strips.coverage().left_fraction == Approx(0.5).margin(0.05));
}

TEST_CASE("segmenter: scattered noise matches do not make a half confident", "[segmenter]") {
  Segmenter seg(level_rig());
  cv::Mat d = empty_map();
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> px(0, 639 * 480);
  for (int i = 0; i < 640 * 480 / 10; ++i) {  // 10 % of the pixels, random disparities
    const int k = px(rng);
    d.at<int16_t>(k / 640, k % 640) = static_cast<int16_t>(16 * (k % 170));
  }
  seg.segment(d);
  CHECK(seg.coverage().left_fraction < 0.02);
  CHECK(seg.coverage().right_fraction < 0.02);
}

TEST_CASE("segmenter: the support rule drops scattered in-band specks, keeps a thin leg",
          "[segmenter]") {
  SegmenterParams p = params_without_floor();
  p.dilation_size_px = 9;
  p.min_area_px = 800;
  cv::Mat d = empty_map();
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> px(0, 639 * 480);
  for (int i = 0; i < 640 * 480 / 20; ++i) {  // 5 % of the pixels in the band
    const int k = px(rng);
    d.at<int16_t>(k / 640, k % 640) = px16_at_depth(0.3);
  }
  Segmenter plain(level_rig(), p);
  CHECK_FALSE(plain.segment(d).empty());  // without the rule the specks dilate into blobs
  p.min_support = 0.35;
  Segmenter supported(level_rig(), p);
  CHECK(supported.segment(d).empty());
  // A 1 cm leg at 0.40 m is about 14 px wide; matched with holes (every fourth pixel missing).
  for (int y = 0; y < 480; ++y) {
    for (int x = 400; x < 414; ++x) {
      if ((x + y) % 4 != 0) d.at<int16_t>(y, x) = px16_at_depth(0.39);
    }
  }
  const std::vector<Blob>& blobs = supported.segment(d);
  REQUIRE(blobs.size() == 1);
  CHECK(blobs[0].bbox_px.x <= 404);
  CHECK(blobs[0].bbox_px.x + blobs[0].bbox_px.width >= 410);
  CHECK(blobs[0].bbox_px.height >= 400);
}
