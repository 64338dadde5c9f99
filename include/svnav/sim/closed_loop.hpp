// One simulated closed-loop drive, scored by the simulator's truth: the assembly of
// `svnav-drive --sim` (Simulator, SimulatedBoards, RobotLink, SimStereoSource, DriveSession and
// DriveLoop in simulated time) with the statistics an evaluation needs (distance, collisions,
// falls, clearance to obstacles, the longest stall, the share of blind image halves).
//
// Tuning and evaluation use disjoint seed ranges (EvaluationSplit); docs/simulation.md says which.
#pragma once

#include <Eigen/Core>

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "svnav/drive.hpp"
#include "svnav/planning.hpp"
#include "svnav/sim/calibrated_rig.hpp"
#include "svnav/sim/simulator.hpp"
#include "svnav/sim/world.hpp"

namespace svnav::sim {

/// The seed ranges that separate tuning from testing (inclusive). Generated-world seeds and
/// simulation seeds (SimParams::seed: noise, slip, the robot's own errors) each have a tuning
/// and an evaluation range; parameters are tuned on the first, targets asserted on the second.
struct EvaluationSplit {
  static constexpr uint64_t kTuningWorldSeedFirst = 1;
  static constexpr uint64_t kTuningWorldSeedLast = 20;
  static constexpr uint64_t kEvaluationWorldSeedFirst = 101;
  static constexpr uint64_t kEvaluationWorldSeedLast = 120;
  static constexpr uint64_t kTuningSimSeedFirst = 1;
  static constexpr uint64_t kTuningSimSeedLast = 3;
  static constexpr uint64_t kEvaluationSimSeedFirst = 101;
  static constexpr uint64_t kEvaluationSimSeedLast = 103;
};

/// The paper's targets for one run (docs/simulation.md): what `--check` asserts.
struct ClosedLoopTargets {
  int max_collisions = 0;               ///< collisions allowed
  int max_falls = 0;                    ///< falls allowed
  double min_distance_m = 15.0;         ///< path length required in a 240 s run
  double reference_duration_s = 240.0;  ///< run length min_distance_m refers to (shorter runs
                                        ///< must cover the same share), > 0
  double max_stall_s = 60.0;            ///< longest stall allowed
};

/// How one closed-loop run is made and measured.
struct ClosedLoopParams {
  SimParams sim;                ///< the robot, its sensors, the seed and the realism profile
  DriveSessionParams session;   ///< perception, policy, command mapping (initial_pose is set to
                                ///< the world's true start)
  double duration_s = 240.0;    ///< simulated run length, s, > 0
  double frame_rate_hz = 10.0;  ///< camera frame rate, Hz, (0, 120]
  double progress_m = 0.5;      ///< a stall is a window in which the rover gets no farther than
                                ///< this from where the window began, m, > 0
  double clearance_resolution_m = 0.01;  ///< grid of the clearance measurement, 0.005..0.05
  /// Decision latency and link timing (duration_ns and frame_period_ns are set from the fields
  /// above). Default: one frame period, as svnav-drive --sim.
  DriveLoopParams loop;
  /// Under Realism::kIdeal drive without decision latency (svnav-drive --realism ideal does).
  bool ideal_without_latency = true;
  /// Cache of the simulated calibrations (calibrate_sim_rig): under kReal the drive uses what
  /// svnav's calibration made of rendered chessboards of this robot's cameras; empty = no cache
  /// (calibrates every run). Default: default_cache_dir(), as svnav-drive.
  std::filesystem::path calibration_cache_dir = default_cache_dir();
  /// Drive to this goal (world metres) instead of wandering; the run ends when the goal is
  /// reached, proven unreachable or the recoveries are exhausted (or at duration_s).
  std::optional<Eigen::Vector2d> goal_m;
  /// Frontier exploration instead of wandering (ends when no reachable frontier is left);
  /// excludes goal_m.
  bool explore = false;

  /// Throws Error naming the first field that breaks its rule (also of nested params).
  void validate() const;
};

/// What one run did (truth from the simulator).
struct ClosedLoopResult {
  std::string world;                ///< World::name
  uint64_t sim_seed = 0;            ///< SimParams::seed
  LoopEnd end = LoopEnd::Duration;  ///< why the loop returned
  double simulated_s = 0.0;         ///< simulated time driven (at most the duration), s
  double wall_s = 0.0;              ///< wall-clock time of the run, s
  int64_t frames = 0;               ///< frames processed
  double distance_m = 0.0;          ///< path length of the robot origin, m
  int collisions = 0;               ///< Simulator::collisions()
  int falls = 0;                    ///< Simulator::falls()
  int wheel_drops = 0;              ///< Simulator::wheel_drops() (near misses at an edge)
  int person_contacts = 0;          ///< times a person who does not give way walked into the rover
  /// Smallest distance between the rover's footprint and a static obstacle (walls, boxes,
  /// cylinders in the body's height range, drop-off edges) over the frames, m; people excluded.
  double min_clearance_m = 0.0;
  double longest_stall_s = 0.0;  ///< longest window without progress_m of progress, s
  /// Share of image halves (two per frame) the drive treated as unknown (too few confident
  /// pixels: Decision::left_unknown / right_unknown), 0..1.
  double blind_fraction = 0.0;
  SimCalibration calibration;  ///< the rig the drive used and its error against the truth
  DriveStats stats;            ///< the session's counters
  uint64_t link_errors = 0;    ///< link error counters summed over the ports
  /// Goal runs and exploration: DriveSession::navigation_end() ("" when it did not end).
  std::string navigation_end;
  bool goal_reached = false;             ///< navigation_end == "goal_reached"
  std::optional<double> time_to_goal_s;  ///< from the first frame to the goal, s
  /// Goal runs: optimal_path() of the goal (status and length; length 0 unless status Ok).
  PlanStatus optimal_status = PlanStatus::NoPath;
  double optimal_path_length_m = 0.0;
  /// Exploration: exploration_coverage() of the online map at the end (0 otherwise).
  double coverage = 0.0;

  /// Whether the run meets `targets` (distance scaled to the run length).
  bool meets(const ClosedLoopTargets& targets) const;
  /// The target it misses first ("2 collisions", "11.2 m < 15 m", ...), or "" when it meets them.
  std::string missed(const ClosedLoopTargets& targets) const;
};

/// The optimal path of a goal in `world`: the drive's planner (planning.navigator.planner) on
/// the true occupancy (obstacles in the rover body's height range, drop-offs and the outside
/// blocked) at the online map's resolution, inflated as the online map is
/// (planning.map.inflation_radius_m()), to within half the goal tolerance as GoalNavigator
/// plans. Throws Error for invalid params.
PlanResult optimal_path(const World& world, const RoverParams& rover,
                        const Eigen::Vector2d& start_m, const Eigen::Vector2d& goal_m,
                        const DrivePlanningParams& planning);

/// The optimal path's status and its length along the waypoints (the any-angle length after
/// line-of-sight shortcuts; the 8-connected cell path is up to 8 % longer), metres (0 unless Ok).
struct OptimalPathLength {
  PlanStatus status = PlanStatus::NoPath;
  double length_m = 0.0;
};
/// optimal_path() reduced to its status and waypoint length.
OptimalPathLength optimal_path_length(const World& world, const RoverParams& rover,
                                      const Eigen::Vector2d& start_m, const Eigen::Vector2d& goal_m,
                                      const DrivePlanningParams& planning);

/// A goal for a goal-navigation benchmark: a cell of the inflated true free space (as
/// optimal_path) whose optimal path cost from `start_m` lies in [min_path_m, min_path_m +
/// 1.5 m], chosen by `seed` among them (deterministic); nullopt when none is that far.
std::optional<Eigen::Vector2d> pick_goal(const World& world, const RoverParams& rover,
                                         const Eigen::Vector2d& start_m,
                                         const DrivePlanningParams& planning, double min_path_m,
                                         uint64_t seed);

/// Cruise speed of `rover` at a FORWARD PWM: top_speed_mps() * pwm / 255 (the motor model is
/// linear in the duty above its dead band), m/s.
double cruise_speed_mps(const RoverParams& rover, int forward_pwm);

/// Fraction of the reachable true free space observed by an online map: reachable = the true
/// free cells (rover body's height range) within the inflation radius of a cell the robot's
/// centre can reach from `start_m` through the inflated true free space; observed = the online
/// grid's cell at the same world position was touched by a sonar reading or a point frame
/// (OccupancyGrid::observed / point_observed). In [0, 1]; 0 for an empty map.
double exploration_coverage(const World& world, const RoverParams& rover,
                            const Eigen::Vector2d& start_m, const svnav::OccupancyGrid& online,
                            double inflation_radius_m);

/// Called after every frame with the simulator (for truth) and the frame's result.
using ClosedLoopFrameCallback = std::function<void(const Simulator&, const FrameResult&)>;

/// Drives `world` for params.duration_s of simulated time as `svnav-drive --sim` does and
/// returns the statistics. Deterministic for a world and params (wall_s aside); independent runs
/// may go in parallel threads. `stop` (may be null) ends the run early when set. Throws Error
/// for invalid params or world.
ClosedLoopResult run_closed_loop(const World& world, const ClosedLoopParams& params,
                                 const std::atomic<bool>* stop = nullptr,
                                 const ClosedLoopFrameCallback& on_frame = {});

/// Longest window [t_i, t_j) in a track (times ascending, s) during which every position stays
/// within `progress_m` of position i; a window still open at the end lasts until `end_s`. 0 for
/// an empty track. Throws Error when the sizes differ or progress_m <= 0.
double longest_stall_s(const std::vector<double>& times_s,
                       const std::vector<Eigen::Vector2d>& positions_m, double progress_m,
                       double end_s);

}  // namespace svnav::sim
