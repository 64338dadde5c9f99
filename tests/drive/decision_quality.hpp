// Decision quality on rendered frames against the simulator's ground truth, shared by the test
// (test_decision_quality.cpp) and the tuning tool (tune_perception.cpp).
//
// The ground-truth decision is navigation's vision_rule() applied to the blobs the same Segmenter
// (same parameters) finds in the TRUE disparity map, restricted to pixels both cameras see (the
// block matcher can find the true match: visible in the right image, its window inside both
// images at the true disparity). Per frame:
// - positive: a true blob exists. Plain positives: no true blob has min_area_px pixels within a
//   matcher window of a textured surface (plain paint only: block matching cannot see them);
//   they are "covered" when detected or when their half is unknown (handed to the sonars), and
//   are kept out of the recall, which is over the textured positives. A hit needs an estimated blob
//   whose in-band pixels overlap the true blobs' region (their dilated components) by at least
//   kMinOverlapPx: a blob elsewhere in the frame is no hit. Thin positives: the true blobs include
//   a cylinder of radius <= 3 cm.
// - negative: not one true in-band pixel. False: the vision rule says anything but FORWARD.
// - agreement: the vision rule on the estimated blobs equals the rule on the true blobs, over
//   all scored frames but the plain positives (scored by their coverage instead).
// - unknown: the policy would call an image half unknown (min_confident_fraction): the frame's
//   decision then falls to the sonars at reduced speed. Counted and reported apart; a positive
//   whose only true blobs lie in unknown halves is "handed to the sonars" (not a hit).
// Frames with a true surface nearer than the band (beyond the matcher's range; the sonars handle
// those) are counted apart and not scored.
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "svnav/drive.hpp"
#include "svnav/sim/sim.hpp"

namespace svnav::test {

struct DqScore {
  int frames = 0;
  int positives = 0;           // frames with a ground-truth blob
  int detected = 0;            // ... in which an estimated blob overlaps a true blob
  int thin_positives = 0;      // positives with a thin cylinder (leg) among the true blobs
  int thin_detected = 0;       // ... detected
  int to_sonar = 0;            // positives missed, all of whose true blobs lie in unknown halves
  int plain_positives = 0;     // positives whose true blobs are all untextured (see above)
  int plain_detected = 0;      // ... detected by vision
  int plain_covered = 0;       // ... detected, or handed to the sonars (their half unknown)
  int negatives = 0;           // frames without a single true in-band pixel
  int false_actions = 0;       // ... in which the vision rule said anything but FORWARD
  int scored = 0;              // frames scored for agreement (all but the plain positives)
  int agree = 0;               // ... in which the vision rule on estimated blobs == on true
  int unknown = 0;             // frames with an image half below min_confident_fraction
  int too_near = 0;            // frames skipped: a true surface nearer than the band
  double confident_sum = 0.0;  // sum over frames of the mean confident fraction of both halves

  void add(const DqScore& o) {
    frames += o.frames;
    positives += o.positives;
    detected += o.detected;
    thin_positives += o.thin_positives;
    thin_detected += o.thin_detected;
    to_sonar += o.to_sonar;
    plain_positives += o.plain_positives;
    plain_detected += o.plain_detected;
    plain_covered += o.plain_covered;
    negatives += o.negatives;
    false_actions += o.false_actions;
    agree += o.agree;
    scored += o.scored;
    unknown += o.unknown;
    too_near += o.too_near;
    confident_sum += o.confident_sum;
  }
  /// Recall over the positives vision can see (a textured true blob): plain ones excluded.
  double recall() const {
    const int n = positives - plain_positives;
    return n > 0 ? double(detected - plain_detected) / n : 0.0;
  }
  double plain_coverage() const {
    return plain_positives ? double(plain_covered) / plain_positives : 1.0;
  }
  double false_rate() const { return negatives ? double(false_actions) / negatives : 1.0; }
  double agreement() const { return scored ? double(agree) / scored : 0.0; }
  double thin_recall() const {
    return thin_positives ? double(thin_detected) / thin_positives : 0.0;
  }
};

/// In-band pixels an estimated blob must share with the true blobs' region to be a hit.
inline constexpr int kMinOverlapPx = 50;
/// A cylinder this thin or thinner is a "thin leg", m (radius).
inline constexpr double kThinRadiusM = 0.03;

/// Pixels where a block matcher with a `window` px window can find the true match.
inline void matchable_mask(const cv::Mat& gt_disparity_px16, int window, cv::Mat& mask) {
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

/// What to score: a world (built-in name or YAML path), how many frames of each class, the seed
/// of the poses and of the simulation (noise), and the perception under test.
struct DqSetup {
  std::string world;
  int want = 100;     // frames with a true blob, and frames without any in-band pixel
  uint64_t seed = 1;  // poses and simulator seed
  PerceptionParams perception;
  sim::SimParams sim;  // its seed is replaced by `seed`
  /// Render with the imperfections of two cheap webcams drawn from `seed` (sim::real_camera:
  /// gain, vignetting, defocus, shot and read noise, MJPG, distortion, misalignment).
  bool real_camera = true;
  bool verbose = std::getenv("SVNAV_DQ_VERBOSE") != nullptr;
};

/// Renders up to `want` positives and `want` negatives (and want / 4 frames with in-band pixels
/// but no true blob) at random free poses of the world and scores Perception on them.
inline DqScore score_world(const DqSetup& setup) {
  sim::SimParams sp = setup.sim;
  sp.seed = setup.seed;
  sp.realism = sim::Realism::kReal;
  if (setup.real_camera) sp.camera = sim::real_camera(sp.camera, setup.seed);
  sim::Simulator sim(sim::resolve_world(setup.world), sp);
  const PerceptionParams& pp = setup.perception;
  Perception perception(sim.rig(), pp);
  Segmenter truth_segmenter(sim.rig(), pp.segmenter);
  const std::vector<sim::ObjectInfo>& objects = sim.renderer().objects();
  const sim::World& world = sim.world();
  const double min_fraction = pp.navigation.min_confident_fraction;
  sim::StereoRender r;
  cv::Mat visible, truth_disparity, truth_region, overlap, textured;
  StereoFrame f;
  DqScore s;
  int neutral = 0;
  const int want = setup.want;
  const std::vector<Pose2D> poses = sim.random_free_poses(want * 12, setup.seed);
  for (const Pose2D& p : poses) {
    if (s.positives >= want && s.negatives >= want) break;
    sim.teleport(p);
    sim.render(r, {false, false, true});  // ground truth only: cheap selection
    matchable_mask(r.disparity_px16, pp.matcher.window, visible);
    truth_disparity.create(r.disparity_px16.size(), CV_16SC1);
    truth_disparity.setTo(kInvalidDisparity16);
    r.disparity_px16.copyTo(truth_disparity, visible);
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
    // The true blobs' region (their dilated components) and whether a thin leg is among them.
    truth_region = cv::Mat::zeros(r.disparity_px16.size(), CV_8U);
    bool thin = false;
    // Textured: a true blob with at least min_area_px pixels within a window's reach of a
    // textured surface (the renderer's textured_mask). A positive whose blobs are all plain
    // paint cannot be seen by block matching; its half should then be unknown (sonar).
    sim.renderer().textured_mask(r, textured);
    cv::dilate(textured, textured,
               cv::getStructuringElement(cv::MORPH_RECT, {pp.matcher.window, pp.matcher.window}));
    bool any_textured = false;
    for (const Blob& b : truth) {
      truth_region.setTo(255, truth_segmenter.labels() == b.label);
      any_textured |=
          cv::countNonZero((truth_segmenter.labels() == b.label) & truth_segmenter.band_mask() &
                           textured) >= pp.segmenter.min_area_px;
      cv::Mat ids = r.object_id(b.bbox_px);
      cv::Mat in_blob = truth_segmenter.labels()(b.bbox_px) == b.label;
      for (int y = 0; y < ids.rows && !thin; ++y) {
        for (int x = 0; x < ids.cols; ++x) {
          if (!in_blob.at<uint8_t>(y, x)) continue;
          const sim::ObjectInfo& o = objects[ids.at<uint16_t>(y, x)];
          if (o.kind == sim::ObjectKind::kCylinder &&
              world.cylinders[o.index].radius_m <= kThinRadiusM) {
            thin = true;
            break;
          }
        }
      }
    }
    sim.render(r);
    f.left = r.left_bgr;
    f.right = r.right_bgr;
    const std::vector<Blob>& est_blobs = perception.perceive(f);
    const VisionVerdict est = NavigationPolicy::vision_rule(est_blobs);
    const ViewCoverage& view = perception.segmenter().coverage();
    const bool left_unknown = min_fraction > 0.0 && view.left_fraction < min_fraction;
    const bool right_unknown = min_fraction > 0.0 && view.right_fraction < min_fraction;
    bool hit = false;
    for (const Blob& b : est_blobs) {
      overlap = (perception.segmenter().labels()(b.bbox_px) == b.label) &
                perception.segmenter().band_mask()(b.bbox_px) & truth_region(b.bbox_px);
      if (cv::countNonZero(overlap) >= kMinOverlapPx) {
        hit = true;
        break;
      }
    }
    bool truth_in_known_half = false;
    for (const Blob& b : truth) {
      truth_in_known_half |= b.side == ImageSide::Left ? !left_unknown : !right_unknown;
    }
    if (setup.verbose && (est.action != truth_verdict.action || (positive && !hit))) {
      std::printf(
          "  %s pose (%.2f %.2f %.0f) truth %s est %s%s view %.2f %.2f%s:", setup.world.c_str(),
          p.x_m, p.y_m, rad_to_deg(p.theta_rad), to_string(truth_verdict.action),
          to_string(est.action), positive && !hit ? " MISS" : "", view.left_fraction,
          view.right_fraction, thin ? " thin" : "");
      for (const Blob& b : truth) {
        std::printf(" T[%d px x %d..%d y %d..%d d %.2f %c]", b.area_px, b.bbox_px.x,
                    b.bbox_px.x + b.bbox_px.width, b.bbox_px.y, b.bbox_px.y + b.bbox_px.height,
                    b.median_depth_m, b.side == ImageSide::Left ? 'L' : 'R');
      }
      for (const Blob& b : est_blobs) {
        std::printf(" E[%d px x %d..%d y %d..%d d %.2f %c]", b.area_px, b.bbox_px.x,
                    b.bbox_px.x + b.bbox_px.width, b.bbox_px.y, b.bbox_px.y + b.bbox_px.height,
                    b.median_depth_m, b.side == ImageSide::Left ? 'L' : 'R');
      }
      std::printf("\n");
    }
    ++s.frames;
    s.confident_sum += 0.5 * (view.left_fraction + view.right_fraction);
    s.unknown += left_unknown || right_unknown ? 1 : 0;
    if (positive) {
      ++s.positives;
      s.detected += hit ? 1 : 0;
      s.to_sonar += !hit && !truth_in_known_half ? 1 : 0;
      if (thin) {
        ++s.thin_positives;
        s.thin_detected += hit ? 1 : 0;
      }
      if (!any_textured) {
        ++s.plain_positives;
        s.plain_detected += hit ? 1 : 0;
        s.plain_covered += hit || !truth_in_known_half ? 1 : 0;
      }
    }
    if (negative) {
      ++s.negatives;
      s.false_actions += est.action != VisionAction::Forward ? 1 : 0;
    }
    if (!positive || any_textured) {
      ++s.scored;
      s.agree += est.action == truth_verdict.action ? 1 : 0;
    }
  }
  return s;
}

inline void print_score(const char* what, const DqScore& s) {
  std::printf(
      "decision quality %-10s too near %3d frames %4d recall %4d/%4d = %.4f (thin %3d/%3d) "
      "plain %3d/%3d = %.3f covered (to sonar %2d) false %3d/%4d = %.4f agree %4d/%4d = %.4f "
      "unknown %3d confident %.3f\n",
      what, s.too_near, s.frames, s.detected - s.plain_detected, s.positives - s.plain_positives,
      s.recall(), s.thin_detected, s.thin_positives, s.plain_covered, s.plain_positives,
      s.plain_coverage(), s.to_sonar, s.false_actions, s.negatives, s.false_rate(), s.agree,
      s.scored, s.agreement(), s.unknown, s.frames ? s.confident_sum / s.frames : 0.0);
}

}  // namespace svnav::test
