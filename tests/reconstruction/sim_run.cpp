#include "sim_run.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <utility>

#include "svnav/error.hpp"
#include "svnav/matcher.hpp"
#include "svnav/navigation.hpp"
#include "svnav/odometry.hpp"
#include "svnav/runlog.hpp"
#include "svnav/sim/sim.hpp"

namespace svnav::test {

namespace {

// Sonar-driven wandering (SimPath::kWander): forward until something is near, then turn on the
// spot away from the nearer side until the way ahead is clear.
class Wander {
 public:
  std::pair<sim::MotorDriverInput, sim::MotorDriverInput> step(const std::array<double, 3>& r,
                                                               int64_t t_ns) {
    const double left = r[0], centre = r[1], right = r[2];
    if (!turning_ && (centre < 0.45 || left < 0.35 || right < 0.35)) {
      turning_ = true;
      turn_left_ = right < left;
      since_ns_ = t_ns;
    } else if (turning_ && t_ns - since_ns_ > 600'000'000 && centre > 0.9 && left > 0.5 &&
               right > 0.5) {
      turning_ = false;
    }
    const sim::MotorDriverInput fwd{255, false}, back{255, true};
    if (!turning_) return {fwd, fwd};
    return turn_left_ ? std::make_pair(back, fwd) : std::make_pair(fwd, back);
  }
  bool turning() const { return turning_; }
  bool turning_left() const { return turn_left_; }

 private:
  bool turning_ = false, turn_left_ = true;
  int64_t since_ns_ = 0;
};

}  // namespace

SimRunInfo write_sim_run(const std::string& run_dir, const SimRunOptions& options) {
  require(options.duration_s > 0.0 && options.frame_rate_hz > 0.0 && options.status_rate_hz >= 0.0,
          "SimRunOptions: duration and rates must be positive");
  sim::SimParams sim_params;
  sim_params.seed = options.seed;
  sim_params.realism = sim::parse_realism(options.realism);
  sim::Simulator sim(sim::resolve_world(options.world), sim_params);
  sim::SimStereoSource camera(sim, {options.frame_rate_hz, true, false, -1});
  // As svnav-drive --sim: the calibration svnav computed for this robot's camera (cached).
  const StereoRig rig = sim::calibrated_rig(sim_params, sim::default_cache_dir());

  // Horopter over 0.3..2 m, as svnav-drive sets the matcher up.
  MatcherParams matcher_params;
  const Horopter horopter = Horopter::for_depth_range(rig.focal_px(), rig.baseline_m, 0.3, 2.0, 16);
  matcher_params.min_disparity = horopter.min_disparity;
  matcher_params.num_disparities = horopter.num_disparities;
  BlockMatcher matcher(matcher_params);

  const sim::SimCameraParams cam = sim::effective_camera(sim_params);
  const nlohmann::json sim_section = {{"mode", "sim"},
                                      {"world", options.world},
                                      {"world_name", sim.world().name},
                                      {"world_yaml", sim::world_to_yaml(sim.world())},
                                      {"seed", options.seed},
                                      {"realism", sim::to_string(sim_params.realism)},
                                      {"camera",
                                       {{"width_px", cam.width_px},
                                        {"height_px", cam.height_px},
                                        {"focal_px", cam.focal_px},
                                        {"baseline_m", cam.baseline_m},
                                        {"height_m", cam.height_m},
                                        {"tilt_down_deg", cam.tilt_down_deg},
                                        {"forward_m", cam.forward_m},
                                        {"lateral_m", cam.lateral_m},
                                        {"noise_sigma", cam.noise_sigma},
                                        {"right_gain", cam.right_gain}}},
                                      {"physics_step_ns", sim_params.physics_step_ns}};
  const nlohmann::json config = {{"mode", "sim"},
                                 {"frame_rate_hz", options.frame_rate_hz},
                                 {"status_rate_hz", options.status_rate_hz},
                                 {"matcher",
                                  {{"min_disparity", matcher_params.min_disparity},
                                   {"num_disparities", matcher_params.num_disparities}}},
                                 {"command_line", "tests/reconstruction fixture"}};
  Manifest manifest;
  manifest.rig = rig;
  manifest.config_json = config.dump();
  manifest.sections_json["sim"] = sim_section.dump();
  RunLogWriterParams writer_params;
  writer_params.block_when_full = true;
  RunLogWriter log(run_dir, manifest, writer_params);

  // Encoders and compass, fused as svnav-drive does (OdometryParams defaults).
  Odometry odometry(OdometryParams{}, sim.true_pose());

  // Control ticks at the status rate (or the frame rate without status records); a frame is
  // taken at the first tick at or after its time.
  const double tick_hz = std::max(options.status_rate_hz, options.frame_rate_hz);
  const int64_t tick_ns = static_cast<int64_t>(std::llround(1e9 / tick_hz));
  const int64_t frame_ns = static_cast<int64_t>(std::llround(1e9 / options.frame_rate_hz));
  const int64_t status_ns = options.status_rate_hz > 0
                                ? static_cast<int64_t>(std::llround(1e9 / options.status_rate_hz))
                                : 0;
  const int64_t end_ns = static_cast<int64_t>(std::llround(options.duration_s * 1e9));
  SimRunInfo info;
  StereoFrame frame;
  FrameRecord record;
  Wander wander;
  std::array<double, 3> ranges{9, 9, 9};
  std::array<int32_t, 3> sonar_mm{};
  int64_t next_frame_ns = 0, next_status_ns = 0;
  const sim::MotorDriverInput full{255, false}, back{255, true};
  for (int64_t t = 0; t < end_ns; t += tick_ns) {
    sim.advance_to(t);
    const sim::EncoderState& enc = sim.encoders();
    odometry.update_ticks(sim.time_ns(), static_cast<int32_t>(enc.ticks[0]),
                          static_cast<int32_t>(enc.ticks[1]));
    for (int i = 0; i < 3; ++i) {
      const sim::SonarReading s = sim.sonar(i);
      ranges[i] = s.echo ? s.range_m : 9.0;
      sonar_mm[i] = s.echo ? static_cast<int32_t>(std::lround(s.range_m * 1000.0)) : kSonarNoEchoMm;
    }
    // The sensor board's compass heading arrives with each status (every tick without status
    // records), clockwise from north like the firmware's.
    const bool status_tick = status_ns > 0 && t >= next_status_ns;
    double compass_cw_rad = 0.0;
    if (status_tick || status_ns == 0) {
      compass_cw_rad = std::fmod(2.0 * kPi - sim.compass().heading_rad, 2.0 * kPi);
      odometry.update_compass(compass_cw_rad);
    }
    if (status_tick) {
      next_status_ns += status_ns;
      StatusRecord status;
      status.host_stamp_ns = sim.time_ns();
      status.board_time_ms = static_cast<uint32_t>(sim.time_ns() / 1'000'000);
      status.board = 2;
      status.sonar_mm = sonar_mm;
      status.heading_rad = compass_cw_rad;
      log.append(status);
    }
    Action action;
    if (options.path == SimPath::kWander) {
      const auto motors = wander.step(ranges, t);
      sim.set_motor_inputs(motors.first, motors.second);
      action = !wander.turning() ? Action::Forward
                                 : (wander.turning_left() ? Action::TurnLeft : Action::TurnRight);
    } else {
      const bool forward = static_cast<double>(t) * 1e-9 < options.forward_s;
      sim.set_motor_inputs(forward ? full : back, full);
      action = forward ? Action::Forward : Action::TurnLeft;
    }
    if (t < next_frame_ns) continue;
    next_frame_ns += frame_ns;
    if (!camera.read(frame)) break;
    matcher.compute(frame.left, frame.right, record.disparity_px16);
    record.stamp_ns = frame.stamp_ns;
    record.sequence = frame.sequence;
    record.T_world_robot = odometry.pose();
    record.pose_covariance = odometry.covariance();
    record.decision_code = static_cast<int>(action);
    record.decision_name = to_string(action);
    record.decision_reason = "fixture path";
    record.sonar_mm = sonar_mm;
    record.cliff_flags = 0;
    record.left = frame.left;
    log.append(record);
    const Pose2D& truth = sim.true_pose();
    const nlohmann::json truth_json = {{"sequence", frame.sequence},
                                       {"T_world_robot", {truth.x_m, truth.y_m, truth.theta_rad}},
                                       {"collisions", sim.collisions()},
                                       {"falls", sim.falls()}};
    log.append(EventRecord{frame.stamp_ns, 1000, "sim.truth", truth_json.dump()});
    info.truth.push_back(truth);
    info.odometry.push_back(record.T_world_robot);
  }
  log.close();
  return info;
}

void truncate_records(const std::string& run_dir, int64_t bytes) {
  const std::filesystem::path path = std::filesystem::path(run_dir) / kRecordsFileName;
  const auto size = static_cast<int64_t>(std::filesystem::file_size(path));
  require(bytes >= 0 && bytes < size, "truncate_records: bad byte count");
  std::filesystem::resize_file(path, static_cast<std::uintmax_t>(size - bytes));
}

}  // namespace svnav::test
