// Decision quality on rendered frames against the simulator's ground truth. The ground-truth
// decision is navigation's vision_rule() applied to the blobs the same Segmenter (same
// parameters) finds in the TRUE disparity map, restricted to pixels both cameras see: so the
// score measures what stereo matching loses or invents, with the segmentation rules held fixed.
// "Both cameras see" means the block matcher can find the true match: the pixel is visible in
// the right image and its window lies inside both images at the true disparity. Frames with a
// true surface nearer than the band (beyond the matcher's range; the sonars handle those) are
// counted apart and not scored.
// SVNAV_DQ_VERBOSE=1 prints every frame whose decision differs, with both blob lists.
#include <catch2/catch.hpp>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "svnav/drive.hpp"
#include "svnav/sim/sim.hpp"

using namespace svnav;

namespace {

struct Score {
  int frames = 0;
  int positives = 0;      // frames with a ground-truth blob
  int detected = 0;       // ... in which Perception found a blob
  int negatives = 0;      // frames without a single true in-band pixel
  int false_actions = 0;  // ... in which the vision rule said anything but FORWARD
  int agree = 0;          // vision rule on estimated blobs == on true blobs
  int too_near = 0;       // frames skipped: a true surface nearer than the band
  void add(const Score& o) {
    too_near += o.too_near;
    frames += o.frames;
    positives += o.positives;
    detected += o.detected;
    negatives += o.negatives;
    false_actions += o.false_actions;
    agree += o.agree;
  }
};

/// Pixels where a block matcher with a `window` px window can find the true match: visible in
/// both images (sim::visible_in_right_mask), with the whole window inside the right image at the
/// true disparity and inside the left image.
void matchable_mask(const cv::Mat& gt_disparity_px16, int window, cv::Mat& mask) {
  sim::visible_in_right_mask(gt_disparity_px16, mask);
  const int half = window / 2;
  for (int y = 0; y < mask.rows; ++y) {
    const int16_t* d = gt_disparity_px16.ptr<int16_t>(y);
    uint8_t* m = mask.ptr<uint8_t>(y);
    for (int x = 0; x < mask.cols; ++x) {
      if (!m[x]) continue;
      const int dx = (d[x] + kDisparityScale - 1) / kDisparityScale;
      if (x - dx - half < 0 || x + half >= mask.cols || x - half < 0) m[x] = 0;
    }
  }
}

/// Renders up to `want` frames with a true blob and `want` frames without any in-band pixel at
/// random free poses of `world` and scores Perception on them.
Score score_world(const std::string& world, int want, uint64_t seed) {
  sim::Simulator sim(sim::resolve_world(world));
  const PerceptionParams pp;  // svnav-drive's defaults
  Perception perception(sim.rig(), pp);
  Segmenter truth_segmenter(sim.rig(), pp.segmenter);
  sim::StereoRender r;
  cv::Mat visible, truth_disparity;
  StereoFrame f;
  Score s;
  int neutral = 0;
  const std::vector<Pose2D> poses = sim.random_free_poses(want * 12, seed);
  for (const Pose2D& p : poses) {
    if (s.positives >= want && s.negatives >= want) break;
    sim.teleport(p);
    sim.render(r, {false, false, true});  // ground truth only: cheap selection
    matchable_mask(r.disparity_px16, pp.matcher.window, visible);
    truth_disparity.create(r.disparity_px16.size(), CV_16SC1);
    truth_disparity.setTo(kInvalidDisparity16);
    r.disparity_px16.copyTo(truth_disparity, visible);
    // A surface nearer than the band (beyond the matcher's range) is not judged by vision: the
    // sonars stop the robot before it; such frames are counted apart.
    if (cv::countNonZero(truth_disparity > truth_segmenter.band_max_disparity_px16()) >=
        pp.segmenter.min_area_px) {
      ++s.too_near;
      continue;
    }
    const std::vector<Blob> truth = truth_segmenter.segment(truth_disparity);
    const bool positive = !truth.empty();
    const bool negative = cv::countNonZero(truth_segmenter.band_mask()) == 0;
    if (positive && s.positives >= want) continue;
    if (negative && s.negatives >= want) continue;
    if (!positive && !negative && neutral >= want / 4) continue;
    neutral += (!positive && !negative) ? 1 : 0;
    const VisionVerdict truth_verdict = NavigationPolicy::vision_rule(truth);
    sim.render(r);
    f.left = r.left_bgr;
    f.right = r.right_bgr;
    const VisionVerdict est = NavigationPolicy::vision_rule(perception.perceive(f));
    if (std::getenv("SVNAV_DQ_VERBOSE") && (est.action != truth_verdict.action)) {
      cv::Mat textured;
      sim.renderer().textured_mask(r, textured);
      std::printf("  %s pose (%.2f %.2f %.0f) truth %s est %s:", world.c_str(), p.x_m, p.y_m,
                  rad_to_deg(p.theta_rad), to_string(truth_verdict.action), to_string(est.action));
      for (const Blob& b : truth) {
        const int tex =
            cv::countNonZero(textured(b.bbox_px) & truth_segmenter.band_mask()(b.bbox_px));
        std::printf(" T[%d px tex %d x %d..%d d %.2f %c]", b.area_px, tex, b.bbox_px.x,
                    b.bbox_px.x + b.bbox_px.width, b.median_depth_m,
                    b.side == ImageSide::Left ? 'L' : 'R');
      }
      for (const Blob& b : perception.blobs()) {
        std::printf(" E[%d px x %d..%d d %.2f %c]", b.area_px, b.bbox_px.x,
                    b.bbox_px.x + b.bbox_px.width, b.median_depth_m,
                    b.side == ImageSide::Left ? 'L' : 'R');
      }
      std::printf("\n");
    }
    ++s.frames;
    if (positive) {
      ++s.positives;
      s.detected += est.left_blobs + est.right_blobs > 0 ? 1 : 0;
    }
    if (negative) {
      ++s.negatives;
      s.false_actions += est.action != VisionAction::Forward ? 1 : 0;
    }
    s.agree += est.action == truth_verdict.action ? 1 : 0;
  }
  return s;
}

void print(const char* what, const Score& s) {
  std::printf(
      "decision quality %-10s too near %3d  frames %4d  recall %4d/%4d = %.4f  false %3d/%4d = "
      "%.4f  "
      "agree %4d/%4d = %.4f\n",
      what, s.too_near, s.frames, s.detected, s.positives,
      s.positives ? double(s.detected) / s.positives : 0.0, s.false_actions, s.negatives,
      s.negatives ? double(s.false_actions) / s.negatives : 0.0, s.agree, s.frames,
      s.frames ? double(s.agree) / s.frames : 0.0);
}

}  // namespace

TEST_CASE("decision quality: recall, false turns and agreement with the true decision", "[slow]") {
  Score all;
  for (const char* world : {"office", "corridor", "person", "ledge"}) {
    const Score s = score_world(world, 100, 7);
    print(world, s);
    CHECK(s.positives >= 50);
    CHECK(s.negatives >= 50);
    all.add(s);
  }
  print("all", all);
  // Targets: recall >= 99 %, false <= 1 %, agreement >= 95 % (measured with svnav-drive's 7x7
  // window: 99.75 %, 0.5 %, 97.1 %; the paper's 9x9 gave 98.25 % recall).
  CHECK(double(all.detected) / all.positives >= 0.99);
  CHECK(double(all.false_actions) / all.negatives <= 0.01);
  CHECK(double(all.agree) / all.frames >= 0.95);
}
