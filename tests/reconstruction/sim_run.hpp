// A short simulated run directory, written exactly as svnav-drive --sim writes one
// (CONVENTIONS: manifest with rig = sim::true_rig(camera) and the "sim" section carrying
// world_yaml, frame records with odometry poses, sonar and the matcher's disparity, a
// "sim.truth" event after each frame). For the reconstruction tests and benchmarks.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "svnav/geometry.hpp"

namespace svnav::test {

struct SimRunOptions {
  std::string world = "office";  ///< built-in world name or world file
  int frames = 60;               ///< frames at 10 Hz (simulated time)
  /// Frames of driving straight ahead at full duty before the rover turns on the spot
  /// (counter-clockwise) for the rest of the run.
  int forward_frames = 25;
  uint64_t seed = 1;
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
