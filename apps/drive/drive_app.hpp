// svnav-drive internals shared by its source files (not part of the library API).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "serve.hpp"
#include "svnav/drive.hpp"
#include "svnav/drive_run.hpp"
#include "svnav/sim/sim.hpp"

#include <Eigen/Core>

namespace svnav::drive_app {

/// Everything the command line sets.
struct Options {
  // modes
  bool sim = false;
  bool firmware_sim = false;
  std::string world;   ///< --sim / --firmware-sim argument ("" = default world)
  std::string camera;  ///< "L,R" webcam devices
  std::string calib;   ///< rig file (real cameras, replay)
  std::string serial;  ///< "A,B" serial ports
  std::string replay;  ///< "L,R" video files or image sequences
  double replay_fps = 30.0;
  bool dry_run = false;
  // run
  double duration_s = 240.0;
  std::string log_dir;
  std::string annotate_dir;
  std::string annotate_video;
  int annotate_every = 1;
  std::string summary_path;
  double status_period_s = 1.0;
  bool quiet = false;
  ServeOptions serve;  ///< --serve, --serve-token, --serve-max-clients (live view)
  // simulation
  uint64_t seed = 1;
  double sim_frame_rate_hz = 10.0;
  std::string realism = "real";  ///< --realism: sim::parse_realism
  std::string latency;           ///< --latency: "" (profile default), none, measured or ms
  std::string calib_cache;       ///< --calib-cache ("" = sim::default_cache_dir())
  // goals
  bool goal_given = false;  ///< --goal was on the command line (with or without a value)
  std::string goal;      ///< --goal value: "X,Y" (metres), a place NAME, or "" = the world file's
  std::string topology;  ///< --topology: topology.json whose places --goal NAME names
  double goal_tolerance_m = 0.3;
  bool explore = false;
  // robot
  int baud = 115200;
  DriveSessionParams session;
  std::vector<std::string> command_line;
};

/// Everything of one run, whatever the mode.
struct Run {
  std::string mode;  ///< sim, firmware-sim, camera or replay
  std::unique_ptr<sim::Simulator> sim;
  std::unique_ptr<sim::RobotBackend> robot;
  std::unique_ptr<StereoSource> source;
  std::unique_ptr<RobotLink> link;
  std::unique_ptr<DriveClock> clock;
  StereoRig rig;
  std::string backend_description;
  sim::SimCalibration calibration;  ///< simulated modes: the rig driven with and its error
};

/// The calibration's JSON (manifest "sim" section and summary.json).
std::string calibration_json(const sim::SimCalibration& c);

/// Checks that `o` chooses exactly one mode, sets up its source, clock and link (simulated
/// modes: the realism profile, the decision latency and the simulated calibration), and the mode's
/// parts of `params` (initial pose, frame period, manifest "sim" section, log blocking, connect
/// timeout). Returns 0, or app::kNotImplemented for a mode this build cannot run. Throws
/// svnav::Error for bad option combinations.
int open_mode(Options& o, Run& run, DriveRunParams& params);

/// Exit codes of svnav-drive beyond app::run's (0 success, 1 error, 3 not implemented).
inline constexpr int kExitGoalUnreachable = 4;  ///< the planner proved the goal unreachable
inline constexpr int kExitGoalFailed = 5;       ///< recoveries exhausted before the goal
inline constexpr int kExitGoalNotReached = 6;   ///< --duration ended before the goal

/// Parses --goal's "X,Y" (two finite numbers, metres). Throws svnav::Error naming the option.
Eigen::Vector2d parse_goal(const std::string& text);
/// --goal's value: "X,Y" (parse_goal), or without a comma the name (or id) of a place of the
/// topology.json at `topology_path` (svnav-reconstruct's, same world frame): its position.
/// Throws svnav::Error for a name without --topology, an unreadable or malformed file, or a
/// name the file does not hold (the message lists the names it holds).
Eigen::Vector2d resolve_goal(const std::string& text, const std::string& topology_path);

/// Prints the one-line status of `s` to stderr (simulated runs add distance, collisions, falls).
void print_status(const Run& run, const DriveStatus& s);

/// "FORWARD=12 TURN_LEFT=3": the decisions per action that occurred.
std::string decision_counts_line(const DriveStats& s);

}  // namespace svnav::drive_app
