// DriveSession: telemetry -> sensors and odometry, frames -> decisions -> DRIVE commands, and the
// run log.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>
#include <type_traits>
#include <variant>

#include <nlohmann/json.hpp>

#include "svnav/drive.hpp"
#include "svnav/error.hpp"
#include "svnav/triangulation.hpp"

namespace svnav {

namespace {

const char* event_kind_name(uint8_t kind) {
  switch (kind) {
    case proto::kEventEStopSonar:
      return "estop_sonar";
    case proto::kEventEStopCliff:
      return "estop_cliff";
    case proto::kEventEStopCleared:
      return "estop_cleared";
    case proto::kEventWatchdogStop:
      return "watchdog_stop";
    case proto::kEventWatchdogCleared:
      return "watchdog_cleared";
    case proto::kEventCliffOn:
      return "cliff_on";
    case proto::kEventCliffOff:
      return "cliff_off";
    case proto::kEventTurnDone:
      return "turn_done";
    case proto::kEventCommandRefused:
      return "command_refused";
    case proto::kEventCompassLost:
      return "compass_lost";
    case proto::kEventCompassOk:
      return "compass_ok";
    default:
      return "unknown";
  }
}

const char* board_name(uint8_t board) {
  return board == proto::kBoardEncoder  ? "encoder"
         : board == proto::kBoardMotion ? "motion"
                                        : "unknown";
}

}  // namespace

void ExplorationParams::validate() const {
  require(std::isfinite(goal_timeout_s) && goal_timeout_s > 0.0,
          "ExplorationParams.goal_timeout_s must be > 0 s, got " + std::to_string(goal_timeout_s));
  require(std::isfinite(goal_timeout_per_m_s) && goal_timeout_per_m_s >= 0.0,
          "ExplorationParams.goal_timeout_per_m_s must be >= 0 s/m, got " +
              std::to_string(goal_timeout_per_m_s));
  require(std::isfinite(stall_time_s) && stall_time_s > 0.0,
          "ExplorationParams.stall_time_s must be > 0 s, got " + std::to_string(stall_time_s));
  require(
      std::isfinite(stall_distance_m) && stall_distance_m > 0.0,
      "ExplorationParams.stall_distance_m must be > 0 m, got " + std::to_string(stall_distance_m));
  require(
      std::isfinite(recheck_period_s) && recheck_period_s > 0.0,
      "ExplorationParams.recheck_period_s must be > 0 s, got " + std::to_string(recheck_period_s));
  require(std::isfinite(frontier_recede_radius_m) && frontier_recede_radius_m >= 0.0,
          "ExplorationParams.frontier_recede_radius_m must be >= 0 m, got " +
              std::to_string(frontier_recede_radius_m));
}

void DrivePlanningParams::validate() const {
  map.validate();
  navigator.validate();
  frontiers.validate();
  exploration.validate();
  require(stereo_pixel_stride >= 1 && stereo_pixel_stride <= 16,
          "DrivePlanningParams.stereo_pixel_stride must be in [1, 16], got " +
              std::to_string(stereo_pixel_stride));
  require(
      std::isfinite(stereo_max_range_m) && stereo_max_range_m > 0.0 && stereo_max_range_m <= 20.0,
      "DrivePlanningParams.stereo_max_range_m must be in (0, 20] m, got " +
          std::to_string(stereo_max_range_m));
  require(stereo_min_support >= 0 && stereo_min_support <= 8,
          "DrivePlanningParams.stereo_min_support must be in [0, 8], got " +
              std::to_string(stereo_min_support));
  require(
      std::isfinite(region_margin_m) && region_margin_m >= 0.0,
      "DrivePlanningParams.region_margin_m must be >= 0 m, got " + std::to_string(region_margin_m));
}

void DriveSessionParams::validate() const {
  perception.validate();
  odometry.validate();
  command.validate();
  require(log_images_every >= 1, "DriveSessionParams.log_images_every must be >= 1, got " +
                                     std::to_string(log_images_every));
  planning.validate();
}

std::string encode_map_snapshot(const PlanningGrid& grid, int64_t stamp_ns) {
  static constexpr char kClass[4] = {'f', 'u', 'i', 'o'};
  std::string cells;
  cells.reserve(static_cast<std::size_t>(grid.rows()) * 4);
  int run = 0;
  char current = 0;
  for (int row = 0; row < grid.rows(); ++row) {
    const uint8_t* p = grid.cells.ptr<uint8_t>(row);
    for (int col = 0; col < grid.cols(); ++col) {
      const char c = kClass[std::min<uint8_t>(p[col], 3)];
      if (c != current && run > 0) {
        cells += std::to_string(run);
        cells += current;
        run = 0;
      }
      current = c;
      ++run;
    }
  }
  if (run > 0) {
    cells += std::to_string(run);
    cells += current;
  }
  const nlohmann::json j = {{"format", "svnav.map_snapshot"},
                            {"version", kMapSnapshotVersion},
                            {"stamp_ns", stamp_ns},
                            {"resolution_m", grid.resolution_m},
                            {"origin_m", {grid.origin_m.x(), grid.origin_m.y()}},
                            {"rows", grid.rows()},
                            {"cols", grid.cols()},
                            {"cells", cells}};
  return j.dump();
}

PlanningGrid decode_map_snapshot(const std::string& text, int64_t* stamp_ns) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  require(!j.is_discarded() && j.is_object() && j.value("format", "") == "svnav.map_snapshot",
          "decode_map_snapshot: not a map snapshot (format svnav.map_snapshot)");
  require(j.value("version", 0) == kMapSnapshotVersion,
          "decode_map_snapshot: version " + std::to_string(j.value("version", 0)) +
              " (this library reads version " + std::to_string(kMapSnapshotVersion) + ")");
  PlanningGrid g;
  try {
    g.resolution_m = j.at("resolution_m").get<double>();
    g.origin_m = {j.at("origin_m").at(0).get<double>(), j.at("origin_m").at(1).get<double>()};
    const int rows = j.at("rows").get<int>(), cols = j.at("cols").get<int>();
    require(rows >= 0 && cols >= 0 && g.resolution_m > 0.0,
            "decode_map_snapshot: bad size or resolution");
    g.cells.create(rows, cols, CV_8UC1);
    const std::string cells = j.at("cells").get<std::string>();
    std::size_t at = 0, i = 0;
    const std::size_t total = static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols);
    uint8_t* out = g.cells.ptr<uint8_t>();  // continuous: just created
    while (i < cells.size()) {
      std::size_t n = 0, digits = 0;
      while (i < cells.size() && cells[i] >= '0' && cells[i] <= '9') {
        n = n * 10 + static_cast<std::size_t>(cells[i++] - '0');
        ++digits;
      }
      require(digits > 0 && i < cells.size(), "decode_map_snapshot: malformed cells");
      const char c = cells[i++];
      const uint8_t v = c == 'f'   ? PlanningGrid::kFree
                        : c == 'u' ? PlanningGrid::kUnknown
                        : c == 'i' ? PlanningGrid::kInflated
                        : c == 'o' ? PlanningGrid::kOccupied
                                   : 255;
      require(v != 255, std::string("decode_map_snapshot: unknown cell class '") + c + "'");
      require(at + n <= total, "decode_map_snapshot: more cells than rows x cols");
      std::fill(out + at, out + at + n, v);
      at += n;
    }
    require(at == total, "decode_map_snapshot: fewer cells than rows x cols");
    if (stamp_ns) *stamp_ns = j.at("stamp_ns").get<int64_t>();
  } catch (const nlohmann::json::exception& e) {
    throw Error(std::string("decode_map_snapshot: ") + e.what());
  }
  return g;
}

uint64_t link_errors(const RobotLink& link) {
  uint64_t n = 0;
  for (std::size_t i = 0; i < link.port_count(); ++i) {
    const PortStats s = link.port_info(i).stats;
    n += s.rx.resyncs() + s.version_mismatch + s.undecodable + s.seq_gaps + s.tx_dropped_bytes +
         s.open_failures;
  }
  return n;
}

std::string link_state(const RobotLink* link) {
  if (!link) return "none";
  const bool motion = link->board_up(proto::kBoardMotion);
  const bool encoder = link->board_up(proto::kBoardEncoder);
  if (motion && encoder) return "up";
  if (motion || encoder) return "partial";
  return "down";
}

DriveSession::DriveSession(const StereoRig& rig, RobotLink* link, RunLogWriter* log,
                           const DriveSessionParams& params)
    : params_((params.validate(), params)),
      perception_(rig, params.perception),
      odometry_(params.odometry, params.initial_pose),
      link_(link),
      log_(log) {
  sensors_.link_up = link_ == nullptr;  // without a robot: vision only, never "link down"
  log_event(0, kEventCodeSession, "session.start", link_ ? "with robot link" : "no robot link");
  if (params_.planning.enabled) enable_planning();
}

void DriveSession::enable_planning() {
  if (map_) return;
  map_.emplace(params_.planning.map);
  navigator_.emplace(params_.planning.navigator);
  stereo_points_.reserve(static_cast<std::size_t>(perception_.rig().image_size.area()) / 16);
  params_.planning.enabled = true;
}

void DriveSession::set_hold(bool held, const std::string& why) {
  if (held == held_) return;
  held_ = held;
  const int64_t t = sensors_.stamp_ns;
  if (held) {
    hold_reason_ = why;
    ++stats_.operator_stops;
    log_event(t, kEventCodeOperator, "operator.hold", why);
  } else {
    log_event(t, kEventCodeOperator, "operator.release", why);
    if (navigator_) navigator_->restart_progress_timer(t);
  }
}

void DriveSession::set_goal(const std::optional<Eigen::Vector2d>& goal_world_m) {
  if (goal_world_m) {
    require(goal_world_m->allFinite(), "DriveSession::set_goal: the goal must be finite");
    enable_planning();
    account_goal(sensors_.stamp_ns);
    goal_ = goal_world_m;
    goal_started_ = false;  // the navigator takes it on the next frame (with the region)
    frontier_goal_ = false;
    exploring_ = false;
    navigation_end_.clear();
    time_to_goal_s_.reset();
    ++stats_.goals_set;
    log_event(sensors_.stamp_ns, kEventCodeGoal, "goal.set",
              std::to_string(goal_->x()) + " " + std::to_string(goal_->y()));
  } else {
    if (goal_) log_event(sensors_.stamp_ns, kEventCodeGoal, "goal.cancel", "");
    account_goal(sensors_.stamp_ns);
    goal_.reset();
    goal_started_ = false;
    frontier_goal_ = false;
    if (navigator_) navigator_.emplace(params_.planning.navigator);  // Idle, no path
    last_replans_ = 0;
    last_recoveries_ = RecoveryCounts{};
  }
}

void DriveSession::set_explore(bool on) {
  if (on == exploring_) return;
  if (on) {
    enable_planning();
    if (!frontier_planner_) frontier_planner_.emplace(params_.planning.navigator.planner);
    if (goal_ && !frontier_goal_) set_goal(std::nullopt);
    // A full turn may take longer than a recovery stage: the sweep gets twice the stage time.
    RecoveryParams rp = params_.planning.navigator.recovery;
    rp.stage_timeout_s *= 2.0;
    sweep_.emplace(rp);
    sweep_pending_ = params_.planning.exploration.initial_sweep;
    swept_since_goal_ = false;
    exploring_ = true;
    navigation_end_.clear();
    log_event(sensors_.stamp_ns, kEventCodeGoal, "explore.start", "");
  } else {
    exploring_ = false;
    if (frontier_goal_) set_goal(std::nullopt);
    if (sweep_) sweep_.emplace(sweep_->params());  // idle
    log_event(sensors_.stamp_ns, kEventCodeGoal, "explore.stop", "");
  }
}

// Adds the navigator's counts of the current goal not yet in stats_ (per-goal counts restart
// with each goal).
void DriveSession::account_goal(int64_t now_ns) {
  (void)now_ns;
  if (!navigator_ || !goal_started_) return;
  stats_.replans += navigator_->replans() - last_replans_;
  const RecoveryCounts& c = navigator_->recoveries();
  stats_.recoveries.back_off += c.back_off - last_recoveries_.back_off;
  stats_.recoveries.rotate += c.rotate - last_recoveries_.rotate;
  stats_.recoveries.replan += c.replan - last_recoveries_.replan;
  last_replans_ = navigator_->replans();
  last_recoveries_ = c;
}

void DriveSession::start_sweep(const Pose2D& pose, int64_t now_ns) {
  sweep_->start(pose, now_ns, RecoveryKind::Rotate);
  sweep_pending_ = false;
  swept_since_goal_ = true;
  ++stats_.exploration_sweeps;
  log_event(now_ns, kEventCodeGoal, "explore.sweep", "");
}

// Ends the current frontier goal (the navigator's counts go to stats_); `exclude`: its place is
// not chosen again.
void DriveSession::end_frontier_goal(int64_t now_ns, const char* why, bool exclude) {
  account_goal(now_ns);
  if (exclude) excluded_frontiers_.push_back(*goal_);
  log_event(now_ns, kEventCodeGoal, "explore.goal_end",
            std::string(why) + " " + std::to_string(goal_->x()) + " " + std::to_string(goal_->y()));
  goal_.reset();
  goal_started_ = false;
  frontier_goal_ = false;
  if (params_.planning.exploration.sweep_at_goal) sweep_pending_ = true;
}

// Once per frame while exploring (not held): ends the frontier goal that is done, turns in place
// when a sweep is due, and chooses the next frontier when there is no goal.
void DriveSession::explore_step(const Pose2D& pose, int64_t now_ns) {
  const ExplorationParams& ep = params_.planning.exploration;
  if (sweep_->active()) return;  // its command is applied after the navigator
  const Eigen::Vector2d p(pose.x_m, pose.y_m);
  if (goal_ && frontier_goal_ && goal_started_) {
    const NavStatus st = nav_status();
    if (st == NavStatus::Reached) {
      end_frontier_goal(now_ns, "reached", true);
    } else if (st == NavStatus::Unreachable || st == NavStatus::Failed) {
      ++stats_.frontiers_abandoned;
      end_frontier_goal(now_ns, st == NavStatus::Unreachable ? "unreachable" : "failed", true);
    } else if (now_ns >= frontier_deadline_ns_) {
      ++stats_.frontiers_abandoned;
      end_frontier_goal(now_ns, "timeout", true);
    } else if ((p - stall_from_m_).norm() > ep.stall_distance_m) {
      stall_from_m_ = p;
      stall_since_ns_ = now_ns;
    } else if (static_cast<double>(now_ns - stall_since_ns_) * 1e-9 > ep.stall_time_s) {
      ++stats_.frontiers_abandoned;
      end_frontier_goal(now_ns, "stalled", true);
    } else if (now_ns >= frontier_check_ns_) {
      frontier_check_ns_ = now_ns + static_cast<int64_t>(ep.recheck_period_s * 1e9);
      if (!frontier_near(map_->grid(), *goal_, ep.frontier_recede_radius_m)) {
        ++stats_.frontiers_receded;
        end_frontier_goal(now_ns, "receded", false);
      }
    }
  }
  if (goal_) return;
  if (sweep_pending_) {
    start_sweep(pose, now_ns);
    return;
  }
  next_frontier(pose, now_ns);
}

void DriveSession::next_frontier(const Pose2D& pose, int64_t now_ns) {
  const Eigen::Vector2d p(pose.x_m, pose.y_m);
  FrontierParams fp = params_.planning.frontiers;
  // Not where the rover already is: at least twice the goal tolerance away.
  fp.min_goal_cost_m =
      std::max(fp.min_goal_cost_m, 2.0 * params_.planning.navigator.follower.goal_tolerance_m);
  std::optional<FrontierGoal> next;
  const PlanningGrid& grid = map_->grid();
  if (grid.cell_at(p)) {
    const std::vector<Frontier> frontiers = find_frontiers(grid, fp);
    if (!frontiers.empty()) {
      try {
        const cv::Mat& cost = frontier_planner_->cost_to_all(grid, p);
        next = select_frontier_goal(grid, cost, frontiers, excluded_frontiers_, fp);
      } catch (const Error&) {
        // The rover stands inside the inflated band beyond the planner's start escape: no
        // path from here to anything; a sweep (or, after one, the end) as for no frontier.
      }
    }
  }
  if (!next) {
    if (params_.planning.exploration.sweep_before_done && !swept_since_goal_) {
      start_sweep(pose, now_ns);
      return;
    }
    goal_.reset();
    goal_started_ = false;
    frontier_goal_ = false;
    exploring_ = false;
    navigation_end_ = "exploration_done";
    log_event(now_ns, kEventCodeGoal, "explore.done",
              std::to_string(stats_.frontier_goals) + " frontier goals");
    return;
  }
  const ExplorationParams& ep = params_.planning.exploration;
  goal_ = next->goal_m;
  goal_started_ = false;
  frontier_goal_ = true;
  swept_since_goal_ = false;
  frontier_deadline_ns_ =
      now_ns +
      static_cast<int64_t>((ep.goal_timeout_s + ep.goal_timeout_per_m_s * next->path_cost_m) * 1e9);
  frontier_check_ns_ = now_ns + static_cast<int64_t>(ep.recheck_period_s * 1e9);
  stall_from_m_ = p;
  stall_since_ns_ = now_ns;
  ++stats_.frontier_goals;
  log_event(now_ns, kEventCodeGoal, "explore.goal",
            std::to_string(goal_->x()) + " " + std::to_string(goal_->y()) + " cost_m " +
                std::to_string(next->path_cost_m) + " cluster_cells " +
                std::to_string(next->cluster_cells));
}

std::vector<Eigen::Vector2d> DriveSession::planned_path_m() const {
  return navigator_ && goal_ ? navigator_->path().waypoints_m : std::vector<Eigen::Vector2d>{};
}

const Path& DriveSession::planned_path() const {
  return navigator_ && goal_ ? navigator_->path() : no_path_;
}

NavStatus DriveSession::nav_status() const {
  return navigator_ && goal_ ? navigator_->status() : NavStatus::Idle;
}

PlanStatus DriveSession::plan_status() const {
  return navigator_ && goal_ ? navigator_->plan_status() : PlanStatus::Ok;
}

RecoveryCounts DriveSession::recoveries() const {
  return navigator_ ? navigator_->recoveries() : RecoveryCounts{};
}

int DriveSession::replans() const {
  return navigator_ ? navigator_->replans() : 0;
}

void DriveSession::require_goal_region(const Pose2D& pose) {
  const double m = params_.planning.region_margin_m;
  const Eigen::Vector2d p(pose.x_m, pose.y_m);
  const Eigen::Vector2d lo = p.cwiseMin(*goal_), hi = p.cwiseMax(*goal_);
  map_->require_region(lo - Eigen::Vector2d(m, m), hi + Eigen::Vector2d(m, m));
}

void DriveSession::update_map(const Pose2D& pose) {
  // Sonar: only with a robot (without one the snapshot holds no readings). Readings repeated
  // from (almost) the same pose are not independent evidence (svnav-reconstruct's update rule,
  // RunReconstructionParams::sonar_update_distance_m): integrated after 5 cm, 5 deg or a range
  // change of more than a cell.
  if (link_) {
    const SonarUpdateRule rule{0.05, deg_to_rad(5.0), 1000.0 * map_->params().grid.resolution_m};
    std::array<double, 3> ranges_m{};
    bool changed = !last_sonar_pose_;
    for (int i = 0; i < 3; ++i) {
      const int mm = sensors_.sonar_mm[i];
      ranges_m[i] = mm > 0 ? mm / 1000.0 : 0.0;
      changed = changed || rule.is_new(pose, mm, *last_sonar_pose_, last_sonar_mm_[i]);
    }
    if (changed) {
      map_->update_sonar(pose, ranges_m);
      last_sonar_pose_ = pose;
      last_sonar_mm_ = sensors_.sonar_mm;
    }
  }
  // Stereo obstacle layer: the disparity map reprojected through Q on a pixel stride (as
  // reproject_to_cloud, but only the sampled pixels), into the world at the frame's pose; the
  // point layer's model (PointLayerParams) bins obstacle and floor points per cell.
  const cv::Mat& disp = perception_.disparity_px16();
  if (disp.empty()) return;
  const cv::Mat& Q = perception_.rig().Q;
  const double q[4][4] = {
      {Q.at<double>(0, 0), Q.at<double>(0, 1), Q.at<double>(0, 2), Q.at<double>(0, 3)},
      {Q.at<double>(1, 0), Q.at<double>(1, 1), Q.at<double>(1, 2), Q.at<double>(1, 3)},
      {Q.at<double>(2, 0), Q.at<double>(2, 1), Q.at<double>(2, 2), Q.at<double>(2, 3)},
      {Q.at<double>(3, 0), Q.at<double>(3, 1), Q.at<double>(3, 2), Q.at<double>(3, 3)}};
  const Eigen::Isometry3f T_world_cam =
      (pose.to_isometry() * perception_.rig().T_robot_cam).cast<float>();
  const int stride = params_.planning.stereo_pixel_stride;
  const float max_z = static_cast<float>(params_.planning.stereo_max_range_m);
  // Samples on the stride lattice; a sample is kept only when enough of its 8 lattice
  // neighbours hold a similar disparity (a surface), so the scattered noise matches of
  // untextured floor do not become obstacles. svnav-reconstruct's cloud drops them by
  // Euclidean clustering (PCL, in the reconstruction target the drive does not link); on a
  // lattice of ~19,000 samples the neighbour count is the same idea at a fraction of the cost.
  const int rows = (disp.rows - stride / 2 + stride - 1) / stride;
  const int cols = (disp.cols - stride / 2 + stride - 1) / stride;
  samples_.create(rows, cols, CV_32FC1);
  for (int j = 0; j < rows; ++j) {
    const int16_t* row = disp.ptr<int16_t>(stride / 2 + j * stride);
    float* out = samples_.ptr<float>(j);
    for (int i = 0; i < cols; ++i) {
      const int16_t v = row[stride / 2 + i * stride];
      out[i] = v == kInvalidDisparity16 || v <= 0 ? 0.0f : v / static_cast<float>(kDisparityScale);
    }
  }
  const int min_support = params_.planning.stereo_min_support;
  stereo_points_.clear();
  for (int j = 1; j + 1 < rows; ++j) {
    const float* up = samples_.ptr<float>(j - 1);
    const float* mid = samples_.ptr<float>(j);
    const float* down = samples_.ptr<float>(j + 1);
    for (int i = 1; i + 1 < cols; ++i) {
      const float d = mid[i];
      if (d <= 0.0f) continue;
      const float tol = std::max(1.0f, 0.05f * d);
      int support = 0;
      for (int k = -1; k <= 1; ++k) {
        support += std::abs(up[i + k] - d) <= tol;
        support += std::abs(down[i + k] - d) <= tol;
      }
      support += std::abs(mid[i - 1] - d) <= tol;
      support += std::abs(mid[i + 1] - d) <= tol;
      if (support < min_support) continue;
      const double x = stride / 2 + i * stride, y = stride / 2 + j * stride;
      const double w = q[3][0] * x + q[3][1] * y + q[3][2] * d + q[3][3];
      if (!(std::abs(w) > 1e-12)) continue;
      const float Z = static_cast<float>((q[2][0] * x + q[2][1] * y + q[2][2] * d + q[2][3]) / w);
      if (!(Z > 0.0f) || Z > max_z) continue;
      const float X = static_cast<float>((q[0][0] * x + q[0][1] * y + q[0][2] * d + q[0][3]) / w);
      const float Y = static_cast<float>((q[1][0] * x + q[1][1] * y + q[1][2] * d + q[1][3]) / w);
      stereo_points_.push_back(T_world_cam * Eigen::Vector3f(X, Y, Z));
    }
  }
  map_->update_points(stereo_points_);
}

void DriveSession::log_event(int64_t stamp_ns, int32_t code, const std::string& name,
                             const std::string& text) {
  if (!log_) return;
  EventRecord e;
  e.stamp_ns = stamp_ns;
  e.code = code;
  e.name = name;
  e.text = text;
  log_->append(e);
}

void DriveSession::handle_messages(int64_t now_ns) {
  if (!link_) return;
  BoardMessage m;
  while (link_->pop(m)) on_message(m);
  sensors_.link_up = link_->board_up(proto::kBoardMotion);
  (void)now_ns;
}

void DriveSession::on_message(const BoardMessage& m) {
  std::visit(
      [&](const auto& msg) {
        using T = std::decay_t<decltype(msg)>;
        if constexpr (std::is_same_v<T, proto::Odometry>) {
          ++stats_.odometry_messages;
          // Board clock (ms) -> ns, unwrapped across 32-bit wrap and board resets.
          if (last_encoder_ms_ && msg.board_ms < *last_encoder_ms_) {
            encoder_epoch_ns_ = last_encoder_stamp_ns_;  // wrapped (or reset): continue after
          }
          last_encoder_ms_ = msg.board_ms;
          const int64_t stamp = encoder_epoch_ns_ + static_cast<int64_t>(msg.board_ms) * 1'000'000;
          last_encoder_stamp_ns_ = stamp;
          if (odometry_.update_ticks(stamp, msg.left_ticks, msg.right_ticks) == TickStatus::Jump) {
            ++stats_.odometry_jumps;
          }
          if (log_) {
            OdometryRecord r;
            r.host_stamp_ns = m.host_stamp_ns;
            r.board_time_ms = msg.board_ms;
            r.board = m.board;
            r.left_ticks = msg.left_ticks;
            r.right_ticks = msg.right_ticks;
            log_->append(r);
          }
        } else if constexpr (std::is_same_v<T, proto::Status>) {
          ++stats_.status_messages;
          apply_status(msg, sensors_);
          if (msg.heading_cdeg < proto::kFullTurnCdeg) {
            // compass_field 0 (not measured) skips the strength check, as update_compass says.
            const CompassStatus c =
                odometry_.update_compass(deg_to_rad(msg.heading_cdeg / 100.0), msg.compass_field);
            if (c == CompassStatus::Rejected) ++stats_.compass_rejected;
            if (c == CompassStatus::Disturbed) ++stats_.compass_disturbed;
          }
          if (log_) {
            StatusRecord r;
            r.host_stamp_ns = m.host_stamp_ns;
            r.board_time_ms = msg.board_ms;
            r.board = m.board;
            for (int i = 0; i < 3; ++i) r.sonar_mm[i] = sonar_mm_for_log(sensors_.sonar_mm[i]);
            r.cliff_flags = msg.cliff;
            r.heading_rad = msg.heading_cdeg < proto::kFullTurnCdeg
                                ? deg_to_rad(msg.heading_cdeg / 100.0)
                                : std::numeric_limits<double>::quiet_NaN();
            r.motor_pwm = {msg.pwm_left, msg.pwm_right};
            r.state = msg.state;
            r.flags = msg.flags;
            uint8_t payload[proto::Status::kSize];
            proto::encode(msg, payload);
            r.raw_payload.assign(payload, payload + proto::Status::kSize);
            log_->append(r);
          }
        } else if constexpr (std::is_same_v<T, proto::Event>) {
          if (is_estop_event(msg)) {
            ++stats_.estop_events;
            pending_estop_event_ = true;
          }
          if (msg.kind == proto::kEventCliffOn) ++stats_.cliff_events;
          if (msg.kind == proto::kEventWatchdogStop) ++stats_.watchdog_stops;
          if (msg.kind == proto::kEventCommandRefused) ++stats_.refused_commands;
          log_event(
              m.host_stamp_ns, kEventCodeBoard, std::string("board.") + event_kind_name(msg.kind),
              "board_ms " + std::to_string(msg.board_ms) + " detail " + std::to_string(msg.detail) +
                  " value " + std::to_string(msg.value) + " state " + std::to_string(msg.state) +
                  " count " + std::to_string(msg.event_count));
        } else if constexpr (std::is_same_v<T, proto::Hello>) {
          if (msg.board_id == proto::kBoardEncoder) {
            // A HELLO whose clock is behind the last ODOMETRY is a board that restarted.
            if (encoder_hello_seen_ && last_encoder_ms_ && msg.board_ms < *last_encoder_ms_) {
              ++stats_.board_resets;
              odometry_.board_reset();
              encoder_epoch_ns_ = last_encoder_stamp_ns_;
              last_encoder_ms_.reset();
            }
            encoder_hello_seen_ = true;
          }
          log_event(m.host_stamp_ns, kEventCodeHello,
                    std::string("hello.") + board_name(msg.board_id),
                    "fw " + std::to_string(msg.fw_major) + "." + std::to_string(msg.fw_minor) +
                        " reset_flags " + std::to_string(msg.reset_flags) + " board_ms " +
                        std::to_string(msg.board_ms));
        } else if constexpr (std::is_same_v<T, PortEvent>) {
          ++stats_.port_events;
          if (msg.state == PortState::kDown || msg.state == PortState::kClosed) {
            ++stats_.link_down_events;
          }
          log_event(m.host_stamp_ns, kEventCodePort, std::string("link.") + to_string(msg.state),
                    "port " + std::to_string(msg.port) + " board " + board_name(msg.board) + ": " +
                        msg.reason);
        }
      },
      m.msg);
}

const FrameResult& DriveSession::process_frame(const StereoFrame& frame, int64_t now_ns) {
  sensors_.stamp_ns = now_ns;
  sensors_.heading_rad = odometry_.pose().theta_rad;
  sensors_.x_m = odometry_.pose().x_m;
  sensors_.y_m = odometry_.pose().y_m;
  sensors_.estop_event = pending_estop_event_;
  pending_estop_event_ = false;
  if (link_) sensors_.link_up = link_->board_up(proto::kBoardMotion);
  // The previous command was not the policy's own (hold, path, recovery): its bump, blocked-turn
  // and stall timers must not count that time (navigation.hpp).
  sensors_.host_override = stats_.frames > 0 && (last_.source == CommandSource::Operator ||
                                                 last_.decision.action != last_.reactive.action);

  FrameResult& r = last_;
  r.stamp_ns = frame.stamp_ns;
  r.sequence = frame.sequence;
  r.reactive = perception_.process(frame, sensors_);
  r.decision = r.reactive;
  r.source = CommandSource::Reactive;
  r.sensors = sensors_;
  r.timings = perception_.timings();
  r.view = r.reactive.view;
  r.T_world_robot = odometry_.pose();
  r.replanned = false;
  if (map_) {
    using Clock = std::chrono::steady_clock;
    const Clock::time_point t0 = Clock::now();
    update_map(r.T_world_robot);
    if (exploring_ && !held_) explore_step(r.T_world_robot, now_ns);
    if (goal_ && !goal_started_) {
      require_goal_region(r.T_world_robot);
      navigator_->set_goal(*goal_);
      goal_started_ = true;
      goal_ended_ = false;
      goal_start_ns_ = now_ns;
      last_replans_ = 0;
      last_recoveries_ = RecoveryCounts{};
    }
    if (goal_) {
      if (held_) {
        navigator_->restart_progress_timer(now_ns);  // held still on purpose: not stuck
      } else {
        const int plans_before = navigator_->plans();
        // A goal given by the user ends Unreachable only by the confirmed-wall proof (step with
        // the map); an exploration frontier is abandoned on the first failed plan.
        const NavCommand c =
            frontier_goal_ ? navigator_->step(map_->grid(), r.T_world_robot, r.reactive, now_ns)
                           : navigator_->step(*map_, r.T_world_robot, r.reactive, now_ns);
        r.decision = c.decision;
        r.source = c.source;
        r.replanned = navigator_->plans() != plans_before;
        if (r.replanned && log_) {
          log_event(now_ns, kEventCodeGoal, "nav.plan",
                    std::string(to_string(navigator_->plan_status())) + " length_m " +
                        std::to_string(navigator_->path().length_m) + " waypoints " +
                        std::to_string(navigator_->path().waypoints_m.size()));
        }
        account_goal(now_ns);
        const NavStatus st = navigator_->status();
        const bool ended =
            st == NavStatus::Reached || st == NavStatus::Unreachable || st == NavStatus::Failed;
        if (ended && !goal_ended_) {
          goal_ended_ = true;
          log_event(now_ns, kEventCodeGoal, "goal.end",
                    std::string(to_string(st)) + " " + to_string(navigator_->plan_status()));
          if (!frontier_goal_) {
            navigation_end_ = st == NavStatus::Reached       ? "goal_reached"
                              : st == NavStatus::Unreachable ? "goal_unreachable"
                                                             : "goal_failed";
            if (st == NavStatus::Reached) time_to_goal_s_ = (now_ns - goal_start_ns_) * 1e-9;
          }
        }
      }
    }
    if (exploring_ && !held_ && sweep_->active()) {
      // The exploration's turn in place; the reactive layer wins as over a path.
      if (reactive_overrides(r.reactive)) {
        r.decision = r.reactive;
        r.source = CommandSource::Reactive;
      } else {
        const NavCommand c = sweep_->command(r.T_world_robot, now_ns);
        r.decision = c.decision;
        r.source = c.source;
      }
    }
    r.timings.plan_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    r.timings.total_ms += r.timings.plan_ms;
    const double period_s = params_.planning.map_snapshot_period_s;
    if (log_ && period_s > 0.0 && !map_->grid().cells.empty() &&
        (last_snapshot_ns_ == INT64_MIN ||
         static_cast<double>(now_ns - last_snapshot_ns_) * 1e-9 >= period_s)) {
      last_snapshot_ns_ = now_ns;  // after the timing: the log's encoding is not decision work
      log_event(now_ns, kEventCodeMap, "map.snapshot", encode_map_snapshot(map_->grid(), now_ns));
    }
    stats_.plan_ms.push_back(r.timings.plan_ms);
    stats_.replanned.push_back(r.replanned ? 1 : 0);
  }
  r.nav_status = nav_status();
  if (held_) {
    r.decision.action = Action::Stop;
    r.decision.target_heading_rad = wrap_angle(r.T_world_robot.theta_rad);
    r.decision.turn_angle_rad = 0.0;
    r.decision.reduced_speed = false;
    r.source = CommandSource::Operator;
    ++stats_.operator_hold_frames;
  }
  r.reason = r.source == CommandSource::Operator
                 ? "operator_stop (" + hold_reason_ + ") " + describe(r.decision)
             : r.source == CommandSource::Reactive
                 ? describe(r.decision)
                 : std::string(to_string(r.source)) + " " + describe(r.decision);
  if (goal_) {
    if (r.source == CommandSource::Path) ++stats_.path_frames;
    if (r.source == CommandSource::Recovery) ++stats_.recovery_frames;
    if (r.source == CommandSource::Reactive) ++stats_.reactive_override_frames;
  }
  r.command = to_drive_command(r.decision, odometry_.north_theta_rad(), params_.command);
  if (link_) {
    if (r.command != link_->command()) ++stats_.commands_sent;
    link_->set_command(r.command);
  }
  ++stats_.frames;
  ++stats_.decisions[static_cast<int>(r.decision.action)];
  if (r.decision.left_unknown || r.decision.right_unknown) ++stats_.unknown_view_frames;
  if (r.decision.reduced_speed) ++stats_.reduced_speed_frames;
  if (r.decision.reason == Reason::Escape && !r.decision.continuing) ++stats_.escapes;
  stats_.latency_ms.push_back(r.timings.total_ms);

  if (log_) {
    FrameRecord& f = record_;
    f.stamp_ns = frame.stamp_ns;
    f.sequence = frame.sequence;
    f.T_world_robot = r.T_world_robot;
    f.pose_covariance = odometry_.covariance();
    f.decision_code = static_cast<int32_t>(r.decision.action);
    f.decision_name = to_string(r.decision.action);
    f.decision_reason = r.reason;
    for (int i = 0; i < 3; ++i) f.sonar_mm[i] = sonar_mm_for_log(sensors_.sonar_mm[i]);
    f.cliff_flags = (sensors_.cliff_left ? 1u : 0u) | (sensors_.cliff_right ? 2u : 0u);
    const bool images = (stats_.frames - 1) % params_.log_images_every == 0;
    if (images) {
      f.disparity_px16 = perception_.disparity_px16();
      f.left = perception_.rectified_left();
    } else {
      f.disparity_px16 = cv::Mat();
      f.left = cv::Mat();
    }
    if (!log_->append(f)) ++stats_.log_frames_dropped;
  }
  return r;
}

void DriveSession::stop(int64_t now_ns, const std::string& why) {
  if (log_ && map_ && params_.planning.map_snapshot_period_s > 0.0 && !map_->grid().cells.empty()) {
    log_event(now_ns, kEventCodeMap, "map.snapshot", encode_map_snapshot(map_->grid(), now_ns));
  }
  if (link_) {
    DriveCommand c;
    c.action = proto::kActionStop;
    link_->set_command(c, true);
    ++stats_.commands_sent;
  }
  log_event(now_ns, kEventCodeSession, "session.stop", why);
}

}  // namespace svnav
