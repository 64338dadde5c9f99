// First pass of reconstruct_run over a run directory (private): poses, sonar readings and the
// simulator's ground-truth poses of every frame, without decoding images.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "svnav/geometry.hpp"
#include "svnav/runlog.hpp"

namespace svnav::detail {

/// What one frame record holds, images aside.
struct FrameSummary {
  int64_t sequence = 0;
  int64_t stamp_ns = 0;
  Pose2D T_world_robot;                      ///< as logged (odometry)
  std::optional<Pose2D> T_world_robot_true;  ///< from the following sim.truth event, if any
  std::array<int32_t, 3> sonar_mm{};
};

/// The sonar part of one STATUS record.
struct StatusSonar {
  int64_t host_stamp_ns = 0;
  std::array<int32_t, 3> sonar_mm{};
};

struct RunSummary {
  Manifest manifest;
  std::vector<FrameSummary> frames;
  std::vector<StatusSonar> status;  ///< every STATUS record, in log order
  RunLogReadStats stats;
  bool simulated = false;  ///< manifest has a "sim" section
};

/// Event code and name of the simulator's per-frame ground truth (CONVENTIONS).
inline constexpr int32_t kSimTruthEventCode = 1000;
inline constexpr const char* kSimTruthEventName = "sim.truth";

/// Reads every record of `run_dir` once (images skipped). Throws Error when it is not a run
/// directory; a damaged tail ends the pass (see stats.tail).
RunSummary read_run_summary(const std::filesystem::path& run_dir);

/// Robot pose at `stamp_ns` interpolated between the frames around it (linear in x, y and in
/// the shortest heading change), from `poses[i]` at `frames[i].stamp_ns`. Before the first or
/// after the last frame: that frame's pose when within `max_gap_ns`, else nullopt.
std::optional<Pose2D> pose_at(const std::vector<FrameSummary>& frames,
                              const std::vector<Pose2D>& poses, int64_t stamp_ns,
                              int64_t max_gap_ns);

}  // namespace svnav::detail
