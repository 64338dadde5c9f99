// svnav-drive --serve: the live view (include/svnav/live_view.hpp) attached to a run.
#pragma once

#include <nlohmann/json.hpp>

#include <atomic>
#include <chrono>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <Eigen/Core>

#include <optional>

#include "svnav/drive.hpp"
#include "svnav/live_view.hpp"
#include "svnav/sim/sim.hpp"

namespace svnav::drive_app {

/// The --serve options.
struct ServeOptions {
  std::string address;  ///< --serve [ADDR:]PORT ("" = no live view)
  std::string token;    ///< --serve-token ("" = a random one)
  int max_clients = 4;  ///< --serve-max-clients
  /// --serve-priority: idle (SCHED_IDLE, default), nice or normal (LiveServerParams::priority)
  std::string priority = "idle";
};

/// The live view of one run: owns the snapshot store and the server. The loop thread calls
/// on_frame (a copy into the store: no encoding), the server threads the controls.
class LiveGlue {
 public:
  /// Starts the server and prints its address and token on stderr. Stop / Resume hold and
  /// release the session (DriveSession::set_hold), a goal starts goal navigation
  /// (set_goal). The run goes on while held
  /// (it ends as before: duration, SIGINT). `sim` may be null. Throws svnav::Error for a bad
  /// address or one that cannot be bound.
  LiveGlue(const ServeOptions& options, const sim::Simulator* sim);
  ~LiveGlue();

  /// Loop thread, after each frame: hands the frame to the store.
  void on_frame(const FrameResult& r, DriveSession& session);
  /// After the run: the page shows that it ended.
  void finish();
  /// {"live_view": {...}}: url, control requests, the session's operator stops and held
  /// frames, request and client counters, the loop's hand-over cost.
  nlohmann::json summary() const;

 private:
  /// Notes the hand-over's wall and CPU time since t0 / cpu0 (ms).
  void record_publish(std::chrono::steady_clock::time_point t0, double cpu0);

  const sim::Simulator* sim_;
  live::SnapshotStore store_;
  live::LiveExtras extras_;
  std::unique_ptr<live::LiveServer> server_;
  static constexpr int kGridEveryFrames = 5;  ///< the occupancy grid goes to the map every n frames
  int64_t frames_ = 0;
  mutable std::mutex mutex_;  ///< guards the requests below (server threads -> loop thread)
  std::optional<bool> pending_hold_;
  std::string pending_why_, hold_why_;
  bool goal_pending_ = false;
  std::optional<Eigen::Vector2d> pending_goal_;
  int64_t stop_requests_ = 0, resume_requests_ = 0, goal_requests_ = 0;
  std::atomic<int64_t> operator_stops_{0}, operator_hold_frames_{0};  ///< the session's counts
  std::vector<double> publish_cpu_ms_;  ///< the same in the loop thread's CPU time, ms
  std::vector<double> publish_ms_;      ///< wall time of each on_frame hand-over, ms
};

}  // namespace svnav::drive_app
