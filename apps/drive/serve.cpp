// svnav-drive --serve: the live view attached to a run (composition of svnav::live).
//
// Stop: this build has no operator hold in DriveSession yet, so Stop ends the run through the
// run's stop flag (the same path as SIGINT): the loop sees it at its next step (one poll period
// in simulated time), commands STOP and flushes it, and summary.json records "end":
// "stop_requested" with live_view.operator_stops. Resume therefore answers 409, and goals 501.
#include "serve.hpp"

#include <chrono>
#include <iostream>

#include "svnav/drive_run.hpp"
#include "svnav/error.hpp"

namespace svnav::drive_app {

LiveGlue::LiveGlue(const ServeOptions& options, std::atomic<bool>& stop, const sim::Simulator* sim)
    : stop_(stop), sim_(sim) {
  live::LiveServerParams p;
  p.address = live::parse_serve_address(options.address);
  p.token = options.token;
  p.max_clients = options.max_clients;
  live::LiveControls controls;
  controls.stop = [this](const std::string& why) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (stop_source_.empty()) stop_source_ = why;
    }
    ++stops_;
    held_.store(true);
    stop_.store(true);
    return std::string();
  };
  controls.resume = [] {
    return std::string(
        "this build ends the run on Stop (no operator hold in the drive session): start a new "
        "run");
  };
  server_ = std::make_unique<live::LiveServer>(p, store_, std::move(controls));
  publish_ms_.reserve(1 << 16);
  if (p.address.host.rfind("127.", 0) != 0) {
    std::cerr << "svnav-drive: warning: the live view listens on " << p.address.host
              << ": whoever reaches this address sees the robot's view (controls need the token)"
              << std::endl;
  }
  std::cerr << "svnav-drive: live view at " << server_->url() << " (control token "
            << server_->token() << "; with the token: " << server_->url()
            << "#token=" << server_->token() << ")" << std::endl;
}

LiveGlue::~LiveGlue() = default;

void LiveGlue::on_frame(const FrameResult& r, DriveSession& session) {
  const auto t0 = std::chrono::steady_clock::now();
  extras_.held = held_.load();
  if (sim_) {
    extras_.sim_distance_m = sim_->distance_travelled_m();
    extras_.collisions = sim_->collisions();
    extras_.falls = sim_->falls();
    extras_.true_pose = sim_->true_pose();
  }
  store_.publish(r, session, extras_);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (publish_ms_.size() < publish_ms_.capacity()) publish_ms_.push_back(ms);
}

void LiveGlue::finish() {
  store_.mark_ended();
}

nlohmann::json LiveGlue::summary() const {
  const live::LiveServerStats s = server_->stats();
  const Percentiles pub = percentiles(publish_ms_);
  std::lock_guard<std::mutex> lock(mutex_);
  return {{"live_view",
           {{"url", server_->url()},
            {"operator_stops", stops_.load()},
            {"stop_source",
             stop_source_.empty() ? nlohmann::json(nullptr) : nlohmann::json(stop_source_)},
            {"requests", s.requests},
            {"forbidden", s.forbidden},
            {"rejected_clients", s.rejected_clients},
            {"frames_encoded", s.frames_encoded},
            {"publish_ms", {{"p50", pub.p50}, {"p99", pub.p99}, {"max", pub.max}}}}}};
}

}  // namespace svnav::drive_app
