// svnav-drive --serve: the live view (include/svnav/live_view.hpp) attached to a run.
#pragma once

#include <nlohmann/json.hpp>

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "svnav/drive.hpp"
#include "svnav/live_view.hpp"
#include "svnav/sim/sim.hpp"

namespace svnav::drive_app {

/// The --serve options.
struct ServeOptions {
  std::string address;  ///< --serve [ADDR:]PORT ("" = no live view)
  std::string token;    ///< --serve-token ("" = a random one)
  int max_clients = 4;  ///< --serve-max-clients
};

/// The live view of one run: owns the snapshot store and the server. The loop thread calls
/// on_frame (a copy into the store: no encoding), the server threads the controls.
class LiveGlue {
 public:
  /// Starts the server and prints its address and token on stderr. `stop` is the run's stop
  /// flag (Stop ends the run through it); `sim` may be null. Throws svnav::Error for a bad
  /// address or one that cannot be bound.
  LiveGlue(const ServeOptions& options, std::atomic<bool>& stop, const sim::Simulator* sim);
  ~LiveGlue();

  /// Loop thread, after each frame: hands the frame to the store.
  void on_frame(const FrameResult& r, DriveSession& session);
  /// After the run: the page shows that it ended.
  void finish();
  /// {"live_view": {...}}: url, operator stops, control and client counters, publish cost.
  nlohmann::json summary() const;

 private:
  std::atomic<bool>& stop_;
  const sim::Simulator* sim_;
  live::SnapshotStore store_;
  live::LiveExtras extras_;
  std::unique_ptr<live::LiveServer> server_;
  std::atomic<int> stops_{0};
  std::atomic<bool> held_{false};
  mutable std::mutex mutex_;
  std::string stop_source_;
  std::vector<double> publish_ms_;  ///< wall time of each on_frame hand-over, ms
};

}  // namespace svnav::drive_app
