// GoalNavigator: plan, replan when the path is blocked or the map changed on it, follow, and
// recover when no progress is made along the path.
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <string>

#include "svnav/error.hpp"
#include "svnav/planning.hpp"

namespace svnav {
namespace {

// Index of the path cell nearest to p and its distance, metres.
std::pair<std::size_t, double> nearest_cell(const PlanningGrid& grid, const Path& path,
                                            const Eigen::Vector2d& p) {
  std::size_t best = 0;
  double best_d2 = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < path.cells.size(); ++i) {
    const double d2 = (grid.cell_center(path.cells[i]) - p).squaredNorm();
    if (d2 < best_d2) {
      best_d2 = d2;
      best = i;
    }
  }
  return {best, std::sqrt(best_d2)};
}

// A reactive turn away from something (a blob, a sonar echo, a remembered echo, a bump, a
// cliff, the policy's stall escape): not a look turn (BlindScan), which avoids nothing.
bool avoidance_turn(const Decision& d) {
  const Action a = d.action;
  return (a == Action::TurnLeft || a == Action::TurnRight || a == Action::Turn90Left ||
          a == Action::Turn90Right) &&
         d.reason != Reason::BlindScan;
}

// Remaining length of the cell path from the cell nearest to p, metres.
double remaining_length(const PlanningGrid& grid, const Path& path, const Eigen::Vector2d& p) {
  if (path.cells.empty()) return std::numeric_limits<double>::infinity();
  const auto [best, d] = nearest_cell(grid, path, p);
  double len = d;
  for (std::size_t i = best + 1; i < path.cells.size(); ++i) {
    const cv::Point d = path.cells[i] - path.cells[i - 1];
    len += (d.x != 0 && d.y != 0 ? 1.41421356237 : 1.0) * grid.resolution_m;
  }
  return len;
}

// FNV-1a over the classes of the path's cells: changes when the map changes on the path.
uint64_t path_cells_hash(const PlanningGrid& grid, const Path& path) {
  uint64_t h = 1469598103934665603ull;
  for (const cv::Point& c : path.cells) {
    h ^= grid.contains(c) ? grid.cells.at<uint8_t>(c) : 255u;
    h *= 1099511628211ull;
  }
  return h;
}

}  // namespace

const char* to_string(NavStatus status) {
  switch (status) {
    case NavStatus::Idle:
      return "idle";
    case NavStatus::Following:
      return "following";
    case NavStatus::Recovering:
      return "recovering";
    case NavStatus::Reached:
      return "reached";
    case NavStatus::Unreachable:
      return "unreachable";
    case NavStatus::Failed:
      return "failed";
  }
  return "unknown";
}

void GoalNavigatorParams::validate() const {
  planner.validate();
  follower.validate();
  recovery.validate();
  require(replan_period_s >= 0.0 && replan_period_s <= 3600.0,
          "GoalNavigatorParams.replan_period_s must be in [0, 3600], got " +
              std::to_string(replan_period_s));
  require(stuck_time_s > 0.0,
          "GoalNavigatorParams.stuck_time_s must be > 0, got " + std::to_string(stuck_time_s));
  require(progress_distance_m > 0.0, "GoalNavigatorParams.progress_distance_m must be > 0, got " +
                                         std::to_string(progress_distance_m));
  require(std::isfinite(proof_period_s) && proof_period_s > 0.0,
          "GoalNavigatorParams.proof_period_s must be > 0, got " + std::to_string(proof_period_s));
  require(std::isfinite(path_clearance_m) && path_clearance_m >= 0.0 && path_clearance_m <= 5.0,
          "GoalNavigatorParams.path_clearance_m must be in [0, 5], got " +
              std::to_string(path_clearance_m));
  require(std::isfinite(path_clearance_cost) && path_clearance_cost >= 0.0 &&
              path_clearance_cost <= 100.0,
          "GoalNavigatorParams.path_clearance_cost must be in [0, 100], got " +
              std::to_string(path_clearance_cost));
  require(std::isfinite(replan_min_gain) && replan_min_gain >= 0.0 && replan_min_gain < 1.0,
          "GoalNavigatorParams.replan_min_gain must be in [0, 1), got " +
              std::to_string(replan_min_gain));
  require(std::isfinite(escape_distance_m) && escape_distance_m >= 0.0 && escape_distance_m <= 5.0,
          "GoalNavigatorParams.escape_distance_m must be in [0, 5], got " +
              std::to_string(escape_distance_m));
  require(
      std::isfinite(escape_timeout_s) && escape_timeout_s > 0.0,
      "GoalNavigatorParams.escape_timeout_s must be > 0, got " + std::to_string(escape_timeout_s));
  require(std::isfinite(final_approach_m) && final_approach_m >= 0.0 && final_approach_m <= 5.0,
          "GoalNavigatorParams.final_approach_m must be in [0, 5], got " +
              std::to_string(final_approach_m));
}

GoalNavigator::GoalNavigator(const GoalNavigatorParams& params)
    : params_((params.validate(), params)),
      planner_([&] {
        PlannerParams p = params_.planner;
        p.clearance_m = params_.path_clearance_m;
        p.clearance_cost = params_.path_clearance_cost;
        return p;
      }()),
      follower_([&] {
        // The plan ends within half the tolerance of the goal and the follower stops within
        // half the tolerance of the plan's end: within the tolerance of the goal.
        FollowerParams f = params_.follower;
        f.goal_tolerance_m *= 0.5;
        return f;
      }()),
      recovery_(params.recovery) {}

void GoalNavigator::set_goal(const Eigen::Vector2d& goal_m) {
  require(goal_m.allFinite(), "GoalNavigator::set_goal: the goal must be finite");
  goal_ = goal_m;
  path_ = Path{};
  follower_.set_path({});
  recovery_.reset();
  status_ = NavStatus::Following;
  plan_status_ = PlanStatus::Ok;
  plans_ = 0;
  replans_ = 0;
  relaxed_ = false;
  proven_by_walls_ = false;
  last_proof_ns_ = 0;
  escape_armed_ = false;
  escape_active_ = false;
  escapes_ = 0;
  kept_paths_ = 0;
  final_approach_frames_ = 0;
}

NavCommand GoalNavigator::step(const PlanningMap& map, const Pose2D& pose, const Decision& reactive,
                               int64_t stamp_ns) {
  struct Reset {
    const PlanningMap*& p;
    ~Reset() { p = nullptr; }
  } reset{map_};
  map_ = &map;
  return step(map.grid(), pose, reactive, stamp_ns);
}

PlanResult GoalNavigator::plan_on_confirmed(const Pose2D& pose, double tolerance_m, bool proof) {
  // The planning grid with only the confirmed walls as obstacles, padded by a ring of unknown
  // cells: a way round the grid's edge counts too, so only a closed contour of confirmed walls
  // round the rover or the goal proves anything. The proof inflates them by the rover's radius
  // alone (a gap the rover's body fits through is a way); the path to follow by the planning
  // grid's radius + margin.
  const PlanningGrid& g = map_->grid();
  const PlanningMapParams& mp = map_->params();
  cv::Mat& kernel = proof ? proof_kernel_ : confirmed_kernel_;
  if (kernel.empty())
    kernel = inflation_kernel(proof ? mp.robot_radius_m : mp.inflation_radius_m(), g.resolution_m);
  const int pad = kernel.rows / 2 + 2;
  cv::threshold(map_->wall_evidence(), confirmed_mask_, mp.confirm_viewpoints - 1, 1,
                cv::THRESH_BINARY);
  cv::copyMakeBorder(confirmed_mask_, confirmed_mask_, pad, pad, pad, pad, cv::BORDER_CONSTANT,
                     cv::Scalar(0));
  cv::dilate(confirmed_mask_, confirmed_dilated_, kernel, {-1, -1}, 1, cv::BORDER_CONSTANT,
             cv::Scalar(0));
  PlanningGrid& c = confirmed_grid_;
  c.resolution_m = g.resolution_m;
  c.origin_m = g.origin_m - Eigen::Vector2d(pad, pad) * g.resolution_m;
  c.cells.create(confirmed_mask_.size(), CV_8UC1);
  for (int r = 0; r < c.rows(); ++r) {
    const uint8_t* m = confirmed_mask_.ptr<uint8_t>(r);
    const uint8_t* d = confirmed_dilated_.ptr<uint8_t>(r);
    const int gr = r - pad;
    const uint8_t* src = gr >= 0 && gr < g.rows() ? g.cells.ptr<uint8_t>(gr) : nullptr;
    uint8_t* out = c.cells.ptr<uint8_t>(r);
    for (int col = 0; col < c.cols(); ++col) {
      const int gc = col - pad;
      const bool known_free = src && gc >= 0 && gc < g.cols() && src[gc] == PlanningGrid::kFree;
      out[col] = m[col]       ? PlanningGrid::kOccupied
                 : d[col]     ? PlanningGrid::kInflated
                 : known_free ? PlanningGrid::kFree
                              : PlanningGrid::kUnknown;
    }
  }
  PlanResult r = planner_.plan(c, {pose.x_m, pose.y_m}, *goal_, tolerance_m);
  for (cv::Point& cell : r.path.cells) cell -= cv::Point(pad, pad);  // the planning grid's cells
  return r;
}

bool GoalNavigator::plan_failed(const Pose2D& pose, int64_t stamp_ns) {
  // With the map, only the confirmed-wall proof (or a goal off the planning grid) ends the goal
  // Unreachable; any other failure (the rover boxed in by its own inflated band, or no plan
  // while the proof does not hold) gets a back-off first.
  const bool proven = !map_ ? plan_status_ != PlanStatus::StartBlocked
                            : proven_by_walls_ || plan_status_ == PlanStatus::GoalOutside ||
                                  plan_status_ == PlanStatus::StartOutside;
  if (proven) {
    status_ = NavStatus::Unreachable;
    return true;
  }
  if (recovery_.exhausted()) {
    status_ = map_ ? NavStatus::Failed : NavStatus::Unreachable;
    return true;
  }
  // Boxed in by the inflated band: back off. No path without a proof: the next recovery of
  // the cycle (back off, rotate, replan), each a look from a new viewpoint.
  if (plan_status_ == PlanStatus::StartBlocked) {
    recovery_.start(pose, stamp_ns, RecoveryKind::BackOff);
  } else {
    recovery_.start(pose, stamp_ns);
  }
  status_ = NavStatus::Recovering;
  return false;
}

NavCommand GoalNavigator::stopped(const Pose2D& pose, const Decision& reactive,
                                  CommandSource source) const {
  if (reactive_overrides(reactive)) return {reactive, CommandSource::Reactive};
  Decision d = reactive;
  d.action = Action::Stop;
  d.target_heading_rad = wrap_angle(pose.theta_rad);
  d.turn_angle_rad = 0.0;
  return {d, source};
}

bool GoalNavigator::replan(const PlanningGrid& grid, const Pose2D& pose, bool forced) {
  // The plan ends inside the follower's tolerance, so reaching its end reaches the goal.
  const double tolerance_m = 0.5 * params_.follower.goal_tolerance_m;
  PlanResult r = planner_.plan(grid, {pose.x_m, pose.y_m}, *goal_, tolerance_m);
  if (plans_ > 0) ++replans_;
  ++plans_;
  if (!forced && !relaxed_ && !path_.empty() && r.status == PlanStatus::Ok &&
      params_.replan_min_gain > 0.0) {
    // Hysteresis: the current path stays unless the new one is clearly cheaper than its rest
    // (on the same cell costs): a map change on the path swapped the rover between two ways
    // round an obstacle of about the same cost, frame after frame.
    const Eigen::Vector2d p(pose.x_m, pose.y_m);
    const auto [from, d] = nearest_cell(grid, path_, p);
    const double rest = d + planner_.cost_from(grid, path_, from);
    if (std::isfinite(rest) && r.path.cost >= (1.0 - params_.replan_min_gain) * rest) {
      ++kept_paths_;
      planned_cells_hash_ = path_cells_hash(grid, path_);
      return true;
    }
  }
  plan_status_ = r.status;
  relaxed_ = false;
  if (map_ && (r.status == PlanStatus::NoPath || r.status == PlanStatus::GoalBlocked)) {
    const PlanResult proof = plan_on_confirmed(pose, tolerance_m, true);
    if (proof.status == PlanStatus::NoPath || proof.status == PlanStatus::GoalBlocked) {
      plan_status_ = proof.status;
      proven_by_walls_ = true;
    } else if ((r.status == PlanStatus::NoPath ? params_.follow_confirmed_plan
                                               : params_.follow_confirmed_plan_to_blocked_goal) &&
               (proof.status == PlanStatus::Ok || proof.status == PlanStatus::StartBlocked)) {
      PlanResult c = plan_on_confirmed(pose, tolerance_m, false);
      if (c.status == PlanStatus::Ok) {
        r = std::move(c);
        relaxed_ = true;
      }
    }
  }
  if (r.status != PlanStatus::Ok) {
    path_ = Path{};
    follower_.set_path({});
    return false;
  }
  path_ = r.path;
  path_origin_m_ = grid.origin_m;
  path_grid_size_ = cv::Size(grid.cols(), grid.rows());
  follower_.set_path(path_.waypoints_m);
  planned_cells_hash_ = path_cells_hash(grid, path_);
  return true;
}

NavCommand GoalNavigator::step(const PlanningGrid& grid, const Pose2D& pose,
                               const Decision& reactive, int64_t stamp_ns) {
  if (!goal_ || status_ == NavStatus::Idle || status_ == NavStatus::Reached ||
      status_ == NavStatus::Unreachable || status_ == NavStatus::Failed) {
    return stopped(pose, reactive, CommandSource::Goal);
  }
  const Eigen::Vector2d p(pose.x_m, pose.y_m);
  const bool first = plans_ == 0;
  // A reactive avoidance turn arms the escape: the first Forward after it drives on (escape()).
  if (reactive_overrides(reactive) && avoidance_turn(reactive)) {
    escape_armed_ = params_.escape_distance_m > 0.0;
    escape_active_ = false;
  }
  // The path's cells are indices into the grid it was planned on: a grown or re-origined grid
  // (PlanningMap grows with the map) needs a new plan.
  const bool same_grid =
      grid.origin_m == path_origin_m_ && cv::Size(grid.cols(), grid.rows()) == path_grid_size_;
  if (first) last_proof_ns_ = stamp_ns;
  const double since_plan_s = static_cast<double>(stamp_ns - last_plan_ns_) * 1e-9;
  // A plan on the confirmed walls crosses obstacles of the planning grid on purpose: it is
  // replanned every replan_period_s instead of when blocked.
  const bool forced =
      path_.empty() || !same_grid ||
      (relaxed_ ? since_plan_s >= params_.replan_period_s : GridPlanner::blocked(grid, path_));
  bool need = forced;
  if (!need && path_cells_hash(grid, path_) != planned_cells_hash_ &&
      since_plan_s >= params_.replan_period_s) {
    need = true;  // the map changed on the path: a better path may exist
  }
  const bool plan_now = need && !recovery_.active();
  if (plan_now) {
    last_plan_ns_ = stamp_ns;
    if (!replan(grid, pose, forced)) {
      // Drifted into the inflated band, or no proof yet: get out, then plan again.
      if (plan_failed(pose, stamp_ns)) return stopped(pose, reactive, CommandSource::Goal);
    } else if (first || (status_ != NavStatus::Recovering && !relaxed_)) {
      progress_ns_ = stamp_ns;
      best_distance_m_ = remaining_length(grid, path_, p);
    }
    // The plan on the confirmed walls is replanned every replan_period_s whatever happens:
    // those replans do not restart the no-progress timer, so a rover the reactive layer keeps
    // from that path gets its recoveries (which look round: new viewpoints).
  }
  if (!plan_now && map_ && !relaxed_ &&
      static_cast<double>(stamp_ns - last_proof_ns_) * 1e-9 >= params_.proof_period_s) {
    // A plan exists on the planning grid (or a recovery is looking round); the confirmed walls
    // may still close every way (a wall the no-echo readings cleared from the grid stays
    // confirmed).
    last_proof_ns_ = stamp_ns;
    const PlanResult c = plan_on_confirmed(pose, 0.5 * params_.follower.goal_tolerance_m, true);
    if (c.status == PlanStatus::NoPath || c.status == PlanStatus::GoalBlocked) {
      plan_status_ = c.status;
      proven_by_walls_ = true;
      status_ = NavStatus::Unreachable;
      path_ = Path{};
      follower_.set_path({});
      return stopped(pose, reactive, CommandSource::Goal);
    }
  }
  if (recovery_.active()) {
    escape_armed_ = escape_active_ = false;
    if (reactive_overrides(reactive)) return {reactive, CommandSource::Reactive};
    NavCommand c = recovery_.command(pose, stamp_ns);
    if (recovery_.active()) return c;
    // Done: plan again from here next frame.
    status_ = NavStatus::Following;
    path_ = Path{};
    progress_ns_ = stamp_ns;
    best_distance_m_ = std::numeric_limits<double>::infinity();
    return c;
  }
  status_ = NavStatus::Following;
  if ((p - *goal_).norm() <= params_.follower.goal_tolerance_m) {
    status_ = NavStatus::Reached;
    return stopped(pose, reactive, CommandSource::Goal);
  }
  // Progress along the path; none for stuck_time_s starts the next recovery.
  const double remaining = remaining_length(grid, path_, p);
  if (remaining < best_distance_m_ - params_.progress_distance_m ||
      !std::isfinite(best_distance_m_)) {
    best_distance_m_ = remaining;
    progress_ns_ = stamp_ns;
  } else if (static_cast<double>(stamp_ns - progress_ns_) * 1e-9 > params_.stuck_time_s) {
    if (recovery_.exhausted()) {
      status_ = NavStatus::Failed;
      return stopped(pose, reactive, CommandSource::Goal);
    }
    progress_ns_ = stamp_ns;
    best_distance_m_ = std::numeric_limits<double>::infinity();
    const RecoveryKind kind = recovery_.start(pose, stamp_ns);
    if (kind == RecoveryKind::Replan) {
      last_plan_ns_ = stamp_ns;
      if (!replan(grid, pose, true)) {
        if (plan_failed(pose, stamp_ns)) return stopped(pose, reactive, CommandSource::Goal);
        if (reactive_overrides(reactive)) return {reactive, CommandSource::Reactive};
        return recovery_.command(pose, stamp_ns);
      }
    } else {
      status_ = NavStatus::Recovering;
      if (reactive_overrides(reactive)) return {reactive, CommandSource::Reactive};
      return recovery_.command(pose, stamp_ns);
    }
  }
  if (const std::optional<NavCommand> c = final_approach(grid, pose, reactive)) return *c;
  return escape(follower_.follow(pose, reactive), pose, reactive, stamp_ns);
}

std::optional<NavCommand> GoalNavigator::final_approach(const PlanningGrid& grid,
                                                        const Pose2D& pose,
                                                        const Decision& reactive) {
  if (params_.final_approach_m <= 0.0 || !goal_) return std::nullopt;
  if (!avoidance_turn(reactive) ||
      (reactive.reason != Reason::SonarAvoid && reactive.reason != Reason::MemoryBlocked))
    return std::nullopt;
  const Eigen::Vector2d p(pose.x_m, pose.y_m);
  const Eigen::Vector2d to_goal = *goal_ - p;
  const double d = to_goal.norm();
  if (d > params_.final_approach_m) return std::nullopt;
  // The stretch still to drive: to a point well inside the tolerance disk (a cell short of
  // its edge), on the straight line to the goal.
  const double drive_m =
      std::max(0.0, d - params_.follower.goal_tolerance_m + 2.0 * grid.resolution_m);
  const std::optional<cv::Point> a = grid.cell_at(p);
  const std::optional<cv::Point> b = grid.cell_at(p + to_goal * (std::min(drive_m, d) / d));
  if (!a || !b) return std::nullopt;
  cv::LineIterator it(*a, *b, 8);
  for (int i = 0; i < it.count; ++i, ++it)
    if (!grid.traversable(it.pos())) return std::nullopt;
  ++final_approach_frames_;
  const double bearing = std::atan2(to_goal.y(), to_goal.x());
  const double err = wrap_angle(bearing - pose.theta_rad);
  Decision dec = reactive;
  dec.continuing = false;
  dec.turn_angle_rad = 0.0;
  dec.sensor = Sensor::None;
  dec.sensor_value_mm = 0;
  if (std::abs(err) > deg_to_rad(params_.follower.align_tolerance_deg)) {
    dec.action = err >= 0.0 ? Action::TurnLeft : Action::TurnRight;
    dec.turn_angle_rad = err;
  } else {
    dec.action = Action::Forward;
  }
  // Sonar-only driving where vision cannot vouch for the way (the policy's own rule).
  dec.reduced_speed =
      dec.action == Action::Forward && (reactive.left_unknown || reactive.right_unknown);
  dec.target_heading_rad = wrap_angle(bearing);
  return NavCommand{dec, CommandSource::Path};
}

NavCommand GoalNavigator::escape(const NavCommand& path_command, const Pose2D& pose,
                                 const Decision& reactive, int64_t stamp_ns) {
  if (path_command.source != CommandSource::Path) return path_command;
  const Eigen::Vector2d p(pose.x_m, pose.y_m);
  if (escape_armed_) {
    escape_armed_ = false;
    escape_active_ = true;
    escape_from_m_ = p;
    escape_since_ns_ = stamp_ns;
    ++escapes_;
  }
  if (!escape_active_) return path_command;
  // Over when driven far enough, timed out, or the path itself says forward (it no longer
  // turns the rover back).
  if ((p - escape_from_m_).norm() >= params_.escape_distance_m ||
      static_cast<double>(stamp_ns - escape_since_ns_) * 1e-9 > params_.escape_timeout_s ||
      path_command.decision.action == Action::Forward) {
    escape_active_ = false;
    return path_command;
  }
  return {reactive, CommandSource::Reactive};  // the policy's Forward: the band ahead is clear
}

}  // namespace svnav
