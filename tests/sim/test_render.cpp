#include <catch2/catch.hpp>

#include <Eigen/Core>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>

#include "sim_test_util.hpp"
#include "svnav/triangulation.hpp"

using namespace svnav;
using namespace svnav::sim;

namespace {

// A 6 m room with a 4 m wide brick panel whose front face is at x = 2.95, and a plain green box.
World panel_world(const std::string& extra = "") {
  return test::square_room(
      6.0,
      "boxes:\n"
      "  - {name: panel, center_m: [3.0, 3.0], size_m: [0.1, 4.0, 2.0], surface: brick}\n" +
          extra);
}

const std::string kGreenBox =
    "  - {name: green, center_m: [2.0, 3.0], size_m: [0.2, 0.4, 0.5],\n"
    "     surface: {texture: plain, color: [40, 255, 40]}}\n";

/// Pixels of the green box's colour (no other surface of panel_world comes close).
cv::Mat green_pixels(const cv::Mat& bgr) {
  cv::Mat m;
  cv::inRange(bgr, cv::Scalar(0, 110, 0), cv::Scalar(70, 255, 70), m);
  return m;
}

int object_index(const StereoRenderer& r, const std::string& name) {
  const auto& objects = r.objects();
  for (std::size_t i = 0; i < objects.size(); ++i)
    if (objects[i].name == name) return static_cast<int>(i);
  FAIL("no object " << name);
  return -1;
}

cv::Rect mask_bbox(const cv::Mat& mask) {
  std::vector<cv::Point> pts;
  cv::findNonZero(mask, pts);
  return pts.empty() ? cv::Rect() : cv::boundingRect(pts);
}

/// Sub-pixel horizontal shift d such that right(x - d, y + dy) matches left(x, y) around (x, y),
/// searched in [d0 - 4, d0 + 4] x [-2, 2]; returns (d, dy).
cv::Point2d match_shift(const cv::Mat& left, const cv::Mat& right, int x, int y, double d0) {
  const int r = 10, sx = 4, sy = 2;
  const cv::Mat tpl = left(cv::Rect(x - r, y - r, 2 * r + 1, 2 * r + 1));
  const int x0 = static_cast<int>(std::floor(x - d0)) - sx;
  const cv::Mat area =
      right(cv::Rect(x0 - r, y - sy - r, 2 * r + 1 + 2 * sx + 1, 2 * r + 1 + 2 * sy));
  cv::Mat score;
  cv::matchTemplate(area, tpl, score, cv::TM_SQDIFF);
  cv::Point best;
  cv::minMaxLoc(score, nullptr, nullptr, &best, nullptr);
  auto refine = [](float a, float b, float c) {
    const float den = a - 2 * b + c;
    return den > 0 ? 0.5 * (a - c) / den : 0.0;
  };
  double bx = best.x, by = best.y;
  if (best.x > 0 && best.x < score.cols - 1)
    bx += refine(score.at<float>(best.y, best.x - 1), score.at<float>(best.y, best.x),
                 score.at<float>(best.y, best.x + 1));
  if (best.y > 0 && best.y < score.rows - 1)
    by += refine(score.at<float>(best.y - 1, best.x), score.at<float>(best.y, best.x),
                 score.at<float>(best.y + 1, best.x));
  return {x - (x0 + bx), by - sy};
}

}  // namespace

TEST_CASE("render: ground-truth disparity of known planes equals f*B/Z", "[render]") {
  Simulator sim(panel_world(), test::noiseless());
  sim.teleport({1.0, 3.0, 0.0});
  StereoRender r;
  sim.render(r);
  const StereoRig& rig = sim.rig();
  const double f = rig.focal_px(), B = rig.baseline_m;
  REQUIRE(r.depth_m.type() == CV_32F);
  REQUIRE(r.disparity_px16.type() == CV_16S);
  const Eigen::Isometry3d T_world_cam = sim.true_pose().to_isometry() * rig.T_robot_cam;
  const double cam_x = T_world_cam.translation().x(), cam_z = T_world_cam.translation().z();

  // Panel (fronto-parallel): constant depth.
  const int panel = object_index(sim.renderer(), "panel");
  const double D = 2.95 - cam_x;
  const int16_t d16 = static_cast<int16_t>(std::lround(f * B / D * kDisparityScale));
  int panel_pixels = 0, floor_pixels = 0;
  double worst_panel = 0, worst_floor = 0;
  int worst_disp = 0;
  const cv::Point2d c = rig.principal_point_px();
  for (int y = 0; y < r.depth_m.rows; ++y) {
    for (int x = 0; x < r.depth_m.cols; ++x) {
      const int id = r.object_id.at<uint16_t>(y, x);
      const double z = r.depth_m.at<float>(y, x);
      if (id == panel) {
        ++panel_pixels;
        worst_panel = std::max(worst_panel, std::abs(z - D) / D);
        worst_disp = std::max(worst_disp, std::abs(r.disparity_px16.at<int16_t>(y, x) - d16));
      } else if (id == 1) {  // floor: Z = h * f / (v - cy) for a level camera
        ++floor_pixels;
        const double expected = cam_z * f / (y - c.y);
        worst_floor = std::max(worst_floor, std::abs(z - expected) / expected);
        const double disp = r.disparity_px16.at<int16_t>(y, x) / 16.0;
        worst_disp = std::max(
            worst_disp, static_cast<int>(std::lround(16 * std::abs(disp - f * B / expected))));
      }
    }
  }
  CHECK(panel_pixels > 50000);
  CHECK(floor_pixels > 30000);
  CHECK(worst_panel < 1e-5);
  CHECK(worst_floor < 1e-4);
  CHECK(worst_disp <= 1);  // 1/16 px: rounding
  // The floor closer than ~0.46 m is out of view with the default mount.
  double nearest_floor = 1e9;
  for (int x = 0; x < r.depth_m.cols; ++x)
    if (r.object_id.at<uint16_t>(r.depth_m.rows - 1, x) == 1)
      nearest_floor =
          std::min(nearest_floor, static_cast<double>(r.depth_m.at<float>(r.depth_m.rows - 1, x)));
  CHECK(nearest_floor > 0.44);
}

TEST_CASE("render: the right image is the left one shifted by the true disparity", "[render]") {
  Simulator sim(panel_world(), test::noiseless());
  sim.teleport({1.0, 3.0, 0.0});
  StereoRender r;
  sim.render(r);
  const double d = r.disparity_px16.at<int16_t>(150, 320) / 16.0;
  for (const cv::Point p : {cv::Point(150, 100), cv::Point(320, 150), cv::Point(500, 200)}) {
    const cv::Point2d s = match_shift(r.left_grey, r.right_grey, p.x, p.y, d);
    INFO("at " << p);
    CHECK(s.x == Approx(d).margin(0.2));
    CHECK(s.y == Approx(0.0).margin(0.2));
  }
}

TEST_CASE("render: a box at a known distance appears where the pinhole model says", "[render]") {
  Simulator sim(panel_world(kGreenBox), test::noiseless());
  sim.teleport({1.0, 3.0, 0.0});
  StereoRender r;
  sim.render(r);
  const StereoRig& rig = sim.rig();
  // Project the front face corners (x = 1.9, y in 2.8..3.2, z in 0..0.5) with the rig.
  const Eigen::Isometry3d T_cam_world = (sim.true_pose().to_isometry() * rig.T_robot_cam).inverse();
  double u0 = 1e9, u1 = -1e9, v0 = 1e9, v1 = -1e9;
  const double f = rig.focal_px();
  const cv::Point2d c = rig.principal_point_px();
  double depth = 0;
  for (double y : {2.8, 3.2}) {
    for (double z : {0.0, 0.5}) {
      const Eigen::Vector3d p = T_cam_world * Eigen::Vector3d(1.9, y, z);
      depth = p.z();
      u0 = std::min(u0, f * p.x() / p.z() + c.x);
      u1 = std::max(u1, f * p.x() / p.z() + c.x);
      v0 = std::min(v0, f * p.y() / p.z() + c.y);
      v1 = std::max(v1, f * p.y() / p.z() + c.y);
    }
  }
  CHECK(depth == Approx(0.8));
  const cv::Rect expected(static_cast<int>(std::ceil(u0)), static_cast<int>(std::ceil(v0)),
                          static_cast<int>(std::floor(u1)) - static_cast<int>(std::ceil(u0)) + 1,
                          static_cast<int>(std::floor(v1)) - static_cast<int>(std::ceil(v0)) + 1);
  const int green = object_index(sim.renderer(), "green");
  const cv::Rect gt = mask_bbox(r.object_id == green);
  CHECK(std::abs(gt.x - expected.x) <= 1);
  CHECK(std::abs(gt.y - expected.y) <= 1);
  CHECK(std::abs(gt.br().x - expected.br().x) <= 1);
  CHECK(std::abs(gt.br().y - expected.br().y) <= 1);
  // In the colour images: the green box, shifted by f * B / Z in the right one.
  const cv::Rect left = mask_bbox(green_pixels(r.left_bgr));
  const cv::Rect right = mask_bbox(green_pixels(r.right_bgr));
  CHECK(left == gt);
  const double shift = f * rig.baseline_m / 0.8;
  CHECK(std::abs(left.x - right.x - shift) <= 1.0);
  CHECK(std::abs(left.br().x - right.br().x - shift) <= 1.0);
  CHECK(right.y == left.y);
}

TEST_CASE("render: textured mask, sensor noise and determinism", "[render]") {
  SimParams p = test::noiseless();
  p.camera.noise_sigma = 2.0;
  StereoRenderer renderer(panel_world(kGreenBox), p.camera, 7);
  StereoRender a, b, c;
  const Pose2D pose{1.0, 3.0, 0.0};
  renderer.render(pose, {}, 1000, a);
  renderer.render(pose, {}, 1000, b);
  renderer.render(pose, {}, 2000, c);
  CHECK(cv::norm(a.left_bgr, b.left_bgr, cv::NORM_INF) == 0);  // same stamp: same pair
  CHECK(cv::norm(a.left_bgr, c.left_bgr, cv::NORM_INF) > 0);   // new stamp: new noise
  cv::Mat textured;
  renderer.textured_mask(a, textured);
  const int green = object_index(renderer, "green");
  const int panel = object_index(renderer, "panel");
  const cv::Mat on_green = a.object_id == green, on_panel = a.object_id == panel;
  CHECK(cv::countNonZero(textured & on_green) == 0);
  CHECK(cv::countNonZero(textured & on_panel) == cv::countNonZero(on_panel));
  // Noise on the plain box: per-channel standard deviation ~ noise_sigma.
  cv::Mat green_channel;
  cv::extractChannel(a.left_bgr, green_channel, 1);
  cv::Mat inner;
  cv::erode(on_green, inner, cv::Mat(), cv::Point(-1, -1), 2);
  cv::Scalar mean, sd;
  cv::meanStdDev(green_channel, mean, sd, inner);
  CHECK(sd[0] == Approx(2.0).epsilon(0.15));
}

TEST_CASE("render: ground truth only, without images", "[render]") {
  Simulator sim(panel_world(), test::noiseless());
  sim.teleport({1.0, 3.0, 0.0});
  StereoRender full, gt;
  sim.render(full);
  RenderRequest request;
  request.colour = request.grey = false;
  sim.render(gt, request);
  CHECK(gt.left_bgr.empty());
  CHECK(cv::norm(full.disparity_px16, gt.disparity_px16, cv::NORM_INF) == 0);
  CHECK(cv::norm(full.object_id, gt.object_id, cv::NORM_INF) == 0);
}

TEST_CASE(
    "render: a distorted, misaligned pair rectified with the true rig matches the ground truth",
    "[render]") {
  SimParams p = test::noiseless();
  p.camera.distortion_left = {-0.25, 0.08, 0.001, -0.0015, 0.0};
  p.camera.distortion_right = {-0.22, 0.06, -0.001, 0.001, 0.0};
  p.camera.right_rotation_deg = {0.4, -0.5, 0.3};
  p.camera.right_offset_m = {0.0, 0.002, 0.001};
  Simulator sim(panel_world(kGreenBox), p);
  sim.teleport({1.0, 3.0, 0.0});
  const StereoRig& rig = sim.rig();
  REQUIRE(rig.rectify);
  CHECK(rig.baseline_m == Approx(std::sqrt(0.063 * 0.063 + 0.002 * 0.002 + 0.001 * 0.001)));
  StereoRender r;
  sim.render(r);
  cv::Mat m1x, m1y, m2x, m2y, left, right;
  cv::initUndistortRectifyMap(rig.K1, rig.D1, rig.R1, rig.P1, rig.image_size, CV_32FC1, m1x, m1y);
  cv::initUndistortRectifyMap(rig.K2, rig.D2, rig.R2, rig.P2, rig.image_size, CV_32FC1, m2x, m2y);
  cv::remap(r.left_grey, left, m1x, m1y, cv::INTER_LINEAR);
  cv::remap(r.right_grey, right, m2x, m2y, cv::INTER_LINEAR);
  // Distortion is real: the raw images differ from the rectified ones.
  CHECK(cv::norm(left, r.left_grey, cv::NORM_L1) / left.total() > 5.0);
  // Rectified pair: the disparity the ground truth predicts, no vertical disparity.
  const int panel = object_index(sim.renderer(), "panel");
  int checked = 0;
  for (const cv::Point pt : {cv::Point(120, 80), cv::Point(320, 60), cv::Point(520, 110),
                             cv::Point(120, 260), cv::Point(560, 240)}) {
    if (r.object_id.at<uint16_t>(pt) != panel) continue;
    const double d = r.disparity_px16.at<int16_t>(pt) / 16.0;
    const cv::Point2d s = match_shift(left, right, pt.x, pt.y, d);
    CHECK(s.x == Approx(d).margin(0.3));
    CHECK(s.y == Approx(0.0).margin(0.3));
    ++checked;
  }
  CHECK(checked >= 3);
  // The ground truth is in the rectified left frame: the green box is where the rectified image
  // shows it.
  cv::Mat bgr_rect;
  cv::remap(r.left_bgr, bgr_rect, m1x, m1y, cv::INTER_LINEAR);
  const cv::Rect img = mask_bbox(green_pixels(bgr_rect));
  const cv::Rect gt = mask_bbox(r.object_id == object_index(sim.renderer(), "green"));
  CHECK(std::abs(img.x - gt.x) <= 1);
  CHECK(std::abs(img.y - gt.y) <= 1);
  CHECK(std::abs(img.br().x - gt.br().x) <= 1);
  CHECK(std::abs(img.br().y - gt.br().y) <= 1);
}

TEST_CASE("render: people appear where the simulator says they are", "[render]") {
  const World w = test::square_room(
      6.0, "people:\n  - {name: bob, path_m: [[3.0, 3.0], [3.0, 5.0]], speed_mps: 0.0}\n",
      "{x_m: 1.0, y_m: 3.0, yaw_deg: 0}");
  Simulator sim(w, test::noiseless());
  StereoRender r;
  sim.render(r);
  const int bob = object_index(sim.renderer(), "bob");
  const cv::Mat on_bob = r.object_id == bob;
  REQUIRE(cv::countNonZero(on_bob) > 1000);
  double nearest = 1e9;
  for (int y = 0; y < r.depth_m.rows; ++y)
    for (int x = 0; x < r.depth_m.cols; ++x)
      if (on_bob.at<uchar>(y, x))
        nearest = std::min(nearest, static_cast<double>(r.depth_m.at<float>(y, x)));
  // Legs 0.065 m in radius beside the path point 1.9 m ahead of the cameras.
  CHECK(nearest > 1.9 - 0.3);
  CHECK(nearest < 1.9);
}

TEST_CASE("render: glossy surfaces show the lamp differently to the two cameras", "[render]") {
  // Left/right difference at corresponding floor points (through the true disparity): a glossy
  // floor's highlight moves with the viewpoint, a matte floor looks the same from both.
  auto view_difference = [](const std::string& floor) {
    const World w = parse_world(
        "name: g\nroom:\n  polygon_m: [[0, 0], [8, 0], [8, 5], [0, 5]]\n"
        "  floor: " +
        floor + "\nstart: {x_m: 1.0, y_m: 2.5}\n");
    Simulator sim(w, test::noiseless());
    StereoRender r;
    sim.render(r);
    double sum = 0;
    int n = 0;
    for (int y = 380; y < 480; y += 4) {
      for (int x = 200; x < 600; x += 4) {
        const double d = r.disparity_px16.at<int16_t>(y, x) / 16.0;
        const int xr = static_cast<int>(std::lround(x - d));
        sum += std::abs(r.left_grey.at<uchar>(y, x) - r.right_grey.at<uchar>(y, xr));
        ++n;
      }
    }
    return sum / n;
  };
  const double matte = view_difference("tiles");
  const double glossy = view_difference("glossy_tiles");
  CHECK(matte < 6.0);
  CHECK(glossy > matte + 2.0);
}
