// run_drive and svnav-drive's outputs: the run log around DriveSession + DriveLoop, status and
// per-frame callbacks, config and summary JSON, annotated frames, recorded pairs.
#include "svnav/drive_run.hpp"

#include <nlohmann/json.hpp>

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numeric>

#include "svnav/error.hpp"
#include "svnav/version.hpp"

namespace svnav {
namespace {

using json = nlohmann::json;

json matcher_json(const MatcherParams& m) {
  return {{"backend", static_cast<int>(m.backend)},
          {"prefilter", m.prefilter == Prefilter::kXSobel ? "xsobel" : "normalized_response"},
          {"prefilter_size", m.prefilter_size},
          {"prefilter_cap", m.prefilter_cap},
          {"window", m.window},
          {"min_disparity", m.min_disparity},
          {"num_disparities", m.num_disparities},
          {"texture_threshold", m.texture_threshold},
          {"uniqueness_ratio", m.uniqueness_ratio},
          {"lr_max_diff", m.lr_max_diff},
          {"speckle_window", m.speckle_window},
          {"speckle_range", m.speckle_range},
          {"subpixel", m.subpixel},
          {"threads", m.threads}};
}

// `base` with the keys of the JSON object text `extra` added (extra's win).
std::string merged(json base, const std::string& extra, const char* what, int indent = 2) {
  const json e = json::parse(extra, nullptr, false);
  require(!e.is_discarded() && e.is_object(),
          std::string(what) + ": extra_json must be a JSON object, got '" + extra + "'");
  for (const auto& [key, value] : e.items()) base[key] = value;
  return base.dump(indent) + "\n";
}

}  // namespace

void DriveRunParams::validate() const {
  session.validate();
  loop.validate();
  require(std::isfinite(status_period_s) && status_period_s >= 0.0,
          "DriveRunParams.status_period_s must be >= 0 s, got " + std::to_string(status_period_s));
  const json config = json::parse(config_json, nullptr, false);
  require(!config.is_discarded(), "DriveRunParams.config_json must be JSON text");
  require(!goal_m || goal_m->allFinite(), "DriveRunParams.goal_m must be finite");
  require(!(goal_m && explore), "DriveRunParams: goal_m and explore exclude each other");
}

Percentiles percentiles(std::vector<double> v) {
  Percentiles p;
  if (v.empty()) return p;
  std::sort(v.begin(), v.end());
  const auto rank = [&](double q) {
    const std::size_t i = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())));
    return v[std::min(v.size() - 1, i == 0 ? 0 : i - 1)];
  };
  p.p50 = rank(0.50);
  p.p90 = rank(0.90);
  p.p99 = rank(0.99);
  p.max = v.back();
  p.mean = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
  return p;
}

DriveRunResult run_drive(const DriveRig& robot, const DriveRunParams& params,
                         const DriveRunCallbacks& callbacks, const std::atomic<bool>* stop) {
  require(robot.rig && robot.source && robot.clock,
          "run_drive: DriveRig needs a rig, a source and a clock");
  params.validate();

  std::unique_ptr<RunLogWriter> log;
  if (!params.log_dir.empty()) {
    Manifest m;
    m.rig = *robot.rig;
    m.config_json = params.config_json;
    m.sections_json = params.manifest_sections;
    RunLogWriterParams lp;
    lp.block_when_full = params.log_block_when_full;
    log = std::make_unique<RunLogWriter>(params.log_dir, m, lp);
  }
  DriveSession session(*robot.rig, robot.link, log.get(), params.session);
  if (params.goal_m) session.set_goal(*params.goal_m);
  if (params.explore) session.set_explore(true);
  DriveLoop loop(session, *robot.source, *robot.clock, robot.link, params.loop);
  if (callbacks.on_start) callbacks.on_start();

  using WallClock = std::chrono::steady_clock;
  const auto wall0 = WallClock::now();
  auto last_status = wall0;
  int64_t frames_at_status = 0, clock_at_status = 0;
  const auto on_frame = [&](const FrameResult& r, const StereoFrame&) {
    if (callbacks.on_frame) callbacks.on_frame(r, session);
    if (!callbacks.on_status || params.status_period_s <= 0.0) return;
    const auto now = WallClock::now();
    const double since = std::chrono::duration<double>(now - last_status).count();
    if (since < params.status_period_s) return;
    const int64_t clock_now = robot.clock->now_ns();
    DriveStatus s;
    s.t_s = (clock_now - loop.start_ns()) * 1e-9;
    s.frames = session.stats().frames;
    s.fps = (s.frames - frames_at_status) / since;
    s.clock_rate = (clock_now - clock_at_status) * 1e-9 / since;
    s.frame = &r;
    s.link = link_state(robot.link);
    s.odometry_distance_m = session.odometry().distance_m();
    callbacks.on_status(s);
    last_status = now;
    frames_at_status = s.frames;
    clock_at_status = clock_now;
  };

  DriveRunResult out;
  try {
    out.end = loop.run(stop, on_frame);
  } catch (const std::exception& e) {
    out.error = e.what();
    out.end = LoopEnd::StopRequested;
  }
  if (callbacks.on_end) {
    try {
      callbacks.on_end(session);
    } catch (const std::exception& e) {
      if (out.error.empty()) out.error = e.what();
    }
  }
  out.wall_s = std::chrono::duration<double>(WallClock::now() - wall0).count();
  out.elapsed_s = (robot.clock->now_ns() - loop.start_ns()) * 1e-9;
  out.decision_latency_last_ms = loop.last_latency_ns() * 1e-6;
  if (log) {
    log->close();
    out.log = log->stats();
  }
  out.stats = session.stats();
  out.latency_ms = percentiles(out.stats.latency_ms);
  out.final_pose_odometry = session.odometry().pose();
  out.odometry_distance_m = session.odometry().distance_m();
  if (robot.link) out.link_errors = link_errors(*robot.link);
  out.link_state = link_state(robot.link);
  out.navigation_end = session.navigation_end();
  out.goal_m = params.goal_m ? params.goal_m : session.goal();
  out.exploring = params.explore;
  out.time_to_goal_s = session.time_to_goal_s();
  out.nav_status = session.nav_status();
  out.plan_status = session.plan_status();
  return out;
}

std::string drive_config_json(const DriveSessionParams& session, const std::string& extra_json) {
  const PerceptionParams& p = session.perception;
  const SegmenterParams& s = p.segmenter;
  const NavigationParams& n = p.navigation;
  const OdometryParams& od = session.odometry;
  const json config = {
      {"matcher", matcher_json(p.matcher)},
      {"segmenter",
       {{"min_depth_m", s.min_depth_m},
        {"max_depth_m", s.max_depth_m},
        {"dilation_size_px", s.dilation_size_px},
        {"connectivity", s.connectivity},
        {"min_area_px", s.min_area_px},
        {"reject_floor", s.reject_floor},
        {"floor_margin_m", s.floor_margin_m},
        {"max_height_m", s.max_height_m},
        {"side_rule", s.side_rule == SideRule::ImageHalf ? "image_half" : "robot_centreline"},
        {"split_column_px", s.split_column_px}}},
      {"navigation",
       {{"stop_distance_mm", n.stop_distance_mm},
        {"avoid_distance_mm", n.avoid_distance_mm},
        {"sonar_max_range_mm", n.sonar_max_range_mm},
        {"confirm_frames", n.confirm_frames},
        {"clear_frames", n.clear_frames},
        {"stop_hold_ms", n.stop_hold_ms},
        {"turn_step_deg", n.turn_step_deg},
        {"heading_tolerance_deg", n.heading_tolerance_deg},
        {"turn_timeout_ms", n.turn_timeout_ms},
        {"keep_turn_direction", n.keep_turn_direction},
        {"side_margin_mm", n.side_margin_mm}}},
      {"odometry",
       {{"ticks_per_rev", od.ticks_per_rev},
        {"wheel_diameter_m", od.wheel_diameter_m},
        {"track_width_m", od.track_width_m},
        {"use_compass", od.use_compass},
        {"compass_sigma_rad", od.compass_sigma_rad},
        {"compass_gate_sigmas", od.compass_gate_sigmas},
        {"compass_field_tolerance", od.compass_field_tolerance}}},
      {"command",
       {{"forward_pwm", session.command.forward_pwm},
        {"turn_pwm", session.command.turn_pwm},
        {"firmware_turn90", session.command.firmware_turn90}}},
      {"log_images_every", session.log_images_every},
  };
  return merged(config, extra_json, "drive_config_json");
}

std::string end_reason(const DriveRunResult& r) {
  if (!r.error.empty()) return "error";
  // The navigation's end names the run's end only when it ended the run (--goal / --explore). A
  // goal set at runtime (the live view) that ends unreachable leaves the run going: the run then
  // ends for its own reason (e.g. stop_requested), and "navigation_end" keeps the goal's.
  if (r.end == LoopEnd::NavigationEnded && !r.navigation_end.empty()) return r.navigation_end;
  return to_string(r.end);
}

std::string drive_summary_json(const DriveRunResult& r, const std::string& extra_json, int indent) {
  const DriveStats& s = r.stats;
  json decisions = json::object();
  for (int a = 0; a < 6; ++a) decisions[to_string(static_cast<Action>(a))] = s.decisions[a];
  const Percentiles& lat = r.latency_ms;
  const Pose2D& op = r.final_pose_odometry;
  // Planning's share of the decision latency, frames with and without a (re)plan apart.
  std::vector<double> no_replan, replan;
  for (std::size_t i = 0; i < s.plan_ms.size() && i < s.replanned.size(); ++i) {
    (s.replanned[i] ? replan : no_replan).push_back(s.plan_ms[i]);
  }
  const auto percentiles_json = [](const std::vector<double>& v) {
    const Percentiles p = percentiles(v);
    return json{{"p50", p.p50}, {"p90", p.p90}, {"p99", p.p99}, {"max", p.max}, {"mean", p.mean}};
  };
  const json summary = {
      {"software_version", kVersion},
      {"end", end_reason(r)},
      {"navigation_end", r.navigation_end.empty() ? json(nullptr) : json(r.navigation_end)},
      {"error", r.error.empty() ? json(nullptr) : json(r.error)},
      {"elapsed_s", r.elapsed_s},
      {"wall_s", r.wall_s},
      {"frames", s.frames},
      {"decisions", decisions},
      {"commands_sent", s.commands_sent},
      {"odometry_distance_m", r.odometry_distance_m},
      {"final_pose_odometry", {op.x_m, op.y_m, op.theta_rad}},
      {"estops", s.estop_events},
      {"cliff_events", s.cliff_events},
      {"watchdog_stops", s.watchdog_stops},
      {"refused_commands", s.refused_commands},
      {"link_errors", r.link_errors ? json(*r.link_errors) : json(0)},
      {"link_down_events", s.link_down_events},
      {"board_resets", s.board_resets},
      {"odometry_jumps", s.odometry_jumps},
      {"compass_rejected", s.compass_rejected},
      {"compass_disturbed", s.compass_disturbed},
      {"unknown_view_frames", s.unknown_view_frames},
      {"reduced_speed_frames", s.reduced_speed_frames},
      {"escapes", s.escapes},
      {"latency_ms",
       {{"p50", lat.p50},
        {"p90", lat.p90},
        {"p99", lat.p99},
        {"max", lat.max},
        {"mean", lat.mean}}},
      {"planning_ms",
       {{"no_replan", percentiles_json(no_replan)},
        {"replan", percentiles_json(replan)},
        {"replan_frames", static_cast<int64_t>(replan.size())}}},
      {"log_frames_dropped", r.log ? json(r.log->frames_dropped) : json(nullptr)},
      {"distance_travelled_m", r.odometry_distance_m},
      {"collisions", nullptr},
      {"falls", nullptr},
      {"operator_stops", s.operator_stops},
      {"goal", r.goal_m ? json{r.goal_m->x(), r.goal_m->y()} : json(nullptr)},
      {"explore", r.exploring},
      {"goal_reached", r.navigation_end == "goal_reached"},
      {"time_to_goal_s", r.time_to_goal_s ? json(*r.time_to_goal_s) : json(nullptr)},
      {"nav_status", to_string(r.nav_status)},
      {"plan_status", to_string(r.plan_status)},
      {"replans", s.replans},
      {"recoveries", s.recoveries.total()},
      {"recoveries_by_kind",
       {{"back_off", s.recoveries.back_off},
        {"rotate", s.recoveries.rotate},
        {"replan", s.recoveries.replan}}},
      {"frontier_goals", s.frontier_goals},
      {"frontiers_abandoned", s.frontiers_abandoned},
      {"frontiers_receded", s.frontiers_receded},
      {"exploration_sweeps", s.exploration_sweeps},
      {"path_frames", s.path_frames},
      {"reactive_override_frames", s.reactive_override_frames},
      {"path_length_m", r.odometry_distance_m},
  };
  return merged(summary, extra_json, "drive_summary_json", indent);
}

void write_text_file_atomic(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    require(static_cast<bool>(f), "cannot write " + tmp + ": " + std::strerror(errno));
    f << text;
    f.flush();
    require(static_cast<bool>(f), "cannot write " + tmp + ": " + std::strerror(errno));
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  require(!ec, "cannot rename " + tmp + " to " + path + ": " + ec.message());
}

DriveAnnotator::DriveAnnotator(const std::string& dir, const std::string& video_path, int every,
                               double fps)
    : dir_(dir), video_path_(video_path), every_(every), fps_(fps) {
  require(every >= 1, "DriveAnnotator: every must be >= 1, got " + std::to_string(every));
  if (!dir_.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(dir_, ec);
    require(!ec, "--annotate: cannot create " + dir_ + ": " + ec.message());
  }
}

void DriveAnnotator::add(Perception& perception, const FrameResult& r) {
  add_impl(perception, nullptr, r);
}

void DriveAnnotator::add(DriveSession& session, const FrameResult& r) {
  add_impl(session.perception(), &session, r);
}

void DriveAnnotator::add_impl(Perception& perception, const DriveSession* session,
                              const FrameResult& r) {
  if (count_++ % every_ != 0) return;
  annotate_frame(
      perception.disparity_px16(), perception.segmenter().band_mask(), perception.blobs(),
      perception.segmenter().split_column_px(), r.decision,
      perception.params().matcher.min_disparity + perception.params().matcher.num_disparities,
      image_);
  if (session) {
    if (r.source != CommandSource::Reactive) annotate_source(r, image_);
    if (const PlanningGrid* grid = session->planning_grid()) {
      annotate_plan_inset(*grid, r.T_world_robot, session->planned_path_m(), session->goal(),
                          image_);
    }
  }
  if (!dir_.empty()) {
    char name[64];
    std::snprintf(name, sizeof name, "/frame_%06lld.png", static_cast<long long>(r.sequence));
    require(cv::imwrite(dir_ + name, image_), "--annotate: cannot write " + dir_ + name);
  }
  if (!video_path_.empty()) {
    if (!video_.isOpened()) {
      video_.open(video_path_, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps_ / every_,
                  image_.size());
      require(video_.isOpened(), "--annotate-video: cannot write " + video_path_ +
                                     " (use an .avi name; needs OpenCV's video backend)");
    }
    video_.write(image_);
  }
  ++written_;
}

void DriveAnnotator::close() {
  if (video_.isOpened()) video_.release();
}

std::unique_ptr<StereoSource> open_recorded_pair(const std::string& left, const std::string& right,
                                                 double fps) {
  const auto is_video = [](const std::string& p) {
    for (const char* ext : {".avi", ".mp4", ".mkv", ".mov", ".webm", ".mjpg"}) {
      const std::string e(ext);
      if (p.size() > e.size() && p.compare(p.size() - e.size(), e.size(), e) == 0) return true;
    }
    return false;
  };
  return is_video(left) ? open_video_pair(left, right) : open_image_sequence_pair(left, right, fps);
}

}  // namespace svnav
