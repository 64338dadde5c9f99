// svnav-drive: closed-loop stereo navigation of the rover (real, simulated or replayed).
#include <nlohmann/json.hpp>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "app.hpp"
#include "drive_app.hpp"
#include "svnav/camera.hpp"
#include "svnav/drive.hpp"
#include "svnav/error.hpp"
#include "svnav/sim/sim.hpp"
#include "svnav/version.hpp"
#ifdef SVNAV_HAVE_AVRSIM
#include "firmware_in_loop.hpp"
#endif

namespace {

using namespace svnav;
using drive_app::Options;
using json = nlohmann::json;

// Set by SIGINT/SIGTERM; the loop reads it between steps (lock-free atomic: signal-safe).
std::atomic<bool> g_stop{false};
static_assert(std::atomic<bool>::is_always_lock_free, "signal handler needs a lock-free flag");

extern "C" void on_signal(int) {
  g_stop.store(true);
}

void install_signal_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

std::vector<std::string> split_pair(const std::string& s, const std::string& option) {
  const auto comma = s.find(',');
  if (comma == std::string::npos || comma == 0 || comma + 1 >= s.size() ||
      s.find(',', comma + 1) != std::string::npos) {
    throw Error(option + " expects two comma-separated values (LEFT,RIGHT), got '" + s + "'");
  }
  return {s.substr(0, comma), s.substr(comma + 1)};
}

/// Replay without a robot: no time source other than the frames, so never wait.
class ReplayClock final : public DriveClock {
 public:
  int64_t now_ns() override { return steady_.now_ns(); }
  void wait_until(int64_t) override {}
  bool simulated() const override { return false; }

 private:
  SteadyDriveClock steady_;
};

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

json config_json(const Options& o, const std::string& mode) {
  const PerceptionParams& p = o.session.perception;
  const SegmenterParams& s = p.segmenter;
  const NavigationParams& n = p.navigation;
  const OdometryParams& od = o.session.odometry;
  return {
      {"mode", mode},
      {"command_line", o.command_line},
      {"duration_s", o.duration_s},
      {"dry_run", o.dry_run},
      {"frame_rate_hz", o.sim || o.firmware_sim ? o.sim_frame_rate_hz : o.replay_fps},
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
        {"compass_gate_sigmas", od.compass_gate_sigmas}}},
      {"command",
       {{"forward_pwm", o.session.command.forward_pwm},
        {"turn_pwm", o.session.command.turn_pwm},
        {"firmware_turn90", o.session.command.firmware_turn90}}},
      {"log_images_every", o.session.log_images_every},
  };
}

json sim_camera_json(const sim::SimCameraParams& c) {
  return {{"width_px", c.width_px},
          {"height_px", c.height_px},
          {"focal_px", c.focal_px},
          {"baseline_m", c.baseline_m},
          {"height_m", c.height_m},
          {"tilt_down_deg", c.tilt_down_deg},
          {"forward_m", c.forward_m},
          {"lateral_m", c.lateral_m},
          {"noise_sigma", c.noise_sigma},
          {"right_gain", c.right_gain},
          {"distortion_left", c.distortion_left},
          {"distortion_right", c.distortion_right},
          {"right_rotation_deg",
           {c.right_rotation_deg.x(), c.right_rotation_deg.y(), c.right_rotation_deg.z()}},
          {"right_offset_m", {c.right_offset_m.x(), c.right_offset_m.y(), c.right_offset_m.z()}},
          {"jpeg_quality", c.jpeg_quality},
          {"real_materials", c.real_materials}};
}

std::string decision_counts_line(const DriveStats& s) {
  std::string out;
  for (int a = 0; a < 6; ++a) {
    if (s.decisions[a] == 0) continue;
    if (!out.empty()) out += ' ';
    out += std::string(to_string(static_cast<Action>(a))) + "=" + std::to_string(s.decisions[a]);
  }
  return out;
}

/// Everything of one run, whatever the mode.
struct Run {
  std::string mode;
  std::unique_ptr<sim::Simulator> sim;
  std::unique_ptr<sim::RobotBackend> robot;
  std::unique_ptr<StereoSource> source;
  sim::SimStereoSource* sim_source = nullptr;
  std::unique_ptr<RobotLink> link;
  std::unique_ptr<DriveClock> clock;
  StereoRig rig;
  std::string world_name;
  std::string backend_description;
  sim::SimCalibration calibration;  ///< simulated modes: the rig driven with and its error
};

/// --latency: "" = the profile's default (one frame period under real, none under ideal),
/// "none", "measured" or a fixed latency in ms.
void set_latency(const std::string& spec, sim::Realism realism, DriveLoopParams& loop) {
  if (spec.empty()) {
    if (realism == sim::Realism::kIdeal) loop.latency = DecisionLatency::kNone;
  } else if (spec == "none" || spec == "measured") {
    loop.latency = parse_decision_latency(spec);
  } else {
    std::size_t used = 0;
    double ms = -1.0;
    try {
      ms = std::stod(spec, &used);
    } catch (const std::exception&) {
    }
    require(used == spec.size() && ms >= 0.0 && ms <= 10000.0,
            "--latency expects none, measured or a latency in ms (0..10000), got '" + spec + "'");
    loop.latency = DecisionLatency::kFixed;
    loop.fixed_latency_ns = static_cast<int64_t>(ms * 1e6 + 0.5);
  }
}

json calibration_json(const sim::SimCalibration& c) {
  return {{"calibrated", c.calibrated},
          {"from_cache", c.from_cache},
          {"cache_file", c.file.string()},
          {"rms_px", c.rms_px},
          {"pairs_used", c.pairs_used},
          {"focal_rel_error", c.error.focal_rel},
          {"baseline_rel_error", c.error.baseline_rel},
          {"epipolar_rms_px", c.error.epipolar_rms_px},
          {"depth_rms_rel_error_0_3m", c.error.depth_rms_rel_0_3m},
          {"depth_rms_rel_error_1m", c.error.depth_rms_rel_1m}};
}

int drive(Options& o) {
  const int modes =
      int(o.sim) + int(o.firmware_sim) + int(!o.camera.empty()) + int(!o.replay.empty());
  if (modes == 0) {
    throw Error(
        "choose a mode: --sim [WORLD], --firmware-sim [WORLD], --camera L,R or --replay L,R");
  }
  if (modes > 1) {
    throw Error("--sim, --firmware-sim, --camera and --replay exclude each other");
  }
  require(o.duration_s > 0.0, "--duration must be > 0 s, got " + std::to_string(o.duration_s));
  require(o.status_period_s >= 0.0, "--status-period must be >= 0 s");
  require(o.sim_frame_rate_hz > 0.0 && o.sim_frame_rate_hz <= 120.0,
          "--frame-rate must be in (0, 120] Hz, got " + std::to_string(o.sim_frame_rate_hz));
  require(o.annotate_every >= 1, "--annotate-every must be >= 1");
  o.session.validate();

  Run run;
  RobotLinkParams link_params;
  link_params.send_drive = !o.dry_run;
  DriveLoopParams loop_params;
  loop_params.duration_ns = static_cast<int64_t>(o.duration_s * 1e9);
  const bool simulated = o.sim || o.firmware_sim;

  if (simulated) {
    require(o.calib.empty(),
            "--calib is not used in simulated modes (the simulated calibration is used)");
    require(o.serial.empty(), "--serial is not used in simulated modes");
    run.mode = o.sim ? "sim" : "firmware-sim";
    sim::SimParams sp;
    sp.seed = o.seed;
    sp.realism = sim::parse_realism(o.realism);
    set_latency(o.latency, sp.realism, loop_params);
    run.sim = std::make_unique<sim::Simulator>(sim::resolve_world(o.world), sp);
    run.world_name = run.sim->world().name;
    if (o.sim) {
      run.robot = std::make_unique<sim::SimulatedBoards>(*run.sim);
    } else {
#ifdef SVNAV_HAVE_AVRSIM
      run.robot = std::make_unique<avrsim::FirmwareInTheLoop>(*run.sim);
#else
      return app::not_implemented(
          "svnav-drive",
          "--firmware-sim in this build (it needs the svnav_avrsim target with "
          "its FirmwareInTheLoop backend, built when simavr is installed: apt "
          "install libsimavr-dev libelf-dev)");
#endif
    }
    run.backend_description = run.robot->describe();
    // Under `real` the robot drives with what svnav's calibration made of rendered chessboard
    // pairs of its camera (cached per rig), under `ideal` with the true rig.
    run.calibration =
        sim::calibrate_sim_rig(sp, o.calib_cache.empty() ? sim::default_cache_dir()
                                                         : std::filesystem::path(o.calib_cache));
    run.rig = run.calibration.rig;
    if (!o.quiet && run.calibration.calibrated) {
      const sim::RigCalibrationError& e = run.calibration.error;
      std::cerr << "svnav-drive: calibration " << (run.calibration.from_cache ? "from " : "in ")
                << (run.calibration.file.empty() ? "memory" : run.calibration.file.string())
                << ": against the true rig epipolar " << e.epipolar_rms_px
                << " px rms, depth error " << 100.0 * e.depth_rms_rel_0_3m << " % at 0.3 m, "
                << 100.0 * e.depth_rms_rel_1m << " % at 1 m (rms)" << std::endl;
    }
    o.session.initial_pose = run.sim->true_pose();
    sim::SimStereoSourceParams cam;
    cam.frame_rate_hz = o.sim_frame_rate_hz;
    cam.advance_time = false;
    auto source = std::make_unique<sim::SimStereoSource>(*run.sim, cam);
    run.sim_source = source.get();
    run.source = std::move(source);
    run.link = std::make_unique<RobotLink>(run.robot->ports(), link_params);
    sim::RobotBackend* robot = run.robot.get();
    run.clock = std::make_unique<SimulatedDriveClock>([robot] { return robot->time_ns(); },
                                                      [robot](int64_t t) { robot->advance_to(t); });
    loop_params.frame_period_ns = static_cast<int64_t>(1e9 / o.sim_frame_rate_hz + 0.5);
  } else if (!o.camera.empty()) {
    run.mode = "camera";
    require(!o.calib.empty(), "--camera needs --calib RIG.yaml (from svnav-calibrate)");
    require(!o.serial.empty() || o.dry_run,
            "--camera needs --serial ENCODER,MOTION (or --dry-run to only watch)");
    const auto dev = split_pair(o.camera, "--camera");
    run.rig = load_stereo_rig(o.calib);
    WebcamParams wp;
    wp.size = run.rig.image_size;
    run.source = open_webcam_pair(dev[0], dev[1], wp);
    if (!o.serial.empty()) {
      const auto ports = split_pair(o.serial, "--serial");
      SerialParams serial;
      serial.baud = o.baud;
      serial.validate();
      run.link =
          std::make_unique<RobotLink>(std::vector<PortSpec>{serial_port_spec(ports[0], serial),
                                                            serial_port_spec(ports[1], serial)},
                                      link_params);
    }
    run.clock = std::make_unique<SteadyDriveClock>();
  } else {
    run.mode = "replay";
    require(!o.calib.empty(), "--replay needs --calib RIG.yaml (the rig that recorded the images)");
    require(o.serial.empty(), "--replay runs without a robot: drop --serial");
    require(o.replay_fps > 0.0, "--replay-fps must be > 0 Hz");
    const auto files = split_pair(o.replay, "--replay");
    run.rig = load_stereo_rig(o.calib);
    const auto is_video = [](const std::string& p) {
      for (const char* ext : {".avi", ".mp4", ".mkv", ".mov", ".webm", ".mjpg"}) {
        const std::string e(ext);
        if (p.size() > e.size() && p.compare(p.size() - e.size(), e.size(), e) == 0) return true;
      }
      return false;
    };
    run.source = is_video(files[0]) ? open_video_pair(files[0], files[1])
                                    : open_image_sequence_pair(files[0], files[1], o.replay_fps);
    run.clock = std::make_unique<ReplayClock>();
    loop_params.connect_timeout_ns = 0;
  }

  // Run log.
  std::unique_ptr<RunLogWriter> log;
  if (!o.log_dir.empty()) {
    Manifest m;
    m.rig = run.rig;
    m.config_json = config_json(o, run.mode).dump();
    if (simulated) {
      const json sim_section = {
          {"mode", run.mode},
          {"world", o.world},
          {"world_name", run.world_name},
          {"world_yaml", sim::world_to_yaml(run.sim->world())},
          {"seed", o.seed},
          {"realism", sim::to_string(run.sim->params().realism)},
          {"decision_latency", to_string(loop_params.latency)},
          {"calibration", calibration_json(run.calibration)},
          {"camera", sim_camera_json(sim::effective_camera(run.sim->params()))},
          {"physics_step_ns", run.sim->params().physics_step_ns}};
      m.sections_json["sim"] = sim_section.dump();
    }
    RunLogWriterParams lp;
    // Simulated time does not wait for the disk: block rather than drop frames. Real robots
    // never block the control loop (a full queue drops the frame and counts it).
    lp.block_when_full = simulated;
    log = std::make_unique<RunLogWriter>(o.log_dir, m, lp);
  }

  std::unique_ptr<drive_app::Annotator> annotator;
  if (!o.annotate_dir.empty() || !o.annotate_video.empty()) {
    annotator =
        std::make_unique<drive_app::Annotator>(o.annotate_dir, o.annotate_video, o.annotate_every,
                                               simulated ? o.sim_frame_rate_hz : o.replay_fps);
  }

  DriveSession session(run.rig, run.link.get(), log.get(), o.session);
  DriveLoop loop(session, *run.source, *run.clock, run.link.get(), loop_params);

  install_signal_handlers();
  const auto wall0 = std::chrono::steady_clock::now();
  auto last_status = wall0;
  int64_t frames_at_status = 0;
  int64_t sim_at_status = 0;
  const auto on_frame = [&](const FrameResult& r, const StereoFrame&) {
    if (simulated && log) {
      const Pose2D& p = run.sim->true_pose();
      const json truth = {{"sequence", r.sequence},
                          {"T_world_robot", {p.x_m, p.y_m, p.theta_rad}},
                          {"collisions", run.sim->collisions()},
                          {"falls", run.sim->falls()}};
      session.log_event(r.stamp_ns, kEventCodeSimTruth, "sim.truth", truth.dump());
    }
    if (annotator) annotator->add(session, session.perception(), r);
    const auto now = std::chrono::steady_clock::now();
    const double since = std::chrono::duration<double>(now - last_status).count();
    if (!o.quiet && o.status_period_s > 0.0 && since >= o.status_period_s) {
      const DriveStats& s = session.stats();
      const double fps = (s.frames - frames_at_status) / since;
      const int64_t clock_now = run.clock->now_ns();
      char line[512];
      if (simulated) {
        const double sim_speed = (clock_now - sim_at_status) * 1e-9 / since;
        std::snprintf(line, sizeof line,
                      "svnav-drive: t=%.1fs frames=%lld fps=%.1f (%.1fx real time) latency=%.1fms "
                      "decision=%s/%s link=%s dist=%.2fm collisions=%d falls=%d",
                      (clock_now - loop.start_ns()) * 1e-9, static_cast<long long>(s.frames), fps,
                      sim_speed, r.timings.total_ms, to_string(r.decision.action),
                      to_string(r.decision.reason), link_state(run.link.get()).c_str(),
                      run.sim->distance_travelled_m(), run.sim->collisions(), run.sim->falls());
      } else {
        std::snprintf(line, sizeof line,
                      "svnav-drive: t=%.1fs frames=%lld fps=%.1f latency=%.1fms decision=%s/%s "
                      "link=%s odom_dist=%.2fm",
                      (clock_now - loop.start_ns()) * 1e-9, static_cast<long long>(s.frames), fps,
                      r.timings.total_ms, to_string(r.decision.action),
                      to_string(r.decision.reason), link_state(run.link.get()).c_str(),
                      session.odometry().distance_m());
      }
      std::cerr << line << std::endl;
      last_status = now;
      frames_at_status = s.frames;
      sim_at_status = clock_now;
    }
  };
  if (!o.quiet) {
    std::cerr << "svnav-drive: mode " << run.mode
              << (run.world_name.empty() ? "" : ", world " + run.world_name)
              << (run.backend_description.empty() ? "" : ", " + run.backend_description)
              << ", source " << run.source->description() << (o.dry_run ? ", dry run" : "")
              << std::endl;
  }

  LoopEnd end;
  std::string error;
  try {
    end = loop.run(&g_stop, on_frame);
  } catch (const std::exception& e) {
    error = e.what();
    end = LoopEnd::StopRequested;
  }
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  if (annotator) annotator->close();
  RunLogWriterStats log_stats;
  if (log) {
    log->close();
    log_stats = log->stats();
  }

  // Summary.
  const DriveStats& s = session.stats();
  json decisions = json::object();
  for (int a = 0; a < 6; ++a) decisions[to_string(static_cast<Action>(a))] = s.decisions[a];
  const drive_app::Percentiles lat = drive_app::percentiles(s.latency_ms);
  const Pose2D& op = session.odometry().pose();
  json summary = {
      {"software_version", kVersion},
      {"mode", run.mode},
      {"dry_run", o.dry_run},
      {"end", error.empty() ? to_string(end) : "error"},
      {"error", error.empty() ? json(nullptr) : json(error)},
      {"duration_s", o.duration_s},
      {"elapsed_s", (run.clock->now_ns() - loop.start_ns()) * 1e-9},
      {"wall_s", wall_s},
      {"frames", s.frames},
      {"decisions", decisions},
      {"commands_sent", s.commands_sent},
      {"odometry_distance_m", session.odometry().distance_m()},
      {"final_pose_odometry", {op.x_m, op.y_m, op.theta_rad}},
      {"estops", s.estop_events},
      {"cliff_events", s.cliff_events},
      {"watchdog_stops", s.watchdog_stops},
      {"refused_commands", s.refused_commands},
      {"link_errors", run.link ? json(link_errors(*run.link)) : json(0)},
      {"link_down_events", s.link_down_events},
      {"board_resets", s.board_resets},
      {"odometry_jumps", s.odometry_jumps},
      {"latency_ms",
       {{"p50", lat.p50},
        {"p90", lat.p90},
        {"p99", lat.p99},
        {"max", lat.max},
        {"mean", lat.mean}}},
      {"log_frames_dropped", log ? json(log_stats.frames_dropped) : json(nullptr)},
      {"annotated_frames", annotator ? annotator->written() : 0},
  };
  if (simulated) {
    const Pose2D& tp = run.sim->true_pose();
    summary["world"] = run.world_name;
    summary["seed"] = o.seed;
    summary["realism"] = sim::to_string(run.sim->params().realism);
    summary["decision_latency"] = to_string(loop_params.latency);
    summary["decision_latency_last_ms"] = loop.last_latency_ns() * 1e-6;
    summary["calibration"] = calibration_json(run.calibration);
    summary["distance_travelled_m"] = run.sim->distance_travelled_m();
    summary["collisions"] = run.sim->collisions();
    summary["person_contacts"] = run.sim->person_contacts();
    summary["falls"] = run.sim->falls();
    summary["wheel_drops"] = run.sim->wheel_drops();
    summary["final_pose_true"] = {tp.x_m, tp.y_m, tp.theta_rad};
  } else {
    summary["distance_travelled_m"] = session.odometry().distance_m();
    summary["collisions"] = nullptr;
    summary["falls"] = nullptr;
  }
  const std::string text = summary.dump(2) + "\n";
  if (!o.log_dir.empty()) drive_app::write_file_atomic(o.log_dir + "/summary.json", text);
  if (!o.summary_path.empty()) drive_app::write_file_atomic(o.summary_path, text);
  std::cout << summary.dump() << std::endl;
  if (!o.quiet) {
    std::cerr << "svnav-drive: " << (error.empty() ? to_string(end) : "error") << " after "
              << s.frames << " frames (" << decision_counts_line(s) << "), "
              << summary["distance_travelled_m"].get<double>() << " m";
    if (simulated) {
      std::cerr << ", " << run.sim->collisions() << " collisions, " << run.sim->falls() << " falls";
    }
    std::cerr << std::endl;
  }
  if (!error.empty()) throw Error(error);
  if (end == LoopEnd::ConnectFailed) {
    throw Error("the robot's boards did not answer (link " + link_state(run.link.get()) + ")");
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App cli{
      "Drive the rover with stereo obstacle avoidance (paper section 3): camera pair -> "
      "disparity -> near-obstacle blobs in the 20-40 cm band -> decision -> robot, with "
      "ultrasound priority, odometry and a run log. Exactly one mode is required.",
      "svnav-drive"};
  Options o;
  for (int i = 0; i < argc; ++i) o.command_line.emplace_back(argv[i]);
  PerceptionParams& pp = o.session.perception;
  NavigationParams& nav = pp.navigation;

  auto* modes = cli.add_option_group("Modes");
  CLI::Option* sim_opt =
      modes
          ->add_option(
              "--sim", o.world,
              "Simulated rover (host-side board model) in WORLD: a built-in world name (" +
                  [] {
                    std::string n;
                    for (const auto& w : sim::builtin_world_names())
                      n += (n.empty() ? "" : ", ") + w;
                    return n;
                  }() +
                  ") or a world YAML file; no value = the default world (" +
                  sim::default_world_name() + ")")
          ->expected(0, 1);
  CLI::Option* fil_opt =
      modes
          ->add_option("--firmware-sim", o.world,
                       "Firmware in the loop: the real firmware ELFs on simulated ATmega328Ps "
                       "(simavr) over pseudo-terminals, in WORLD (as --sim)")
          ->expected(0, 1);
  modes->add_option("--camera", o.camera,
                    "Real robot: two webcams LEFT,RIGHT (index or /dev/videoN); needs --calib and "
                    "--serial (or --dry-run); none by default");
  modes->add_option(
      "--replay", o.replay,
      "Recorded pair LEFT,RIGHT: two video files, or two image sequences (glob, "
      "printf pattern, folder or list file); vision only, no robot; needs --calib; none by "
      "default");

  cli.add_option(
      "--calib", o.calib,
      "Stereo calibration (svnav-calibrate YAML) for --camera / --replay; none by default");
  cli.add_option("--serial", o.serial,
                 "Serial ports of the two boards PORT1,PORT2 (any order: boards are told apart by "
                 "their HELLO), e.g. /dev/ttyUSB0,/dev/ttyUSB1; none by default");
  cli.add_option("--baud", o.baud, "Serial line rate, baud")->capture_default_str();
  cli.add_option("--replay-fps", o.replay_fps, "Frame rate of replayed image sequences, Hz")
      ->capture_default_str();
  cli.add_flag("--dry-run", o.dry_run,
               "Run everything but send no DRIVE command (heartbeats only: the robot stays put); "
               "off by default");
  cli.add_option("--duration", o.duration_s,
                 "Run length, s (simulated seconds in --sim/--firmware-sim, wall-clock seconds "
                 "otherwise; replay also ends with the recording)")
      ->capture_default_str();
  cli.add_option("--log", o.log_dir,
                 "Write a run directory (manifest.json, rig.yaml, records.svlog, summary.json); "
                 "must not hold a run yet; none (no log) by default")
      ->capture_default_str();
  cli.add_option("--annotate", o.annotate_dir,
                 "Write the paper's Figure 5 view (disparity, blobs, boxes, centres, decision) of "
                 "every frame as DIR/frame_NNNNNN.png; none by default")
      ->capture_default_str();
  cli.add_option(
         "--annotate-video", o.annotate_video,
         "Also (or only) write the annotated frames as a video (MJPG .avi) at the frame rate; "
         "none by default")
      ->capture_default_str();
  cli.add_option("--annotate-every", o.annotate_every, "Annotate every N-th frame")
      ->capture_default_str();
  cli.add_option(
         "--summary", o.summary_path,
         "Also write summary.json here (it always goes to stdout and into the --log dir); none "
         "by default")
      ->capture_default_str();
  cli.add_option("--status-period", o.status_period_s,
                 "Wall-clock period of the one-line status on stderr, s (0 = none)")
      ->capture_default_str();
  cli.add_flag("--quiet", o.quiet, "No status lines on stderr (off by default)");
  cli.add_option("--seed", o.seed, "Simulation seed (noise, slip, camera)")->capture_default_str();
  cli.add_option("--frame-rate", o.sim_frame_rate_hz, "Simulated camera frame rate, Hz")
      ->capture_default_str();
  cli.add_option("--realism", o.realism,
                 "Simulation profile: real (camera, calibration from rendered chessboards, "
                 "odometry, latency and sonar imperfections; docs/simulation.md) or ideal "
                 "(exact truth)")
      ->check(CLI::IsMember({"real", "ideal"}))
      ->capture_default_str();
  cli.add_option("--latency", o.latency,
                 "Simulated decision latency: none, measured (the frame's processing time, at "
                 "least one frame period) or a fixed latency in ms; default: one frame period "
                 "under --realism real, none under ideal");
  cli.add_option("--calib-cache", o.calib_cache,
                 "Cache directory of the simulated calibrations (default $SVNAV_CACHE_DIR, "
                 "$XDG_CACHE_HOME/svnav or ~/.cache/svnav)");
  cli.add_option("--forward-pwm", o.session.command.forward_pwm,
                 "Forward cruise PWM, 0..255 (255 = 0.20 m/s on the paper's rover)")
      ->capture_default_str();
  cli.add_option("--turn-pwm", o.session.command.turn_pwm, "Turn-in-place PWM, 0..255")
      ->capture_default_str();
  cli.add_flag("--firmware-turn90", o.session.command.firmware_turn90,
               "Send TURN_90 decisions as the protocol's TURN_90 (firmware turns by its compass) "
               "instead of TURN_LEFT/RIGHT to the policy's target heading (off by default)");
  cli.add_option("--min-disparity", pp.matcher.min_disparity, "Matcher: smallest disparity, px")
      ->capture_default_str();
  cli.add_option("--num-disparities", pp.matcher.num_disparities,
                 "Matcher: disparities searched, px (must cover the band: 174 px for 0.20 m at "
                 "f 550 px, B 63 mm)")
      ->capture_default_str();
  cli.add_option("--window", pp.matcher.window, "Matcher: SAD window side, px (odd)")
      ->capture_default_str();
  cli.add_option("--speckle-window", pp.matcher.speckle_window,
                 "Matcher: speckle filter region size, px (0 = off)")
      ->capture_default_str();
  cli.add_option("--matcher-threads", pp.matcher.threads, "Matcher: worker threads")
      ->capture_default_str();
  cli.add_option("--min-depth", pp.segmenter.min_depth_m, "Obstacle band near edge, m")
      ->capture_default_str();
  cli.add_option("--max-depth", pp.segmenter.max_depth_m, "Obstacle band far edge, m")
      ->capture_default_str();
  cli.add_option("--min-area", pp.segmenter.min_area_px, "Smallest blob, in-band pixels")
      ->capture_default_str();
  cli.add_option("--confirm-frames", nav.confirm_frames,
                 "Frames an obstacle must persist to interrupt forward driving")
      ->capture_default_str();
  cli.add_option("--clear-frames", nav.clear_frames, "Clear frames before driving forward again")
      ->capture_default_str();
  cli.add_option("--stop-hold", nav.stop_hold_ms, "Hold of a safety stop, ms")
      ->capture_default_str();
  cli.add_option("--turn-step", nav.turn_step_deg, "Size of a TURN_LEFT/TURN_RIGHT step, deg")
      ->capture_default_str();
  cli.add_option("--turn-timeout", nav.turn_timeout_ms,
                 "A turn not done after this is abandoned, ms")
      ->capture_default_str();
  cli.add_option("--stop-distance", nav.stop_distance_mm, "Sonar stop distance, mm")
      ->capture_default_str();
  cli.add_option("--avoid-distance", nav.avoid_distance_mm,
                 "Sonar range below which the robot does not drive forward, mm")
      ->capture_default_str();
  cli.add_option("--log-images-every", o.session.log_images_every,
                 "Log the disparity map and left image of every N-th frame")
      ->capture_default_str();

  return svnav::app::run(cli, argc, argv, [&] {
    o.sim = sim_opt->count() > 0;
    o.firmware_sim = fil_opt->count() > 0;
    return drive(o);
  });
}
