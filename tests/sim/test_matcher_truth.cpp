// The project's BlockMatcher on rendered pairs against the renderer's ground-truth disparity:
// on textured surfaces the matcher reproduces the truth (bad2 <= 5 %).
#include <catch2/catch.hpp>

#include <opencv2/core.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "svnav/matcher.hpp"
#include "svnav/rectify.hpp"
#include "svnav/sim/sim.hpp"
#include "svnav/triangulation.hpp"

using namespace svnav;
using namespace svnav::sim;

namespace {

/// Agreement of a matcher's disparity map with the ground truth on the evaluated pixels.
struct Agreement {
  int evaluated = 0;  ///< textured, visible in both cameras, inside the horopter
  int matched = 0;    ///< of those, with a valid matcher disparity
  int bad = 0;        ///< of the matched, more than 2 px from the truth
  double density() const { return evaluated ? static_cast<double>(matched) / evaluated : 0.0; }
  double bad2() const { return matched ? static_cast<double>(bad) / matched : 1.0; }
  void add(const Agreement& o) {
    evaluated += o.evaluated;
    matched += o.matched;
    bad += o.bad;
  }
};

/// Pixels of the left image that the right camera sees too: a pixel is occluded when a nearer
/// surface (larger disparity by more than 1 px) lands on the same right-image column of its row.
cv::Mat visible_in_right(const cv::Mat& gt_px16) {
  cv::Mat visible(gt_px16.size(), CV_8U, cv::Scalar(0));
  std::vector<float> nearest(static_cast<std::size_t>(gt_px16.cols));
  for (int y = 0; y < gt_px16.rows; ++y) {
    const int16_t* g = gt_px16.ptr<int16_t>(y);
    std::fill(nearest.begin(), nearest.end(), -1.0f);
    for (int x = 0; x < gt_px16.cols; ++x) {
      if (g[x] == kInvalidDisparity16) continue;
      const float d = g[x] / 16.0f;
      const int xr = static_cast<int>(std::lround(x - d));
      if (xr < 0 || xr >= gt_px16.cols) continue;
      float& n = nearest[static_cast<std::size_t>(xr)];
      n = std::max(n, d);
    }
    uint8_t* v = visible.ptr<uint8_t>(y);
    for (int x = 0; x < gt_px16.cols; ++x) {
      if (g[x] == kInvalidDisparity16) continue;
      const float d = g[x] / 16.0f;
      const int xr = static_cast<int>(std::lround(x - d));
      if (xr < 0 || xr >= gt_px16.cols) continue;
      v[x] = d >= nearest[static_cast<std::size_t>(xr)] - 1.0f ? 255 : 0;
    }
  }
  return visible;
}

Agreement compare(const cv::Mat& disparity_px16, const StereoRender& truth, const cv::Mat& textured,
                  const Horopter& horopter) {
  const cv::Mat visible = visible_in_right(truth.disparity_px16);
  Agreement a;
  for (int y = 0; y < disparity_px16.rows; ++y) {
    const int16_t* d = disparity_px16.ptr<int16_t>(y);
    const int16_t* g = truth.disparity_px16.ptr<int16_t>(y);
    const uint8_t* t = textured.ptr<uint8_t>(y);
    const uint8_t* v = visible.ptr<uint8_t>(y);
    for (int x = 0; x < disparity_px16.cols; ++x) {
      if (!t[x] || !v[x] || g[x] == kInvalidDisparity16) continue;
      const double gt = g[x] / 16.0;
      if (gt < horopter.min_disparity || gt > horopter.max_disparity()) continue;
      ++a.evaluated;
      if (d[x] == kInvalidDisparity16) continue;
      ++a.matched;
      if (std::abs(d[x] / 16.0 - gt) > 2.0) ++a.bad;
    }
  }
  return a;
}

/// The paper's matcher (9x9 SAD, x-Sobel prefilter) over the rig's whole useful range: from
/// the 20 cm near edge of the obstacle band to infinity.
MatcherParams rig_matcher(const StereoRig& rig) {
  const Horopter h = Horopter::for_depth_range(rig.focal_px(), rig.baseline_m, 0.20,
                                               std::numeric_limits<double>::infinity());
  MatcherParams p;
  p.min_disparity = h.min_disparity;
  p.num_disparities = h.num_disparities;
  return p;
}

/// Views of the office world: the start pose and a turn towards the clutter.
const std::vector<Pose2D> kOfficeViews = {
    {2.0, 2.2, 0.0}, {2.0, 2.2, deg_to_rad(-120.0)}, {4.5, 3.2, deg_to_rad(-135.0)}};

/// Matches the office views seen through `camera`; checks bad2 <= 5 % per view and over all
/// views, and the density over all views.
void match_office(const SimCameraParams& camera, double min_density) {
  const World world = builtin_world("office");
  StereoRenderer renderer(world, camera, 3);
  const StereoRig& rig = renderer.rig();
  const MatcherParams params = rig_matcher(rig);
  const Horopter horopter{params.min_disparity, params.num_disparities};
  BlockMatcher matcher(params);
  Rectifier rectifier(rig);
  StereoRender r;
  cv::Mat left, right, disparity, textured;
  Agreement total;
  for (const Pose2D& pose : kOfficeViews) {
    renderer.render(pose, {}, 0, r);
    rectifier.rectify(r.left_grey, r.right_grey, left, right);
    matcher.compute(rectifier.pass_through() ? r.left_grey : left,
                    rectifier.pass_through() ? r.right_grey : right, disparity);
    renderer.textured_mask(r, textured);
    const Agreement a = compare(disparity, r, textured, horopter);
    INFO("pose (" << pose.x_m << ", " << pose.y_m << ", " << rad_to_deg(pose.theta_rad)
                  << " deg): evaluated " << a.evaluated << " px, density " << a.density()
                  << ", bad2 " << a.bad2());
    CHECK(a.evaluated > 50000);  // most of the image is textured and in range
    CHECK(a.bad2() <= 0.05);
    total.add(a);
  }
  INFO("all views: evaluated " << total.evaluated << " px, density " << total.density() << ", bad2 "
                               << total.bad2());
  CHECK(total.bad2() <= 0.05);
  CHECK(total.density() >= min_density);
}

}  // namespace

TEST_CASE("matcher vs truth: BlockMatcher reproduces the rendered disparity of the office",
          "[matcher_truth]") {
  SimCameraParams camera;  // the paper's rig: ideal pinhole pair, sensor noise 1.5 grey levels
  REQUIRE(camera.ideal());
  match_office(camera, 0.80);
}

TEST_CASE("matcher vs truth: a distorted, misaligned rig rectified with its true calibration",
          "[matcher_truth]") {
  SimCameraParams camera;
  camera.distortion_left = {-0.12, 0.03, 0.0, 0.0, 0.0};
  camera.distortion_right = {-0.10, 0.02, 0.0, 0.0, 0.0};
  camera.right_rotation_deg = {0.3, -0.4, 0.2};
  REQUIRE_FALSE(camera.ideal());
  match_office(camera, 0.75);
}
