#include "sim_run.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>

#include "svnav/error.hpp"
#include "svnav/matcher.hpp"
#include "svnav/navigation.hpp"
#include "svnav/odometry.hpp"
#include "svnav/runlog.hpp"
#include "svnav/sim/sim.hpp"

namespace svnav::test {

SimRunInfo write_sim_run(const std::string& run_dir, const SimRunOptions& options) {
  sim::SimParams sim_params;
  sim_params.seed = options.seed;
  sim::Simulator sim(sim::resolve_world(options.world), sim_params);
  sim::SimStereoSource camera(sim, {10.0, true, true, options.frames});
  const StereoRig rig = sim::true_rig(sim_params.camera);

  // Horopter over 0.3..2 m, as svnav-drive sets the matcher up.
  MatcherParams matcher_params;
  const Horopter horopter = Horopter::for_depth_range(rig.focal_px(), rig.baseline_m, 0.3, 2.0, 16);
  matcher_params.min_disparity = horopter.min_disparity;
  matcher_params.num_disparities = horopter.num_disparities;
  BlockMatcher matcher(matcher_params);

  const sim::SimCameraParams& cam = sim_params.camera;
  const nlohmann::json sim_section = {{"mode", "sim"},
                                      {"world", options.world},
                                      {"world_name", sim.world().name},
                                      {"world_yaml", sim::world_to_yaml(sim.world())},
                                      {"seed", options.seed},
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
                                 {"frame_rate_hz", 10.0},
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

  OdometryParams odometry_params;
  odometry_params.use_compass = false;
  Odometry odometry(odometry_params, sim.true_pose());

  SimRunInfo info;
  StereoFrame frame;
  FrameRecord record;
  const sim::MotorDriverInput full{255, false}, back{255, true};
  for (int k = 0; k < options.frames; ++k) {
    if (k == 0) sim.set_motor_inputs(full, full);
    if (k == options.forward_frames) sim.set_motor_inputs(back, full);
    if (!camera.read(frame)) break;
    const sim::EncoderState& enc = sim.encoders();
    odometry.update_ticks(frame.stamp_ns, static_cast<int32_t>(enc.ticks[0]),
                          static_cast<int32_t>(enc.ticks[1]));
    matcher.compute(frame.left, frame.right, record.disparity_px16);
    record.stamp_ns = frame.stamp_ns;
    record.sequence = frame.sequence;
    record.T_world_robot = odometry.pose();
    record.pose_covariance = odometry.covariance();
    const Action action = k < options.forward_frames ? Action::Forward : Action::TurnLeft;
    record.decision_code = static_cast<int>(action);
    record.decision_name = to_string(action);
    record.decision_reason = "fixture path";
    for (int i = 0; i < 3; ++i) {
      const sim::SonarReading s = sim.sonar(i);
      record.sonar_mm[i] =
          s.echo ? static_cast<int32_t>(std::lround(s.range_m * 1000.0)) : kSonarNoEchoMm;
    }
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
