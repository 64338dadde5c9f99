// Perception (rectify -> match -> segment -> decide) and the Decision <-> protocol mapping.
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cmath>
#include <string>

#include "svnav/drive.hpp"
#include "svnav/error.hpp"

namespace svnav {

namespace {

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

/// Checks that the matcher's search range holds the band's disparities for this rig.
void require_band_in_range(const MatcherParams& m, const Segmenter& s) {
  const double lo_px = s.band_min_disparity_px16() / static_cast<double>(kDisparityScale);
  const double hi_px = s.band_max_disparity_px16() / static_cast<double>(kDisparityScale);
  const int range_end = m.min_disparity + m.num_disparities;  // exclusive
  require(m.min_disparity <= lo_px && hi_px < range_end,
          "PerceptionParams.matcher: disparities [" + std::to_string(m.min_disparity) + ", " +
              std::to_string(range_end) + ") px must cover the segmenter's band " +
              std::to_string(lo_px) + ".." + std::to_string(hi_px) +
              " px (raise num_disparities or lower min_disparity)");
}

}  // namespace

MatcherParams drive_matcher_params() {
  MatcherParams p;
  p.min_disparity = 0;
  p.num_disparities = 176;
  p.window = 9;
  p.presmooth_sigma_px = 2.0;
  p.texture_threshold = 30;
  p.speckle_window = 0;
  p.threads = 1;
  return p;
}

SegmenterParams drive_segmenter_params() {
  SegmenterParams p;
  p.dilation_size_px = 9;
  p.min_area_px = 800;
  p.min_support = 0.25;
  p.coverage_strips = 3;
  return p;
}

void PerceptionParams::validate() const {
  rectifier.validate();
  matcher.validate();
  segmenter.validate();
  navigation.validate();
}

Perception::Perception(const StereoRig& rig, const PerceptionParams& params)
    : rig_(rig),
      params_(params),
      rectifier_((params.validate(), rig), params.rectifier),
      matcher_(params.matcher),
      segmenter_(rig, params.segmenter),
      policy_(params.navigation) {
  require_band_in_range(params_.matcher, segmenter_);
}

const std::vector<Blob>& Perception::perceive(const StereoFrame& raw) {
  require(raw.left.size() == rig_.image_size && raw.right.size() == rig_.image_size,
          "Perception: images must be " + std::to_string(rig_.image_size.width) + "x" +
              std::to_string(rig_.image_size.height) + " px (the rig's size)");
  require(raw.left.type() == raw.right.type() &&
              (raw.left.type() == CV_8UC1 || raw.left.type() == CV_8UC3),
          "Perception: images must both be CV_8UC1 or both CV_8UC3");
  const auto t0 = std::chrono::steady_clock::now();
  raw_left_ = raw.left;
  rectified_left_valid_ = false;
  if (!rectifier_.pass_through()) {
    // Converts BGR to grey on the way (no separate grey copy of the raw pair).
    rectifier_.rectify_grey(raw.left, raw.right, rectified_.left, rectified_.right);
  } else if (raw.left.type() == CV_8UC3) {
    cv::cvtColor(raw.left, grey_raw_.left, cv::COLOR_BGR2GRAY);
    cv::cvtColor(raw.right, grey_raw_.right, cv::COLOR_BGR2GRAY);
    rectified_.left = grey_raw_.left;  // shares the pixels: nothing to remap
    rectified_.right = grey_raw_.right;
  } else {
    rectified_.left = raw.left;
    rectified_.right = raw.right;
  }
  rectified_.stamp_ns = raw.stamp_ns;
  rectified_.sequence = raw.sequence;
  timings_.rectify_ms = ms_since(t0);
  const auto t1 = std::chrono::steady_clock::now();
  matcher_.compute(rectified_.left, rectified_.right, disparity_);
  timings_.match_ms = ms_since(t1);
  const auto t2 = std::chrono::steady_clock::now();
  const std::vector<Blob>& blobs = segmenter_.segment(disparity_);
  timings_.segment_ms = ms_since(t2);
  timings_.decide_ms = 0.0;
  timings_.total_ms = timings_.rectify_ms + timings_.match_ms + timings_.segment_ms;
  return blobs;
}

const cv::Mat& Perception::rectified_left() {
  if (!rectified_left_valid_) {
    if (rectifier_.pass_through()) {
      rectified_left_ = raw_left_;
    } else {
      if (left_map1_.empty()) {
        // The Rectifier's left map (same call, same fixed-point format), for the colour image.
        cv::initUndistortRectifyMap(rig_.K1, rig_.D1, rig_.R1, rig_.P1, rig_.image_size, CV_16SC2,
                                    left_map1_, left_map2_);
      }
      cv::remap(raw_left_, rectified_left_, left_map1_, left_map2_, cv::INTER_LINEAR,
                cv::BORDER_CONSTANT);
    }
    rectified_left_valid_ = true;
  }
  return rectified_left_;
}

Decision Perception::decide(const SensorSnapshot& sensors) {
  const auto t0 = std::chrono::steady_clock::now();
  Decision d = policy_.decide(segmenter_.blobs(), sensors, segmenter_.coverage());
  timings_.decide_ms = ms_since(t0);
  timings_.total_ms =
      timings_.rectify_ms + timings_.match_ms + timings_.segment_ms + timings_.decide_ms;
  return d;
}

Decision Perception::process(const StereoFrame& raw, const SensorSnapshot& sensors) {
  perceive(raw);
  return decide(sensors);
}

// ---- protocol mapping ---------------------------------------------------------------------------

void DriveCommandParams::validate() const {
  require(forward_pwm >= 0 && forward_pwm <= 255,
          "DriveCommandParams.forward_pwm must be in 0..255, got " + std::to_string(forward_pwm));
  require(turn_pwm >= 0 && turn_pwm <= 255,
          "DriveCommandParams.turn_pwm must be in 0..255, got " + std::to_string(turn_pwm));
  require(reduced_forward_pwm >= 0 && reduced_forward_pwm <= forward_pwm,
          "DriveCommandParams.reduced_forward_pwm must be in 0..forward_pwm (" +
              std::to_string(forward_pwm) + "), got " + std::to_string(reduced_forward_pwm));
}

namespace {

uint16_t heading_cdeg(double theta_rad, double north_theta_rad) {
  const double h = compass_from_theta(theta_rad, north_theta_rad);  // [0, 2 pi)
  long c = std::lround(rad_to_deg(h) * 100.0);
  if (c >= proto::kFullTurnCdeg) c -= proto::kFullTurnCdeg;
  return static_cast<uint16_t>(c);
}

}  // namespace

DriveCommand to_drive_command(const Decision& d, double north_theta_rad,
                              const DriveCommandParams& p) {
  DriveCommand c;
  const uint16_t target = heading_cdeg(d.target_heading_rad, north_theta_rad);
  switch (d.action) {
    case Action::Forward:
      c.action = proto::kActionForward;
      c.speed = static_cast<uint8_t>(d.reduced_speed ? p.reduced_forward_pwm : p.forward_pwm);
      c.target_heading_cdeg = target;
      break;
    case Action::TurnLeft:
    case Action::TurnRight:
      c.action = d.action == Action::TurnLeft ? proto::kActionTurnLeft : proto::kActionTurnRight;
      c.speed = static_cast<uint8_t>(p.turn_pwm);
      c.target_heading_cdeg = target;
      break;
    case Action::Turn90Left:
    case Action::Turn90Right: {
      const bool left = d.action == Action::Turn90Left;
      c.speed = static_cast<uint8_t>(p.turn_pwm);
      if (p.firmware_turn90) {
        c.action = left ? proto::kActionTurn90Left : proto::kActionTurn90Right;
      } else {
        c.action = left ? proto::kActionTurnLeft : proto::kActionTurnRight;
        c.target_heading_cdeg = target;
      }
      break;
    }
    case Action::Stop:
      c.action = proto::kActionStop;
      break;
  }
  return c;
}

int sonar_mm_from_proto(uint16_t range_mm) {
  if (range_mm == proto::kRangeNoEcho || range_mm == proto::kRangeNone) return kSonarNoEcho;
  return range_mm;
}

int32_t sonar_mm_for_log(int sonar_mm) {
  return sonar_mm <= 0 ? kSonarNoEchoMm : sonar_mm;
}

void apply_status(const proto::Status& s, SensorSnapshot& snapshot) {
  for (int i = 0; i < 3; ++i) snapshot.sonar_mm[i] = sonar_mm_from_proto(s.sonar_mm[i]);
  snapshot.cliff_left = (s.cliff & proto::kCliffLeft) != 0;
  snapshot.cliff_right = (s.cliff & proto::kCliffRight) != 0;
  snapshot.estop_active = (s.flags & proto::kFlagEStop) != 0;
}

bool is_estop_event(const proto::Event& e) {
  return e.kind == proto::kEventEStopSonar || e.kind == proto::kEventEStopCliff;
}

}  // namespace svnav
