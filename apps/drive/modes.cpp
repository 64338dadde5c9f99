// svnav-drive's modes: the source, clock and link of --sim, --firmware-sim, --camera and
// --replay (composition only; the run itself is svnav::run_drive).
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "app.hpp"
#include "drive_app.hpp"
#include "svnav/camera.hpp"
#include "svnav/error.hpp"
#include "svnav/planning.hpp"
#ifdef SVNAV_HAVE_AVRSIM
#include "firmware_in_loop.hpp"
#endif

namespace svnav::drive_app {
namespace {

using json = nlohmann::json;

std::vector<std::string> split_pair(const std::string& s, const std::string& option) {
  const auto comma = s.find(',');
  if (comma == std::string::npos || comma == 0 || comma + 1 >= s.size() ||
      s.find(',', comma + 1) != std::string::npos) {
    throw Error(option + " expects two comma-separated values (LEFT,RIGHT), got '" + s + "'");
  }
  return {s.substr(0, comma), s.substr(comma + 1)};
}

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

// The manifest's "sim" section: the world (for the scorer), seed, profile, calibration, camera.
std::string sim_section(const Run& run, const Options& o, const DriveLoopParams& loop) {
  // The camera the simulator renders with (the profile's effective camera).
  const sim::SimCameraParams c = sim::effective_camera(run.sim->params());
  const json camera = {
      {"width_px", c.width_px},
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
  return json{{"mode", run.mode},
              {"world", o.world},
              {"world_name", run.sim->world().name},
              {"world_yaml", sim::world_to_yaml(run.sim->world())},
              {"seed", o.seed},
              {"realism", sim::to_string(run.sim->params().realism)},
              {"decision_latency", to_string(loop.latency)},
              {"calibration", json::parse(calibration_json(run.calibration))},
              {"camera", camera},
              {"physics_step_ns", run.sim->params().physics_step_ns}}
      .dump();
}

}  // namespace

Eigen::Vector2d parse_goal(const std::string& text) {
  const auto comma = text.find(',');
  double v[2] = {0.0, 0.0};
  bool ok = comma != std::string::npos && text.find(',', comma + 1) == std::string::npos;
  for (int i = 0; ok && i < 2; ++i) {
    const std::string part = i == 0 ? text.substr(0, comma) : text.substr(comma + 1);
    std::size_t used = 0;
    try {
      v[i] = std::stod(part, &used);
    } catch (const std::exception&) {
      ok = false;
    }
    ok = ok && !part.empty() && used == part.size() && std::isfinite(v[i]);
  }
  require(ok,
          "--goal expects X,Y in metres (world frame), e.g. --goal 4.5,2.0, or a place "
          "NAME with --topology FILE, got '" +
              text + "'");
  return {v[0], v[1]};
}

Eigen::Vector2d resolve_goal(const std::string& text, const std::string& topology_path) {
  if (text.find(',') != std::string::npos) return parse_goal(text);
  require(!topology_path.empty(), "--goal " + text +
                                      " names a place: give the topology.json it is in with "
                                      "--topology FILE (svnav-reconstruct writes one), or X,Y");
  std::ifstream in(topology_path, std::ios::binary);
  require(in.good(), "--topology: cannot read '" + topology_path + "'");
  std::stringstream text_buf;
  text_buf << in.rdbuf();
  TopologicalMap map;
  try {
    map = topology_from_json(text_buf.str());
  } catch (const Error& e) {
    throw Error("--topology '" + topology_path + "': " + e.what());
  }
  const Place* place = map.find(text);
  if (!place) {
    std::string names;
    for (const Place& p : map.places) names += (names.empty() ? "" : ", ") + p.name;
    throw Error("--goal " + text + ": no such place in '" + topology_path + "' (" +
                (names.empty() ? std::string("it holds no places") : "places: " + names) +
                "; a place's id works too)");
  }
  return place->position_m;
}

std::string calibration_json(const sim::SimCalibration& c) {
  return json{{"calibrated", c.calibrated},
              {"from_cache", c.from_cache},
              {"cache_file", c.file.string()},
              {"rms_px", c.rms_px},
              {"pairs_used", c.pairs_used},
              {"focal_rel_error", c.error.focal_rel},
              {"baseline_rel_error", c.error.baseline_rel},
              {"epipolar_rms_px", c.error.epipolar_rms_px},
              {"depth_rms_rel_error_0_3m", c.error.depth_rms_rel_0_3m},
              {"depth_rms_rel_error_1m", c.error.depth_rms_rel_1m}}
      .dump();
}

int open_mode(Options& o, Run& run, DriveRunParams& params) {
  const int modes =
      int(o.sim) + int(o.firmware_sim) + int(!o.camera.empty()) + int(!o.replay.empty());
  if (modes == 0) {
    throw Error(
        "choose a mode: --sim [WORLD], --firmware-sim [WORLD], --camera L,R or --replay L,R");
  }
  if (modes > 1) throw Error("--sim, --firmware-sim, --camera and --replay exclude each other");
  RobotLinkParams link_params;
  link_params.send_drive = !o.dry_run;
  require(!(o.goal_given && o.explore), "--goal and --explore exclude each other");
  require(std::isfinite(o.goal_tolerance_m) && o.goal_tolerance_m > 0.0,
          "--goal-tolerance must be > 0 m, got " + std::to_string(o.goal_tolerance_m));
  if (!o.replay.empty()) {
    require(!o.goal_given,
            "--goal needs a robot that drives (--sim, --firmware-sim or --camera "
            "with --serial); --replay only watches recorded images");
    require(!o.explore,
            "--explore needs a robot that drives (--sim, --firmware-sim or --camera "
            "with --serial); --replay only watches recorded images");
  }
  require(o.topology.empty() ||
              (o.goal_given && !o.goal.empty() && o.goal.find(',') == std::string::npos),
          "--topology is for --goal NAME (a place of the topology.json)");
  if (o.goal_given && !o.goal.empty()) params.goal_m = resolve_goal(o.goal, o.topology);
  params.explore = o.explore;
  if (o.goal_given || o.explore) {
    params.session.planning.enabled = true;
    params.session.planning.navigator.follower.goal_tolerance_m = o.goal_tolerance_m;
    params.loop.end_on_navigation = true;
  }
  if (o.sim || o.firmware_sim) {
    require(o.calib.empty(),
            "--calib is not used in simulated modes (the simulated calibration is used)");
    require(o.serial.empty(), "--serial is not used in simulated modes");
    run.mode = o.sim ? "sim" : "firmware-sim";
    sim::SimParams sp;
    sp.seed = o.seed;
    sp.realism = sim::parse_realism(o.realism);
    set_latency(o.latency, sp.realism, params.loop);
    run.sim = std::make_unique<sim::Simulator>(sim::resolve_world(o.world), sp);
    if (o.sim) {
      run.robot = std::make_unique<sim::SimulatedBoards>(*run.sim);
    } else {
#ifdef SVNAV_HAVE_AVRSIM
      run.robot = std::make_unique<avrsim::FirmwareInTheLoop>(*run.sim);
#else
      return app::not_implemented("svnav-drive",
                                  "--firmware-sim in this build (it needs the svnav_avrsim target "
                                  "with its FirmwareInTheLoop backend, built when simavr is "
                                  "installed: apt install libsimavr-dev libelf-dev)");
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
    params.session.initial_pose = run.sim->true_pose();
    if (o.goal_given && o.goal.empty()) {
      require(run.sim->world().goal_m.has_value(),
              "--goal without X,Y drives to the world file's goal, but world '" +
                  run.sim->world().name + "' has none (add goal: {x_m: X, y_m: Y} or give X,Y)");
      params.goal_m = run.sim->world().goal_m;
    }
    // The online map's sonar cones where the simulated sonars sit (svnav-reconstruct does the
    // same for simulated runs).
    params.session.planning.map.grid.mounts.clear();
    for (const auto& m : sim::SonarParams{}.mounts) {
      params.session.planning.map.grid.mounts.push_back({m.x_m, m.y_m, deg_to_rad(m.yaw_deg)});
    }
    sim::SimStereoSourceParams cam;
    cam.frame_rate_hz = o.sim_frame_rate_hz;
    cam.advance_time = false;
    run.source = std::make_unique<sim::SimStereoSource>(*run.sim, cam);
    run.link = std::make_unique<RobotLink>(run.robot->ports(), link_params);
    sim::RobotBackend* robot = run.robot.get();
    run.clock = std::make_unique<SimulatedDriveClock>([robot] { return robot->time_ns(); },
                                                      [robot](int64_t t) { robot->advance_to(t); });
    params.loop.frame_period_ns = static_cast<int64_t>(1e9 / o.sim_frame_rate_hz + 0.5);
    // Simulated time does not wait for the disk: block rather than drop frames.
    params.log_block_when_full = true;
    params.manifest_sections["sim"] = sim_section(run, o, params.loop);
  } else if (!o.camera.empty()) {
    run.mode = "camera";
    require(!o.calib.empty(), "--camera needs --calib RIG.yaml (from svnav-calibrate)");
    require(!o.goal_given || !o.goal.empty(),
            "--goal needs X,Y on the real robot (only simulated worlds carry a goal)");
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
    run.source = open_recorded_pair(files[0], files[1], o.replay_fps);
    run.clock = std::make_unique<ReplayDriveClock>();
    params.loop.connect_timeout_ns = 0;
  }
  return 0;
}

}  // namespace svnav::drive_app
