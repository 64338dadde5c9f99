// A short simulated run directory, written exactly as svnav-drive --sim writes one
// (CONVENTIONS: manifest with rig = sim::calibrated_rig(params) and the "sim" section carrying
// world_yaml, frame records with odometry poses, sonar and the matcher's disparity, a
// "sim.truth" event after each frame). For the reconstruction tests and benchmarks.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "svnav/geometry.hpp"

namespace svnav::test {

/// How the rover moves.
enum class SimPath {
  /// Straight ahead at full duty for forward_s, then turning on the spot (counter-clockwise).
  kForwardThenSpin,
  /// Sonar-driven wandering: forward until the centre sonar reads < 0.45 m or a side sonar
  /// < 0.35 m, then turn on the spot away from the nearer side until the way is clear (the
  /// paper's behaviour without the stereo part), so the rover explores the room.
  kWander,
};

struct SimRunOptions {
  std::string world = "office";  ///< built-in world name or world file
  double duration_s = 6.0;       ///< simulated time, s
  double frame_rate_hz = 10.0;   ///< camera frames (frame records), Hz
  /// STATUS records (sonar) per second, as the motion board sends them (every 50 ms); 0 = none,
  /// the sonar is then only in the frame records.
  double status_rate_hz = 20.0;
  SimPath path = SimPath::kForwardThenSpin;
  double forward_s = 2.5;  ///< kForwardThenSpin: time driving straight, s
  uint64_t seed = 1;
  std::string realism = "real";  ///< simulation profile (sim::parse_realism)
};

struct SimRunInfo {
  std::vector<Pose2D> truth;     ///< true pose per frame
  std::vector<Pose2D> odometry;  ///< logged (odometry) pose per frame
};

/// Writes the run into `run_dir` (must not hold a run yet). Throws svnav::Error.
SimRunInfo write_sim_run(const std::string& run_dir, const SimRunOptions& options = {});

/// Cuts `bytes` bytes off the end of RUN_DIR/records.svlog (what kill -9 leaves).
void truncate_records(const std::string& run_dir, int64_t bytes);

}  // namespace svnav::test
