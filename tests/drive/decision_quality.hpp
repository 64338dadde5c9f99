// Decision quality on rendered frames against the simulator's ground truth, shared by the test
// (test_decision_quality.cpp) and the tuning tool (tune_perception.cpp).
//
// The ground-truth decision is navigation's vision_rule() applied to the blobs the same Segmenter
// (same parameters) finds in the TRUE disparity map, restricted to pixels both cameras see (the
// block matcher can find the true match: visible in the right image, its window inside both
// images at the true disparity). Frames are drawn at random free poses; a frame with a true
// surface nearer than the band (beyond the matcher's range; the sonars handle those) is counted
// apart (too_near) and not scored. Per scored frame:
// - positive: a true blob exists. A hit (detected) needs an estimated blob whose in-band pixels
//   overlap the true blobs' region (their dilated components) by at least kMinOverlapPx: a blob
//   elsewhere in the frame is no hit.
// - recall (STRICT, the one the 99 % target is judged on): hits / all positives. Nothing is left
//   out: plain-painted obstacles and obstacles in halves vision calls unknown count as misses.
// - safe (not declared free): hits plus the missed positives all of whose true blobs lie in an
//   image half the policy calls unknown (below min_confident_fraction): the policy then does not
//   drive on vision's word but on the sonars at reduced speed. safe / positives is the safety
//   figure; a positive that is neither is an obstacle vision declared free.
// - textured recall (for diagnosis): hits / textured positives, a textured positive being one
//   with a true blob that has min_area_px pixels within a matcher window of a textured surface
//   (the others are plain paint, which block matching cannot see). Thin positives: the true blobs
//   include a cylinder of radius <= kThinRadiusM (a leg).
// - negative: not one true in-band pixel. False STOP/turn: the vision rule says anything but
//   FORWARD; false rate = false / negatives.
// - agreement (STRICT): the vision rule on the estimated blobs equals the rule on the true blobs,
//   over all scored frames (positives, negatives and frames with in-band pixels but no true
//   blob). Also reported without the plain positives (the figure before plain paint counted).
// - unknown: frames with an image half below min_confident_fraction (reported apart).
//
// The figures above judge VISION ALONE. The rover decides on vision and sonars together
// (NavigationPolicy: ultrasound and cliff priority, unknown halves driven on the sonars), so
// each scored frame is also scored as the WHOLE DECISION (whole_decision() below):
// - estimated: svnav-drive's policy (a fresh NavigationPolicy with the perception's
//   NavigationParams) on the estimated blobs and view coverage, and the sensor readings the
//   rover has at that pose under the `real` profile: the simulator's own sonar model (missed
//   echoes from smooth surfaces at glancing incidence, dropouts, false short readings,
//   crosstalk; sim::RealismParams) and cliff sensors, read afresh for every policy frame.
// - ground truth: the same procedure on the TRUE blobs (above) with full view coverage and
//   IDEAL readings: a second Simulator at the same pose under Realism::kIdeal with no range or
//   cliff noise, no dropouts and echoes up to 89 degrees incidence (the true range to the
//   nearest surface in each beam, no misses).
// A fresh policy has state (startup stop, confirmation counters, stop holds), so the policy is
// first brought to steady forward driving by clear_frames clear frames (no blob, full
// coverage, no echo), then given the frame confirm_frames times (100 ms apart, the frame's
// blobs and coverage held, the sensors read again each time: the confirmation window the
// policy applies to every obstacle, which also filters a single false short reading as on the
// rover); the last Decision is the frame's whole decision. No stateless per-frame rule of the
// whole policy exists (vision_rule() is the vision part only), and a second copy of decide()'s
// priorities in the test would drift from the drive's: the drive's decide() itself is scored.
// - whole positive: the ground-truth whole decision is not FORWARD (every frame with a true
//   blob is one: the policy turns on it; so are frames whose ideal sonar or cliff reading makes
//   it turn or stop). Whole recall: the estimated whole decision is not FORWARD either (STOP or
//   any turn). Slowed: a missed whole positive the policy drives into at reduced speed on the
//   sonars (VisionUnknown, Decision::reduced_speed); whole safe = (avoided + slowed) /
//   positives. The blob positives (the vision figures' positives) are also reported apart.
// - whole negative: a vision negative (not one true in-band pixel) whose ideal sonar ranges
//   are all at least blind_avoid_distance_mm (the farthest range the policy reacts to) or no
//   echo, and no ideal cliff; its ground-truth whole decision is FORWARD. False STOP/turn: the
//   estimated whole decision is STOP or a turn (FORWARD at reduced speed is not false, it is
//   counted as slowed).
// - whole agreement: the estimated whole decision's Action equals the ground truth's (the six
//   Actions; TURN_90 left and right differ), over all scored frames.
// - too-near frames (a true surface nearer than the band; not scored above) are scored for the
//   whole decision apart, up to want / 2 per world, after all other frames: STOP/turn over them
//   and over those whose ground-truth whole decision is not FORWARD.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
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
  int agree_all = 0;           // frames in which the vision rule on estimated blobs == on true
  int scored = 0;              // frames scored for agreement without the plain positives
  int agree = 0;               // ... in which the vision rule on estimated blobs == on true
  int unknown = 0;             // frames with an image half below min_confident_fraction
  int negatives_unknown = 0;   // negatives among them (slowed down without need)
  int too_near = 0;            // frames skipped: a true surface nearer than the band
  double confident_sum = 0.0;  // sum over frames of the mean confident fraction of both halves
  // Whole decision (vision + sonars + cliff through the policy; see the header comment).
  int w_positives = 0;       // frames whose ground-truth whole decision is not FORWARD
  int w_avoided = 0;         // ... whose estimated whole decision is not FORWARD either
  int w_slowed = 0;          // ... missed, estimated FORWARD at reduced speed (on the sonars)
  int w_blob_positives = 0;  // frames with a true blob (the vision positives)
  int w_blob_avoided = 0;    // ... whose estimated whole decision is not FORWARD
  int w_blob_slowed = 0;     // ... missed, estimated FORWARD at reduced speed
  int w_negatives = 0;       // vision negatives with every ideal sonar and cliff clear
  int w_false = 0;           // ... whose estimated whole decision is STOP or a turn
  int w_false_stop = 0;      // ... of them STOP
  int w_neg_slowed = 0;      // ... FORWARD at reduced speed (slowed without need)
  int w_agree = 0;           // frames: estimated whole Action == ground-truth whole Action
  // Too-near frames (a true surface nearer than the band), scored for the whole decision only.
  int near_frames = 0;
  int near_avoided = 0;            // ... whose estimated whole decision is not FORWARD
  int near_slowed = 0;             // ... estimated FORWARD at reduced speed
  int near_positives = 0;          // ... whose ground-truth whole decision is not FORWARD
  int near_positives_avoided = 0;  // ... and the estimated one is not FORWARD either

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
    agree_all += o.agree_all;
    scored += o.scored;
    unknown += o.unknown;
    negatives_unknown += o.negatives_unknown;
    too_near += o.too_near;
    confident_sum += o.confident_sum;
    w_positives += o.w_positives;
    w_avoided += o.w_avoided;
    w_slowed += o.w_slowed;
    w_blob_positives += o.w_blob_positives;
    w_blob_avoided += o.w_blob_avoided;
    w_blob_slowed += o.w_blob_slowed;
    w_negatives += o.w_negatives;
    w_false += o.w_false;
    w_false_stop += o.w_false_stop;
    w_neg_slowed += o.w_neg_slowed;
    w_agree += o.w_agree;
    near_frames += o.near_frames;
    near_avoided += o.near_avoided;
    near_slowed += o.near_slowed;
    near_positives += o.near_positives;
    near_positives_avoided += o.near_positives_avoided;
  }
  /// STRICT recall: detected / all positives (plain ones and unknown halves included).
  double recall() const { return positives ? double(detected) / positives : 0.0; }
  /// Not declared free: (detected + handed to the sonars) / all positives.
  double safe_rate() const { return positives ? double(detected + to_sonar) / positives : 0.0; }
  /// Recall over the textured positives only (diagnostic; not the target's figure).
  double textured_recall() const {
    const int n = positives - plain_positives;
    return n > 0 ? double(detected - plain_detected) / n : 0.0;
  }
  double plain_coverage() const {
    return plain_positives ? double(plain_covered) / plain_positives : 1.0;
  }
  double false_rate() const { return negatives ? double(false_actions) / negatives : 1.0; }
  /// STRICT agreement: over all scored frames.
  double agreement() const { return frames ? double(agree_all) / frames : 0.0; }
  /// Agreement without the plain positives (diagnostic).
  double agreement_seen() const { return scored ? double(agree) / scored : 0.0; }
  double thin_recall() const {
    return thin_positives ? double(thin_detected) / thin_positives : 0.0;
  }
  /// Whole decision: STOP/turn over the frames whose ground-truth whole decision is not FORWARD.
  double whole_recall() const { return w_positives ? double(w_avoided) / w_positives : 0.0; }
  /// Whole decision: STOP/turn or reduced-speed FORWARD over the same frames.
  double whole_safe_rate() const {
    return w_positives ? double(w_avoided + w_slowed) / w_positives : 0.0;
  }
  /// Whole decision: STOP/turn over the frames with a true blob.
  double whole_blob_recall() const {
    return w_blob_positives ? double(w_blob_avoided) / w_blob_positives : 0.0;
  }
  double whole_false_rate() const { return w_negatives ? double(w_false) / w_negatives : 1.0; }
  double whole_agreement() const { return frames ? double(w_agree) / frames : 0.0; }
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

/// Policy frames are this far apart in whole_decision() (svnav-drive's frame period), ns.
inline constexpr int64_t kPolicyFramePeriodNs = 100'000'000;

/// The sensors of the simulated rover at its current pose as the host's SensorSnapshot holds
/// them: each sonar's echo pulse converted as the motion firmware does (us * 10 / 58 mm, no echo
/// beyond 4 m), the cliff sensors' digital outputs. Draws fresh readings (the sim's model).
inline SensorSnapshot read_sensors(sim::Simulator& sim) {
  SensorSnapshot s;
  for (int i = 0; i < 3; ++i) {
    const sim::SonarReading r = sim.sonar(i);
    const long mm = std::lround(r.echo_pulse_us) * 10 / 58;
    s.sonar_mm[static_cast<std::size_t>(i)] = r.echo && mm <= 4000 ? int(mm) : kSonarNoEcho;
  }
  s.cliff_left = sim.cliff(0).cliff;
  s.cliff_right = sim.cliff(1).cliff;
  return s;
}

/// The policy's whole decision on one frame (see the header comment): a fresh NavigationPolicy
/// brought to forward driving by clear_frames clear frames, then given `blobs` and `view`
/// confirm_frames times with the snapshot read_snapshot() returns each time; returns the last
/// decision and, in *last, the last snapshot.
template <class ReadSensors>
Decision whole_decision(const NavigationParams& params, const std::vector<Blob>& blobs,
                        const ViewCoverage& view, ReadSensors&& read_snapshot,
                        SensorSnapshot* last = nullptr) {
  NavigationPolicy policy(params);
  SensorSnapshot clear;
  int64_t t = 0;
  Decision d;
  for (int i = 0; i < params.clear_frames; ++i, t += kPolicyFramePeriodNs) {
    clear.stamp_ns = t;
    d = policy.decide({}, clear, ViewCoverage{});
  }
  if (d.action != Action::Forward) {
    throw std::runtime_error("whole_decision: the policy does not drive forward after " +
                             std::to_string(params.clear_frames) + " clear frames");
  }
  SensorSnapshot s;
  for (int i = 0; i < std::max(1, params.confirm_frames); ++i, t += kPolicyFramePeriodNs) {
    s = read_snapshot();
    s.stamp_ns = t;
    d = policy.decide(blobs, s, view);
  }
  if (last) *last = s;
  return d;
}

/// What to score: a world (built-in name or YAML path), how many frames of each class, the seed
/// of the poses and of the simulation (noise), and the perception under test.
struct DqSetup {
  std::string world;
  int want = 100;     // frames with a true blob, and frames without any in-band pixel
  uint64_t seed = 1;  // poses and simulator seed
  PerceptionParams perception;
  sim::SimParams sim;  // its seed is replaced by `seed`
  /// Render under the `real` profile (sim::effective_camera: the imperfections of two cheap
  /// webcams drawn from `seed`; real materials); false: `ideal`.
  bool real_camera = true;
  bool verbose = std::getenv("SVNAV_DQ_VERBOSE") != nullptr;
  /// Non-empty: with verbose, the frames printed are also written there as PNGs (left image,
  /// estimated and true disparity in false colour).
  std::string dump_dir;
};

/// Writes one scored frame's images to `dir` (see DqSetup::dump_dir).
inline void dump_frame(const std::string& dir, const std::string& world, int index,
                       const cv::Mat& left_bgr, const cv::Mat& est_px16, const cv::Mat& truth_px16,
                       const cv::Mat& band, int num_disparities) {
  cv::Mat e, t;
  const double scale = 255.0 / (num_disparities * kDisparityScale);
  est_px16.convertTo(e, CV_8U, scale);
  truth_px16.convertTo(t, CV_8U, scale);
  cv::applyColorMap(e, e, cv::COLORMAP_JET);
  cv::applyColorMap(t, t, cv::COLORMAP_JET);
  e.setTo(cv::Scalar::all(0), est_px16 == kInvalidDisparity16);
  t.setTo(cv::Scalar::all(0), truth_px16 == kInvalidDisparity16);
  cv::Mat b, row;
  cv::cvtColor(band, b, cv::COLOR_GRAY2BGR);
  cv::hconcat(std::vector<cv::Mat>{left_bgr, e, t, b}, row);
  std::string name = world.substr(world.find_last_of('/') + 1);
  name = name.substr(0, name.find('.'));
  cv::imwrite(dir + "/" + name + "_" + std::to_string(index) + ".png", row);
}

/// Renders up to `want` positives and `want` negatives (and want / 4 frames with in-band pixels
/// but no true blob) at random free poses of the world and scores Perception on them.
inline DqScore score_world(const DqSetup& setup) {
  sim::SimParams sp = setup.sim;
  sp.seed = setup.seed;
  // The real profile renders with the robot's webcam pair drawn from the seed (real_camera)
  // and real materials; ideal renders the world as given.
  sp.realism = setup.real_camera ? sim::Realism::kReal : sim::Realism::kIdeal;
  sim::Simulator sim(sim::resolve_world(setup.world), sp);
  // The ground truth's sensors: the same world and pose, exact ranges, no misses.
  sim::SimParams ideal_params = setup.sim;
  ideal_params.seed = setup.seed;
  ideal_params.realism = sim::Realism::kIdeal;
  ideal_params.sonar.glancing_deg = 89.0;
  ideal_params.sonar.noise_m = 0.0;
  ideal_params.sonar.dropout_probability = 0.0;
  ideal_params.cliff.noise_m = 0.0;
  sim::Simulator ideal(sim::resolve_world(setup.world), ideal_params);
  const PerceptionParams& pp = setup.perception;
  const NavigationParams& np = pp.navigation;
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
  std::vector<Pose2D> near_poses;  // too-near frames, scored after the others (up to want / 2)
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
      if (static_cast<int>(near_poses.size()) < want / 2) near_poses.push_back(p);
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
    // The whole decision, estimated and true.
    ideal.teleport(p);
    const SensorSnapshot ideal_sensors = read_sensors(ideal);
    const Decision whole_truth =
        whole_decision(np, truth, ViewCoverage{}, [&] { return ideal_sensors; });
    SensorSnapshot real_sensors;
    const Decision whole_est = whole_decision(
        np, est_blobs, view, [&] { return read_sensors(sim); }, &real_sensors);
    bool sensors_clear = !ideal_sensors.cliff_left && !ideal_sensors.cliff_right;
    for (const int mm : ideal_sensors.sonar_mm) {
      sensors_clear &= mm == kSonarNoEcho || mm >= np.blind_avoid_distance_mm;
    }
    const bool whole_avoids = whole_est.action != Action::Forward;
    const bool whole_slowed = whole_est.action == Action::Forward && whole_est.reduced_speed;
    bool truth_in_known_half = false;
    for (const Blob& b : truth) {
      truth_in_known_half |= b.side == ImageSide::Left ? !left_unknown : !right_unknown;
    }
    if (setup.verbose && (est.action != truth_verdict.action || (positive && !hit) ||
                          whole_est.action != whole_truth.action)) {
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
      std::printf(" | whole truth %s (%s) est %s (%s)%s sonar ideal %d %d %d real %d %d %d",
                  to_string(whole_truth.action), to_string(whole_truth.reason),
                  to_string(whole_est.action), to_string(whole_est.reason),
                  whole_slowed ? " slowed" : "", ideal_sensors.sonar_mm[0],
                  ideal_sensors.sonar_mm[1], ideal_sensors.sonar_mm[2], real_sensors.sonar_mm[0],
                  real_sensors.sonar_mm[1], real_sensors.sonar_mm[2]);
      std::printf(" [#%d]\n", s.frames);
      if (!setup.dump_dir.empty()) {
        dump_frame(setup.dump_dir, setup.world, s.frames, perception.rectified_left(),
                   perception.disparity_px16(), truth_disparity, perception.segmenter().band_mask(),
                   pp.matcher.num_disparities);
      }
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
      s.negatives_unknown += left_unknown || right_unknown ? 1 : 0;
    }
    if (whole_truth.action != Action::Forward) {
      ++s.w_positives;
      s.w_avoided += whole_avoids ? 1 : 0;
      s.w_slowed += whole_slowed ? 1 : 0;
    }
    if (positive) {
      ++s.w_blob_positives;
      s.w_blob_avoided += whole_avoids ? 1 : 0;
      s.w_blob_slowed += whole_slowed ? 1 : 0;
    }
    if (negative && sensors_clear) {
      ++s.w_negatives;
      s.w_false += whole_avoids ? 1 : 0;
      s.w_false_stop += whole_est.action == Action::Stop ? 1 : 0;
      s.w_neg_slowed += whole_slowed ? 1 : 0;
    }
    s.w_agree += whole_est.action == whole_truth.action ? 1 : 0;
    s.agree_all += est.action == truth_verdict.action ? 1 : 0;
    if (!positive || any_textured) {
      ++s.scored;
      s.agree += est.action == truth_verdict.action ? 1 : 0;
    }
  }
  // Too-near frames: the matcher cannot see the surface (nearer than its disparity range); the
  // sonars must. Scored for the whole decision only, after all the frames above, so that those
  // draw the same camera and sonar noise as without them. Ground truth as above: the true band
  // blobs (matchable pixels) and ideal readings.
  for (const Pose2D& p : near_poses) {
    sim.teleport(p);
    ideal.teleport(p);
    sim.render(r);
    matchable_mask(r.disparity_px16, pp.matcher.window, visible);
    truth_disparity.setTo(kInvalidDisparity16);
    r.disparity_px16.copyTo(truth_disparity, visible);
    const std::vector<Blob> truth = truth_segmenter.segment(truth_disparity);
    f.left = r.left_bgr;
    f.right = r.right_bgr;
    const std::vector<Blob>& est_blobs = perception.perceive(f);
    const SensorSnapshot ideal_sensors = read_sensors(ideal);
    const Decision whole_truth =
        whole_decision(np, truth, ViewCoverage{}, [&] { return ideal_sensors; });
    const Decision whole_est = whole_decision(np, est_blobs, perception.segmenter().coverage(),
                                              [&] { return read_sensors(sim); });
    const bool avoids = whole_est.action != Action::Forward;
    ++s.near_frames;
    s.near_avoided += avoids ? 1 : 0;
    s.near_slowed += !avoids && whole_est.reduced_speed ? 1 : 0;
    if (whole_truth.action != Action::Forward) {
      ++s.near_positives;
      s.near_positives_avoided += avoids ? 1 : 0;
    }
  }
  return s;
}

inline void print_score(const char* what, const DqScore& s) {
  const int textured = s.positives - s.plain_positives;
  std::printf(
      "whole decision   %-10s frames %4d | recall (STOP/turn) %4d/%4d = %.4f (true blob %4d/%4d "
      "= %.4f) | safe (or slowed) %4d/%4d = %.4f | false STOP/turn %3d/%4d = %.4f (STOP %d, "
      "slowed %d) | agree %4d/%4d = %.4f | too near: STOP/turn %3d/%3d, slowed %3d, true "
      "decision not FORWARD %3d (STOP/turn %3d)\n",
      what, s.frames, s.w_avoided, s.w_positives, s.whole_recall(), s.w_blob_avoided,
      s.w_blob_positives, s.whole_blob_recall(), s.w_avoided + s.w_slowed, s.w_positives,
      s.whole_safe_rate(), s.w_false, s.w_negatives, s.whole_false_rate(), s.w_false_stop,
      s.w_neg_slowed, s.w_agree, s.frames, s.whole_agreement(), s.near_avoided, s.near_frames,
      s.near_slowed, s.near_positives, s.near_positives_avoided);
  std::printf(
      "vision only      %-10s frames %4d (too near %3d) | recall %4d/%4d = %.4f | safe %4d/%4d = "
      "%.4f | false %3d/%4d = %.4f | agree %4d/%4d = %.4f | textured recall %4d/%4d = %.4f, thin "
      "%3d/%3d, plain %3d/%3d covered, to sonar %3d, agree w/o plain %4d/%4d = %.4f, unknown %3d "
      "(negatives %3d), confident %.3f\n",
      what, s.frames, s.too_near, s.detected, s.positives, s.recall(), s.detected + s.to_sonar,
      s.positives, s.safe_rate(), s.false_actions, s.negatives, s.false_rate(), s.agree_all,
      s.frames, s.agreement(), s.detected - s.plain_detected, textured, s.textured_recall(),
      s.thin_detected, s.thin_positives, s.plain_covered, s.plain_positives, s.to_sonar, s.agree,
      s.scored, s.agreement_seen(), s.unknown, s.negatives_unknown,
      s.frames ? s.confident_sum / s.frames : 0.0);
}

}  // namespace svnav::test
