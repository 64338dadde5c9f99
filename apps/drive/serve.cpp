// svnav-drive --serve: the live view attached to a run (composition of svnav::live).
//
// The controls run on server threads and only leave a request for the loop (under a mutex held
// for a copy); the loop thread applies it in on_frame, between frames, with DriveSession's
// set_hold / set_goal (not thread-safe, so never from a server thread). Stop also puts STOP on
// the link at once, so it goes out at the loop's next poll instead of after the next frame.
#include "serve.hpp"

#include <time.h>

#include <chrono>
#include <iostream>
#include <optional>

#include "svnav/drive_run.hpp"
#include "svnav/error.hpp"

namespace svnav::drive_app {

LiveGlue::LiveGlue(const ServeOptions& options, const sim::Simulator* sim) : sim_(sim) {
  live::LiveServerParams p;
  p.address = live::parse_serve_address(options.address);
  p.token = options.token;
  p.max_clients = options.max_clients;
  p.priority = live::parse_server_priority(options.priority);
  live::LiveControls controls;
  controls.stop = [this](const std::string& why) {
    std::lock_guard<std::mutex> lock(mutex_);
    pending_hold_ = true;
    pending_why_ = why;
    ++stop_requests_;
    return std::string();
  };
  controls.resume = [this] {
    std::lock_guard<std::mutex> lock(mutex_);
    pending_hold_ = false;
    ++resume_requests_;
    return std::string();
  };
  controls.goal = [this](const live::GoalRequest& g) {
    std::lock_guard<std::mutex> lock(mutex_);
    pending_goal_ = g.clear ? std::optional<Eigen::Vector2d>() : Eigen::Vector2d(g.x_m, g.y_m);
    goal_pending_ = true;
    ++goal_requests_;
    return std::string();
  };
  server_ = std::make_unique<live::LiveServer>(p, store_, std::move(controls));
  publish_ms_.reserve(1 << 16);
  publish_cpu_ms_.reserve(1 << 16);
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

namespace {
double thread_cpu_ms() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}
}  // namespace

void LiveGlue::on_frame(const FrameResult& r, DriveSession& session) {
  const auto t0 = std::chrono::steady_clock::now();
  const double cpu0 = thread_cpu_ms();
  std::optional<bool> hold;
  std::optional<std::optional<Eigen::Vector2d>> goal;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (pending_hold_) hold = *pending_hold_;
    pending_hold_.reset();
    if (goal_pending_) goal = pending_goal_;
    goal_pending_ = false;
    if (hold && *hold) hold_why_ = pending_why_;
  }
  if (hold && *hold != session.held()) {
    session.set_hold(*hold, hold_why_);
    if (*hold && session.link()) {  // STOP now, not after the next frame
      DriveCommand stop;
      stop.action = proto::kActionStop;
      session.link()->set_command(stop, true);
    }
  }
  if (goal) session.set_goal(*goal);
  operator_stops_ = session.stats().operator_stops;
  operator_hold_frames_ = session.stats().operator_hold_frames;
  // The rest only while the server's encoder waits for a frame (at most its frame rate): the
  // other frames cost the loop this test and the latency window's entry in publish().
  if (!store_.wanted()) {
    store_.publish(r, session, extras_);
    record_publish(t0, cpu0);
    return;
  }
  extras_.held = session.held();
  extras_.hold_reason = session.hold_reason();
  const auto& g = session.goal();
  extras_.goal_m = g ? std::optional<cv::Point2d>(cv::Point2d(g->x(), g->y())) : std::nullopt;
  extras_.path_m.clear();
  if (g) {
    for (const Eigen::Vector2d& p : session.planned_path_m())
      extras_.path_m.emplace_back(p.x(), p.y());
  }
  if (sim_) {
    extras_.sim_distance_m = sim_->distance_travelled_m();
    extras_.collisions = sim_->collisions();
    extras_.falls = sim_->falls();
    extras_.true_pose = sim_->true_pose();
  }
  store_.publish(r, session, extras_);
  if (session.occupancy_grid() && ++frames_ % kGridEveryFrames == 0) {
    store_.publish_grid(*session.occupancy_grid());
  }
  record_publish(t0, cpu0);
}

void LiveGlue::record_publish(std::chrono::steady_clock::time_point t0, double cpu0) {
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (publish_ms_.size() < publish_ms_.capacity()) {
    publish_ms_.push_back(ms);
    publish_cpu_ms_.push_back(thread_cpu_ms() - cpu0);
  }
}

void LiveGlue::finish() {
  store_.mark_ended();
}

nlohmann::json LiveGlue::summary() const {
  const live::LiveServerStats s = server_->stats();
  const Percentiles pub = percentiles(publish_ms_);
  const Percentiles cpu = percentiles(publish_cpu_ms_);
  std::lock_guard<std::mutex> lock(mutex_);
  return {{"live_view",
           {{"url", server_->url()},
            {"stop_requests", stop_requests_},
            {"resume_requests", resume_requests_},
            {"goal_requests", goal_requests_},
            {"operator_stops", operator_stops_.load()},
            {"operator_hold_frames", operator_hold_frames_.load()},
            {"last_hold_reason",
             hold_why_.empty() ? nlohmann::json(nullptr) : nlohmann::json(hold_why_)},
            {"requests", s.requests},
            {"forbidden", s.forbidden},
            {"rejected_clients", s.rejected_clients},
            {"frames_encoded", s.frames_encoded},
            {"frames_rendered", s.frames_rendered},
            {"encoder_cpu_s", s.encoder_cpu_s},
            {"encoder_priority", live::to_string(s.encoder_priority)},
            {"request_priority", live::to_string(s.request_priority)},
            {"publish_ms", {{"p50", pub.p50}, {"p99", pub.p99}, {"max", pub.max}}},
            {"publish_cpu_ms", {{"p50", cpu.p50}, {"p99", cpu.p99}, {"max", cpu.max}}}}}};
}

}  // namespace svnav::drive_app
