// DriveLoop: runs a DriveSession against a clock (real time or simulated), and SteadyDriveClock.
#include <algorithm>
#include <chrono>
#include <string>
#include <thread>

#include "svnav/drive.hpp"
#include "svnav/error.hpp"

namespace svnav {

namespace {
int64_t steady_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}
}  // namespace

int64_t SteadyDriveClock::now_ns() {
  return steady_now_ns();
}

void SteadyDriveClock::wait_until(int64_t t_ns) {
  const int64_t dt = t_ns - now_ns();
  if (dt > 0) std::this_thread::sleep_for(std::chrono::nanoseconds(dt));
}

PacedDriveClock::PacedDriveClock(std::unique_ptr<DriveClock> inner, double rate)
    : inner_(std::move(inner)), rate_(rate) {
  require(inner_ != nullptr, "PacedDriveClock: the wrapped clock is null");
  require(inner_->simulated(), "PacedDriveClock: the wrapped clock must be simulated");
  require(rate >= 0.01 && rate <= 100.0,
          "PacedDriveClock: rate must be in [0.01, 100], got " + std::to_string(rate));
}

void PacedDriveClock::wait_until(int64_t t_ns) {
  const int64_t wall = steady_now_ns();
  if (!anchored_) {
    sim0_ns_ = inner_->now_ns();
    wall0_ns_ = wall;
    anchored_ = true;
  }
  inner_->wait_until(t_ns);
  const int64_t target =
      wall0_ns_ + static_cast<int64_t>(static_cast<double>(t_ns - sim0_ns_) / rate_);
  ++waits_;
  const int64_t now = steady_now_ns();
  if (now < target) {
    std::this_thread::sleep_until(std::chrono::steady_clock::time_point(
        std::chrono::duration_cast<std::chrono::steady_clock::duration>(
            std::chrono::nanoseconds(target))));
  } else {
    const int64_t lag = now - target;
    max_lag_ns_ = std::max(max_lag_ns_, lag);
    if (lag > 1'000'000) ++late_waits_;
    // A camera does not replay the frames a slow loop missed: past kMaxCatchUpNs of lag the
    // pace restarts from now instead of running flat out until it has caught up.
    if (lag > kMaxCatchUpNs) wall0_ns_ += lag;
  }
}

void DriveLoopParams::validate() const {
  require(poll_period_ns > 0 && poll_period_ns <= 10'000'000,
          "DriveLoopParams.poll_period_ns must be in (0, 10 ms], got " +
              std::to_string(poll_period_ns) + " ns");
  require(frame_period_ns > 0, "DriveLoopParams.frame_period_ns must be > 0, got " +
                                   std::to_string(frame_period_ns) + " ns");
  require(connect_timeout_ns >= 0, "DriveLoopParams.connect_timeout_ns must be >= 0, got " +
                                       std::to_string(connect_timeout_ns) + " ns");
  require(latency == DecisionLatency::kNone || latency == DecisionLatency::kFixed ||
              latency == DecisionLatency::kMeasured,
          "DriveLoopParams.latency must be kNone, kFixed or kMeasured");
  require(shutdown_flush_ns >= 0, "DriveLoopParams.shutdown_flush_ns must be >= 0, got " +
                                      std::to_string(shutdown_flush_ns) + " ns");
}

const char* to_string(DecisionLatency latency) {
  switch (latency) {
    case DecisionLatency::kNone:
      return "none";
    case DecisionLatency::kFixed:
      return "fixed";
    case DecisionLatency::kMeasured:
      return "measured";
  }
  return "unknown";
}

DecisionLatency parse_decision_latency(const std::string& name) {
  if (name == "none") return DecisionLatency::kNone;
  if (name == "fixed") return DecisionLatency::kFixed;
  if (name == "measured") return DecisionLatency::kMeasured;
  throw Error("unknown decision latency '" + name + "' (expected none, fixed or measured)");
}

const char* to_string(LoopEnd end) {
  switch (end) {
    case LoopEnd::Duration:
      return "duration";
    case LoopEnd::SourceEnded:
      return "source_ended";
    case LoopEnd::StopRequested:
      return "stop_requested";
    case LoopEnd::ConnectFailed:
      return "connect_failed";
    case LoopEnd::NavigationEnded:
      return "navigation_ended";
  }
  return "unknown";
}

DriveLoop::DriveLoop(DriveSession& session, StereoSource& source, DriveClock& clock,
                     RobotLink* link, const DriveLoopParams& params)
    : session_(session), source_(source), clock_(clock), link_(link), params_(params) {
  params_.validate();
}

void DriveLoop::poll(int64_t t_ns) {
  if (!link_) return;
  link_->poll(t_ns);
  session_.handle_messages(t_ns);
}

int64_t DriveLoop::decision_latency_ns(const FrameResult& r) const {
  switch (params_.latency) {
    case DecisionLatency::kNone:
      return 0;
    case DecisionLatency::kFixed:
      return params_.fixed_latency_ns < 0 ? params_.frame_period_ns : params_.fixed_latency_ns;
    case DecisionLatency::kMeasured: {
      const int64_t floor =
          params_.min_latency_ns < 0 ? params_.frame_period_ns : params_.min_latency_ns;
      return std::max(floor, static_cast<int64_t>(r.timings.total_ms * 1e6));
    }
  }
  return 0;
}

void DriveLoop::shutdown(const std::string& why) {
  int64_t t = clock_.now_ns();
  session_.stop(t, why);
  if (!link_) return;
  // Keep polling so the STOP goes out (and is repeated) before the caller closes the ports.
  const int64_t end = t + params_.shutdown_flush_ns;
  const int64_t step = clock_.simulated() ? params_.poll_period_ns : 10'000'000;
  do {
    poll(t);
    if (t >= end) break;
    t += step;
    clock_.wait_until(t);
    t = clock_.now_ns();
  } while (true);
}

LoopEnd DriveLoop::run(const std::atomic<bool>* stop_requested, const FrameCallback& on_frame) {
  const auto stopping = [&] { return stop_requested && stop_requested->load(); };
  start_ns_ = clock_.now_ns();
  const int64_t end_ns = params_.duration_ns > 0 ? start_ns_ + params_.duration_ns : INT64_MAX;
  const bool sim = clock_.simulated();
  const int64_t real_step_ns = 10'000'000;  // real time: link poll period while connecting
  LoopEnd result = LoopEnd::Duration;
  try {
    // Wait for both boards, so the first decisions see real sensor data.
    if (link_ && params_.connect_timeout_ns > 0) {
      const int64_t deadline = start_ns_ + params_.connect_timeout_ns;
      int64_t t = start_ns_;
      poll(t);
      while (link_state(link_) != "up") {
        if (stopping()) {
          shutdown("stop requested");
          return LoopEnd::StopRequested;
        }
        if (t >= deadline) {
          shutdown("boards did not come up");
          return LoopEnd::ConnectFailed;
        }
        t += sim ? params_.poll_period_ns : real_step_ns;
        clock_.wait_until(t);
        t = clock_.now_ns();
        poll(t);
      }
    }
    if (sim) {
      int64_t t = clock_.now_ns();
      int64_t next_frame = t;
      while (true) {
        if (stopping()) {
          result = LoopEnd::StopRequested;
          break;
        }
        if (t >= end_ns) break;
        clock_.wait_until(t);
        poll(t);
        if (t >= next_frame) {
          next_frame += params_.frame_period_ns;
          if (!source_.read(frame_)) {
            result = LoopEnd::SourceEnded;
            break;
          }
          const FrameResult& r = session_.process_frame(frame_, t);
          if (on_frame) on_frame(r, frame_);
          if (params_.end_on_navigation && session_.navigation_done()) {
            result = LoopEnd::NavigationEnded;
            break;
          }
          // The world moves on while the frame is processed: the boards keep the previous
          // command until the loop polls the link again at t + latency (rounded up to polls).
          const int64_t latency = decision_latency_ns(r);
          last_latency_ns_ = latency;
          if (latency > 0) {
            t += (latency + params_.poll_period_ns - 1) / params_.poll_period_ns *
                 params_.poll_period_ns;
            continue;
          }
        }
        t += params_.poll_period_ns;
      }
    } else {
      while (true) {
        if (stopping()) {
          result = LoopEnd::StopRequested;
          break;
        }
        if (clock_.now_ns() >= end_ns) break;
        poll(clock_.now_ns());
        if (!source_.read(frame_)) {  // blocks until the camera's next frame
          result = LoopEnd::SourceEnded;
          break;
        }
        const int64_t t = clock_.now_ns();
        poll(t);
        const FrameResult& r = session_.process_frame(frame_, t);
        if (link_) link_->poll(clock_.now_ns());  // send a changed command at once
        if (on_frame) on_frame(r, frame_);
        if (params_.end_on_navigation && session_.navigation_done()) {
          result = LoopEnd::NavigationEnded;
          break;
        }
      }
    }
  } catch (...) {
    session_.stop(clock_.now_ns(), "error");
    if (link_) link_->poll(clock_.now_ns());
    throw;
  }
  shutdown(to_string(result));
  return result;
}

}  // namespace svnav
