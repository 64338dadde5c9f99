// svnav-reconstruct RUN_DIR -o OUT_DIR: offline 3D point-cloud map and 2D ultrasound map from a
// run directory (docs/reconstruction.md).
//
// Pass 1 reads poses and sonar (no images) and builds the 2D grid; pass 2 decodes the frames and
// builds the 3D map. Every output is written to a temporary name and renamed; Ctrl-C stops
// between frames or files, so an output file is either complete or absent.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include <unistd.h>

#include "app.hpp"
#include "run_input.hpp"
#include "svnav/error.hpp"
#include "svnav/map2d.hpp"
#include "svnav/reconstruction.hpp"
#include "svnav/runlog.hpp"
#include "svnav/sim/sensors.hpp"
#include "svnav/version.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

volatile std::sig_atomic_t g_interrupted = 0;  // set by SIGINT/SIGTERM (app, not library)

void on_signal(int) {
  g_interrupted = 1;
}

constexpr int kExitInterrupted = 130;

struct Options {
  std::string run_dir, out_dir;
  svnav::ReconstructionParams recon;
  bool no_cloud = false;
  std::string pose_source = "odometry";
  double resolution_m = 0.05;
  std::string sonar_mounts = "auto";
  std::string sonar_source = "auto";
  svnav::SonarModelParams sonar_model;
  svnav::PointLayerParams point_layer;
  double max_pose_gap_s = 1.0;
  double sonar_update_distance_m = 0.05;
  double sonar_update_angle_deg = 5.0;
  double obstacle_min_height_m = 0.03;
  double obstacle_max_height_m = 0.35;
  int obstacle_min_points = 3;
  bool pose_correction = false;  // --pose-correction
  svnav::PoseCorrectionParams correction;
  bool no_progress = false;
};

struct Timing {
  std::vector<double> ms;
  void add(double v) { ms.push_back(v); }
  json summary() const {
    if (ms.empty()) return nullptr;
    std::vector<double> s = ms;
    std::sort(s.begin(), s.end());
    auto at = [&](double q) {
      return s[std::min(s.size() - 1, static_cast<std::size_t>(q * (s.size() - 1) + 0.5))];
    };
    double sum = 0.0;
    for (double v : s) sum += v;
    auto r = [](double v) { return std::round(v * 1e4) / 1e4; };
    return {{"count", s.size()},
            {"median", r(at(0.5))},
            {"p95", r(at(0.95))},
            {"mean", r(sum / s.size())},
            {"max", r(s.back())}};
  }
};

// What the pose correction did over the run.
struct CorrectionStats {
  int64_t frames = 0, accepted = 0, moved = 0;
  Timing ms, step_m, step_deg, overlap;
  void add(const svnav::PoseCorrection& c, const svnav::Pose2D& /*odometry*/) {
    ++frames;
    ms.add(c.ms);
    overlap.add(c.overlap);
    if (!c.accepted) return;
    ++accepted;
    const svnav::Pose2D& a = c.T_world_robot;
    const svnav::Pose2D& b = c.predicted;
    moved += a.x_m != b.x_m || a.y_m != b.y_m || a.theta_rad != b.theta_rad;
    step_m.add(
        std::hypot(c.T_world_robot.x_m - c.predicted.x_m, c.T_world_robot.y_m - c.predicted.y_m));
    step_deg.add(std::abs(
        svnav::rad_to_deg(svnav::wrap_angle(c.T_world_robot.theta_rad - c.predicted.theta_rad))));
  }
};

// Position and heading error of `poses` against the frames' sim.truth poses (null without).
json pose_error_json(const std::vector<svnav::app::FrameSummary>& frames,
                     const std::vector<svnav::Pose2D>& poses) {
  Timing position_m, heading_deg;
  double final_m = 0.0, final_deg = 0.0;
  for (std::size_t i = 0; i < frames.size() && i < poses.size(); ++i) {
    if (!frames[i].T_world_robot_true) continue;
    const svnav::Pose2D& t = *frames[i].T_world_robot_true;
    final_m = std::hypot(poses[i].x_m - t.x_m, poses[i].y_m - t.y_m);
    final_deg = std::abs(svnav::rad_to_deg(svnav::wrap_angle(poses[i].theta_rad - t.theta_rad)));
    position_m.add(final_m);
    heading_deg.add(final_deg);
  }
  if (position_m.ms.empty()) return nullptr;
  auto r = [](double v) { return std::round(v * 1e4) / 1e4; };
  return {{"position_m", position_m.summary()},
          {"heading_deg", heading_deg.summary()},
          {"final_position_m", r(final_m)},
          {"final_heading_deg", r(final_deg)}};
}

// "x,y,yaw_deg;x,y,yaw_deg;x,y,yaw_deg" (robot frame, metres, degrees CCW).
std::vector<svnav::SonarMount> parse_mounts(const std::string& text, bool simulated) {
  if (text == "auto") {
    if (!simulated) return svnav::default_sonar_mounts();
    std::vector<svnav::SonarMount> mounts;
    for (const auto& m : svnav::sim::SonarParams{}.mounts) {
      mounts.push_back({m.x_m, m.y_m, svnav::deg_to_rad(m.yaw_deg)});
    }
    return mounts;
  }
  std::vector<svnav::SonarMount> mounts;
  std::stringstream all(text);
  std::string one;
  while (std::getline(all, one, ';')) {
    std::stringstream in(one);
    double x, y, yaw;
    char c1, c2;
    if (!(in >> x >> c1 >> y >> c2 >> yaw) || c1 != ',' || c2 != ',') {
      throw svnav::Error("--sonar-mounts: expected 'x,y,yaw_deg' per sensor, got '" + one + "'");
    }
    mounts.push_back({x, y, svnav::deg_to_rad(yaw)});
  }
  svnav::require(mounts.size() == 3, "--sonar-mounts: expected three sensors (left;centre;right)");
  return mounts;
}

class Progress {
 public:
  Progress(bool enabled, int64_t total) : enabled_(enabled && total > 0), total_(total) {}
  void update(int64_t done) {
    if (!enabled_) return;
    const int width = 40;
    const int filled = static_cast<int>(width * done / total_);
    std::printf("\r3D [%s%s] %lld/%lld frames", std::string(filled, '#').c_str(),
                std::string(width - filled, '.').c_str(), static_cast<long long>(done),
                static_cast<long long>(total_));
    std::fflush(stdout);
  }
  void finish() {
    if (enabled_) std::printf("\n");
  }

 private:
  bool enabled_;
  int64_t total_;
};

void write_text_file(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.parent_path() / ("." + path.filename().string() + ".tmp");
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << text;
    if (!out.flush()) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw svnav::Error(path.string() + ": cannot write");
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw svnav::Error(path.string() + ": cannot rename the temporary file into place");
  }
}

json damage_json(const svnav::LogDamage& d) {
  return {{"offset", d.offset}, {"bytes", d.bytes}, {"reason", d.reason}};
}

int reconstruct(const Options& opt) {
  using Clock = std::chrono::steady_clock;
  auto ms_since = [](Clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  };
  opt.recon.validate();
  svnav::require(opt.pose_source == "odometry" || opt.pose_source == "truth",
                 "--pose must be 'odometry' or 'truth', got '" + opt.pose_source + "'");
  svnav::require(opt.obstacle_min_height_m < opt.obstacle_max_height_m,
                 "--obstacle-min-height must be below --obstacle-max-height");
  svnav::require(opt.obstacle_min_points >= 1, "--obstacle-min-points must be >= 1");
  svnav::PoseCorrectionParams correction_params = opt.correction;
  correction_params.obstacle_min_height_m = opt.obstacle_min_height_m;
  correction_params.obstacle_max_height_m = opt.obstacle_max_height_m;
  correction_params.validate();
  svnav::require(opt.sonar_update_distance_m >= 0.0, "--sonar-update-distance must be >= 0");
  svnav::require(opt.sonar_update_angle_deg >= 0.0, "--sonar-update-angle must be >= 0");

  svnav::require(!fs::exists(opt.out_dir) || fs::is_directory(opt.out_dir),
                 opt.out_dir + ": exists and is not a directory");

  // ---- pass 1: poses and sonar (no images); errors about the run directory surface here ----
  const svnav::app::RunSummary run = svnav::app::read_run_summary(opt.run_dir);
  const bool want_cloud = !opt.no_cloud;
  if (want_cloud && !run.manifest.rig) {
    throw svnav::Error(opt.run_dir +
                       ": the run has no stereo calibration (manifest rig_yaml is null), which "
                       "the 3D cloud needs; use --no-cloud for the 2D sonar map alone");
  }
  const svnav::RunLogReadStats& stats = run.stats;
  const int64_t damaged = static_cast<int64_t>(stats.corrupt.size()) + (stats.tail ? 1 : 0);
  if (stats.tail) {
    std::cerr << "svnav-reconstruct: warning: " << opt.run_dir << "/" << svnav::kRecordsFileName
              << " ends in a damaged or truncated record at byte " << stats.tail->offset << " ("
              << stats.tail->bytes << " bytes: " << stats.tail->reason << "); using the "
              << run.frames.size() << " complete frame records before it\n";
  }
  for (const svnav::LogDamage& d : stats.corrupt) {
    std::cerr << "svnav-reconstruct: warning: skipped " << d.bytes << " corrupt bytes at byte "
              << d.offset << " (" << d.reason << ")\n";
  }
  std::vector<svnav::Pose2D> poses;  // replaced by the corrected poses in pass 2
  poses.reserve(run.frames.size());
  for (const auto& f : run.frames) {
    if (opt.pose_source == "truth") {
      svnav::require(f.T_world_robot_true.has_value(),
                     "--pose truth: frame " + std::to_string(f.sequence) +
                         " has no sim.truth event (only simulated runs carry ground truth)");
      poses.push_back(*f.T_world_robot_true);
    } else {
      poses.push_back(f.T_world_robot);
    }
  }

  const std::vector<svnav::Pose2D> logged_poses = poses;

  // ---- 2D sonar grid ----
  svnav::OccupancyGridParams grid_params;
  grid_params.resolution_m = opt.resolution_m;
  grid_params.mounts = parse_mounts(opt.sonar_mounts, run.simulated);
  grid_params.sonar = opt.sonar_model;
  grid_params.points = opt.point_layer;
  grid_params.points.obstacle_min_height_m = opt.obstacle_min_height_m;
  grid_params.points.obstacle_max_height_m = opt.obstacle_max_height_m;
  grid_params.points.min_points = opt.obstacle_min_points;
  svnav::OccupancyGrid grid(grid_params);
  // ---- pass 2: 3D, the stereo layer and the pose correction ----
  std::optional<svnav::CloudReconstructor> recon;
  if (want_cloud) recon.emplace(*run.manifest.rig, opt.recon);
  Timing per_frame_3d, per_frame_3d_cpu, stage_reproject, stage_cluster, stage_outliers,
      stage_merge, per_point_frame;
  json points = {{"valid_disparities", 0}, {"in_range", 0},       {"clusters", 0},
                 {"clusters_kept", 0},     {"after_clusters", 0}, {"after_outliers", 0}};
  int64_t frames_3d = 0, frames_without_images = 0;
  // Pose correction (scan-to-map on the stereo obstacle points) replaces the odometry poses
  // in `poses` frame by frame; the sonar layer below uses the corrected poses too.
  const bool correct_poses = want_cloud && opt.pose_correction && opt.pose_source == "odometry";
  std::optional<svnav::PoseCorrector> corrector;
  if (correct_poses) corrector.emplace(correction_params);
  CorrectionStats correction;
  if (want_cloud && !g_interrupted) {
    svnav::RunLogReader reader(opt.run_dir);
    Progress progress(!opt.no_progress && ::isatty(STDOUT_FILENO),
                      static_cast<int64_t>(run.frames.size()));
    svnav::RunLogRecord record;
    std::size_t index = 0;
    const Eigen::Isometry3f T_robot_cam = run.manifest.rig->T_robot_cam.cast<float>();
    std::vector<Eigen::Vector3f> points_robot;
    while (!g_interrupted && index < poses.size() && reader.next(record)) {
      const auto* f = std::get_if<svnav::FrameRecord>(&record);
      if (!f) continue;
      svnav::Pose2D& pose = poses[index++];
      if (f->disparity_px16.empty()) {
        ++frames_without_images;
        // No points: the corrector composes the odometry increment onto its last pose.
        if (corrector) pose = corrector->correct(pose, {}).T_world_robot;
        continue;
      }
      recon->filter_frame(f->disparity_px16, f->left);
      if (corrector) {
        const std::vector<Eigen::Vector3f>& cam = recon->filtered_points_cam();
        points_robot.resize(cam.size());
        for (std::size_t i = 0; i < cam.size(); ++i) points_robot[i] = T_robot_cam * cam[i];
        const svnav::PoseCorrection c = corrector->correct(pose, points_robot);
        correction.add(c, pose);
        pose = c.T_world_robot;
      }
      const svnav::FrameCloudStats s = recon->merge_filtered(pose);
      const Clock::time_point t_points = Clock::now();
      grid.integrate_points(recon->last_frame().xyz_m);
      per_point_frame.add(ms_since(t_points));
      ++frames_3d;
      per_frame_3d.add(s.total_ms);
      per_frame_3d_cpu.add(s.cpu_ms);
      stage_reproject.add(s.reproject_ms);
      stage_cluster.add(s.cluster_ms);
      if (opt.recon.remove_outliers) stage_outliers.add(s.outlier_ms);
      stage_merge.add(s.transform_merge_ms);
      points["valid_disparities"] =
          points["valid_disparities"].get<int64_t>() + s.valid_disparities;
      points["in_range"] = points["in_range"].get<int64_t>() + s.in_range;
      points["clusters"] = points["clusters"].get<int64_t>() + s.clusters;
      points["clusters_kept"] = points["clusters_kept"].get<int64_t>() + s.clusters_kept;
      points["after_clusters"] = points["after_clusters"].get<int64_t>() + s.after_clusters;
      points["after_outliers"] = points["after_outliers"].get<int64_t>() + s.after_outliers;
      progress.update(static_cast<int64_t>(index));
    }
    progress.finish();
  }

  // ---- 2D sonar layer, at the (corrected) poses ----
  Timing per_reading, per_sonar_frame;
  svnav::require(
      opt.sonar_source == "auto" || opt.sonar_source == "frames" || opt.sonar_source == "status",
      "--sonar-source must be auto, frames or status, got '" + opt.sonar_source + "'");
  const auto max_gap_ns = static_cast<int64_t>(opt.max_pose_gap_s * 1e9);
  bool from_status =
      opt.sonar_source == "status" || (opt.sonar_source == "auto" && !run.status.empty());
  if (from_status && opt.sonar_source == "auto") {
    // STATUS stamps on another clock than the frames (or far from every frame) cannot be
    // placed; then the frame records' own sonar readings are the better source.
    std::size_t placed = 0;
    for (const auto& st : run.status) {
      placed += svnav::app::pose_at(run.frames, poses, st.host_stamp_ns, max_gap_ns).has_value();
    }
    if (2 * placed < run.status.size()) {
      std::cerr << "svnav-reconstruct: warning: only " << placed << " of " << run.status.size()
                << " STATUS records lie within --max-pose-gap of a frame; using the frame "
                   "records' sonar readings\n";
      from_status = false;
    }
  }
  int64_t sonar_updates = 0, sonar_without_pose = 0, sonar_repeats_skipped = 0;
  // Readings repeated from (almost) the same pose are not independent evidence: integrating
  // each of them would make one echo's whole arc look certain. A sensor's reading is used only
  // after the robot moved --sonar-update-distance or turned --sonar-update-angle since that
  // sensor's last used reading (or when its range changed by more than one cell).
  std::array<std::optional<std::pair<svnav::Pose2D, int32_t>>, 3> last_used;
  const double update_angle_rad = svnav::deg_to_rad(opt.sonar_update_angle_deg);
  auto integrate = [&](const svnav::Pose2D& pose, const std::array<int32_t, 3>& sonar_mm) {
    const Clock::time_point t_frame = Clock::now();
    for (std::size_t s = 0; s < 3; ++s) {
      if (const auto& last = last_used[s]) {
        const svnav::Pose2D& q = last->first;
        const bool moved =
            std::hypot(pose.x_m - q.x_m, pose.y_m - q.y_m) >= opt.sonar_update_distance_m ||
            std::abs(svnav::wrap_angle(pose.theta_rad - q.theta_rad)) >= update_angle_rad ||
            std::abs(sonar_mm[s] - last->second) > opt.resolution_m * 1000.0;
        if (!moved) {
          ++sonar_repeats_skipped;
          continue;
        }
      }
      last_used[s] = std::make_pair(pose, sonar_mm[s]);
      const Clock::time_point t0 = Clock::now();
      // 0 mm = no echo: integrate() treats range <= 0 as clear-only.
      grid.integrate(pose, s, sonar_mm[s] / 1000.0);
      per_reading.add(ms_since(t0));
    }
    per_sonar_frame.add(ms_since(t_frame));
    ++sonar_updates;
  };
  if (from_status) {
    for (std::size_t i = 0; i < run.status.size() && !g_interrupted; ++i) {
      const auto pose =
          svnav::app::pose_at(run.frames, poses, run.status[i].host_stamp_ns, max_gap_ns);
      if (!pose) {
        ++sonar_without_pose;
        continue;
      }
      integrate(*pose, run.status[i].sonar_mm);
    }
  } else {
    for (std::size_t i = 0; i < run.frames.size() && !g_interrupted; ++i) {
      integrate(poses[i], run.frames[i].sonar_mm);
    }
  }

  if (g_interrupted) {
    std::cerr << "svnav-reconstruct: interrupted; no output written\n";
    return kExitInterrupted;
  }

  // ---- outputs ----
  std::error_code mkdir_error;
  fs::create_directories(opt.out_dir, mkdir_error);
  svnav::require(!mkdir_error, opt.out_dir + ": cannot create the output directory (" +
                                   mkdir_error.message() + ")");
  const fs::path out(opt.out_dir);
  json outputs = json::object();
  auto publish = [&](const char* key, const fs::path& path, const auto& write) {
    if (g_interrupted) return;
    write(path.string());
    outputs[key] = path.string();
  };
  svnav::ColouredCloud cloud;
  int64_t obstacle_points = 0;
  if (recon) {
    recon->merged_cloud(cloud);
    points["merged_voxels"] = cloud.size();
    std::vector<Eigen::Vector2d> obstacles;
    for (const Eigen::Vector3f& p : cloud.xyz_m) {
      if (p.z() >= opt.obstacle_min_height_m && p.z() <= opt.obstacle_max_height_m) {
        obstacles.emplace_back(p.x(), p.y());
      }
    }
    obstacle_points = static_cast<int64_t>(obstacles.size());
    if (!grid.empty() || !obstacles.empty()) grid.add_overlay_points(obstacles);
    publish("cloud_ply", out / "cloud.ply",
            [&](const std::string& p) { svnav::save_cloud_ply(cloud, p); });
    publish("cloud_pcd", out / "cloud.pcd",
            [&](const std::string& p) { svnav::save_cloud_pcd(cloud, p); });
    publish("cloud_png", out / "cloud.png",
            [&](const std::string& p) { svnav::save_cloud_png(cloud, poses, p); });
  }
  json map2d = {{"resolution_m", opt.resolution_m},
                {"sonar_source", from_status ? "status" : "frames"},
                {"sonar_updates", sonar_updates},
                {"sonar_updates_without_pose", sonar_without_pose},
                {"sonar_repeats_skipped", sonar_repeats_skipped},
                {"readings", grid.readings()}};
  if (!grid.empty()) {
    svnav::MapRenderParams render;
    render.overlay_min_points = opt.obstacle_min_points;
    render.fuse_point_layer = recon.has_value();  // the map to use: the fused one
    publish("map_yaml", out / "map.yaml", [&](const std::string& p) {
      const svnav::MapServerFiles files = svnav::save_map_server(grid, p);
      outputs["map_pgm"] = files.pgm_path;
    });
    if (recon) {
      svnav::MapServerParams fused;
      fused.fuse_point_layer = true;
      publish("map_fused_yaml", out / "map_fused.yaml", [&](const std::string& p) {
        outputs["map_fused_pgm"] = svnav::save_map_server(grid, p, fused).pgm_path;
      });
    }
    publish("map_png", out / "map.png",
            [&](const std::string& p) { svnav::save_map_png(grid, poses, p, render); });
    map2d["rows"] = grid.rows();
    map2d["cols"] = grid.cols();
    map2d["origin_m"] = {grid.origin_m().x(), grid.origin_m().y()};
    map2d["occupied_cells"] = cv::countNonZero(grid.occupied_raster().cells);
    map2d["stereo_obstacle_points"] = obstacle_points;
    map2d["stereo_obstacle_cells"] =
        cv::countNonZero(grid.overlay_raster(opt.obstacle_min_points).cells);
  } else {
    std::cerr << "svnav-reconstruct: warning: the run has no frames with sonar readings; no 2D "
                 "map written\n";
  }
  if (g_interrupted) {
    std::cerr << "svnav-reconstruct: interrupted; the files already written are complete\n";
    return kExitInterrupted;
  }

  json pose_correction = {{"enabled", correct_poses}};
  if (correct_poses) {
    const svnav::PoseCorrectionParams& cp = correction_params;
    pose_correction["frames"] = correction.frames;
    pose_correction["accepted"] = correction.accepted;  // registered (overlap test passed)
    pose_correction["moved"] = correction.moved;        // ... and the pose changed
    pose_correction["step_m"] = correction.step_m.summary();
    pose_correction["step_deg"] = correction.step_deg.summary();
    pose_correction["overlap"] = correction.overlap.summary();
    pose_correction["map_cells"] = corrector->map_cells();
    pose_correction["params"] = {{"resolution_m", cp.resolution_m},
                                 {"max_range_m", cp.max_range_m},
                                 {"search_xy_m", cp.search_xy_m},
                                 {"step_xy_m", cp.step_xy_m},
                                 {"search_angle_deg", svnav::rad_to_deg(cp.search_theta_rad)},
                                 {"step_angle_deg", svnav::rad_to_deg(cp.step_theta_rad)},
                                 {"sigma_m", cp.sigma_m},
                                 {"prior_weight", cp.prior_weight},
                                 {"min_gain", cp.min_gain},
                                 {"min_cells", cp.min_cells},
                                 {"min_overlap", cp.min_overlap},
                                 {"map_min_frames", cp.map_min_frames}};
  }
  // Simulated runs: how far the poses used are from the truth (odometry as logged, and the
  // poses the maps were built with).
  pose_correction["error_vs_truth"] = {{"logged", pose_error_json(run.frames, logged_poses)},
                                       {"used", pose_error_json(run.frames, poses)}};

  json log = {{"closed_cleanly", stats.closed_cleanly},
              {"truncated_records_skipped", damaged},
              {"tail", stats.tail ? damage_json(*stats.tail) : json(nullptr)},
              {"corrupt", json::array()},
              {"writer_frames_dropped", stats.writer_frames_dropped},
              {"file_bytes", stats.file_bytes}};
  for (const auto& d : stats.corrupt) log["corrupt"].push_back(damage_json(d));
  const svnav::ReconstructionParams& rp = opt.recon;
  json report = {{"software_version", svnav::kVersion},
                 {"run_dir", opt.run_dir},
                 {"output_dir", opt.out_dir},
                 {"simulated", run.simulated},
                 {"pose_source", opt.pose_source},
                 {"frames_read", run.frames.size()},
                 {"status_records_read", run.status.size()},
                 {"frames_3d", frames_3d},
                 {"frames_without_images", frames_without_images},
                 {"log", log},
                 {"params",
                  {{"max_range_m", rp.max_range_m},
                   {"pixel_stride", rp.pixel_stride},
                   {"cluster_tolerance_m", rp.cluster_tolerance_m},
                   {"min_cluster_points", rp.min_cluster_points},
                   {"remove_outliers", rp.remove_outliers},
                   {"outlier_neighbours", rp.outlier_neighbours},
                   {"outlier_stddev", rp.outlier_stddev},
                   {"voxel_size_m", rp.voxel_size_m},
                   {"resolution_m", opt.resolution_m},
                   {"sonar_source", opt.sonar_source},
                   {"max_pose_gap_s", opt.max_pose_gap_s},
                   {"sonar_update_distance_m", opt.sonar_update_distance_m},
                   {"sonar_update_angle_deg", opt.sonar_update_angle_deg},
                   {"sonar_model",
                    {{"beam_deg", svnav::rad_to_deg(opt.sonar_model.beam_width_rad)},
                     {"max_range_m", opt.sonar_model.max_range_m},
                     {"no_echo_clear_range_m", opt.sonar_model.no_echo_clear_range_m},
                     {"log_odds_hit", opt.sonar_model.log_odds_hit},
                     {"hit_full_range_m", opt.sonar_model.hit_full_range_m},
                     {"hit_concentration_max", opt.sonar_model.hit_concentration_max},
                     {"log_odds_miss", opt.sonar_model.log_odds_miss},
                     {"occluder_log_odds", opt.sonar_model.occluder_log_odds}}},
                   {"obstacle_min_height_m", opt.obstacle_min_height_m},
                   {"obstacle_max_height_m", opt.obstacle_max_height_m},
                   {"obstacle_min_points", opt.obstacle_min_points},
                   {"stereo_layer",
                    {{"floor_max_height_m", opt.point_layer.floor_max_height_m},
                     {"log_odds_hit", opt.point_layer.log_odds_hit},
                     {"log_odds_miss", opt.point_layer.log_odds_miss},
                     {"log_odds_min", opt.point_layer.log_odds_min},
                     {"log_odds_max", opt.point_layer.log_odds_max}}}}},
                 {"pose_correction", pose_correction},
                 {"points", recon ? points : json(nullptr)},
                 {"timing_ms",
                  {{"cloud_per_frame", per_frame_3d.summary()},
                   {"cloud_per_frame_cpu", per_frame_3d_cpu.summary()},
                   {"cloud_stages",
                    {{"reproject", stage_reproject.summary()},
                     {"clusters", stage_cluster.summary()},
                     {"outliers", stage_outliers.summary()},
                     {"transform_merge", stage_merge.summary()}}},
                   {"map2d_per_sonar_reading", per_reading.summary()},
                   {"map2d_per_frame_of_3_readings", per_sonar_frame.summary()},
                   {"map2d_per_stereo_frame", per_point_frame.summary()},
                   {"pose_correction_per_frame", correction.ms.summary()}}},
                 {"map2d", map2d},
                 {"outputs", outputs}};
  report["outputs"]["report"] = (out / "report.json").string();
  write_text_file(out / "report.json", report.dump(2) + "\n");

  auto median_of = [&](const char* key) {
    const json& t = report["timing_ms"][key];
    return t.is_object() ? t.value("median", 0.0) : 0.0;
  };
  std::cout << "frames read: " << run.frames.size() << (stats.tail ? " (log truncated)" : "")
            << "\n";
  if (recon) {
    std::cout << "cloud: " << cloud.size() << " points; 3D median " << median_of("cloud_per_frame")
              << " ms/frame (" << median_of("cloud_per_frame_cpu") << " ms CPU)\n";
  }
  std::cout << "map: " << grid.readings() << " sonar readings; 2D median "
            << median_of("map2d_per_frame_of_3_readings") << " ms per update of 3 readings\n";
  std::cout << "wrote " << (out / "report.json").string() << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  CLI::App cli{
      "Rebuild a 3D point cloud and a 2D occupancy map from a run log "
      "(docs/reconstruction.md)",
      "svnav-reconstruct"};
  Options opt;
  svnav::ReconstructionParams& rp = opt.recon;
  double sonar_beam_deg = svnav::rad_to_deg(opt.sonar_model.beam_width_rad);
  cli.add_option("RUN_DIR", opt.run_dir, "Run directory written by svnav-drive --log")->required();
  cli.add_option("-o,--output", opt.out_dir,
                 "Output directory (created if missing; existing outputs are replaced)")
      ->required();
  cli.add_option("--max-range", rp.max_range_m,
                 "3D: drop points deeper than this along the camera axis, m")
      ->capture_default_str();
  cli.add_option("--stride", rp.pixel_stride, "3D: use every n-th pixel in x and y, 1..8")
      ->capture_default_str();
  cli.add_option("--cluster-tolerance", rp.cluster_tolerance_m,
                 "3D: Euclidean cluster neighbour distance at 1 m depth (scales with depth^2), m")
      ->capture_default_str();
  cli.add_option("--min-cluster", rp.min_cluster_points,
                 "3D: drop clusters with fewer points (after the stride), points")
      ->capture_default_str();
  cli.add_flag("--outlier-removal", rp.remove_outliers,
               "3D: also run PCL statistical outlier removal on each frame (default off)");
  cli.add_option("--outlier-neighbours", rp.outlier_neighbours,
                 "3D: neighbours of the outlier statistics, points")
      ->capture_default_str();
  cli.add_option("--outlier-stddev", rp.outlier_stddev,
                 "3D: outlier threshold, standard deviations above the mean distance")
      ->capture_default_str();
  cli.add_option("--voxel", rp.voxel_size_m, "3D: merge voxel edge, m")->capture_default_str();
  cli.add_flag("--no-cloud", opt.no_cloud,
               "Build only the 2D map (runs without calibration or images)");
  cli.add_option("--pose", opt.pose_source,
                 "Poses: 'odometry' (logged) or 'truth' (sim.truth events of simulated runs)")
      ->capture_default_str();
  cli.add_option("--resolution", opt.resolution_m, "2D: grid cell size, m")->capture_default_str();
  cli.add_option("--sonar-mounts", opt.sonar_mounts,
                 "2D: 'x,y,yaw_deg;x,y,yaw_deg;x,y,yaw_deg' (left;centre;right, robot frame, m "
                 "and deg); 'auto' = the simulator's mounts for simulated runs, else map2d's")
      ->capture_default_str();
  cli.add_option("--sonar-source", opt.sonar_source,
                 "2D: readings from 'status' records (poses interpolated between frames), "
                 "'frames', or 'auto' (status when the log has any)")
      ->capture_default_str();
  svnav::SonarModelParams& sm = opt.sonar_model;
  cli.add_option("--sonar-beam", sonar_beam_deg, "2D: full opening angle of the sonar cone, deg")
      ->capture_default_str();
  cli.add_option("--sonar-max-range", sm.max_range_m,
                 "2D: readings at or beyond this are 'no echo', m")
      ->capture_default_str();
  cli.add_option("--sonar-no-echo-clear", sm.no_echo_clear_range_m,
                 "2D: how far a no-echo reading clears, m")
      ->capture_default_str();
  cli.add_option("--sonar-hit", sm.log_odds_hit, "2D: log-odds added at an echo on the beam axis")
      ->capture_default_str();
  cli.add_option("--sonar-hit-full-range", sm.hit_full_range_m,
                 "2D: echoes up to this range get the full hit, farther ones hit * this / range, m")
      ->capture_default_str();
  cli.add_option("--sonar-hit-concentration", sm.hit_concentration_max,
                 "2D: up to this factor, an echo's arc evidence goes to the arc cells not yet "
                 "confidently free (1 = off)")
      ->capture_default_str();
  cli.add_option("--sonar-miss", sm.log_odds_miss, "2D: log-odds added to free cells (< 0)")
      ->capture_default_str();
  cli.add_option("--sonar-occluder", sm.occluder_log_odds,
                 "2D: stereo-layer log-odds from which a cell blocks the sonar cone (the cone "
                 "clears neither it nor what lies behind it); 0 = off")
      ->capture_default_str();
  cli.add_option("--sonar-update-distance", opt.sonar_update_distance_m,
                 "2D: a sensor's reading is used after the robot moved this far since its last "
                 "used one (or turned --sonar-update-angle, or the range changed), m; 0 = all")
      ->capture_default_str();
  cli.add_option("--sonar-update-angle", opt.sonar_update_angle_deg,
                 "2D: a sensor's reading is also used after the robot turned this much since "
                 "its last used one, deg")
      ->capture_default_str();
  cli.add_option("--max-pose-gap", opt.max_pose_gap_s,
                 "2D: status readings farther than this from a frame pose are skipped, s")
      ->capture_default_str();
  cli.add_option("--obstacle-min-height", opt.obstacle_min_height_m,
                 "2D stereo layer: lowest cloud point counted as an obstacle, m above the floor")
      ->capture_default_str();
  cli.add_option("--obstacle-max-height", opt.obstacle_max_height_m,
                 "2D stereo layer: highest cloud point counted (robot height), m")
      ->capture_default_str();
  cli.add_option(
         "--obstacle-min-points", opt.obstacle_min_points,
         "2D stereo layer: points a cell needs (per frame for map_fused, in the merged cloud "
         "for the orange cells of map.png), points")
      ->capture_default_str();
  svnav::PointLayerParams& pl = opt.point_layer;
  cli.add_option("--stereo-floor-height", pl.floor_max_height_m,
                 "2D stereo layer: cloud points within this of the floor mark their cell free, m")
      ->capture_default_str();
  cli.add_option("--stereo-hit", pl.log_odds_hit,
                 "2D stereo layer: log-odds added per frame to a cell with obstacle points")
      ->capture_default_str();
  cli.add_option("--stereo-miss", pl.log_odds_miss,
                 "2D stereo layer: log-odds added per frame to a cell with only floor points (< 0)")
      ->capture_default_str();
  svnav::PoseCorrectionParams& pc = opt.correction;
  double match_angle_deg = svnav::rad_to_deg(pc.search_theta_rad);
  bool pose_correction = false, no_pose_correction = false;
  cli.add_flag("--pose-correction", pose_correction,
               "Correct each frame's odometry pose by registering its stereo obstacle points "
               "against the map of the earlier frames (2D correlative scan-to-map matching), when "
               "the registration is unambiguous (only with the cloud and --pose odometry). Off by "
               "default: on simulated runs it helps as often as it hurts (docs/reconstruction.md)");
  cli.add_flag("--no-pose-correction", no_pose_correction,
               "Use the logged odometry poses as they are (the default)")
      ->excludes("--pose-correction");
  cli.add_option("--match-search", pc.search_xy_m,
                 "Pose correction: translation search window, +- m around the odometry")
      ->capture_default_str();
  cli.add_option("--match-search-angle", match_angle_deg,
                 "Pose correction: rotation search window, +- deg around the odometry")
      ->capture_default_str();
  cli.add_option("--match-sigma", pc.sigma_m,
                 "Pose correction: width of the likelihood field around map points, m")
      ->capture_default_str();
  cli.add_option("--match-min-overlap", pc.min_overlap,
                 "Pose correction: share of a frame's obstacle cells that must lie within 2 "
                 "sigma of the map for the correction to be accepted, 0..1")
      ->capture_default_str();
  cli.add_option("--match-prior", pc.prior_weight,
                 "Pose correction: cost of leaving the odometry at the window's edge, in mean "
                 "likelihood units")
      ->capture_default_str();
  cli.add_option("--match-min-gain", pc.min_gain,
                 "Pose correction: the registered pose must beat the odometry's by this much "
                 "(mean likelihood, 0..1), else the odometry stands")
      ->capture_default_str();
  cli.add_option("--match-min-cells", pc.min_cells,
                 "Pose correction: obstacle cells a frame needs to be registered, cells")
      ->capture_default_str();
  cli.add_option("--match-max-range", pc.max_range_m,
                 "Pose correction: frame points farther from the robot are not matched, m")
      ->capture_default_str();
  cli.add_option("--match-map-min-frames", pc.map_min_frames,
                 "Pose correction: frames a map cell needs before frames are matched to it")
      ->capture_default_str();
  cli.add_flag("--no-progress", opt.no_progress,
               "No progress bar (it is shown only when stdout is a terminal anyway)");
  return svnav::app::run(cli, argc, argv, [&] {
    opt.sonar_model.beam_width_rad = svnav::deg_to_rad(sonar_beam_deg);
    opt.correction.search_theta_rad = svnav::deg_to_rad(match_angle_deg);
    opt.pose_correction = pose_correction && !no_pose_correction;
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    return reconstruct(opt);
  });
}
