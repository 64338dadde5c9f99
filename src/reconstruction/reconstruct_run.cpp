// reconstruct_run: the two passes over a run directory (svnav-reconstruct's pipeline).
//
// Pass 1 reads poses and sonar (no images); pass 2 decodes the frames and builds the cloud, the
// grid's stereo layer and the corrected poses; the sonar readings are integrated last, at the
// poses pass 2 settled on, so the stereo layer blocks the cones.
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <optional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "run_summary.hpp"
#include "svnav/error.hpp"
#include "svnav/reconstruction.hpp"
#include "svnav/sim/sensors.hpp"

namespace svnav {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

std::string num(double v) {
  std::string s = std::to_string(v);
  s.erase(s.find_last_not_of('0') + 1);
  if (!s.empty() && s.back() == '.') s.pop_back();
  return s;
}

// The mounts of the grid: the simulator's for simulated runs, map2d's for others, or the
// params' own.
std::vector<SonarMount> mounts_for(const RunReconstructionParams& p, bool simulated) {
  if (!p.auto_sonar_mounts) return p.grid.mounts;
  if (!simulated) return default_sonar_mounts();
  std::vector<SonarMount> mounts;
  for (const auto& m : sim::SonarParams{}.mounts) {
    mounts.push_back({m.x_m, m.y_m, deg_to_rad(m.yaw_deg)});
  }
  return mounts;
}

void add_damage_warnings(const std::filesystem::path& run_dir, const RunLogReadStats& stats,
                         std::size_t frames, std::vector<std::string>& warnings) {
  if (stats.tail) {
    warnings.push_back(
        (run_dir / kRecordsFileName).string() + " ends in a damaged or truncated record at byte " +
        std::to_string(stats.tail->offset) + " (" + std::to_string(stats.tail->bytes) +
        " bytes: " + stats.tail->reason + "); using the " + std::to_string(frames) +
        " complete frame records before it");
  }
  for (const LogDamage& d : stats.corrupt) {
    warnings.push_back("skipped " + std::to_string(d.bytes) + " corrupt bytes at byte " +
                       std::to_string(d.offset) + " (" + d.reason + ")");
  }
}

// Accumulates one frame's filter-chain counts and timings.
void add_frame_stats(const FrameCloudStats& s, bool outliers, FrameCloudStats& sum,
                     ReconstructionTimings& t) {
  t.cloud_per_frame.push_back(s.total_ms);
  t.cloud_per_frame_cpu.push_back(s.cpu_ms);
  t.reproject.push_back(s.reproject_ms);
  t.clusters.push_back(s.cluster_ms);
  if (outliers) t.outliers.push_back(s.outlier_ms);
  t.transform_merge.push_back(s.transform_merge_ms);
  sum.valid_disparities += s.valid_disparities;
  sum.in_range += s.in_range;
  sum.clusters += s.clusters;
  sum.clusters_kept += s.clusters_kept;
  sum.after_clusters += s.after_clusters;
  sum.after_outliers += s.after_outliers;
}

void add_correction(const PoseCorrection& c, PoseCorrectionSummary& sum, ReconstructionTimings& t) {
  ++sum.frames;
  t.pose_correction_per_frame.push_back(c.ms);
  sum.overlap.push_back(c.overlap);
  if (!c.accepted) return;
  ++sum.accepted;
  const Pose2D& a = c.T_world_robot;
  const Pose2D& b = c.predicted;
  sum.moved += a.x_m != b.x_m || a.y_m != b.y_m || a.theta_rad != b.theta_rad;
  sum.step_m.push_back(std::hypot(a.x_m - b.x_m, a.y_m - b.y_m));
  sum.step_deg.push_back(std::abs(rad_to_deg(wrap_angle(a.theta_rad - b.theta_rad))));
}

// The sonar update rule of RunReconstructionParams::sonar_update_distance_m: integrates the
// readings of one set that are new evidence, timing each.
class SonarIntegrator {
 public:
  SonarIntegrator(const RunReconstructionParams& p, ReconstructionResult& r)
      : rule_{p.sonar_update_distance_m, p.sonar_update_angle_rad, r.grid.resolution_m() * 1000.0},
        r_(r) {}

  void integrate(const Pose2D& pose, const std::array<int32_t, 3>& sonar_mm) {
    const Clock::time_point t_frame = Clock::now();
    for (std::size_t s = 0; s < 3; ++s) {
      if (const auto& last = last_used_[s]) {
        if (!rule_.is_new(pose, sonar_mm[s], last->first, last->second)) {
          ++r_.sonar_repeats_skipped;
          continue;
        }
      }
      last_used_[s] = std::make_pair(pose, sonar_mm[s]);
      const Clock::time_point t0 = Clock::now();
      // 0 mm = no echo: integrate() treats range <= 0 as clear-only.
      r_.grid.integrate(pose, s, sonar_mm[s] / 1000.0);
      r_.timing_ms.map2d_per_sonar_reading.push_back(ms_since(t0));
    }
    r_.timing_ms.map2d_per_frame_of_3_readings.push_back(ms_since(t_frame));
    ++r_.sonar_updates;
  }

 private:
  SonarUpdateRule rule_;
  ReconstructionResult& r_;
  // Readings repeated from (almost) the same pose are not independent evidence: integrating
  // each of them would make one echo's whole arc look certain.
  std::array<std::optional<std::pair<Pose2D, int32_t>>, 3> last_used_;
};

}  // namespace

void RunReconstructionParams::validate() const {
  cloud.validate();
  grid.validate();
  require(auto_sonar_mounts || grid.mounts.size() == 3,
          "RunReconstructionParams.grid.mounts must hold three sensors (left, centre, right) "
          "when auto_sonar_mounts is false, got " +
              std::to_string(grid.mounts.size()));
  require(std::isfinite(max_pose_gap_s) && max_pose_gap_s >= 0.0,
          "RunReconstructionParams.max_pose_gap_s must be >= 0, got " + num(max_pose_gap_s));
  require(sonar_update_distance_m >= 0.0,
          "RunReconstructionParams.sonar_update_distance_m must be >= 0, got " +
              num(sonar_update_distance_m));
  require(sonar_update_angle_rad >= 0.0,
          "RunReconstructionParams.sonar_update_angle_rad must be >= 0, got " +
              num(sonar_update_angle_rad));
  correction.validate();
  topology.validate();
}

void MapTopologyParams::validate() const {
  graph.validate();
  require(footprint_radius_m >= 0.0 && footprint_radius_m <= 2.0,
          "MapTopologyParams.footprint_radius_m must be in [0, 2], got " + num(footprint_radius_m));
  require(fill_gaps_m >= 0.0 && fill_gaps_m <= 2.0,
          "MapTopologyParams.fill_gaps_m must be in [0, 2], got " + num(fill_gaps_m));
}

cv::Mat map_topology_free_mask(const OccupancyGrid& grid, bool fused,
                               const std::vector<Pose2D>& trajectory,
                               const MapTopologyParams& params) {
  params.validate();
  require(!grid.empty(), "map_topology: the grid is empty (no reading integrated)");
  MapServerParams classes;
  classes.fuse_point_layer = fused;
  const cv::Mat cells = map_server_cells(grid, classes);
  constexpr uint8_t kFreeCell = 254, kOccupiedCell = 0;  // map_server_cells' classes
  cv::Mat free_mask = cells == kFreeCell;
  const double res = grid.resolution_m();
  const int footprint_px = static_cast<int>(std::lround(params.footprint_radius_m / res));
  if (params.footprint_radius_m > 0.0) {
    for (const Pose2D& pose : trajectory)
      if (const auto cell = grid.cell_at({pose.x_m, pose.y_m}))
        cv::circle(free_mask, *cell, footprint_px, cv::Scalar(255), cv::FILLED);
  }
  const int gap_px = static_cast<int>(std::lround(0.5 * params.fill_gaps_m / res));
  if (gap_px > 0) {
    const cv::Mat kernel = cv::getStructuringElement(
        cv::MORPH_ELLIPSE, cv::Size(2 * gap_px + 1, 2 * gap_px + 1), cv::Point(gap_px, gap_px));
    cv::morphologyEx(free_mask, free_mask, cv::MORPH_CLOSE, kernel, cv::Point(-1, -1), 1,
                     cv::BORDER_CONSTANT, cv::Scalar(0));
  }
  free_mask.setTo(0, cells == kOccupiedCell);
  return free_mask;
}

TopologicalMap map_topology(const OccupancyGrid& grid, bool fused,
                            const std::vector<Pose2D>& trajectory,
                            const MapTopologyParams& params) {
  return build_topology(map_topology_free_mask(grid, fused, trajectory, params),
                        grid.resolution_m(), grid.origin_m(), params.graph);
}

ReconstructionResult reconstruct_run(const std::filesystem::path& run_dir,
                                     const RunReconstructionParams& params,
                                     const ReconstructionProgress& progress,
                                     const std::atomic<bool>* cancel) {
  params.validate();
  auto cancelled = [cancel] { return cancel && cancel->load(); };
  ReconstructionResult r;
  r.run_dir = run_dir;
  r.params = params;

  // ---- pass 1: poses and sonar (no images); errors about the run directory surface here ----
  const detail::RunSummary run = detail::read_run_summary(run_dir);
  const bool want_cloud = params.build_cloud;
  if (want_cloud && !run.manifest.rig) {
    throw Error(run_dir.string() +
                ": the run has no stereo calibration (manifest rig_yaml is null), which the 3D "
                "cloud needs; build the 2D sonar map alone (build_cloud false, "
                "svnav-reconstruct --no-cloud)");
  }
  r.simulated = run.simulated;
  r.log = run.stats;
  r.frames_read = static_cast<int64_t>(run.frames.size());
  r.status_records_read = static_cast<int64_t>(run.status.size());
  add_damage_warnings(run_dir, run.stats, run.frames.size(), r.warnings);
  std::vector<Pose2D>& poses = r.poses;  // replaced by the corrected poses in pass 2
  poses.reserve(run.frames.size());
  for (const auto& f : run.frames) {
    r.true_poses.push_back(f.T_world_robot_true);
    if (params.pose_source == PoseSource::kTruth) {
      require(f.T_world_robot_true.has_value(),
              "pose source truth: frame " + std::to_string(f.sequence) +
                  " has no sim.truth event (only simulated runs carry ground truth)");
      poses.push_back(*f.T_world_robot_true);
    } else {
      poses.push_back(f.T_world_robot);
    }
  }
  r.logged_poses = poses;

  // ---- 2D grid ----
  OccupancyGridParams grid_params = params.grid;
  grid_params.mounts = mounts_for(params, run.simulated);
  r.grid = OccupancyGrid(grid_params);

  // ---- pass 2: 3D, the stereo layer and the pose correction ----
  std::optional<CloudReconstructor> recon;
  if (want_cloud) recon.emplace(*run.manifest.rig, params.cloud);
  // Pose correction (scan-to-map on the stereo obstacle points) replaces the poses frame by
  // frame; the sonar layer below uses the corrected poses too.
  const bool correct_poses =
      want_cloud && params.correct_poses && params.pose_source == PoseSource::kOdometry;
  r.pose_correction.enabled = correct_poses;
  std::optional<PoseCorrector> corrector;
  if (correct_poses) corrector.emplace(params.correction);
  if (want_cloud && !cancelled()) {
    RunLogReader reader(run_dir.string());
    RunLogRecord record;
    std::size_t index = 0;
    const auto total = static_cast<int64_t>(run.frames.size());
    const Eigen::Isometry3f T_robot_cam = run.manifest.rig->T_robot_cam.cast<float>();
    std::vector<Eigen::Vector3f> points_robot;
    while (!cancelled() && index < poses.size() && reader.next(record)) {
      const auto* f = std::get_if<FrameRecord>(&record);
      if (!f) continue;
      Pose2D& pose = poses[index++];
      if (f->disparity_px16.empty()) {
        ++r.frames_without_images;
        // No points: the corrector composes the odometry increment onto its last pose.
        if (corrector) pose = corrector->correct(pose, {}).T_world_robot;
        continue;
      }
      recon->filter_frame(f->disparity_px16, f->left);
      if (corrector) {
        const std::vector<Eigen::Vector3f>& cam = recon->filtered_points_cam();
        points_robot.resize(cam.size());
        for (std::size_t i = 0; i < cam.size(); ++i) points_robot[i] = T_robot_cam * cam[i];
        const PoseCorrection c = corrector->correct(pose, points_robot);
        add_correction(c, r.pose_correction, r.timing_ms);
        pose = c.T_world_robot;
      }
      const FrameCloudStats s = recon->merge_filtered(pose);
      const Clock::time_point t_points = Clock::now();
      r.grid.integrate_points(recon->last_frame().xyz_m);
      r.timing_ms.map2d_per_stereo_frame.push_back(ms_since(t_points));
      ++r.frames_3d;
      add_frame_stats(s, params.cloud.remove_outliers, r.points, r.timing_ms);
      if (progress) progress(ReconstructionStage::kCloud, static_cast<int64_t>(index), total);
    }
  }
  if (corrector) r.pose_correction.map_cells = corrector->map_cells();

  // ---- 2D sonar layer, at the (corrected) poses ----
  const auto max_gap_ns = static_cast<int64_t>(params.max_pose_gap_s * 1e9);
  bool from_status = params.sonar_source == SonarSource::kStatus ||
                     (params.sonar_source == SonarSource::kAuto && !run.status.empty());
  if (from_status && params.sonar_source == SonarSource::kAuto) {
    // STATUS stamps on another clock than the frames (or far from every frame) cannot be
    // placed; then the frame records' own sonar readings are the better source.
    std::size_t placed = 0;
    for (const auto& st : run.status) {
      placed += detail::pose_at(run.frames, poses, st.host_stamp_ns, max_gap_ns).has_value();
    }
    if (2 * placed < run.status.size()) {
      r.warnings.push_back(
          "only " + std::to_string(placed) + " of " + std::to_string(run.status.size()) +
          " STATUS records lie within max_pose_gap_s (" + num(params.max_pose_gap_s) +
          " s) of a frame; using the frame records' sonar readings");
      from_status = false;
    }
  }
  r.sonar_source = from_status ? SonarSource::kStatus : SonarSource::kFrames;
  SonarIntegrator sonar(params, r);
  if (from_status) {
    const auto total = static_cast<int64_t>(run.status.size());
    for (std::size_t i = 0; i < run.status.size() && !cancelled(); ++i) {
      const auto pose = detail::pose_at(run.frames, poses, run.status[i].host_stamp_ns, max_gap_ns);
      if (!pose) {
        ++r.sonar_updates_without_pose;
        continue;
      }
      sonar.integrate(*pose, run.status[i].sonar_mm);
      if (progress) progress(ReconstructionStage::kSonar, static_cast<int64_t>(i) + 1, total);
    }
  } else {
    const auto total = static_cast<int64_t>(run.frames.size());
    for (std::size_t i = 0; i < run.frames.size() && !cancelled(); ++i) {
      sonar.integrate(poses[i], run.frames[i].sonar_mm);
      if (progress) progress(ReconstructionStage::kSonar, static_cast<int64_t>(i) + 1, total);
    }
  }
  if (cancelled()) {
    r.cancelled = true;
    return r;
  }

  // ---- the merged cloud, and its points in the obstacle band as the grid's overlay ----
  if (recon) {
    recon->merged_cloud(r.cloud);
    std::vector<Eigen::Vector2d> obstacles;
    const PointLayerParams& band = params.grid.points;
    for (const Eigen::Vector3f& p : r.cloud.xyz_m) {
      if (p.z() >= band.obstacle_min_height_m && p.z() <= band.obstacle_max_height_m) {
        obstacles.emplace_back(p.x(), p.y());
      }
    }
    r.stereo_obstacle_points = static_cast<int64_t>(obstacles.size());
    if (!r.grid.empty() || !obstacles.empty()) r.grid.add_overlay_points(obstacles);
  }
  if (r.grid.empty()) {
    r.warnings.push_back("the run has no frames with sonar readings; no 2D map");
  } else if (params.build_topology) {
    const Clock::time_point t0 = Clock::now();
    r.topology = map_topology(r.grid, params.build_cloud, r.poses, params.topology);
    r.timing_ms.topology.push_back(ms_since(t0));
  }
  return r;
}

}  // namespace svnav
