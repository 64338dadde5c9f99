// svnav-drive: closed-loop stereo navigation of the rover (real, simulated or replayed). Option
// parsing, the choice of source, clock and link per mode, and svnav::run_drive (drive_run.hpp),
// which runs the loop and the log; this file prints the status lines and writes summary.json.
#include <nlohmann/json.hpp>

#include <sys/resource.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "app.hpp"
#include "drive_app.hpp"
#include "svnav/drive.hpp"
#include "svnav/drive_run.hpp"
#include "svnav/error.hpp"
#include "svnav/sim/closed_loop.hpp"
#include "svnav/sim/sim.hpp"

namespace {

using namespace svnav;
using drive_app::Options;
using drive_app::Run;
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

int drive(Options& o) {
  require(o.duration_s > 0.0, "--duration must be > 0 s, got " + std::to_string(o.duration_s));
  require(o.status_period_s >= 0.0, "--status-period must be >= 0 s");
  require(o.sim_frame_rate_hz > 0.0 && o.sim_frame_rate_hz <= 120.0,
          "--frame-rate must be in (0, 120] Hz, got " + std::to_string(o.sim_frame_rate_hz));
  require(o.annotate_every >= 1, "--annotate-every must be >= 1");
  o.session.validate();

  Run run;
  DriveRunParams params;
  params.session = o.session;
  params.loop.duration_ns = static_cast<int64_t>(o.duration_s * 1e9);
  params.log_dir = o.log_dir;
  params.status_period_s = o.quiet ? 0.0 : o.status_period_s;
  if (const int rc = drive_app::open_mode(o, run, params)) return rc;
  const bool simulated = run.sim != nullptr;
  const double fps = simulated ? o.sim_frame_rate_hz : o.replay_fps;
  params.config_json = drive_config_json(params.session, json{{"mode", run.mode},
                                                              {"command_line", o.command_line},
                                                              {"duration_s", o.duration_s},
                                                              {"dry_run", o.dry_run},
                                                              {"frame_rate_hz", fps}}
                                                             .dump());
  std::unique_ptr<DriveAnnotator> annotator;
  if (!o.annotate_dir.empty() || !o.annotate_video.empty()) {
    annotator =
        std::make_unique<DriveAnnotator>(o.annotate_dir, o.annotate_video, o.annotate_every, fps);
  }

#ifdef SVNAV_HAVE_LIVE
  std::unique_ptr<drive_app::LiveGlue> live;
  if (!o.serve.address.empty()) {
    live = std::make_unique<drive_app::LiveGlue>(o.serve, run.sim.get());
  }
#else
  struct NoLive {  // this build has no live view (svnav_live needs cpp-httplib)
    void on_frame(const FrameResult&, DriveSession&) {}
    void finish() {}
    json summary() const { return json::object(); }
  };
  std::unique_ptr<NoLive> live;
  if (!o.serve.address.empty()) {
    return app::not_implemented("svnav-drive",
                                "--serve in this build (the live view needs cpp-httplib: apt "
                                "install libcpp-httplib-dev)");
  }
#endif

  DriveRunCallbacks callbacks;
  std::vector<Pose2D> trajectory;  // odometry poses, for map.png
  callbacks.on_frame = [&](const FrameResult& r, DriveSession& session) {
    if (simulated && !o.log_dir.empty()) {  // ground truth for the scorers
      const Pose2D& p = run.sim->true_pose();
      const json truth = {{"sequence", r.sequence},
                          {"T_world_robot", {p.x_m, p.y_m, p.theta_rad}},
                          {"collisions", run.sim->collisions()},
                          {"falls", run.sim->falls()}};
      session.log_event(r.stamp_ns, kEventCodeSimTruth, "sim.truth", truth.dump());
    }
    if (annotator) annotator->add(session, r);
    if (session.planning_map()) trajectory.push_back(r.T_world_robot);
    if (live) live->on_frame(r, session);
  };
  callbacks.on_status = [&](const DriveStatus& s) { drive_app::print_status(run, s); };
  callbacks.on_start = [&] {
    install_signal_handlers();
    if (o.quiet) return;
    std::cerr << "svnav-drive: mode " << run.mode
              << (simulated ? ", world " + run.sim->world().name : "")
              << (run.backend_description.empty() ? "" : ", " + run.backend_description)
              << ", source " << run.source->description() << (o.dry_run ? ", dry run" : "")
              << std::endl;
  };
  std::optional<double> coverage;
  callbacks.on_end = [&](DriveSession& session) {
    if (simulated && o.explore && session.occupancy_grid()) {
      coverage = sim::exploration_coverage(run.sim->world(), run.sim->params().rover,
                                           {run.sim->world().start.x_m, run.sim->world().start.y_m},
                                           *session.occupancy_grid(),
                                           params.session.planning.map.inflation_radius_m());
    }
    if (!o.log_dir.empty() && session.planning_map()) {
      save_plan_png(session, trajectory, o.log_dir + "/map.png");
    }
  };
  const DriveRunResult r = run_drive({&run.rig, run.source.get(), run.clock.get(), run.link.get()},
                                     params, callbacks, &g_stop);
  if (annotator) annotator->close();
  if (live) live->finish();

  json extra = {{"mode", run.mode},
                {"dry_run", o.dry_run},
                {"duration_s", o.duration_s},
                {"annotated_frames", annotator ? annotator->written() : 0}};
  if (simulated) {
    const Pose2D& tp = run.sim->true_pose();
    extra.update({{"world", run.sim->world().name},
                  {"seed", o.seed},
                  {"realism", sim::to_string(run.sim->params().realism)},
                  {"decision_latency", to_string(params.loop.latency)},
                  {"decision_latency_last_ms", r.decision_latency_last_ms},
                  {"calibration", json::parse(drive_app::calibration_json(run.calibration))},
                  {"person_contacts", run.sim->person_contacts()},
                  {"distance_travelled_m", run.sim->distance_travelled_m()},
                  {"collisions", run.sim->collisions()},
                  {"falls", run.sim->falls()},
                  {"wheel_drops", run.sim->wheel_drops()},
                  {"final_pose_true", {tp.x_m, tp.y_m, tp.theta_rad}},
                  {"path_length_m", run.sim->distance_travelled_m()}});
    const Eigen::Vector2d start(run.sim->world().start.x_m, run.sim->world().start.y_m);
    if (params.goal_m) {
      const sim::OptimalPathLength opt =
          sim::optimal_path_length(run.sim->world(), run.sim->params().rover, start, *params.goal_m,
                                   params.session.planning);
      extra["optimal_path_length_m"] =
          opt.status == PlanStatus::Ok ? json(opt.length_m) : json(nullptr);
      extra["optimal_plan_status"] = to_string(opt.status);
      if (opt.status == PlanStatus::Ok && opt.length_m > 0.0 && r.time_to_goal_s) {
        const double cruise_mps =
            sim::cruise_speed_mps(run.sim->params().rover, params.session.command.forward_pwm);
        extra["time_ratio"] = *r.time_to_goal_s / (opt.length_m / cruise_mps);
        extra["path_ratio"] = run.sim->distance_travelled_m() / opt.length_m;
      }
    }
    if (coverage) extra["coverage"] = *coverage;
  }
  if (live) extra.update(live->summary());
  rusage loop_usage{};  // this thread ran the loop: its CPU time, whatever else the machine does
  getrusage(RUSAGE_THREAD, &loop_usage);
  extra["loop_thread_cpu_s"] = loop_usage.ru_utime.tv_sec + loop_usage.ru_stime.tv_sec +
                               1e-6 * (loop_usage.ru_utime.tv_usec + loop_usage.ru_stime.tv_usec);
  const std::string text = drive_summary_json(r, extra.dump());
  if (!o.log_dir.empty()) write_text_file_atomic(o.log_dir + "/summary.json", text);
  if (!o.summary_path.empty()) write_text_file_atomic(o.summary_path, text);
  std::cout << drive_summary_json(r, extra.dump(), -1) << std::flush;
  const std::string end = r.error.empty() ? to_string(r.end) : "error";
  if (!o.quiet) {
    std::cerr << "svnav-drive: " << end << " after " << r.stats.frames << " frames ("
              << drive_app::decision_counts_line(r.stats) << "), "
              << (simulated ? run.sim->distance_travelled_m() : r.odometry_distance_m) << " m";
    if (simulated) {
      std::cerr << ", " << run.sim->collisions() << " collisions, " << run.sim->falls() << " falls";
    }
    std::cerr << std::endl;
  }
  if (!r.error.empty()) throw Error(r.error);
  if (r.end == LoopEnd::ConnectFailed) {
    throw Error("the robot's boards did not answer (link " + r.link_state + ")");
  }
  if (params.goal_m) {
    const std::string where =
        "(" + json(params.goal_m->x()).dump() + ", " + json(params.goal_m->y()).dump() + ")";
    if (r.navigation_end == "goal_unreachable") {
      std::cerr << "svnav-drive: goal " << where << " is unreachable: " << to_string(r.plan_status)
                << " ("
                << (r.plan_status == PlanStatus::GoalBlocked
                        ? "inside an obstacle seen from several viewpoints"
                    : r.plan_status == PlanStatus::GoalOutside ? "outside the map"
                    : r.plan_status == PlanStatus::NoPath
                        ? "enclosed: every way to it crosses walls seen from several viewpoints"
                    : r.plan_status == PlanStatus::StartOutside ? "the rover is off the map"
                                                                : "the rover is boxed in")
                << ")" << std::endl;
      return drive_app::kExitGoalUnreachable;
    }
    if (r.navigation_end == "goal_failed") {
      std::cerr << "svnav-drive: goal " << where << " not reached: recoveries exhausted ("
                << r.stats.recoveries.total() << ")" << std::endl;
      return drive_app::kExitGoalFailed;
    }
    if (r.navigation_end != "goal_reached") {
      std::cerr << "svnav-drive: goal " << where << " not reached before the end (" << end << ")"
                << std::endl;
      return drive_app::kExitGoalNotReached;
    }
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

  CLI::Option* goal_opt =
      cli.add_option("--goal", o.goal,
                     "Drive to X,Y (metres, world frame: in simulation the world file's frame, "
                     "on the real rover the frame of the start pose) or to the place NAME of "
                     "--topology's map (e.g. room_1, or its id) on the map built while "
                     "driving, with the reactive layer always able to override; no value = the "
                     "world file's goal: {x_m, y_m}. The run ends when the goal is reached (exit "
                     "0), proven unreachable (exit 4: every way to it is closed by walls seen "
                     "from several viewpoints, or it lies inside one), the recoveries are "
                     "exhausted (exit 5) or --duration ends first (exit 6). None by default "
                     "(wander)")
          ->expected(0, 1);
  cli.add_option("--topology", o.topology,
                 "topology.json (svnav-reconstruct's, of a run in the same world frame) whose "
                 "places --goal NAME names; none by default");
  cli.add_option("--goal-tolerance", o.goal_tolerance_m,
                 "The goal counts as reached within this distance, m")
      ->capture_default_str();
  cli.add_flag("--explore", o.explore,
               "Frontier exploration: drive to the nearest reachable frontier of the map built "
               "while driving until none is left (exit 0) or --duration ends (exit 0); the run "
               "log holds map snapshots as it grew. Off by default");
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
  cli.add_option("--serve", o.serve.address,
                 "Live view in a browser at [ADDR:]PORT (docs/live_view.md): decision view, map, "
                 "status, Stop; binds 127.0.0.1 unless ADDR is given, PORT 0 = a free port; the "
                 "URL and the control token are printed on stderr; off by default");
  cli.add_option("--serve-token", o.serve.token,
                 "Control token of the live view (>= 8 characters); default: a random one");
  cli.add_option("--serve-max-clients", o.serve.max_clients,
                 "Live view pages open at once (1..64); more are refused")
      ->capture_default_str();
  cli.add_option("--serve-priority", o.serve.priority,
                 "Scheduling of the live view's encoder thread: idle (SCHED_IDLE: only CPU time "
                 "the loop leaves), nice (niced by 10) or normal")
      ->check(CLI::IsMember({"idle", "nice", "normal"}))
      ->capture_default_str();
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
    o.goal_given = goal_opt->count() > 0;
    return drive(o);
  });
}
