// Live view: the triple buffer between the drive loop and the server's encoder thread.
#include <algorithm>
#include <chrono>
#include <cstring>
#include <utility>

#include "svnav/live_view.hpp"

namespace svnav::live {

namespace {

LiveCounters counters_of(const DriveStats& s) {
  LiveCounters c;
  c.frames = s.frames;
  c.commands_sent = s.commands_sent;
  c.estop_events = s.estop_events;
  c.cliff_events = s.cliff_events;
  c.watchdog_stops = s.watchdog_stops;
  c.link_down_events = s.link_down_events;
  c.unknown_view_frames = s.unknown_view_frames;
  c.reduced_speed_frames = s.reduced_speed_frames;
  c.escapes = s.escapes;
  c.operator_stops = s.operator_stops;
  c.operator_hold_frames = s.operator_hold_frames;
  c.recovery_frames = s.recovery_frames;
  c.path_frames = s.path_frames;
  c.log_frames_dropped = s.log_frames_dropped;
  return c;
}

void swap_contents(LiveSnapshot& a, LiveSnapshot& b) {
  std::swap(a, b);  // member-wise moves: Mats and vectors trade buffers, nothing is copied
}

}  // namespace

SnapshotStore::SnapshotStore()
    : writing_(std::make_unique<LiveSnapshot>()), latest_(std::make_unique<LiveSnapshot>()) {}

bool SnapshotStore::wanted(bool* images) const {
  const int want = want_.load(std::memory_order_acquire);
  if (images) *images = want == 2;
  return want != 0;
}

bool SnapshotStore::publish(const FrameResult& r, DriveSession& session, const LiveExtras& extras) {
  latency_ring_[latency_next_] = static_cast<float>(r.timings.total_ms);
  latency_next_ = (latency_next_ + 1) % kLatencyWindow;
  latency_count_ = std::min(latency_count_ + 1, kLatencyWindow);
  if (first_stamp_ns_ < 0) first_stamp_ns_ = r.stamp_ns;
  bool images = false;
  if (!wanted(&images)) return false;  // nobody waits: nothing to copy
  LiveSnapshot& w = *writing_;         // the producer's own slot: no lock needed
  Perception& p = session.perception();
  w.frame = r;
  w.counters = counters_of(session.stats());
  w.latency_ms = latency_ring_;
  w.latency_count = latency_count_;
  w.t_s = (r.stamp_ns - first_stamp_ns_) * 1e-9;
  w.odometry_distance_m = session.odometry().distance_m();
  const std::string link = link_state(session.link());  // short: fits the small-string buffer
  w.link.fill('\0');
  std::memcpy(w.link.data(), link.data(), std::min(link.size(), w.link.size() - 1));
  w.images = images;
  if (images) {
    p.disparity_px16().copyTo(w.disparity_px16);  // same size every frame: reuses the buffer
    p.segmenter().band_mask().copyTo(w.band_mask);
    w.blobs.assign(p.blobs().begin(), p.blobs().end());  // keeps its capacity
  }
  w.split_column_px = p.segmenter().split_column_px();
  w.num_disparities = p.params().matcher.min_disparity + p.params().matcher.num_disparities;
  w.extras = extras;
  publish(w);
  return true;
}

void SnapshotStore::publish(LiveSnapshot& snapshot) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    snapshot.version = ++version_;
    if (&snapshot == writing_.get()) {
      std::swap(writing_, latest_);
    } else {
      swap_contents(snapshot, *latest_);
    }
    want_.store(0, std::memory_order_release);  // the consumer asks again for the next one
  }
  changed_.notify_one();
}

void SnapshotStore::publish_grid(const OccupancyGrid& grid) {
  if (!grid_taken_.load(std::memory_order_acquire)) return;  // the last copy is still waiting
  std::unique_lock<std::mutex> lock(grid_mutex_, std::try_to_lock);
  if (!lock.owns_lock() || grid.empty()) return;  // the server is copying the last one
  grid_taken_.store(false, std::memory_order_release);
  grid.log_odds().copyTo(grid_.log_odds);
  grid.observed().copyTo(grid_.observed);
  grid_.origin_m = {grid.origin_m().x(), grid.origin_m().y()};
  grid_.resolution_m = grid.resolution_m();
  ++grid_.version;
}

bool SnapshotStore::take_grid(LiveGrid& out) {
  std::lock_guard<std::mutex> lock(grid_mutex_);
  if (grid_.version <= out.version) return false;
  grid_.log_odds.copyTo(out.log_odds);
  grid_.observed.copyTo(out.observed);
  out.origin_m = grid_.origin_m;
  out.resolution_m = grid_.resolution_m;
  out.version = grid_.version;
  grid_taken_.store(true, std::memory_order_release);
  return true;
}

void SnapshotStore::mark_ended() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    ended_ = true;
  }
  changed_.notify_all();
}

bool SnapshotStore::take(LiveSnapshot& out, int64_t after_version, int timeout_ms, bool images) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (!closed_ && latest_->version <= after_version) {
    want_.store(images ? 2 : 1, std::memory_order_release);
    changed_.wait_for(lock, std::chrono::milliseconds(timeout_ms),
                      [&] { return closed_ || latest_->version > after_version; });
    want_.store(0, std::memory_order_release);
  }
  if (closed_ || latest_->version <= after_version) return false;
  swap_contents(out, *latest_);
  return true;
}

void SnapshotStore::close() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
  }
  changed_.notify_all();
}

bool SnapshotStore::ended() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return ended_;
}

int64_t SnapshotStore::published() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return version_;
}

}  // namespace svnav::live
