// PathFollower (carrot on the path -> turn in place or drive holding the bearing) and
// RecoveryBehaviour (back off / rotate / replan).
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <string>

#include "svnav/error.hpp"
#include "svnav/planning.hpp"

namespace svnav {
namespace {

std::string num(double v) {
  return std::to_string(v);
}

Decision make_decision(const Decision& base, Action action, double heading_now_rad,
                       double target_rad) {
  Decision d = base;
  d.action = action;
  d.continuing = false;
  d.target_heading_rad = wrap_angle(action == Action::Stop ? heading_now_rad : target_rad);
  d.turn_angle_rad = (action == Action::TurnLeft || action == Action::TurnRight)
                         ? wrap_angle(target_rad - heading_now_rad)
                         : 0.0;
  return d;
}

Decision plain_decision(int64_t stamp_ns) {
  Decision d;
  d.stamp_ns = stamp_ns;
  d.reason = Reason::PathClear;
  return d;
}

// Turn in place towards `target` (Left when counter-clockwise is shorter).
Decision turn_towards(const Decision& base, double heading_rad, double target_rad) {
  const double err = wrap_angle(target_rad - heading_rad);
  return make_decision(base, err >= 0.0 ? Action::TurnLeft : Action::TurnRight, heading_rad,
                       target_rad);
}

}  // namespace

const char* to_string(CommandSource source) {
  switch (source) {
    case CommandSource::Reactive:
      return "reactive";
    case CommandSource::Path:
      return "path";
    case CommandSource::Recovery:
      return "recovery";
    case CommandSource::Goal:
      return "goal";
    case CommandSource::Operator:
      return "operator";
  }
  return "unknown";
}

const char* to_string(RecoveryKind kind) {
  switch (kind) {
    case RecoveryKind::BackOff:
      return "back_off";
    case RecoveryKind::Rotate:
      return "rotate";
    case RecoveryKind::Replan:
      return "replan";
  }
  return "unknown";
}

bool reactive_overrides(const Decision& reactive) {
  // A look turn (Reason::BlindScan) sweeps the sonars for walls vision cannot see; it is not
  // evidence of an obstacle. On a path the follower's own heading changes sweep them, and the
  // corridor check on the sonar memory (MemoryBlocked) still overrides.
  return reactive.action != Action::Forward && reactive.reason != Reason::BlindScan;
}

void FollowerParams::validate() const {
  require(lookahead_m > 0.0 && lookahead_m <= 10.0,
          "FollowerParams.lookahead_m must be in (0, 10], got " + num(lookahead_m));
  require(
      align_tolerance_deg > 0.0 && align_tolerance_deg < 180.0,
      "FollowerParams.align_tolerance_deg must be in (0, 180), got " + num(align_tolerance_deg));
  require(
      vertex_radius_m > 0.0 && vertex_radius_m < lookahead_m,
      "FollowerParams.vertex_radius_m must be in (0, lookahead_m), got " + num(vertex_radius_m));
  require(goal_tolerance_m > 0.0 && goal_tolerance_m <= 10.0,
          "FollowerParams.goal_tolerance_m must be in (0, 10], got " + num(goal_tolerance_m));
}

PathFollower::PathFollower(const FollowerParams& params) : params_(params) {
  params_.validate();
}

void PathFollower::set_path(const std::vector<Eigen::Vector2d>& waypoints_m) {
  waypoints_ = waypoints_m;
  segment_ = 0;
  goal_reached_ = false;
}

double PathFollower::distance_to_goal(const Pose2D& pose) const {
  if (waypoints_.empty()) return std::numeric_limits<double>::infinity();
  return (waypoints_.back() - Eigen::Vector2d(pose.x_m, pose.y_m)).norm();
}

NavCommand PathFollower::follow(const Pose2D& pose, const Decision& reactive) {
  if (reactive_overrides(reactive)) return {reactive, CommandSource::Reactive};
  const Eigen::Vector2d p(pose.x_m, pose.y_m);
  if (waypoints_.empty() || distance_to_goal(pose) <= params_.goal_tolerance_m) {
    goal_reached_ = !waypoints_.empty();
    return {make_decision(reactive, Action::Stop, pose.theta_rad, pose.theta_rad),
            CommandSource::Goal};
  }
  if (waypoints_.size() == 1) {
    const Eigen::Vector2d d = waypoints_[0] - p;
    const double bearing = std::atan2(d.y(), d.x());
    const double err = wrap_angle(bearing - pose.theta_rad);
    if (std::abs(err) > deg_to_rad(params_.align_tolerance_deg))
      return {turn_towards(reactive, pose.theta_rad, bearing), CommandSource::Path};
    return {make_decision(reactive, Action::Forward, pose.theta_rad, bearing), CommandSource::Path};
  }
  // Progress: move to the next segment while the robot's projection passes the current end
  // or the next segment is nearer. Never goes back (a loop in the path is followed in order).
  auto project = [&](std::size_t s, double* t_out) {
    const Eigen::Vector2d a = waypoints_[s], b = waypoints_[s + 1];
    const double len2 = (b - a).squaredNorm();
    const double t = len2 > 0 ? std::clamp((p - a).dot(b - a) / len2, 0.0, 1.0) : 1.0;
    if (t_out) *t_out = t;
    return (a + t * (b - a) - p).norm();
  };
  double t = 0.0;
  while (segment_ + 2 < waypoints_.size()) {
    double t_next = 0.0;
    const double d_cur = project(segment_, &t);
    const double d_next = project(segment_ + 1, &t_next);
    // Near the vertex only passing it counts (switching early would cut the corner); away
    // from it (pushed off the path by the reactive layer) the nearer segment wins.
    const double to_vertex = (p - waypoints_[segment_ + 1]).norm();
    const bool near_vertex = to_vertex <= params_.lookahead_m;
    if (t >= 1.0 || to_vertex <= params_.vertex_radius_m || (d_next < d_cur && !near_vertex)) {
      ++segment_;
    } else {
      break;
    }
  }
  project(segment_, &t);
  // Carrot: lookahead_m along the path from the projection.
  const Eigen::Vector2d from =
      waypoints_[segment_] + t * (waypoints_[segment_ + 1] - waypoints_[segment_]);
  // The carrot never passes the current segment's end: the rover drives to each vertex of the
  // (line-of-sight) path and turns there instead of cutting the corner into the margin.
  const Eigen::Vector2d end = waypoints_[segment_ + 1];
  Eigen::Vector2d carrot = end;
  if ((end - from).norm() > params_.lookahead_m)
    carrot = from + (end - from).normalized() * params_.lookahead_m;
  const Eigen::Vector2d d = carrot - p;
  const double bearing = std::atan2(d.y(), d.x());
  const double err = wrap_angle(bearing - pose.theta_rad);
  if (std::abs(err) > deg_to_rad(params_.align_tolerance_deg))
    return {turn_towards(reactive, pose.theta_rad, bearing), CommandSource::Path};
  return {make_decision(reactive, Action::Forward, pose.theta_rad, bearing), CommandSource::Path};
}

void RecoveryParams::validate() const {
  require(backoff_distance_m > 0.0 && backoff_distance_m <= 5.0,
          "RecoveryParams.backoff_distance_m must be in (0, 5], got " + num(backoff_distance_m));
  require(rotate_angle_deg > 0.0 && rotate_angle_deg <= 720.0,
          "RecoveryParams.rotate_angle_deg must be in (0, 720], got " + num(rotate_angle_deg));
  require(turn_step_deg > 0.0 && turn_step_deg < 180.0,
          "RecoveryParams.turn_step_deg must be in (0, 180), got " + num(turn_step_deg));
  require(
      heading_tolerance_deg > 0.0 && heading_tolerance_deg < 90.0,
      "RecoveryParams.heading_tolerance_deg must be in (0, 90), got " + num(heading_tolerance_deg));
  require(stage_timeout_s > 0.0,
          "RecoveryParams.stage_timeout_s must be > 0, got " + num(stage_timeout_s));
  require(max_recoveries >= 1,
          "RecoveryParams.max_recoveries must be >= 1, got " + std::to_string(max_recoveries));
}

RecoveryBehaviour::RecoveryBehaviour(const RecoveryParams& params) : params_(params) {
  params_.validate();
}

void RecoveryBehaviour::reset() {
  counts_ = {};
  stage_ = Stage::Idle;
  next_ = 0;
}

RecoveryKind RecoveryBehaviour::start(const Pose2D& pose, int64_t stamp_ns,
                                      std::optional<RecoveryKind> only) {
  RecoveryKind kind = static_cast<RecoveryKind>(next_ % 3);
  if (only) {
    kind = *only;
  } else {
    ++next_;
  }
  stage_since_ns_ = stamp_ns;
  last_heading_rad_ = pose.theta_rad;
  switch (kind) {
    case RecoveryKind::BackOff:
      ++counts_.back_off;
      stage_ = Stage::TurnAround;
      target_heading_rad_ = wrap_angle(pose.theta_rad + kPi);
      break;
    case RecoveryKind::Rotate:
      ++counts_.rotate;
      stage_ = Stage::Rotating;
      rotated_rad_ = 0.0;
      break;
    case RecoveryKind::Replan:
      ++counts_.replan;
      stage_ = Stage::Idle;
      break;
  }
  return kind;
}

NavCommand RecoveryBehaviour::command(const Pose2D& pose, int64_t stamp_ns) {
  const Decision base = plain_decision(stamp_ns);
  const double tol = deg_to_rad(params_.heading_tolerance_deg);
  if (stage_ != Stage::Idle &&
      static_cast<double>(stamp_ns - stage_since_ns_) * 1e-9 > params_.stage_timeout_s) {
    stage_ = Stage::Idle;
  }
  switch (stage_) {
    case Stage::Idle:
      break;
    case Stage::TurnAround:
      if (std::abs(wrap_angle(target_heading_rad_ - pose.theta_rad)) > tol) {
        // Always the same way round (counter-clockwise): a half turn has no shorter side.
        Decision d = make_decision(base, Action::TurnLeft, pose.theta_rad, target_heading_rad_);
        return {d, CommandSource::Recovery};
      }
      stage_ = Stage::DriveOut;
      start_m_ = Eigen::Vector2d(pose.x_m, pose.y_m);
      stage_since_ns_ = stamp_ns;
      [[fallthrough]];
    case Stage::DriveOut:
      if ((Eigen::Vector2d(pose.x_m, pose.y_m) - start_m_).norm() < params_.backoff_distance_m) {
        return {make_decision(base, Action::Forward, pose.theta_rad, target_heading_rad_),
                CommandSource::Recovery};
      }
      stage_ = Stage::Idle;
      break;
    case Stage::Rotating: {
      rotated_rad_ += std::abs(wrap_angle(pose.theta_rad - last_heading_rad_));
      last_heading_rad_ = pose.theta_rad;
      const double remaining = deg_to_rad(params_.rotate_angle_deg) - rotated_rad_;
      if (remaining > tol) {
        const double step = std::min(deg_to_rad(params_.turn_step_deg), remaining);
        return {make_decision(base, Action::TurnLeft, pose.theta_rad, pose.theta_rad + step),
                CommandSource::Recovery};
      }
      stage_ = Stage::Idle;
      break;
    }
  }
  return {make_decision(base, Action::Stop, pose.theta_rad, pose.theta_rad),
          CommandSource::Recovery};
}

}  // namespace svnav
