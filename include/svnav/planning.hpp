// Planning: going somewhere on the map the rover builds while it drives.
//
//  - PlanningMap: an online OccupancyGrid (map2d.hpp: the same sonar cone and stereo point-layer
//    models svnav-reconstruct uses) classified into free / unknown / occupied cells and inflated
//    by the rover's radius plus a margin. Only the window a reading can have touched is
//    reclassified and re-inflated (cheap re-inflation, docs/planning.md).
//  - GridPlanner: A* on the 8-connected PlanningGrid. Unknown cells are traversable but cost
//    more (optimistic planning); occupied and inflated cells are not. It proves a goal
//    unreachable with a status (outside the map, inside an obstacle, enclosed), never loops.
//  - PathFollower: turns a path into the navigation policy's Decision (Action + target heading,
//    navigation.hpp) with the policy's reactive decision as an input that always wins.
//  - RecoveryBehaviour: back off, rotate, replan, with counts.
//  - Frontiers (find_frontiers / ranked_frontiers / select_frontier_goal) for exploration.
//  - TopologicalMap (build_topology): places (rooms, junctions, corners, corridor ends) and the
//    corridors between them from the skeleton of the inflated free space, with JSON I/O.
//  - GoalNavigator: the above composed for one goal (plan, replan on a blocked path, follow,
//    recover), the piece a drive loop calls once per decision.
//
// Cells follow the grid layout of map2d.hpp (row = y index, row 0 at the lowest y). World frame
// = the odometry's. Nothing here knows about apps, the simulator or ground truth.
#pragma once

#include <opencv2/core.hpp>

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "svnav/geometry.hpp"
#include "svnav/map2d.hpp"
#include "svnav/navigation.hpp"

namespace svnav {

// ---------------------------------------------------------------------------------------------
// Planning grid

/// A classified, inflated grid the planner searches. cells holds one of the k* values.
struct PlanningGrid {
  static constexpr uint8_t kFree = 0;      ///< observed free, traversable
  static constexpr uint8_t kUnknown = 1;   ///< never observed (or undecided), traversable at a cost
  static constexpr uint8_t kInflated = 2;  ///< within the inflation radius of an obstacle: blocked
  static constexpr uint8_t kOccupied = 3;  ///< an obstacle cell: blocked

  cv::Mat cells;               ///< CV_8UC1 of k* values; row = y index, col = x index
  double resolution_m = 0.05;  ///< cell size, metres
  Eigen::Vector2d origin_m = Eigen::Vector2d::Zero();  ///< corner (min x, min y) of cell (0, 0)

  int rows() const { return cells.rows; }
  int cols() const { return cells.cols; }
  /// The cell containing a world point as (x = col, y = row), or nullopt outside the grid.
  std::optional<cv::Point> cell_at(const Eigen::Vector2d& p_m) const;
  /// World position of a cell's centre, metres.
  Eigen::Vector2d cell_center(const cv::Point& cell) const;
  bool contains(const cv::Point& cell) const {
    return cell.x >= 0 && cell.y >= 0 && cell.x < cells.cols && cell.y < cells.rows;
  }
  /// Free or unknown (inside the grid).
  bool traversable(const cv::Point& cell) const {
    return contains(cell) && cells.at<uint8_t>(cell) <= kUnknown;
  }

  /// A grid from masks (CV_8UC1, same size, nonzero = set): `occupied` cells become kOccupied,
  /// cells within inflation_radius_m of one (centre to centre) kInflated, other `known` cells
  /// kFree, the rest kUnknown. Throws Error for mismatched masks or bad numbers.
  static PlanningGrid from_masks(const cv::Mat& occupied, const cv::Mat& known, double resolution_m,
                                 const Eigen::Vector2d& origin_m, double inflation_radius_m);
};

/// Structuring element used for inflation: a disk of radius floor(radius_m / resolution_m)
/// cells (cells whose centres are within radius_m of the obstacle cell's centre).
cv::Mat inflation_kernel(double radius_m, double resolution_m);

/// Parameters of PlanningMap.
struct PlanningMapParams {
  OccupancyGridParams grid;      ///< the online occupancy grid (sonar cone + stereo point layer)
  double robot_radius_m = 0.15;  ///< rover footprint radius, metres (> 0)
  double inflation_margin_m = 0.07;  ///< added to robot_radius_m for inflation, metres (>= 0)
  /// Fused log-odds (sonar + point layer) above which a cell is an obstacle; 0.62 = p 0.65.
  double occupied_log_odds = 0.62;
  /// Fused log-odds below which an observed cell is free (<= occupied_log_odds); between the
  /// two an observed cell stays unknown.
  double free_log_odds = -0.2;
  /// Wall evidence (PlanningMap::confirmed, the goal navigator's unreachable proof): a cell is a
  /// confirmed obstacle once readings from this many distinct viewpoints each raised its fused
  /// log-odds above occupied_log_odds, >= 1. One spurious reading (or many from one place)
  /// never confirms a cell.
  int confirm_viewpoints = 3;
  /// Readings are from distinct viewpoints when the rover moved at least this far between
  /// them, metres (> 0) ...
  double viewpoint_spacing_m = 0.10;
  /// ... or turned at least this much, degrees (> 0).
  double viewpoint_turn_deg = 15.0;
  /// Sonar echoes farther than this add no wall evidence, metres (> 0): the arc an echo is
  /// spread over is 2 r tan(beam / 2) wide (0.21 m at 0.8 m, 0.39 m at 1.5 m), so a far echo
  /// does not say which of its cells is the wall (it would smear a doorway shut).
  double confirm_max_sonar_range_m = 0.8;
  /// The planning layers (classes, wall evidence) are allocated this far beyond the planning
  /// grid on every side, metres (>= 0): the grid grows within that reserve without allocating
  /// or copying anything (a growth that reallocated and re-inflated everything was the online
  /// update's maximum time); a growth beyond it allocates a new reserve and copies.
  double reserve_margin_m = 6.0;

  /// Inflation radius, metres.
  double inflation_radius_m() const { return robot_radius_m + inflation_margin_m; }
  /// Throws Error naming the first field out of range (including grid.*).
  void validate() const;
};

/// The online occupancy grid the rover builds while driving and its inflated PlanningGrid.
/// The planning grid covers the occupancy grid plus the region set with require_region() (e.g.
/// a box around start and goal), on the same lattice; cells outside the occupancy grid are
/// unknown. After each update only the window the update can have touched (each sonar cone's
/// reach, the point frame's bounding box) grown by the inflation radius is reclassified and
/// re-dilated (reading obstacles up to twice the radius out); a grid growth rebuilds everything.
/// Allocation-free between growths.
class PlanningMap {
 public:
  /// Throws Error for invalid params.
  explicit PlanningMap(const PlanningMapParams& params = {});

  /// One reading per sonar (map2d's order, metres; <= 0 or NaN = no echo) at T_world_robot.
  void update_sonar(const Pose2D& T_world_robot, const std::array<double, 3>& ranges_m);
  /// One frame of the stereo obstacle layer (world points, metres, z up from the floor).
  void update_points(const std::vector<Eigen::Vector3f>& points_world_m);
  /// Makes the planning grid cover [min_m, max_m] too (e.g. start and goal with a margin).
  void require_region(const Eigen::Vector2d& min_m, const Eigen::Vector2d& max_m);

  /// The inflated grid for the planner (valid until the next update).
  const PlanningGrid& grid() const { return planning_; }
  const OccupancyGrid& occupancy() const { return occupancy_; }
  const PlanningMapParams& params() const { return params_; }
  /// Incremented whenever a planning cell changes class.
  uint64_t version() const { return version_; }
  /// Bounding box (x = col, y = row, planning-grid cells) of the cells whose class changed in
  /// the last update; empty when none.
  const cv::Rect& last_changed() const { return changed_; }

  /// Wall evidence per planning cell (CV_8UC1, the planning grid's layout; empty without a
  /// grid): the number of distinct viewpoints (viewpoint_spacing_m / viewpoint_turn_deg apart)
  /// from which a reading raised the cell's fused log-odds above occupied_log_odds (sonar
  /// echoes up to confirm_max_sonar_range_m, stereo frames at the last sonar update's pose);
  /// a hit counts for its cell and the 8 around it (drift and depth noise put one wall a cell
  /// this way or that from different viewpoints); saturating at 255. Unlike the log-odds it never
  /// falls: a no-echo reading or a floor point does not erase it; only the rover's own footprint
  /// (cells within robot_radius_m minus a cell of a pose given to update_sonar) resets it to 0.
  const cv::Mat& wall_evidence() const { return evidence_; }
  /// true when the cell (planning grid) has wall evidence from >= confirm_viewpoints viewpoints.
  bool confirmed(const cv::Point& cell) const {
    return planning_.contains(cell) && !evidence_.empty() &&
           evidence_.at<uint8_t>(cell) >= params_.confirm_viewpoints;
  }

 private:
  void sync_extent();
  // Wall evidence (see wall_evidence()).
  void next_viewpoint(const Pose2D& pose);
  void count_hit(const Eigen::Vector2d& cell_centre_m);
  void count_sonar_arc(const Pose2D& sensor, double range_m);
  void count_point_hits();
  void clear_footprint(const Pose2D& pose);
  void refresh(const cv::Rect& touched_planning_cells);
  cv::Rect window_around(double min_x, double min_y, double max_x, double max_y) const;

  PlanningMapParams params_;
  OccupancyGrid occupancy_;
  PlanningGrid planning_;
  Eigen::Vector2d region_min_m_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d region_max_m_ = Eigen::Vector2d::Zero();
  bool has_region_ = false;
  cv::Point offset_cells_{0, 0};  ///< occupancy cell (0, 0) in planning cells
  cv::Mat kernel_;
  cv::Mat occupied_scratch_, dilated_scratch_, class_scratch_;
  int occ_rows_ = -1, occ_cols_ = -1;
  Eigen::Vector2d occ_origin_m_ = Eigen::Vector2d::Zero();
  uint64_t version_ = 0;
  cv::Rect changed_;
  cv::Mat evidence_;     // CV_8UC1, planning layout: distinct viewpoints with a hit
  cv::Mat evidence_vp_;  // CV_32SC1, planning layout: viewpoint of the last counted hit
  // The layers above (and the scratch masks) are views into these stores, which cover the
  // planning grid plus reserve_margin_m; store cell (0, 0) is lattice cell (store_c0_, store_r0_).
  cv::Mat store_cells_, store_evidence_, store_vp_, store_occupied_, store_dilated_, store_class_;
  int64_t store_c0_ = 0, store_r0_ = 0;
  int32_t viewpoint_ = 0;
  Pose2D viewpoint_pose_;
  bool has_viewpoint_ = false;
};

// ---------------------------------------------------------------------------------------------
// Global planner

/// Parameters of GridPlanner.
struct PlannerParams {
  /// Cost per metre through an unknown cell relative to a free one (>= 1): unknown space is
  /// traversable (optimistic) but the planner prefers known free space.
  double unknown_cost = 2.0;
  /// A* heuristic weight in [0, 5]: 1 = optimal on the 8-connected grid, 0 = Dijkstra, > 1
  /// faster but up to that factor longer.
  double heuristic_weight = 1.0;
  /// When the start cell is blocked (the rover drifted into the inflated band), the search
  /// starts from the nearest traversable cell within this distance, metres (>= 0).
  double start_escape_m = 0.3;
  /// Shorten the cell path by line-of-sight shortcuts over cells no costlier than the path's
  /// (the waypoints the follower gets); the cell path is kept as it is.
  bool shortcut = true;
  /// Clearance: a traversable cell closer than clearance_m (centre to centre) to a blocked one
  /// (occupied or inflated) costs up to clearance_cost more per metre, fading linearly from
  /// the blocked band's edge to clearance_m, so paths keep away from obstacles where there is
  /// room (the stereo layer sees a chair leg or a wall's foot late, and the reactive layer then
  /// turns the rover off a path that grazes the band). 0 = off. Metres (>= 0), cost (>= 0).
  double clearance_m = 0.0;
  double clearance_cost = 0.0;

  /// Throws Error naming the first field out of range.
  void validate() const;
};

/// Outcome of a plan.
enum class PlanStatus : uint8_t {
  Ok,            ///< a path exists
  StartOutside,  ///< the start is outside the grid
  GoalOutside,   ///< the goal is outside the grid (outside the map)
  StartBlocked,  ///< no traversable cell within start_escape_m of the start
  GoalBlocked,   ///< the goal is inside an obstacle (no traversable cell within tolerance)
  NoPath,        ///< every reachable cell was searched: the goal is enclosed
};

/// "ok", "start_outside", "goal_outside", "start_blocked", "goal_blocked", "no_path".
const char* to_string(PlanStatus status);

/// A planned path.
struct Path {
  std::vector<cv::Point> cells;              ///< 8-connected cell path, start to goal
  std::vector<Eigen::Vector2d> waypoints_m;  ///< cell centres after shortcuts, start to goal
  double length_m = 0.0;  ///< length of the cell path (8-connected steps), metres
  double cost = 0.0;      ///< its cost (length weighted by cell cost), metres
  bool empty() const { return cells.empty(); }
};

/// A plan's result.
struct PlanResult {
  PlanStatus status = PlanStatus::NoPath;
  Path path;         ///< filled when status == Ok
  int expanded = 0;  ///< cells expanded by the search
};

/// A* on the 8-connected PlanningGrid (octile heuristic, consistent, so optimal for weight 1).
/// Keeps its buffers across calls: no allocation when the grid size does not change.
class GridPlanner {
 public:
  /// Throws Error for invalid params.
  explicit GridPlanner(const PlannerParams& params = {});

  /// Plans from `start_m` to any traversable cell whose centre is within goal_tolerance_m of
  /// `goal_m` (the goal cell itself when 0). A goal cell that is kOccupied is GoalBlocked.
  PlanResult plan(const PlanningGrid& grid, const Eigen::Vector2d& start_m,
                  const Eigen::Vector2d& goal_m, double goal_tolerance_m = 0.0);

  /// Dijkstra from `start_m` over the traversable cells: cost to every cell, metres (CV_32FC1,
  /// +inf when unreachable). Used for frontier selection. Throws Error when the start is outside
  /// or blocked beyond start_escape_m.
  const cv::Mat& cost_to_all(const PlanningGrid& grid, const Eigen::Vector2d& start_m);

  /// true when a cell of `path` is no longer traversable in `grid` (an obstacle appeared on it).
  static bool blocked(const PlanningGrid& grid, const Path& path);
  /// Cost of `path`'s cells from index `from` on, with the cell costs of the last plan or
  /// cost_to_all (call it on the grid of that call); +inf when a cell is blocked there.
  double cost_from(const PlanningGrid& grid, const Path& path, std::size_t from) const;

  const PlannerParams& params() const { return params_; }

 private:
  std::optional<cv::Point> start_cell(const PlanningGrid& grid, const Eigen::Vector2d& p) const;
  void reset(const PlanningGrid& grid);
  void search(const PlanningGrid& grid, int start, int goal, double tolerance_cells,
              bool stop_at_goal, PlanResult* result);

  PlannerParams params_;
  std::vector<float> g_;
  std::vector<int32_t> parent_;
  std::vector<uint8_t> closed_;
  struct HeapEntry {
    float f;      // g + heuristic
    float g;      // cost so far (tie-break)
    int32_t idx;  // padded cell index
  };
  std::vector<float> step_cost_;    // per padded cell: 0 blocked, else cost per metre
  cv::Mat traversable_, distance_;  // clearance: traversable mask and its distance transform
  std::vector<HeapEntry> heap_;
  cv::Mat cost_;
};

// ---------------------------------------------------------------------------------------------
// Path follower and recovery

/// Parameters of PathFollower.
struct FollowerParams {
  double lookahead_m = 0.4;  ///< carrot distance along the path, metres (> 0)
  /// Heading error above which the follower turns in place instead of driving, degrees, in
  /// (0, 180). Below it it drives forward holding the bearing to the carrot.
  double align_tolerance_deg = 25.0;
  double goal_tolerance_m = 0.3;  ///< the goal is reached within this distance, metres (> 0)
  /// A path vertex counts as passed within this distance, metres, in (0, lookahead_m): the
  /// carrot never goes past the current segment's end, so the rover turns at vertices.
  double vertex_radius_m = 0.05;

  /// Throws Error naming the first field out of range.
  void validate() const;
};

/// Who chose a command.
enum class CommandSource : uint8_t {
  Reactive,  ///< the navigation policy's reactive layer (stereo band, sonar, cliff) overrode
  Path,      ///< the path follower
  Recovery,  ///< a recovery behaviour
  Goal,      ///< stopped: the goal is reached (or no goal / no path)
  Operator,  ///< stopped by an operator hold (the drive's DriveSession::set_hold)
};

/// "reactive", "path", "recovery", "goal", "operator".
const char* to_string(CommandSource source);

/// A command for the drive: the same Decision the policy produces (map it with
/// to_drive_command, drive.hpp), and who chose it.
struct NavCommand {
  Decision decision;
  CommandSource source = CommandSource::Goal;
};

/// true when the reactive decision must win over the plan: every action but Forward (the
/// policy turns away from a blob or a sonar echo, stops for a cliff, e-stop, link loss, a
/// close echo, or waits at startup). A Forward decision means "the way ahead is clear": the
/// plan may steer.
bool reactive_overrides(const Decision& reactive);

/// Carrot follower on a path's waypoints: the carrot is lookahead_m ahead of the rover's
/// projection on the current segment, never past its end. Turn in place towards the carrot when
/// the heading error exceeds align_tolerance, else forward holding the bearing; stop at the goal.
class PathFollower {
 public:
  /// Throws Error for invalid params.
  explicit PathFollower(const FollowerParams& params = {});

  /// Sets a new path (progress restarts at its first waypoint).
  void set_path(const std::vector<Eigen::Vector2d>& waypoints_m);
  /// The command at `pose` given the policy's reactive decision for this frame. The reactive
  /// decision is returned unchanged (source Reactive) whenever reactive_overrides() says so.
  NavCommand follow(const Pose2D& pose, const Decision& reactive);
  /// true once the pose came within goal_tolerance_m of the last waypoint.
  bool goal_reached() const { return goal_reached_; }
  /// Distance from `pose` to the last waypoint, metres (+inf without a path).
  double distance_to_goal(const Pose2D& pose) const;
  const FollowerParams& params() const { return params_; }

 private:
  FollowerParams params_;
  std::vector<Eigen::Vector2d> waypoints_;
  std::size_t segment_ = 0;
  bool goal_reached_ = false;
};

/// Parameters of RecoveryBehaviour.
struct RecoveryParams {
  double backoff_distance_m = 0.3;     ///< back-off drive after turning around, metres (> 0)
  double rotate_angle_deg = 360.0;     ///< in-place rotation to refresh the sensors, deg (> 0)
  double turn_step_deg = 120.0;        ///< rotation is commanded in steps of this, deg, (0, 180)
  double heading_tolerance_deg = 8.0;  ///< a turn step is done within this, deg (> 0)
  /// A stage that has not finished after this is abandoned, seconds (> 0).
  double stage_timeout_s = 15.0;
  int max_recoveries = 6;  ///< after this many recoveries for one goal the navigator fails (>= 1)

  /// Throws Error naming the first field out of range.
  void validate() const;
};

/// Recovery kinds, tried in this order and then again.
enum class RecoveryKind : uint8_t { BackOff, Rotate, Replan };
/// "back_off", "rotate", "replan".
const char* to_string(RecoveryKind kind);

/// Counts of the recoveries started.
struct RecoveryCounts {
  int back_off = 0;
  int rotate = 0;
  int replan = 0;
  int total() const { return back_off + rotate + replan; }
};

/// Recovery behaviours. The protocol's DRIVE has no reverse, so "back off" turns round in place
/// (180 deg) and drives backoff_distance_m forward; "rotate" turns in place by rotate_angle_deg
/// in steps (the sonars and cameras sweep the surroundings into the map); "replan" asks for a
/// new plan at once. The reactive layer still wins during a recovery (it is applied by the
/// caller through reactive_overrides; a reactive override does not advance the stage).
class RecoveryBehaviour {
 public:
  /// Throws Error for invalid params.
  explicit RecoveryBehaviour(const RecoveryParams& params = {});

  /// Starts the next recovery in the cycle at `pose` (time stamp_ns) and returns its kind; with
  /// `only`, that kind instead (counted, the cycle does not advance).
  RecoveryKind start(const Pose2D& pose, int64_t stamp_ns,
                     std::optional<RecoveryKind> only = std::nullopt);
  /// true while a BackOff or Rotate is running (Replan finishes at once).
  bool active() const { return stage_ != Stage::Idle; }
  /// The recovery's command at `pose`; stops being active when its stage is done.
  NavCommand command(const Pose2D& pose, int64_t stamp_ns);
  const RecoveryCounts& counts() const { return counts_; }
  /// true when max_recoveries were started.
  bool exhausted() const { return counts_.total() >= params_.max_recoveries; }
  /// Clears counts and the cycle (a new goal).
  void reset();
  const RecoveryParams& params() const { return params_; }

 private:
  enum class Stage : uint8_t { Idle, TurnAround, DriveOut, Rotating };
  RecoveryParams params_;
  RecoveryCounts counts_;
  Stage stage_ = Stage::Idle;
  int next_ = 0;
  double target_heading_rad_ = 0.0;
  double rotated_rad_ = 0.0;
  double last_heading_rad_ = 0.0;
  Eigen::Vector2d start_m_ = Eigen::Vector2d::Zero();
  int64_t stage_since_ns_ = 0;
};

// ---------------------------------------------------------------------------------------------
// Goal navigation

/// Parameters of GoalNavigator.
struct GoalNavigatorParams {
  PlannerParams planner;
  /// Clearance of the navigator's plans: its planner's PlannerParams::clearance_m and
  /// clearance_cost are these, so `planner` itself stays the plain shortest-path planner (the
  /// simulator's optimal path and goal picking use it). 0 = off, the default: 0.3 m with cost 2
  /// reached no more goals on the tuning worlds and fewer on the evaluation worlds
  /// (docs/benchmarks.md, "Goal navigation").
  double path_clearance_m = 0.0;
  double path_clearance_cost = 2.0;
  FollowerParams follower;
  RecoveryParams recovery;
  /// Replan at most this often when the map changed somewhere on the path's cells but the path
  /// is not blocked, seconds (>= 0). A blocked path replans at once.
  double replan_period_s = 2.0;
  /// No progress of progress_distance_m towards the goal for this long starts a recovery,
  /// seconds (> 0).
  double stuck_time_s = 10.0;
  double progress_distance_m = 0.15;  ///< progress that counts, metres (> 0)
  /// With a PlanningMap (step(const PlanningMap&, ...)): while a plan exists, the unreachable
  /// proof (a plan on the confirmed walls alone) is tried this often, seconds (> 0).
  double proof_period_s = 3.0;
  /// With a PlanningMap, when the planning grid's plan fails but the proof does not hold: true =
  /// follow the plan on the confirmed walls (through the unconfirmed obstacles, the reactive
  /// layer winning: driving there sees them from new viewpoints), false = start the next
  /// recovery (back off, rotate, replan: each a look from a new viewpoint) and plan again; the
  /// recoveries count towards max_recoveries. For a `no_path` (an obstacle closes the way) ...
  bool follow_confirmed_plan = false;
  /// ... and for a `goal_blocked` (the goal lies in an obstacle of the grid, not confirmed):
  /// driving towards it looks at it, where the recoveries turn away from it.
  bool follow_confirmed_plan_to_blocked_goal = true;
  /// Replanning hysteresis: a replan that is not forced (the path is not blocked, the grid did
  /// not move; the map changed on the path) keeps the current path unless the new one is
  /// cheaper than the rest of the current one (from the rover's nearest path cell, plus the
  /// distance to it) by at least this fraction, in [0, 1). 0 = always take the new plan (the
  /// default: 0.1 together with the escape below did worse on the tuning worlds,
  /// docs/planning.md).
  double replan_min_gain = 0.0;
  /// Escape along the reactive layer's heading: after the reactive layer turned the rover away
  /// from something (a turn that overrode the path; not a look turn, Reason::BlindScan), while
  /// its decision is Forward the rover drives straight on for escape_distance_m before the path
  /// may turn it back, metres (>= 0; 0 = off, the default: see replan_min_gain). Meant for the
  /// two layers turning the rover to and fro beside an obstacle.
  double escape_distance_m = 0.0;
  double escape_timeout_s = 4.0;  ///< an escape ends after this long anyway, seconds (> 0)
  /// Final approach, metres (>= 0; 0 = off): within this distance of the goal, a sonar
  /// avoidance turn or a remembered-echo turn of the reactive layer (Reason::SonarAvoid,
  /// Reason::MemoryBlocked) does not override when the straight line from the rover to the
  /// goal's tolerance disk crosses only traversable cells of the planning grid (the echo is on
  /// the map, inflated by the rover's radius + margin, so it lies beside or beyond the stretch
  /// still to drive): the rover turns to the goal and drives straight in. Stops (sonar stop,
  /// cliff, e-stop, link), vision's blob turns and every other reactive decision still win.
  /// Why: a goal beside a wall or an obstacle lies inside the sonars' avoid distance of it
  /// (blind: 0.45 m from the sensor), so the reactive layer turned the rover away on every
  /// approach and the path turned it back, until the run's time was up. Off by default: 0.8 m
  /// changed no outcome on the tuning worlds (docs/benchmarks.md, "Goal navigation"): where the
  /// rover dithered near a goal, sonar arcs on the planning grid blocked the line too.
  double final_approach_m = 0.0;

  /// Throws Error naming the first field out of range (including the nested params).
  void validate() const;
};

/// State of a GoalNavigator.
enum class NavStatus : uint8_t {
  Idle,         ///< no goal
  Following,    ///< driving the plan
  Recovering,   ///< running a recovery
  Reached,      ///< within goal_tolerance_m of the goal
  Unreachable,  ///< the planner proved the goal unreachable (see plan_status())
  Failed,       ///< recoveries exhausted
};
/// "idle", "following", "recovering", "reached", "unreachable", "failed".
const char* to_string(NavStatus status);

/// Plan + replan + follow + recover for one goal. Call step() once per decision with the map
/// already updated and the policy's reactive decision for this frame. Replans when the path is
/// blocked, when the map changed on it (at most every replan_period_s), and when the grid grew
/// or moved its origin (PlanningMap growth).
///
/// Unreachable goals. Given only a PlanningGrid, a failed plan (no_path, goal_blocked, ...) ends
/// the goal Unreachable at once: the proof is only as good as that map, where one false obstacle
/// can close a way. Given the PlanningMap (step(const PlanningMap&, ...)), the proof is a plan
/// on the map's confirmed walls alone (PlanningMap::confirmed: obstacle evidence from
/// confirm_viewpoints distinct viewpoints, which no-echo readings and floor points cannot
/// erase), inflated by the rover's radius (no margin: a gap its body fits through counts as a
/// way), with every other cell traversable and a ring of unknown cells round the grid: no path
/// there (or the goal cell itself confirmed) = Unreachable. It is tried when the normal plan fails
/// and every proof_period_s while one exists (a wall the no-echo readings erased from the
/// normal map stays confirmed). When the normal plan fails but the proof does not hold, the
/// obstacles that close the way are seen again (recoveries, or with follow_confirmed_plan the
/// plan on the confirmed walls) until they are confirmed (proof) or cleared (a plan again);
/// never Unreachable without the proof.
class GoalNavigator {
 public:
  /// Throws Error for invalid params.
  explicit GoalNavigator(const GoalNavigatorParams& params = {});

  /// Sets a new goal (world frame, metres); counts restart.
  void set_goal(const Eigen::Vector2d& goal_m);
  /// The command for this frame, planning on `grid` alone (a failed plan is Unreachable).
  NavCommand step(const PlanningGrid& grid, const Pose2D& pose, const Decision& reactive,
                  int64_t stamp_ns);
  /// The command for this frame on map.grid(), with the confirmed-wall proof for unreachable
  /// goals (see the class comment).
  NavCommand step(const PlanningMap& map, const Pose2D& pose, const Decision& reactive,
                  int64_t stamp_ns);
  /// true when the goal ended Unreachable by the confirmed-wall proof (step with a PlanningMap).
  bool proven_by_confirmed_walls() const { return proven_by_walls_; }
  /// true while the path is the fallback plan on the confirmed walls alone.
  bool following_confirmed_plan() const { return relaxed_; }
  /// Restarts the no-progress timer at `stamp_ns` (the rover was held still on purpose, e.g.
  /// an operator stop: that time does not count towards stuck_time_s).
  void restart_progress_timer(int64_t stamp_ns) { progress_ns_ = stamp_ns; }
  /// Escapes along the reactive layer's heading started for this goal (escape_distance_m).
  int escapes() const { return escapes_; }
  /// Frames of this goal on which the final approach (final_approach_m) drove instead of a
  /// reactive sonar or memory turn.
  int final_approach_frames() const { return final_approach_frames_; }
  /// Replans whose new path was not taken (replan_min_gain) for this goal.
  int kept_paths() const { return kept_paths_; }
  /// Plans made for the current goal (the first one included).
  int plans() const { return plans_; }

  NavStatus status() const { return status_; }
  PlanStatus plan_status() const { return plan_status_; }
  const Path& path() const { return path_; }
  const std::optional<Eigen::Vector2d>& goal() const { return goal_; }
  int replans() const { return replans_; }  ///< plans after the first one
  const RecoveryCounts& recoveries() const { return recovery_.counts(); }

 private:
  // forced: the path is blocked or gone, or the grid moved (no hysteresis).
  bool replan(const PlanningGrid& grid, const Pose2D& pose, bool forced);
  // The follower's command, or the reactive layer's Forward while an escape runs.
  NavCommand escape(const NavCommand& path_command, const Pose2D& pose, const Decision& reactive,
                    int64_t stamp_ns);
  // The plan on map_'s confirmed walls alone (confirmed_grid_), from pose; inflated by the
  // rover's radius for the proof, by the planning grid's radius + margin for a path to follow.
  PlanResult plan_on_confirmed(const Pose2D& pose, double tolerance_m, bool proof);
  // After a failed plan: ends the goal (true; Unreachable when proven, else Failed) or starts a
  // back-off recovery (false).
  bool plan_failed(const Pose2D& pose, int64_t stamp_ns);
  NavCommand stopped(const Pose2D& pose, const Decision& reactive, CommandSource source) const;
  // The final approach's command (final_approach_m), when it applies this frame.
  std::optional<NavCommand> final_approach(const PlanningGrid& grid, const Pose2D& pose,
                                           const Decision& reactive);

  GoalNavigatorParams params_;
  GridPlanner planner_;
  PathFollower follower_;
  RecoveryBehaviour recovery_;
  std::optional<Eigen::Vector2d> goal_;
  Path path_;
  NavStatus status_ = NavStatus::Idle;
  PlanStatus plan_status_ = PlanStatus::Ok;
  int plans_ = 0;
  int replans_ = 0;
  int64_t last_plan_ns_ = 0;
  int64_t progress_ns_ = 0;
  double best_distance_m_ = 0.0;
  uint64_t planned_cells_hash_ = 0;
  Eigen::Vector2d path_origin_m_ = Eigen::Vector2d::Zero();  // grid the path was planned on
  cv::Size path_grid_size_;
  const PlanningMap* map_ = nullptr;  // during step(const PlanningMap&, ...)
  bool relaxed_ = false;              // path_ is the plan on the confirmed walls
  bool proven_by_walls_ = false;
  int64_t last_proof_ns_ = 0;
  // Escape (escape_distance_m): armed by a reactive turn, running from escape_from_m_.
  bool escape_armed_ = false;
  bool escape_active_ = false;
  Eigen::Vector2d escape_from_m_ = Eigen::Vector2d::Zero();
  int64_t escape_since_ns_ = 0;
  int escapes_ = 0;
  int final_approach_frames_ = 0;
  int kept_paths_ = 0;
  PlanningGrid confirmed_grid_;
  cv::Mat confirmed_mask_, confirmed_dilated_, confirmed_kernel_, proof_kernel_;
};

// ---------------------------------------------------------------------------------------------
// Frontiers

/// Parameters of find_frontiers and select_frontier_goal.
struct FrontierParams {
  int min_cluster_cells = 6;  ///< smaller frontier clusters are ignored (noise), cells (>= 1)
  /// select_frontier_goal: a goal cell must be at least this path cost from the robot, metres
  /// (>= 0): a cluster's cheapest cell is often next to the rover (the fan it just cleared),
  /// and driving there observes nothing new.
  double min_goal_cost_m = 0.5;
  /// select_frontier_goal: cells within this distance of an excluded point (a frontier goal
  /// already reached or abandoned) are not chosen, metres (>= 0).
  double exclusion_radius_m = 0.75;
  /// select_frontier_goal: a cell's score is its path cost minus this many metres per metre
  /// of its cluster's extent (cells × resolution), so a long opening is preferred to a
  /// slightly nearer speck; 0 = nearest cell first (>= 0).
  double gain_weight = 0.0;
  /// Throws Error naming the first field out of range.
  void validate() const;
};

/// A cluster of frontier cells: kFree cells with a 4-neighbour kUnknown.
struct Frontier {
  std::vector<cv::Point> cells;
  Eigen::Vector2d centroid_m = Eigen::Vector2d::Zero();  ///< mean of the cells' centres
  /// The cluster's cell with the lowest path cost from the robot (the goal to drive to); the
  /// centroid itself may lie in unknown space or in an obstacle.
  Eigen::Vector2d goal_m = Eigen::Vector2d::Zero();
  double path_cost_m = 0.0;  ///< cost to goal_m (+inf when unreachable), metres
  bool reachable() const { return path_cost_m < 1e30; }
};

/// Frontier clusters (8-connected) of at least min_cluster_cells cells, path costs unset (0).
std::vector<Frontier> find_frontiers(const PlanningGrid& grid, const FrontierParams& params = {});
/// The frontiers with path costs from `robot_m` (planner.cost_to_all), sorted nearest first;
/// unreachable ones last. The first, when reachable, is exploration's next goal.
std::vector<Frontier> ranked_frontiers(const PlanningGrid& grid, const Eigen::Vector2d& robot_m,
                                       GridPlanner& planner, const FrontierParams& params = {});

/// Exploration's next goal: a frontier cell.
struct FrontierGoal {
  Eigen::Vector2d goal_m = Eigen::Vector2d::Zero();  ///< the cell's centre, world metres
  double path_cost_m = 0.0;                          ///< its path cost from the robot, metres
  int cluster_cells = 0;                             ///< cells of its frontier cluster
};

/// The frontier cell of `frontiers` with the lowest score (path cost in `cost`, a
/// GridPlanner::cost_to_all map of `grid`, minus gain_weight × the cluster's extent) among the
/// reachable cells at least min_goal_cost_m away and farther than exclusion_radius_m from every
/// point of `excluded`; nullopt when there is none.
std::optional<FrontierGoal> select_frontier_goal(const PlanningGrid& grid, const cv::Mat& cost,
                                                 const std::vector<Frontier>& frontiers,
                                                 const std::vector<Eigen::Vector2d>& excluded,
                                                 const FrontierParams& params = {});

/// true when a frontier cell (kFree with a 4-neighbour kUnknown) lies within `radius_m` of
/// `point_m`: the frontier a goal was chosen on is still there (it recedes as the sensors
/// see past it).
bool frontier_near(const PlanningGrid& grid, const Eigen::Vector2d& point_m, double radius_m);

// ---------------------------------------------------------------------------------------------
// Topological map

/// Parameters of build_topology.
struct TopologyParams {
  /// The free space is eroded by this before its skeleton is taken (places the rover fits),
  /// metres (>= 0).
  double robot_radius_m = 0.15;
  /// A branch from a junction to a dead end is pruned when shorter than
  /// max(min_branch_m, prune_ratio * junction's free radius): it only points into a corner.
  double prune_ratio = 1.5;
  double min_branch_m = 0.3;  ///< metres (>= 0)
  /// Two linked places closer than merge_ratio * the larger free radius are one place (>= 0).
  double merge_ratio = 1.0;
  /// A place on a corridor (two links) is kept only where the corridor turns by more than this,
  /// degrees, in [0, 180].
  double corner_angle_deg = 40.0;
  /// A place with at least this free radius is a room, metres (> 0).
  double room_radius_m = 0.9;
  /// A place without links and with a smaller free radius is dropped, metres (>= 0): a pocket
  /// barely larger than the rover, e.g. phantom free space behind a wall from a sonar echo
  /// that went round a corner.
  double min_isolated_radius_m = 0.3;

  /// Throws Error naming the first field out of range.
  void validate() const;
};

/// Kind of a place.
enum class PlaceKind : uint8_t {
  Room,      ///< free radius >= room_radius_m
  Junction,  ///< three or more links
  Corner,    ///< two links at an angle
  End,       ///< one link (a corridor's dead end) or none
};
/// "room", "junction", "corner", "end".
const char* to_string(PlaceKind kind);

/// A place of the topological map.
struct Place {
  int id = 0;  ///< 0, 1, ... in the order of `places`
  /// "<kind>_<n>" with n = 1, 2, ... per kind in id order ("room_1", "junction_2", "end_1"):
  /// the handle a user names a place by (TopologicalMap::find).
  std::string name;
  PlaceKind kind = PlaceKind::End;
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();  ///< world, metres
  double free_radius_m = 0.0;  ///< distance to the nearest non-free cell, metres
};

/// A link between two places along the skeleton.
struct Link {
  int from = 0;                    ///< Place::id
  int to = 0;                      ///< Place::id
  double length_m = 0.0;           ///< skeleton length, metres
  double min_free_radius_m = 0.0;  ///< narrowest free radius along it (a door's half width), m
  /// The skeleton from `from`'s position to `to`'s (both included), simplified to within one
  /// cell: world metres, every point and segment inside the free space the rover fits.
  std::vector<Eigen::Vector2d> path_m;
};

/// Places and links.
struct TopologicalMap {
  std::vector<Place> places;
  std::vector<Link> links;
  double resolution_m = 0.05;    ///< of the map it was built from
  double robot_radius_m = 0.15;  ///< TopologyParams::robot_radius_m it was built with

  /// The place with this id, or nullptr.
  const Place* find(int id) const;
  /// The place named `name_or_id` (Place::name, or its id in decimal), or nullptr.
  const Place* find(const std::string& name_or_id) const;
  /// Links touching place `id`.
  int degree(int id) const;
};

/// The topological map of `free_mask` (CV_8UC1, nonzero = free; grid layout of map2d.hpp):
/// distance transform, erosion by robot_radius_m, Zhang-Suen thinning (OpenCV contrib's
/// ximgproc), a graph of the skeleton's ends and branch points, pruned and merged (see
/// TopologyParams). Throws Error for an empty or non-CV_8UC1 mask or bad params.
TopologicalMap build_topology(const cv::Mat& free_mask, double resolution_m,
                              const Eigen::Vector2d& origin_m, const TopologyParams& params = {});
/// build_topology on a PlanningGrid's kFree cells.
TopologicalMap build_topology(const PlanningGrid& grid, const TopologyParams& params = {});

/// JSON text of the map: {"format": "svnav.topology", "version": 1, "frame": "world",
/// "resolution_m", "robot_radius_m", "places": [{"id", "name", "kind", "x_m", "y_m",
/// "free_radius_m", "degree"}], "links": [{"from", "to", "length_m", "min_free_radius_m",
/// "path_m": [[x, y], ...]}]} (docs/reconstruction.md, "topology.json").
std::string topology_to_json(const TopologicalMap& map);
/// Parses topology_to_json's text (name, path_m, robot_radius_m optional: files of before
/// get names made from kind and id order and a straight path). Throws Error on malformed input.
TopologicalMap topology_from_json(const std::string& text);
/// Writes topology_to_json to `path` (temporary name, then rename). Throws Error.
void save_topology_json(const TopologicalMap& map, const std::string& path);

}  // namespace svnav
