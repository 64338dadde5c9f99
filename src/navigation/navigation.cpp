#include "svnav/navigation.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "svnav/error.hpp"
#include "svnav/geometry.hpp"

namespace svnav {
namespace {

/// Sonar echoes up to this range are also remembered at the beam's width for the out-of-view
/// guard (NavigationParams::near_guard_m), m: beyond it the cameras see the band.
constexpr double kNearEchoRangeM = 0.5;

std::string int_rule(const char* field, const char* rule, int got) {
  return std::string("NavigationParams.") + field + " must be " + rule + ", got " +
         std::to_string(got);
}

bool is_step(Action a) {
  return a == Action::TurnLeft || a == Action::TurnRight;
}

bool turns_left(Action a) {
  return a == Action::TurnLeft || a == Action::Turn90Left;
}

// Nearest sonar with an echo; index -1 when none has one.
struct NearestSonar {
  int index = -1;
  int range_mm = std::numeric_limits<int>::max();
};

NearestSonar nearest_sonar(const SensorSnapshot& s) {
  NearestSonar n;
  for (int i = 0; i < 3; ++i) {
    const int r = s.sonar_mm[i];
    if (r != kSonarNoEcho && r >= 0 && r < n.range_mm) n = {i, r};
  }
  return n;
}

Sensor sonar_sensor(int index) {
  constexpr Sensor kSensors[] = {Sensor::SonarLeft, Sensor::SonarCentre, Sensor::SonarRight};
  return index >= 0 && index < 3 ? kSensors[index] : Sensor::None;
}

Sensor cliff_sensor(const SensorSnapshot& s) {
  if (s.cliff_left && s.cliff_right) return Sensor::CliffBoth;
  return s.cliff_left ? Sensor::CliffLeft : Sensor::CliffRight;
}

}  // namespace

void NavigationParams::validate() const {
  require(stop_distance_mm > 0, int_rule("stop_distance_mm", "> 0", stop_distance_mm));
  require(avoid_distance_mm >= stop_distance_mm,
          int_rule("avoid_distance_mm", ">= stop_distance_mm", avoid_distance_mm));
  require(sonar_max_range_mm > avoid_distance_mm,
          int_rule("sonar_max_range_mm", "> avoid_distance_mm", sonar_max_range_mm));
  require(confirm_frames >= 1, int_rule("confirm_frames", ">= 1", confirm_frames));
  require(clear_frames >= 1, int_rule("clear_frames", ">= 1", clear_frames));
  require(stop_hold_ms >= 0, int_rule("stop_hold_ms", ">= 0", stop_hold_ms));
  require(
      std::isfinite(turn_step_deg) && turn_step_deg > 0.0 && turn_step_deg < 90.0,
      "NavigationParams.turn_step_deg must be in (0, 90), got " + std::to_string(turn_step_deg));
  require(std::isfinite(heading_tolerance_deg) && heading_tolerance_deg > 0.0 &&
              heading_tolerance_deg < turn_step_deg,
          "NavigationParams.heading_tolerance_deg must be in (0, turn_step_deg), got " +
              std::to_string(heading_tolerance_deg));
  require(turn_timeout_ms > 0, int_rule("turn_timeout_ms", "> 0", turn_timeout_ms));
  require(side_margin_mm >= 0, int_rule("side_margin_mm", ">= 0", side_margin_mm));
  require(std::isfinite(min_confident_fraction) && min_confident_fraction >= 0.0 &&
              min_confident_fraction < 1.0,
          "NavigationParams.min_confident_fraction must be in [0, 1), got " +
              std::to_string(min_confident_fraction));
  require(blind_avoid_distance_mm >= avoid_distance_mm,
          int_rule("blind_avoid_distance_mm", ">= avoid_distance_mm", blind_avoid_distance_mm));
  require(blind_avoid_distance_mm < sonar_max_range_mm,
          int_rule("blind_avoid_distance_mm", "< sonar_max_range_mm", blind_avoid_distance_mm));
  require(stall_timeout_ms >= 0,
          int_rule("stall_timeout_ms", ">= 0 (0 disables)", stall_timeout_ms));
  require(std::isfinite(stall_distance_m) && stall_distance_m > 0.0,
          "NavigationParams.stall_distance_m must be > 0, got " + std::to_string(stall_distance_m));
  require(std::isfinite(escape_turn_deg) && escape_turn_deg >= 90.0 && escape_turn_deg <= 180.0,
          "NavigationParams.escape_turn_deg must be in [90, 180], got " +
              std::to_string(escape_turn_deg));
  for (std::size_t i = 0; i < sonar_mounts.size(); ++i) {
    const SonarMountGeometry& m = sonar_mounts[i];
    require(std::isfinite(m.x_m) && std::isfinite(m.y_m) && std::isfinite(m.yaw_deg),
            "NavigationParams.sonar_mounts[" + std::to_string(i) + "] must be finite");
  }
  const auto real_rule = [](const char* field, const char* rule, double got) {
    return std::string("NavigationParams.") + field + " must be " + rule + ", got " +
           std::to_string(got);
  };
  require(std::isfinite(sonar_cone_deg) && sonar_cone_deg > 0.0 && sonar_cone_deg < 90.0,
          real_rule("sonar_cone_deg", "in (0, 90)", sonar_cone_deg));
  require(std::isfinite(footprint_front_m) && footprint_front_m > 0.0,
          real_rule("footprint_front_m", "> 0", footprint_front_m));
  require(std::isfinite(footprint_half_width_m) && footprint_half_width_m > 0.0,
          real_rule("footprint_half_width_m", "> 0", footprint_half_width_m));
  require(memory_ms >= 0, int_rule("memory_ms", ">= 0 (0 disables)", memory_ms));
  require(std::isfinite(memory_range_m) && memory_range_m > 0.0,
          real_rule("memory_range_m", "> 0", memory_range_m));
  require(std::isfinite(memory_segment_half_m) && memory_segment_half_m >= 0.0,
          real_rule("memory_segment_half_m", ">= 0", memory_segment_half_m));
  require(memory_confirm_mm > 0, int_rule("memory_confirm_mm", "> 0", memory_confirm_mm));
  require(std::isfinite(blind_corridor_m) && blind_corridor_m > 0.0,
          real_rule("blind_corridor_m", "> 0", blind_corridor_m));
  require(std::isfinite(corridor_margin_m) && corridor_margin_m >= 0.0,
          real_rule("corridor_margin_m", ">= 0", corridor_margin_m));
  require(std::isfinite(blind_leg_m) && blind_leg_m >= 0.0,
          real_rule("blind_leg_m", ">= 0 (0 disables)", blind_leg_m));
  require(std::isfinite(blind_scan_deg) && blind_scan_deg > 0.0 && blind_scan_deg < 90.0,
          real_rule("blind_scan_deg", "in (0, 90)", blind_scan_deg));
  require(weak_confident_fraction == 0.0 ||
              (std::isfinite(weak_confident_fraction) &&
               weak_confident_fraction >= min_confident_fraction && weak_confident_fraction < 1.0),
          real_rule("weak_confident_fraction", "0 or in [min_confident_fraction, 1)",
                    weak_confident_fraction));
  require(weak_hold_ms >= 0, int_rule("weak_hold_ms", ">= 0", weak_hold_ms));
  require(std::isfinite(weak_leg_m) && weak_leg_m >= 0.0,
          real_rule("weak_leg_m", ">= 0 (0 disables)", weak_leg_m));
  require(std::isfinite(blob_memory_half_m) && blob_memory_half_m >= 0.0,
          real_rule("blob_memory_half_m", ">= 0 (0 disables)", blob_memory_half_m));
  require(blob_confirm_ms > 0, int_rule("blob_confirm_ms", "> 0", blob_confirm_ms));
  require(std::isfinite(blob_confirm_m) && blob_confirm_m > 0.0,
          real_rule("blob_confirm_m", "> 0", blob_confirm_m));
  require(std::isfinite(blob_parallax_m) && blob_parallax_m > blob_confirm_m,
          real_rule("blob_parallax_m", "> blob_confirm_m", blob_parallax_m));
  require(std::isfinite(near_guard_m) && near_guard_m >= 0.0,
          real_rule("near_guard_m", ">= 0 (0 disables)", near_guard_m));
  require(turn_blocked_ms >= 0, int_rule("turn_blocked_ms", ">= 0 (0 disables)", turn_blocked_ms));
  require(std::isfinite(turn_blocked_deg) && turn_blocked_deg > 0.0,
          real_rule("turn_blocked_deg", "> 0", turn_blocked_deg));
  require(forward_blocked_ms >= 0,
          int_rule("forward_blocked_ms", ">= 0 (0 disables)", forward_blocked_ms));
  require(std::isfinite(forward_blocked_m) && forward_blocked_m > 0.0,
          real_rule("forward_blocked_m", "> 0", forward_blocked_m));
}

const char* to_string(Action action) {
  switch (action) {
    case Action::Forward:
      return "FORWARD";
    case Action::TurnLeft:
      return "TURN_LEFT";
    case Action::TurnRight:
      return "TURN_RIGHT";
    case Action::Turn90Left:
      return "TURN_90_LEFT";
    case Action::Turn90Right:
      return "TURN_90_RIGHT";
    case Action::Stop:
      return "STOP";
  }
  return "?";
}

const char* to_string(VisionAction action) {
  switch (action) {
    case VisionAction::Forward:
      return "FORWARD";
    case VisionAction::TurnLeft:
      return "TURN_LEFT";
    case VisionAction::TurnRight:
      return "TURN_RIGHT";
    case VisionAction::Turn90:
      return "TURN_90";
  }
  return "?";
}

const char* to_string(Reason reason) {
  switch (reason) {
    case Reason::Startup:
      return "startup";
    case Reason::PathClear:
      return "path_clear";
    case Reason::BlobLeft:
      return "blob_left";
    case Reason::BlobRight:
      return "blob_right";
    case Reason::BlobsBothSides:
      return "blobs_both_sides";
    case Reason::KeepDirection:
      return "keep_direction";
    case Reason::ObstacleUnconfirmed:
      return "obstacle_unconfirmed";
    case Reason::ClearUnconfirmed:
      return "clear_unconfirmed";
    case Reason::SonarAvoid:
      return "sonar_avoid";
    case Reason::SonarStop:
      return "sonar_stop";
    case Reason::Cliff:
      return "cliff";
    case Reason::EStop:
      return "estop";
    case Reason::LinkDown:
      return "link_down";
    case Reason::VisionUnknown:
      return "vision_unknown";
    case Reason::Escape:
      return "escape";
    case Reason::MemoryBlocked:
      return "memory_blocked";
    case Reason::BlindScan:
      return "blind_scan";
    case Reason::Bumped:
      return "bumped";
  }
  return "?";
}

const char* to_string(Sensor sensor) {
  switch (sensor) {
    case Sensor::None:
      return "none";
    case Sensor::SonarLeft:
      return "sonar_left";
    case Sensor::SonarCentre:
      return "sonar_centre";
    case Sensor::SonarRight:
      return "sonar_right";
    case Sensor::CliffLeft:
      return "cliff_left";
    case Sensor::CliffRight:
      return "cliff_right";
    case Sensor::CliffBoth:
      return "cliff_both";
    case Sensor::EStop:
      return "estop";
    case Sensor::Link:
      return "link";
  }
  return "?";
}

std::string describe(const Decision& d) {
  const VisionVerdict& v = d.vision;
  std::string out = std::string(to_string(d.action)) + " " + to_string(d.reason);
  if (d.continuing) out += " cont";
  char buf[160];
  std::snprintf(buf, sizeof buf,
                " (vision %s: left %d blobs %d px, right %d blobs %d px, nearest %.2f m)",
                to_string(v.action), v.left_blobs, v.left_area_px, v.right_blobs, v.right_area_px,
                v.nearest_depth_m);
  out += buf;
  if (d.sensor != Sensor::None) {
    out += std::string(" ") + to_string(d.sensor);
    if (d.sensor_value_mm != 0) out += " " + std::to_string(d.sensor_value_mm) + " mm";
  }
  std::snprintf(buf, sizeof buf, " view L %.2f R %.2f", d.view.left_fraction,
                d.view.right_fraction);
  out += buf;
  if (d.left_unknown || d.right_unknown) {
    out += d.left_unknown && d.right_unknown ? " (both halves unknown)"
           : d.left_unknown                  ? " (left half unknown)"
                                             : " (right half unknown)";
  }
  if (d.reduced_speed) out += " reduced speed";
  std::snprintf(buf, sizeof buf, " target %.3f rad", d.target_heading_rad);
  return out + buf;
}

NavigationPolicy::NavigationPolicy(const NavigationParams& params) : params_(params) {
  params_.validate();
  // Three sonars at up to 20 Hz each for memory_ms (twice that with the out-of-view guard,
  // which also keeps near echoes at the beam's width), and up to 4 remembered blobs per frame
  // at 30 frames/s, allocated once (beyond that the oldest entries are overwritten first).
  if (params_.memory_ms > 0) {
    const int per_sonar_reading = params_.near_guard_m > 0.0 ? 2 : 1;
    echoes_.resize(3 * per_sonar_reading * (params_.memory_ms / 50 + 1) +
                   4 * (params_.memory_ms / 33 + 1));
  }
}

void NavigationPolicy::reset() {
  *this = NavigationPolicy(params_);
}

VisionVerdict NavigationPolicy::vision_rule(const std::vector<Blob>& blobs) {
  VisionVerdict v;
  double nearest = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < blobs.size(); ++i) {
    const Blob& b = blobs[i];
    if (b.side == ImageSide::Left) {
      ++v.left_blobs;
      v.left_area_px += b.area_px;
    } else {
      ++v.right_blobs;
      v.right_area_px += b.area_px;
    }
    if (b.median_depth_m < nearest) {
      nearest = b.median_depth_m;
      v.nearest_blob = static_cast<int>(i);
    }
  }
  v.nearest_depth_m = v.nearest_blob >= 0 ? nearest : 0.0;
  if (v.left_blobs > 0 && v.right_blobs > 0) {
    v.action = VisionAction::Turn90;
  } else if (v.left_blobs > 0) {
    v.action = VisionAction::TurnRight;
  } else if (v.right_blobs > 0) {
    v.action = VisionAction::TurnLeft;
  }
  return v;
}

Decision NavigationPolicy::decide(const std::vector<Blob>& blobs, const SensorSnapshot& s,
                                  const ViewCoverage& coverage) {
  if (started_ && s.stamp_ns < last_stamp_ns_) {
    throw Error("NavigationPolicy::decide: snapshot stamps must not decrease, got " +
                std::to_string(s.stamp_ns) + " ns after " + std::to_string(last_stamp_ns_) + " ns");
  }
  const bool first = !started_;
  if (first) {
    started_ = true;
    mode_since_ns_ = s.stamp_ns;
    progress_ns_ = s.stamp_ns;
    progress_x_m_ = s.x_m;
    progress_y_m_ = s.y_m;
  }
  last_stamp_ns_ = s.stamp_ns;
  if (s.host_override) {  // progress is measured from here: the robot followed another command
    progress_ns_ = fwd_ns_ = turn_progress_ns_ = s.stamp_ns;
    progress_x_m_ = fwd_x_m_ = s.x_m;
    progress_y_m_ = fwd_y_m_ = s.y_m;
    turn_start_heading_rad_ = s.heading_rad;
  }

  const VisionVerdict vision = vision_rule(blobs);
  const double min_fraction = params_.min_confident_fraction;
  const bool left_unknown = min_fraction > 0.0 && coverage.left_fraction < min_fraction;
  const bool right_unknown = min_fraction > 0.0 && coverage.right_fraction < min_fraction;
  // Blind: the halves vision can see are clear, but a half it cannot see might not be. The
  // sonars then decide alone, from farther away (the band itself is not watched there).
  const bool blind = (left_unknown || right_unknown) && vision.action == VisionAction::Forward;
  const int avoid_mm = blind ? params_.blind_avoid_distance_mm : params_.avoid_distance_mm;
  const NearestSonar sonar = nearest_sonar(s);
  const bool sonar_blocked = sonar.index >= 0 && sonar.range_mm < avoid_mm;
  remember_echoes(s);
  // Weak vision: a half seen only in part. Held for weak_hold_ms, so that a coverage that
  // wavers around the threshold does not switch the safeguards off and on every frame.
  const double weak_fraction = params_.weak_confident_fraction;
  if (weak_fraction > 0.0 &&
      std::min(coverage.left_fraction, coverage.right_fraction) < weak_fraction) {
    weak_ns_ = s.stamp_ns;
    weak_seen_ = true;
  }
  const bool weak =
      weak_seen_ && s.stamp_ns - weak_ns_ <= static_cast<int64_t>(params_.weak_hold_ms) * 1000000;
  if (left_unknown || right_unknown || weak || params_.near_guard_m > 0.0) {
    remember_blobs(blobs, s);
  }
  const bool weak_now = weak_seen_ && weak_ns_ == s.stamp_ns;
  // Look-turn legs run while weak is held; the memory's corridor check applies to the frames
  // that are weak (or blind) themselves: a frame that sees both halves well decides on vision
  // (after clear_frames clear frames once something blocked), so that a rover turning in a
  // tight spot, where the memory holds echoes all round, drives out where vision sees free.
  looking_now_ = vision.action == VisionAction::Forward && (blind || weak);
  guarded_now_ = vision.action == VisionAction::Forward && (blind || weak_now);
  // Seeing well, the cameras still miss what just left their view at the front corners.
  near_now_ =
      params_.near_guard_m > 0.0 && vision.action == VisionAction::Forward && !blind && !weak_now;
  const bool memory_blocked =
      (guarded_now_ && corridor_blocked(s, 0.0)) ||
      (near_now_ && corridor_blocked(s, 0.0, nullptr, params_.near_guard_m, true));
  if (vision.action != VisionAction::Forward || sonar_blocked || memory_blocked) {
    ++obstacle_frames_;
    clear_frames_ = 0;
  } else {
    ++clear_frames_;
    obstacle_frames_ = 0;
  }
  // Edges: the firmware latches its e-stop flag until the host sends a new command, so only
  // its rising edge (or an EVENT) starts a stop; a level flag would keep the robot stopped.
  const bool estop_edge = s.estop_event || (s.estop_active && !prev_estop_);
  const bool cliff_edge =
      (s.cliff_left && !prev_cliff_left_) || (s.cliff_right && !prev_cliff_right_);
  const bool cliff = s.cliff_left || s.cliff_right;
  prev_estop_ = s.estop_active;
  prev_cliff_left_ = s.cliff_left;
  prev_cliff_right_ = s.cliff_right;
  const int64_t hold_ns = static_cast<int64_t>(params_.stop_hold_ms) * 1000000;

  Decision d;
  if (!s.link_up) {
    d = stop(Reason::LinkDown, Sensor::Link, 0, hold_ns, s);
  } else if (estop_edge) {
    d = stop(Reason::EStop, Sensor::EStop, 0, hold_ns, s);
  } else if (cliff_edge || (cliff && mode_ == Mode::Forward)) {
    d = stop(Reason::Cliff, cliff_sensor(s), 0, hold_ns, s);
  } else if (mode_ == Mode::Forward && sonar.index >= 0 &&
             sonar.range_mm < params_.stop_distance_mm) {
    d = stop(Reason::SonarStop, sonar_sensor(sonar.index), sonar.range_mm, hold_ns, s);
  } else if (stalled(s)) {
    d = start_escape(s);
  } else if (mode_ == Mode::Stopped) {
    d = s.stamp_ns - mode_since_ns_ < hold_ns_ ? make(Action::Stop, reason_, true, s)
                                               : choose(vision, s, false, blind);
  } else if (mode_ == Mode::Turning) {
    const double error = std::abs(wrap_angle(target_heading_rad_ - s.heading_rad));
    const bool reached = error <= deg_to_rad(params_.heading_tolerance_deg);
    // Turns larger than 90 degrees (escapes) get proportionally longer.
    const double timeout_scale = std::max(1.0, std::abs(turn_angle_rad_) / deg_to_rad(90.0));
    const bool timed_out = s.stamp_ns - mode_since_ns_ >=
                           static_cast<int64_t>(params_.turn_timeout_ms * timeout_scale * 1e6);
    if (std::abs(wrap_angle(s.heading_rad - turn_start_heading_rad_)) >=
        deg_to_rad(params_.turn_blocked_deg)) {
      turn_start_heading_rad_ = s.heading_rad;
      turn_progress_ns_ = s.stamp_ns;
    }
    const bool blocked =
        params_.turn_blocked_ms > 0 && !turn_reversed_ &&
        s.stamp_ns - turn_progress_ns_ >= static_cast<int64_t>(params_.turn_blocked_ms) * 1000000;
    if (reached || timed_out) {
      d = choose(vision, s, true, blind);
    } else if (blocked) {
      // Pushing a corner against what it hit: the other way round swings it clear (no reverse
      // in the protocol). Once: if that is blocked too, the turn times out.
      const Action other = turn_action_ == Action::TurnLeft     ? Action::TurnRight
                           : turn_action_ == Action::TurnRight  ? Action::TurnLeft
                           : turn_action_ == Action::Turn90Left ? Action::Turn90Right
                                                                : Action::Turn90Left;
      const int scan = scan_side_;
      d = start_turn(other, reason_, sensor_, sensor_value_mm_, s, std::abs(turn_angle_rad_));
      scan_side_ = scan;
      turn_reversed_ = true;
    } else {
      d = make(turn_action_, reason_, true, s);
    }
  } else if (forward_stuck(s)) {  // Mode::Forward from here on
    d = bumped(vision, s);
  } else if (obstacle_frames_ >= params_.confirm_frames) {
    d = choose(vision, s, false, blind);
  } else if (obstacle_frames_ > 0) {
    d = make(Action::Forward, Reason::ObstacleUnconfirmed, true, s);
  } else if (looking_now_ && leg_started_ && leg_m(blind) > 0.0 && params_.memory_ms > 0 &&
             std::hypot(s.x_m - leg_x_m_, s.y_m - leg_y_m_) >= leg_m(blind)) {
    // A look turn: the side sonars sweep the walls a straight blind (or weakly seen) drive
    // meets at glancing angles; the memory then holds them for the corridor check. Alternate
    // sides (a zigzag around the mean direction): the first turn blind_scan_deg, later ones
    // twice that.
    const int side = scan_side_ == 0 ? 1 : -scan_side_;
    const double size = deg_to_rad(params_.blind_scan_deg) * (scan_side_ == 0 ? 1.0 : 2.0);
    d = start_turn(side > 0 ? Action::TurnLeft : Action::TurnRight, Reason::BlindScan, Sensor::None,
                   0, s, size);
    scan_side_ = side;
  } else {
    // A forward run switches between full speed and sonar-only driving as the view changes.
    const Reason now = blind ? Reason::VisionUnknown : Reason::PathClear;
    const bool same = reason_ == now;
    reason_ = now;
    if (looking_now_ && !leg_started_) start_leg(s);
    if (!looking_now_) leg_started_ = false;
    d = make(Action::Forward, now, same, s);
  }
  d.vision = vision;
  d.view = coverage;
  d.left_unknown = left_unknown;
  d.right_unknown = right_unknown;
  d.reduced_speed = d.action == Action::Forward && blind;
  if (first) d.continuing = false;
  return d;
}

bool NavigationPolicy::stalled(const SensorSnapshot& s) {
  if (params_.stall_timeout_ms <= 0) return false;
  if (std::hypot(s.x_m - progress_x_m_, s.y_m - progress_y_m_) >= params_.stall_distance_m) {
    progress_x_m_ = s.x_m;
    progress_y_m_ = s.y_m;
    progress_ns_ = s.stamp_ns;
    return false;
  }
  return s.stamp_ns - progress_ns_ >= static_cast<int64_t>(params_.stall_timeout_ms) * 1000000;
}

Decision NavigationPolicy::start_escape(const SensorSnapshot& s) {
  // The protocol has no reverse, so the escape is a large turn in place towards the side whose
  // sonar sees the most free range (ties: the previous turn direction), after which the policy
  // decides afresh. The stall timer restarts: the next escape comes after another timeout.
  progress_ns_ = s.stamp_ns;
  const int left = free_range_mm(s.sonar_mm[kSonarLeft]);
  const int right = free_range_mm(s.sonar_mm[kSonarRight]);
  const bool turn_left = left != right ? left > right : last_turn_left_;
  const int value_mm = turn_left ? s.sonar_mm[kSonarLeft] : s.sonar_mm[kSonarRight];
  return start_turn(turn_left ? Action::TurnLeft : Action::TurnRight, Reason::Escape,
                    turn_left ? Sensor::SonarLeft : Sensor::SonarRight,
                    value_mm == kSonarNoEcho ? 0 : value_mm, s,
                    deg_to_rad(params_.escape_turn_deg));
}

Decision NavigationPolicy::choose(const VisionVerdict& vision, const SensorSnapshot& s,
                                  bool after_turn, bool blind) {
  if (s.cliff_left || s.cliff_right) {
    const Sensor sensor = cliff_sensor(s);
    if (sensor == Sensor::CliffBoth) {
      return start_turn90(Reason::Cliff, sensor, 0, vision, s, after_turn);
    }
    return start_turn(s.cliff_left ? Action::Turn90Right : Action::Turn90Left, Reason::Cliff,
                      sensor, 0, s);
  }
  if (vision.action == VisionAction::Turn90) {
    return start_turn90(Reason::BlobsBothSides, Sensor::None, 0, vision, s, after_turn);
  }
  if (vision.action == VisionAction::TurnRight) {
    return start_step(Action::TurnRight, Reason::BlobLeft, Sensor::None, 0, s, after_turn);
  }
  if (vision.action == VisionAction::TurnLeft) {
    return start_step(Action::TurnLeft, Reason::BlobRight, Sensor::None, 0, s, after_turn);
  }
  int memory_side = 0;
  if (guarded_now_ && corridor_blocked(s, 0.0, &memory_side)) {
    // Turn to where the memory's corridor frees first; without a free direction, away from
    // the nearest remembered echo (90 degrees when it is straight ahead).
    const int side = memory_turn_side(s);
    if (side != 0) {
      return start_turn(side > 0 ? Action::TurnLeft : Action::TurnRight, Reason::MemoryBlocked,
                        Sensor::None, 0, s, deg_to_rad(45.0 * std::abs(side)));
    }
    if (memory_side == 0) {
      return start_turn90(Reason::MemoryBlocked, Sensor::None, 0, vision, s, after_turn);
    }
    return start_step(memory_side > 0 ? Action::TurnRight : Action::TurnLeft, Reason::MemoryBlocked,
                      Sensor::None, 0, s, after_turn);
  }
  if (near_now_ && corridor_blocked(s, 0.0, &memory_side, params_.near_guard_m, true)) {
    // Away from the remembered leg beside the front corner; 90 degrees when it is ahead.
    if (memory_side == 0) {
      return start_turn90(Reason::MemoryBlocked, Sensor::None, 0, vision, s, after_turn);
    }
    return start_step(memory_side > 0 ? Action::TurnRight : Action::TurnLeft, Reason::MemoryBlocked,
                      Sensor::None, 0, s, after_turn);
  }
  const NearestSonar sonar = nearest_sonar(s);
  const int avoid_mm = blind ? params_.blind_avoid_distance_mm : params_.avoid_distance_mm;
  if (sonar.index >= 0 && sonar.range_mm < avoid_mm) {
    const Sensor sensor = sonar_sensor(sonar.index);
    const Action away = sonar.index == kSonarLeft ? Action::TurnRight : Action::TurnLeft;
    // Boxed in (a narrow gap, a corner): both side sonars inside the avoid distance, or the
    // opposite side's sonar triggering right after a sonar step away from the first side. A
    // 20 degree step away from the nearer side brings the other side nearer, and stepping away
    // from whichever is nearer swings the robot back and forth on the spot forever. Turn 90
    // degrees instead, with the TURN_90 hysteresis: the same way round as the previous turn.
    const bool both_sides = side_blocked(s.sonar_mm[kSonarLeft], avoid_mm) &&
                            side_blocked(s.sonar_mm[kSonarRight], avoid_mm);
    const bool reversal = after_turn && params_.keep_turn_direction &&
                          reason_ == Reason::SonarAvoid && is_step(turn_action_) &&
                          away != turn_action_;
    if (sonar.index == kSonarCentre || both_sides || reversal) {
      return start_turn90(Reason::SonarAvoid, sensor, sonar.range_mm, vision, s, after_turn);
    }
    // Otherwise no direction hysteresis: a side sonar measures where the obstacle is, it does
    // not flicker across the image split like a blob centroid (after a turn made for a blob,
    // the robot steps away from the side the sonar measured).
    return start_step(away, Reason::SonarAvoid, sensor, sonar.range_mm, s, false);
  }
  if (clear_frames_ >= params_.clear_frames) {
    const Reason reason = blind ? Reason::VisionUnknown : Reason::PathClear;
    mode_ = Mode::Forward;
    reason_ = reason;
    fwd_x_m_ = s.x_m;
    fwd_y_m_ = s.y_m;
    fwd_ns_ = s.stamp_ns;
    // A leg runs from turn to turn: a stop (a false short reading, an e-stop) does not restart it.
    if (!looking_now_) leg_started_ = false;
    if (looking_now_ && !leg_started_) start_leg(s);
    sensor_ = Sensor::None;
    sensor_value_mm_ = 0;
    target_heading_rad_ = wrap_angle(s.heading_rad);
    turn_angle_rad_ = 0.0;
    mode_since_ns_ = s.stamp_ns;
    return make(Action::Forward, reason, false, s);
  }
  // Clear, but not for long enough: wait in place (no hold) and look again next frame.
  const Reason reason = mode_ == Mode::Stopped && reason_ == Reason::Startup
                            ? Reason::Startup
                            : Reason::ClearUnconfirmed;
  const bool continuing = mode_ == Mode::Stopped && reason_ == reason;
  Decision d = stop(reason, Sensor::None, 0, 0, s);
  d.continuing = continuing;
  return d;
}

Decision NavigationPolicy::start_step(Action wanted, Reason reason, Sensor sensor, int value_mm,
                                      const SensorSnapshot& s, bool after_turn) {
  // Hysteresis: a wide obstacle whose centre wanders across the split must not make the robot
  // alternate left/right steps; once turning, keep the direction until the view is clear.
  if (after_turn && params_.keep_turn_direction && is_step(turn_action_) &&
      wanted != turn_action_) {
    wanted = turn_action_;
    reason = Reason::KeepDirection;
  }
  return start_turn(wanted, reason, sensor, value_mm, s);
}

Decision NavigationPolicy::start_turn90(Reason reason, Sensor sensor, int value_mm,
                                        const VisionVerdict& vision, const SensorSnapshot& s,
                                        bool after_turn) {
  // Hysteresis: right after a turn that still ends boxed in, keep turning the same way. Picking
  // the direction afresh (sonar, blob areas) can reverse it, and in a corner the robot then
  // swings back and forth between the two walls forever; the same way round it gets out.
  bool left = turn90_left(vision, s);
  if (after_turn && params_.keep_turn_direction && turn_action_ != Action::Stop &&
      turn_action_ != Action::Forward) {
    left = turns_left(turn_action_);
  }
  return start_turn(left ? Action::Turn90Left : Action::Turn90Right, reason, sensor, value_mm, s);
}

Decision NavigationPolicy::start_turn(Action action, Reason reason, Sensor sensor, int value_mm,
                                      const SensorSnapshot& s, double size_rad) {
  if (size_rad <= 0.0) {
    size_rad = is_step(action) ? deg_to_rad(params_.turn_step_deg) : deg_to_rad(90.0);
  }
  const bool left = turns_left(action);
  if (reason != Reason::BlindScan) scan_side_ = 0;  // the next look turn starts a new zigzag
  leg_started_ = false;
  turn_start_heading_rad_ = s.heading_rad;
  turn_progress_ns_ = s.stamp_ns;
  turn_reversed_ = false;
  mode_ = Mode::Turning;
  reason_ = reason;
  sensor_ = sensor;
  sensor_value_mm_ = value_mm;
  turn_action_ = action;
  turn_angle_rad_ = left ? size_rad : -size_rad;
  target_heading_rad_ = wrap_angle(s.heading_rad + turn_angle_rad_);
  mode_since_ns_ = s.stamp_ns;
  last_turn_left_ = left;
  return make(action, reason, false, s);
}

Decision NavigationPolicy::stop(Reason reason, Sensor sensor, int value_mm, int64_t hold_ns,
                                const SensorSnapshot& s) {
  const bool continuing = mode_ == Mode::Stopped && reason_ == reason;
  mode_ = Mode::Stopped;
  reason_ = reason;
  sensor_ = sensor;
  sensor_value_mm_ = value_mm;
  turn_action_ = Action::Stop;
  turn_angle_rad_ = 0.0;
  mode_since_ns_ = s.stamp_ns;
  hold_ns_ = hold_ns;
  return make(Action::Stop, reason, continuing, s);
}

Decision NavigationPolicy::make(Action action, Reason reason, bool continuing,
                                const SensorSnapshot& s) const {
  Decision d;
  d.stamp_ns = s.stamp_ns;
  d.action = action;
  d.reason = reason;
  d.continuing = continuing;
  d.target_heading_rad = action == Action::Stop ? wrap_angle(s.heading_rad) : target_heading_rad_;
  d.turn_angle_rad = mode_ == Mode::Turning ? turn_angle_rad_ : 0.0;
  d.sensor = sensor_;
  d.sensor_value_mm = sensor_value_mm_;
  return d;
}

bool NavigationPolicy::side_blocked(int sonar_mm, int avoid_mm) const {
  return sonar_mm != kSonarNoEcho && sonar_mm >= 0 && sonar_mm < avoid_mm;
}

int NavigationPolicy::free_range_mm(int sonar_mm) const {
  if (sonar_mm == kSonarNoEcho || sonar_mm < 0) return params_.sonar_max_range_mm;
  return std::min(sonar_mm, params_.sonar_max_range_mm);
}

double NavigationPolicy::leg_m(bool blind) const {
  return blind ? params_.blind_leg_m : params_.weak_leg_m;
}

void NavigationPolicy::start_leg(const SensorSnapshot& s) {
  leg_x_m_ = s.x_m;
  leg_y_m_ = s.y_m;
  leg_started_ = true;
}

void NavigationPolicy::remember_echoes(const SensorSnapshot& s) {
  if (echoes_.empty()) return;
  const double c = std::cos(s.heading_rad), sn = std::sin(s.heading_rad);
  const double tan_half = std::tan(deg_to_rad(0.5 * params_.sonar_cone_deg));
  for (int i = 0; i < 3; ++i) {
    const int r = s.sonar_mm[i];
    const int prev = prev_sonar_mm_[i];
    prev_sonar_mm_[i] = r;
    const bool echo = r != kSonarNoEcho && r > 0;
    if (!echo || prev == kSonarNoEcho || prev <= 0 ||
        std::abs(r - prev) > params_.memory_confirm_mm || r > params_.memory_range_m * 1000.0) {
      continue;
    }
    const SonarMountGeometry& m = params_.sonar_mounts[static_cast<std::size_t>(i)];
    const double range_m = r * 1e-3;
    const double yaw = s.heading_rad + deg_to_rad(m.yaw_deg);
    const double px = s.x_m + c * m.x_m - sn * m.y_m + range_m * std::cos(yaw);
    const double py = s.y_m + sn * m.x_m + c * m.y_m + range_m * std::sin(yaw);
    const double half = params_.memory_segment_half_m + range_m * tan_half;
    add_echo(px - half * std::sin(yaw), py + half * std::cos(yaw), px + half * std::sin(yaw),
             py - half * std::cos(yaw), s.stamp_ns);
    // Near, the echo is also kept as the beam's own width (a leg beside a front corner, for
    // the out-of-view guard): no wider than the cone there plus 2 cm.
    if (params_.near_guard_m > 0.0 && range_m <= kNearEchoRangeM) {
      const double narrow = 0.02 + range_m * tan_half;
      add_echo(px - narrow * std::sin(yaw), py + narrow * std::cos(yaw),
               px + narrow * std::sin(yaw), py - narrow * std::cos(yaw), s.stamp_ns, true);
    }
  }
}

void NavigationPolicy::remember_blobs(const std::vector<Blob>& blobs, const SensorSnapshot& s) {
  if (params_.blob_memory_half_m <= 0.0) return;
  const double c = std::cos(s.heading_rad), sn = std::sin(s.heading_rad);
  const int64_t confirm_ns = static_cast<int64_t>(params_.blob_confirm_ms) * 1000000;
  for (const Blob& b : blobs) {
    const double x = b.position_robot_m.x(), y = b.position_robot_m.y();
    const double r = std::hypot(x, y);
    if (!(r > 1e-6) || r > params_.memory_range_m) continue;
    const double wx = s.x_m + c * x - sn * y, wy = s.y_m + sn * x + c * y;
    // Confirmed by an earlier sighting at the same place, seen from elsewhere (parallax).
    bool confirmed = false;
    for (std::size_t k = 0; k < sighting_count_ && !confirmed; ++k) {
      const BlobSighting& o = sightings_[k];
      if (o.stamp_ns >= s.stamp_ns || s.stamp_ns - o.stamp_ns > confirm_ns) continue;
      // Driven, not only turned: a turn in place moves the cameras a little, but a noise blob
      // at a fixed depth then lies on a circle round the robot, and two sightings on it can
      // fall within blob_confirm_m of each other.
      const bool moved =
          std::hypot(s.x_m - o.robot_x_m, s.y_m - o.robot_y_m) >= params_.blob_parallax_m;
      confirmed = moved && std::hypot(wx - o.x_m, wy - o.y_m) <= params_.blob_confirm_m;
    }
    sightings_[sighting_next_] = {wx, wy, s.x_m, s.y_m, s.stamp_ns};
    sighting_next_ = (sighting_next_ + 1) % sightings_.size();
    sighting_count_ = std::min(sighting_count_ + 1, sightings_.size());
    if (!confirmed) continue;
    // A piece across the ray from the robot origin to the blob, in the odometry frame.
    const double h = params_.blob_memory_half_m / r;
    const double ax = x - h * y, ay = y + h * x, bx = x + h * y, by = y - h * x;
    add_echo(s.x_m + c * ax - sn * ay, s.y_m + sn * ax + c * ay, s.x_m + c * bx - sn * by,
             s.y_m + sn * bx + c * by, s.stamp_ns, true);
  }
}

void NavigationPolicy::add_echo(double ax_m, double ay_m, double bx_m, double by_m,
                                int64_t stamp_ns, bool precise) {
  if (echoes_.empty()) return;
  echoes_[echo_next_] = {ax_m, ay_m, bx_m, by_m, stamp_ns, precise};
  echo_next_ = (echo_next_ + 1) % echoes_.size();
  echo_count_ = std::min(echo_count_ + 1, echoes_.size());
}

bool NavigationPolicy::forward_stuck(const SensorSnapshot& s) {
  if (params_.forward_blocked_ms <= 0) return false;
  if (std::hypot(s.x_m - fwd_x_m_, s.y_m - fwd_y_m_) >= params_.forward_blocked_m) {
    fwd_x_m_ = s.x_m;
    fwd_y_m_ = s.y_m;
    fwd_ns_ = s.stamp_ns;
    return false;
  }
  return s.stamp_ns - fwd_ns_ >= static_cast<int64_t>(params_.forward_blocked_ms) * 1000000;
}

Decision NavigationPolicy::bumped(const VisionVerdict& vision, const SensorSnapshot& s) {
  // Driving forward without moving: the front is against something the sensors miss. Remember
  // it across the front edge (the corridor check then keeps the robot from driving back into
  // it while blind) and turn 90 degrees to the side the memory leaves open.
  const double c = std::cos(s.heading_rad), sn = std::sin(s.heading_rad);
  const double x = params_.footprint_front_m + 0.02, y = params_.footprint_half_width_m;
  add_echo(s.x_m + c * x + sn * y, s.y_m + sn * x - c * y, s.x_m + c * x - sn * y,
           s.y_m + sn * x + c * y, s.stamp_ns, true);
  fwd_ns_ = s.stamp_ns;
  const bool saved = guarded_now_;
  guarded_now_ = true;  // the memory decides the side
  Decision d = start_turn90(Reason::Bumped, Sensor::None, 0, vision, s, false);
  guarded_now_ = saved;
  return d;
}

bool NavigationPolicy::corridor_blocked(const SensorSnapshot& s, double offset_rad, int* side,
                                        double depth_m, bool precise_only) const {
  if (echoes_.empty()) return false;
  const double h = s.heading_rad + offset_rad;
  const double c = std::cos(h), sn = std::sin(h);
  // The corridor in the robot frame (x forward, y left): from just behind the front edge (the
  // footprint itself is not checked: an echo there is one already touching, or a phantom) to
  // blind_corridor_m beyond it, footprint width plus margins.
  const double x0 = params_.footprint_front_m - 0.05;
  const double x1 =
      params_.footprint_front_m + (depth_m < 0.0 ? params_.blind_corridor_m : depth_m);
  const double y1 = params_.footprint_half_width_m + params_.corridor_margin_m;
  const int64_t max_age_ns = static_cast<int64_t>(params_.memory_ms) * 1000000;
  bool blocked = false;
  double nearest_x = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < echo_count_; ++k) {
    const Echo& e = echoes_[k];
    if (s.stamp_ns - e.stamp_ns > max_age_ns || (precise_only && !e.precise)) continue;
    // End points in the (rotated) robot frame, then Liang-Barsky clipping to the rectangle.
    const double ax = c * (e.ax_m - s.x_m) + sn * (e.ay_m - s.y_m);
    const double ay = -sn * (e.ax_m - s.x_m) + c * (e.ay_m - s.y_m);
    const double dx = c * (e.bx_m - s.x_m) + sn * (e.by_m - s.y_m) - ax;
    const double dy = -sn * (e.bx_m - s.x_m) + c * (e.by_m - s.y_m) - ay;
    double t0 = 0.0, t1 = 1.0;
    const double p[4] = {-dx, dx, -dy, dy};
    const double q[4] = {ax - x0, x1 - ax, ay + y1, y1 - ay};
    bool inside = true;
    for (int j = 0; j < 4 && inside; ++j) {
      if (p[j] == 0.0) {
        inside = q[j] >= 0.0;
      } else {
        const double t = q[j] / p[j];
        if (p[j] < 0.0) {
          t0 = std::max(t0, t);
        } else {
          t1 = std::min(t1, t);
        }
        inside = t0 <= t1;
      }
    }
    if (!inside) continue;
    blocked = true;
    if (!side) return true;
    const double tm = 0.5 * (t0 + t1);
    const double xm = ax + tm * dx, ym = ay + tm * dy;
    if (xm < nearest_x) {
      nearest_x = xm;
      *side = std::abs(ym) < 0.5 * params_.footprint_half_width_m ? 0 : (ym > 0.0 ? 1 : -1);
    }
  }
  return blocked;
}

int NavigationPolicy::memory_turn_side(const SensorSnapshot& s) const {
  for (int k = 1; k <= 3; ++k) {
    const double a = deg_to_rad(45.0 * k);
    const bool left = !corridor_blocked(s, a), right = !corridor_blocked(s, -a);
    if (left != right) return left ? k : -k;
    if (left && right) return 0;  // both free: the memory cannot tell
  }
  return 0;
}

bool NavigationPolicy::turn90_left(const VisionVerdict& vision, const SensorSnapshot& s) const {
  // 0) blind: the side the remembered echoes leave open; 1) the side sonar with clearly more
  // free range; 2) the image half with less blob area; 3) the previous turn direction (keeps
  // exploring one way, avoids ping-pong in corners).
  if (guarded_now_) {
    const int side = memory_turn_side(s);
    if (side != 0) return side > 0;
  }
  const int left = free_range_mm(s.sonar_mm[kSonarLeft]);
  const int right = free_range_mm(s.sonar_mm[kSonarRight]);
  if (std::abs(left - right) > params_.side_margin_mm) return left > right;
  if (vision.left_area_px != vision.right_area_px) {
    return vision.left_area_px < vision.right_area_px;
  }
  return last_turn_left_;
}

}  // namespace svnav
