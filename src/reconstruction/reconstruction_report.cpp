// save_reconstruction and report.json: svnav-reconstruct's output files of a
// ReconstructionResult.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <string>
#include <system_error>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "publish_file.hpp"
#include "svnav/error.hpp"
#include "svnav/reconstruction.hpp"
#include "svnav/version.hpp"

namespace svnav {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

double round4(double v) {
  return std::round(v * 1e4) / 1e4;
}

json summary_json(const std::vector<double>& ms) {
  if (ms.empty()) return nullptr;
  const TimingSummary s = summarize(ms);
  return {{"count", s.count},
          {"median", round4(s.median)},
          {"p95", round4(s.p95)},
          {"mean", round4(s.mean)},
          {"max", round4(s.max)}};
}

// Position and heading error of `poses` against the true poses (null without any).
json pose_error_json(const std::vector<std::optional<Pose2D>>& truth,
                     const std::vector<Pose2D>& poses) {
  std::vector<double> position_m, heading_deg;
  double final_m = 0.0, final_deg = 0.0;
  for (std::size_t i = 0; i < truth.size() && i < poses.size(); ++i) {
    if (!truth[i]) continue;
    const Pose2D& t = *truth[i];
    final_m = std::hypot(poses[i].x_m - t.x_m, poses[i].y_m - t.y_m);
    final_deg = std::abs(rad_to_deg(wrap_angle(poses[i].theta_rad - t.theta_rad)));
    position_m.push_back(final_m);
    heading_deg.push_back(final_deg);
  }
  if (position_m.empty()) return nullptr;
  return {{"position_m", summary_json(position_m)},
          {"heading_deg", summary_json(heading_deg)},
          {"final_position_m", round4(final_m)},
          {"final_heading_deg", round4(final_deg)}};
}

json damage_json(const LogDamage& d) {
  return {{"offset", d.offset}, {"bytes", d.bytes}, {"reason", d.reason}};
}

const char* name_of(SonarSource s) {
  switch (s) {
    case SonarSource::kAuto:
      return "auto";
    case SonarSource::kFrames:
      return "frames";
    case SonarSource::kStatus:
      return "status";
  }
  return "?";
}

json params_json(const RunReconstructionParams& p) {
  const ReconstructionParams& rp = p.cloud;
  const SonarModelParams& sm = p.grid.sonar;
  const PointLayerParams& pl = p.grid.points;
  return {{"max_range_m", rp.max_range_m},
          {"pixel_stride", rp.pixel_stride},
          {"cluster_tolerance_m", rp.cluster_tolerance_m},
          {"min_cluster_points", rp.min_cluster_points},
          {"remove_outliers", rp.remove_outliers},
          {"outlier_neighbours", rp.outlier_neighbours},
          {"outlier_stddev", rp.outlier_stddev},
          {"voxel_size_m", rp.voxel_size_m},
          {"resolution_m", p.grid.resolution_m},
          {"sonar_source", name_of(p.sonar_source)},
          {"max_pose_gap_s", p.max_pose_gap_s},
          {"sonar_update_distance_m", p.sonar_update_distance_m},
          {"sonar_update_angle_deg", rad_to_deg(p.sonar_update_angle_rad)},
          {"sonar_model",
           {{"beam_deg", rad_to_deg(sm.beam_width_rad)},
            {"max_range_m", sm.max_range_m},
            {"no_echo_clear_range_m", sm.no_echo_clear_range_m},
            {"log_odds_hit", sm.log_odds_hit},
            {"hit_full_range_m", sm.hit_full_range_m},
            {"hit_concentration_max", sm.hit_concentration_max},
            {"log_odds_miss", sm.log_odds_miss},
            {"occluder_log_odds", sm.occluder_log_odds}}},
          {"obstacle_min_height_m", pl.obstacle_min_height_m},
          {"obstacle_max_height_m", pl.obstacle_max_height_m},
          {"obstacle_min_points", pl.min_points},
          {"stereo_layer",
           {{"floor_max_height_m", pl.floor_max_height_m},
            {"log_odds_hit", pl.log_odds_hit},
            {"log_odds_miss", pl.log_odds_miss},
            {"log_odds_min", pl.log_odds_min},
            {"log_odds_max", pl.log_odds_max}}}};
}

json pose_correction_json(const ReconstructionResult& r) {
  const PoseCorrectionSummary& c = r.pose_correction;
  json out = {{"enabled", c.enabled}};
  if (c.enabled) {
    const PoseCorrectionParams& cp = r.params.correction;
    out["frames"] = c.frames;
    out["accepted"] = c.accepted;  // registered (overlap test passed)
    out["moved"] = c.moved;        // ... and the pose changed
    out["step_m"] = summary_json(c.step_m);
    out["step_deg"] = summary_json(c.step_deg);
    out["overlap"] = summary_json(c.overlap);
    out["map_cells"] = c.map_cells;
    out["params"] = {{"resolution_m", cp.resolution_m},
                     {"max_range_m", cp.max_range_m},
                     {"search_xy_m", cp.search_xy_m},
                     {"step_xy_m", cp.step_xy_m},
                     {"search_angle_deg", rad_to_deg(cp.search_theta_rad)},
                     {"step_angle_deg", rad_to_deg(cp.step_theta_rad)},
                     {"sigma_m", cp.sigma_m},
                     {"prior_weight", cp.prior_weight},
                     {"min_gain", cp.min_gain},
                     {"min_cells", cp.min_cells},
                     {"min_overlap", cp.min_overlap},
                     {"map_min_frames", cp.map_min_frames}};
  }
  // Simulated runs: how far the poses used are from the truth (as logged, and the poses the
  // maps were built with).
  out["error_vs_truth"] = {{"logged", pose_error_json(r.true_poses, r.logged_poses)},
                           {"used", pose_error_json(r.true_poses, r.poses)}};
  return out;
}

json topology_json(const ReconstructionResult& r) {
  if (!r.params.build_topology || r.grid.empty()) return nullptr;
  const TopologicalMap& t = r.topology;
  json kinds = json::object();
  for (PlaceKind k : {PlaceKind::Room, PlaceKind::Junction, PlaceKind::Corner, PlaceKind::End}) {
    kinds[to_string(k)] = std::count_if(t.places.begin(), t.places.end(),
                                        [k](const Place& p) { return p.kind == k; });
  }
  double length_m = 0.0;
  for (const Link& l : t.links) length_m += l.length_m;
  const TopologyParams& p = r.params.topology.graph;
  return {{"places", t.places.size()},
          {"links", t.links.size()},
          {"kinds", kinds},
          {"links_length_m", round4(length_m)},
          {"map", r.params.build_cloud ? "fused" : "sonar"},
          {"params",
           {{"robot_radius_m", p.robot_radius_m},
            {"prune_ratio", p.prune_ratio},
            {"min_branch_m", p.min_branch_m},
            {"merge_ratio", p.merge_ratio},
            {"corner_angle_deg", p.corner_angle_deg},
            {"room_radius_m", p.room_radius_m},
            {"min_isolated_radius_m", p.min_isolated_radius_m},
            {"footprint_radius_m", r.params.topology.footprint_radius_m},
            {"fill_gaps_m", r.params.topology.fill_gaps_m}}}};
}

json map2d_json(const ReconstructionResult& r) {
  const OccupancyGrid& grid = r.grid;
  json map2d = {{"resolution_m", r.params.grid.resolution_m},
                {"sonar_source", name_of(r.sonar_source)},
                {"sonar_updates", r.sonar_updates},
                {"sonar_updates_without_pose", r.sonar_updates_without_pose},
                {"sonar_repeats_skipped", r.sonar_repeats_skipped},
                {"readings", grid.readings()}};
  if (!grid.empty()) {
    map2d["rows"] = grid.rows();
    map2d["cols"] = grid.cols();
    map2d["origin_m"] = {grid.origin_m().x(), grid.origin_m().y()};
    map2d["occupied_cells"] = cv::countNonZero(grid.occupied_raster().cells);
    map2d["stereo_obstacle_points"] = r.stereo_obstacle_points;
    map2d["stereo_obstacle_cells"] =
        cv::countNonZero(grid.overlay_raster(r.params.grid.points.min_points).cells);
  }
  return map2d;
}

}  // namespace

TimingSummary summarize(const std::vector<double>& values) {
  TimingSummary out;
  if (values.empty()) return out;
  std::vector<double> s = values;
  std::sort(s.begin(), s.end());
  auto at = [&](double q) {
    return s[std::min(s.size() - 1, static_cast<std::size_t>(q * (s.size() - 1) + 0.5))];
  };
  double sum = 0.0;
  for (double v : s) sum += v;
  out.count = static_cast<int64_t>(s.size());
  out.median = at(0.5);
  out.p95 = at(0.95);
  out.mean = sum / s.size();
  out.max = s.back();
  return out;
}

std::string reconstruction_report_json(const ReconstructionResult& r, const fs::path& out_dir,
                                       const ReconstructionFiles& files) {
  const RunLogReadStats& stats = r.log;
  json log = {{"closed_cleanly", stats.closed_cleanly},
              {"truncated_records_skipped",
               static_cast<int64_t>(stats.corrupt.size()) + (stats.tail ? 1 : 0)},
              {"tail", stats.tail ? damage_json(*stats.tail) : json(nullptr)},
              {"corrupt", json::array()},
              {"writer_frames_dropped", stats.writer_frames_dropped},
              {"file_bytes", stats.file_bytes}};
  for (const auto& d : stats.corrupt) log["corrupt"].push_back(damage_json(d));
  json points = nullptr;
  if (r.params.build_cloud) {
    const FrameCloudStats& p = r.points;
    points = {{"valid_disparities", p.valid_disparities},
              {"in_range", p.in_range},
              {"clusters", p.clusters},
              {"clusters_kept", p.clusters_kept},
              {"after_clusters", p.after_clusters},
              {"after_outliers", p.after_outliers},
              {"merged_voxels", r.cloud.size()}};
  }
  const ReconstructionTimings& t = r.timing_ms;
  json outputs = json::object();
  for (const auto& [key, path] : files.paths) outputs[key] = path;
  const json report = {
      {"software_version", kVersion},
      {"run_dir", r.run_dir.string()},
      {"output_dir", out_dir.string()},
      {"simulated", r.simulated},
      {"pose_source", r.params.pose_source == PoseSource::kTruth ? "truth" : "odometry"},
      {"frames_read", r.frames_read},
      {"status_records_read", r.status_records_read},
      {"frames_3d", r.frames_3d},
      {"frames_without_images", r.frames_without_images},
      {"log", log},
      {"params", params_json(r.params)},
      {"pose_correction", pose_correction_json(r)},
      {"points", points},
      {"timing_ms",
       {{"cloud_per_frame", summary_json(t.cloud_per_frame)},
        {"cloud_per_frame_cpu", summary_json(t.cloud_per_frame_cpu)},
        {"cloud_stages",
         {{"reproject", summary_json(t.reproject)},
          {"clusters", summary_json(t.clusters)},
          {"outliers", summary_json(t.outliers)},
          {"transform_merge", summary_json(t.transform_merge)}}},
        {"map2d_per_sonar_reading", summary_json(t.map2d_per_sonar_reading)},
        {"map2d_per_frame_of_3_readings", summary_json(t.map2d_per_frame_of_3_readings)},
        {"map2d_per_stereo_frame", summary_json(t.map2d_per_stereo_frame)},
        {"pose_correction_per_frame", summary_json(t.pose_correction_per_frame)},
        {"topology", summary_json(t.topology)}}},
      {"map2d", map2d_json(r)},
      {"topology", topology_json(r)},
      {"outputs", outputs}};
  return report.dump(2) + "\n";
}

ReconstructionFiles save_reconstruction(const ReconstructionResult& r, const fs::path& out_dir,
                                        const std::atomic<bool>* cancel) {
  require(!r.cancelled, "save_reconstruction: the reconstruction was cancelled (partial result)");
  require(!fs::exists(out_dir) || fs::is_directory(out_dir),
          out_dir.string() + ": exists and is not a directory");
  std::error_code mkdir_error;
  fs::create_directories(out_dir, mkdir_error);
  require(!mkdir_error, out_dir.string() + ": cannot create the output directory (" +
                            mkdir_error.message() + ")");
  ReconstructionFiles files;
  // Writes one file unless cancelled; `write` may add more paths (a PGM next to its YAML).
  auto publish = [&](const char* key, const fs::path& path, const auto& write) {
    if (!files.complete || (cancel && cancel->load())) {
      files.complete = false;
      return;
    }
    write(path.string());
    files.paths[key] = path.string();
  };
  const bool with_cloud = r.params.build_cloud;
  if (with_cloud) {
    publish("cloud_ply", out_dir / "cloud.ply",
            [&](const std::string& p) { save_cloud_ply(r.cloud, p); });
    publish("cloud_pcd", out_dir / "cloud.pcd",
            [&](const std::string& p) { save_cloud_pcd(r.cloud, p); });
    publish("cloud_png", out_dir / "cloud.png",
            [&](const std::string& p) { save_cloud_png(r.cloud, r.poses, p); });
  }
  if (!r.grid.empty()) {
    MapRenderParams render;
    render.overlay_min_points = r.params.grid.points.min_points;
    render.fuse_point_layer = with_cloud;  // the map to use: the fused one
    publish("map_yaml", out_dir / "map.yaml", [&](const std::string& p) {
      files.paths["map_pgm"] = save_map_server(r.grid, p).pgm_path;
    });
    if (with_cloud) {
      MapServerParams fused;
      fused.fuse_point_layer = true;
      publish("map_fused_yaml", out_dir / "map_fused.yaml", [&](const std::string& p) {
        files.paths["map_fused_pgm"] = save_map_server(r.grid, p, fused).pgm_path;
      });
    }
    if (!r.params.build_topology) {
      publish("map_png", out_dir / "map.png",
              [&](const std::string& p) { save_map_png(r.grid, r.poses, p, render); });
    } else {
      publish("map_png", out_dir / "map.png", [&](const std::string& p) {
        cv::Mat image = render_map(r.grid, r.poses, render);
        draw_topology(image, r.topology, render_map_frame(r.grid, r.poses, render));
        std::vector<uint8_t> png;
        require(cv::imencode(".png", image, png), p + ": PNG encoding failed");
        publish_file(p, [&](const std::string& tmp) {
          std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
          out.write(reinterpret_cast<const char*>(png.data()),
                    static_cast<std::streamsize>(png.size()));
          return static_cast<bool>(out.flush());
        });
      });
      publish("topology", out_dir / "topology.json",
              [&](const std::string& p) { save_topology_json(r.topology, p); });
    }
  }
  if (!files.complete || (cancel && cancel->load())) {
    files.complete = false;
    return files;
  }
  const fs::path report = out_dir / "report.json";
  files.paths["report"] = report.string();
  const std::string text = reconstruction_report_json(r, out_dir, files);
  publish_file(report.string(), [&](const std::string& tmp) {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << text;
    return static_cast<bool>(out.flush());
  });
  return files;
}

}  // namespace svnav
