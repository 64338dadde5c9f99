// The project's BlockMatcher on rendered pairs against the renderer's ground-truth disparity:
// on textured surfaces the matcher reproduces the truth (bad2 <= 5 %).
#include <catch2/catch.hpp>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <limits>
#include <vector>

#include "svnav/matcher.hpp"
#include "svnav/rectify.hpp"
#include "svnav/sim/sim.hpp"
#include "svnav/triangulation.hpp"

using namespace svnav;
using namespace svnav::sim;

namespace {

/// Pixels a block matcher is expected to get right: on textured surfaces, visible in both
/// cameras and with a true disparity inside the horopter searched.
void evaluation_mask(const StereoRenderer& renderer, const StereoRender& truth,
                     const Horopter& horopter, cv::Mat& mask) {
  cv::Mat textured, visible;
  renderer.textured_mask(truth, textured);
  visible_in_right_mask(truth.disparity_px16, visible);
  cv::Mat in_range;
  cv::inRange(truth.disparity_px16, cv::Scalar(horopter.min_disparity * kDisparityScale),
              cv::Scalar(horopter.max_disparity() * kDisparityScale), in_range);
  mask = textured & visible & in_range;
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
  cv::Mat left, right, disparity, mask;
  int64_t evaluated = 0, matched = 0;
  double bad = 0.0;
  for (const Pose2D& pose : kOfficeViews) {
    renderer.render(pose, {}, 0, r);
    rectifier.rectify(r.left_grey, r.right_grey, left, right);
    matcher.compute(rectifier.pass_through() ? r.left_grey : left,
                    rectifier.pass_through() ? r.right_grey : right, disparity);
    evaluation_mask(renderer, r, horopter, mask);
    const DisparityScore s = score_disparity(disparity, r.disparity_px16, mask);
    INFO("pose (" << pose.x_m << ", " << pose.y_m << ", " << rad_to_deg(pose.theta_rad)
                  << " deg): evaluated " << s.evaluated_pixels << " px, density " << s.density
                  << ", bad2 " << s.bad2 << ", mean error " << s.mean_abs_error_px << " px");
    CHECK(s.evaluated_pixels > 50000);  // most of the image is textured and in range
    CHECK(s.bad2 <= 0.05);
    evaluated += s.evaluated_pixels;
    matched += s.matched_pixels;
    bad += s.bad2 * static_cast<double>(s.matched_pixels);
  }
  const double density = static_cast<double>(matched) / static_cast<double>(evaluated);
  const double bad2 = bad / static_cast<double>(matched);
  INFO("all views: evaluated " << evaluated << " px, density " << density << ", bad2 " << bad2);
  CHECK(bad2 <= 0.05);
  CHECK(density >= min_density);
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
