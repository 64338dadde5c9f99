// svnav-reconstruct RUN_DIR -o OUT_DIR: offline 3D point-cloud map and 2D ultrasound map from a
// run directory (docs/reconstruction.md). Option parsing around svnav::reconstruct_run and
// svnav::save_reconstruction; Ctrl-C sets the flag both poll, so an output file is either
// complete or absent.
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "app.hpp"
#include "svnav/error.hpp"
#include "svnav/reconstruction.hpp"

namespace fs = std::filesystem;

namespace {

// Set by SIGINT/SIGTERM; the library polls it (std::atomic<bool> is lock-free here, so the
// handler may store to it).
std::atomic<bool> g_interrupted{false};
static_assert(std::atomic<bool>::is_always_lock_free);

void on_signal(int) {
  g_interrupted = true;
}

constexpr int kExitInterrupted = 130;

struct Options {
  std::string run_dir, out_dir;
  svnav::RunReconstructionParams params;
  std::string sonar_mounts = "auto";
  bool no_progress = false;
};

// "x,y,yaw_deg;x,y,yaw_deg;x,y,yaw_deg" (robot frame, metres, degrees CCW).
std::vector<svnav::SonarMount> parse_mounts(const std::string& text) {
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

// "3D [####....] done/total frames" on a terminal.
void draw_progress(svnav::ReconstructionStage stage, int64_t done, int64_t total) {
  if (stage != svnav::ReconstructionStage::kCloud || total <= 0) return;
  const int width = 40;
  const int filled = static_cast<int>(width * done / total);
  std::printf("\r3D [%s%s] %lld/%lld frames", std::string(filled, '#').c_str(),
              std::string(width - filled, '.').c_str(), static_cast<long long>(done),
              static_cast<long long>(total));
  std::fflush(stdout);
}

int reconstruct(const Options& opt) {
  svnav::RunReconstructionParams params = opt.params;
  params.auto_sonar_mounts = opt.sonar_mounts == "auto";
  if (!params.auto_sonar_mounts) params.grid.mounts = parse_mounts(opt.sonar_mounts);
  params.validate();
  svnav::require(!fs::exists(opt.out_dir) || fs::is_directory(opt.out_dir),
                 opt.out_dir + ": exists and is not a directory");
  const bool bar = !opt.no_progress && ::isatty(STDOUT_FILENO);
  const svnav::ReconstructionResult r = svnav::reconstruct_run(
      opt.run_dir, params, bar ? draw_progress : svnav::ReconstructionProgress{}, &g_interrupted);
  if (bar && params.build_cloud && r.frames_read > 0) std::printf("\n");
  for (const std::string& w : r.warnings) {
    std::cerr << "svnav-reconstruct: warning: " << w << '\n';
  }
  if (r.cancelled) {
    std::cerr << "svnav-reconstruct: interrupted at frame " << r.frames_3d + r.frames_without_images
              << " of " << r.frames_read << "; no output written\n";
    return kExitInterrupted;
  }
  const svnav::ReconstructionFiles files =
      svnav::save_reconstruction(r, opt.out_dir, &g_interrupted);
  if (!files.complete) {
    std::cerr << "svnav-reconstruct: interrupted; the files already written are complete\n";
    return kExitInterrupted;
  }
  std::cout << "frames read: " << r.frames_read << (r.log.tail ? " (log truncated)" : "") << "\n";
  if (params.build_cloud) {
    std::cout << "cloud: " << r.cloud.size() << " points; 3D median "
              << svnav::summarize(r.timing_ms.cloud_per_frame).median << " ms/frame ("
              << svnav::summarize(r.timing_ms.cloud_per_frame_cpu).median << " ms CPU)\n";
  }
  std::cout << "map: " << r.grid.readings() << " sonar readings; 2D median "
            << svnav::summarize(r.timing_ms.map2d_per_frame_of_3_readings).median
            << " ms per update of 3 readings\n";
  if (params.build_topology && !r.grid.empty()) {
    std::cout << "topology: " << r.topology.places.size() << " places, " << r.topology.links.size()
              << " links (" << files.paths.at("topology") << ")\n";
  }
  std::cout << "wrote " << files.paths.at("report") << "\n";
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
  svnav::RunReconstructionParams& params = opt.params;
  svnav::ReconstructionParams& rp = params.cloud;
  svnav::PointLayerParams& pl = params.grid.points;
  double sonar_beam_deg = svnav::rad_to_deg(params.grid.sonar.beam_width_rad);
  double update_angle_deg = svnav::rad_to_deg(params.sonar_update_angle_rad);
  bool no_cloud = false;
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
  cli.add_flag("--no-cloud", no_cloud,
               "Build only the 2D map (runs without calibration or images)");
  std::string pose = "odometry", sonar_source = "auto";
  cli.add_option("--pose", pose,
                 "Poses: 'odometry' (logged) or 'truth' (sim.truth events of simulated runs)")
      ->check(CLI::IsMember({"odometry", "truth"}))
      ->capture_default_str();
  cli.add_option("--resolution", params.grid.resolution_m, "2D: grid cell size, m")
      ->capture_default_str();
  cli.add_option("--sonar-mounts", opt.sonar_mounts,
                 "2D: 'x,y,yaw_deg;x,y,yaw_deg;x,y,yaw_deg' (left;centre;right, robot frame, m "
                 "and deg); 'auto' = the simulator's mounts for simulated runs, else map2d's")
      ->capture_default_str();
  cli.add_option("--sonar-source", sonar_source,
                 "2D: readings from 'status' records (poses interpolated between frames), "
                 "'frames', or 'auto' (status when the log has any)")
      ->check(CLI::IsMember({"auto", "frames", "status"}))
      ->capture_default_str();
  svnav::SonarModelParams& sm = params.grid.sonar;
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
  cli.add_option("--sonar-update-distance", params.sonar_update_distance_m,
                 "2D: a sensor's reading is used after the robot moved this far since its last "
                 "used one (or turned --sonar-update-angle, or the range changed), m; 0 = all")
      ->capture_default_str();
  cli.add_option("--sonar-update-angle", update_angle_deg,
                 "2D: a sensor's reading is also used after the robot turned this much since "
                 "its last used one, deg")
      ->capture_default_str();
  cli.add_option("--max-pose-gap", params.max_pose_gap_s,
                 "2D: status readings farther than this from a frame pose are skipped, s")
      ->capture_default_str();
  cli.add_option("--obstacle-min-height", pl.obstacle_min_height_m,
                 "2D stereo layer: lowest cloud point counted as an obstacle, m above the floor")
      ->capture_default_str();
  cli.add_option("--obstacle-max-height", pl.obstacle_max_height_m,
                 "2D stereo layer: highest cloud point counted (robot height), m")
      ->capture_default_str();
  cli.add_option(
         "--obstacle-min-points", pl.min_points,
         "2D stereo layer: points a cell needs (per frame for map_fused, in the merged cloud "
         "for the orange cells of map.png), points")
      ->capture_default_str();
  cli.add_option("--stereo-floor-height", pl.floor_max_height_m,
                 "2D stereo layer: cloud points within this of the floor mark their cell free, m")
      ->capture_default_str();
  cli.add_option("--stereo-hit", pl.log_odds_hit,
                 "2D stereo layer: log-odds added per frame to a cell with obstacle points")
      ->capture_default_str();
  cli.add_option("--stereo-miss", pl.log_odds_miss,
                 "2D stereo layer: log-odds added per frame to a cell with only floor points (< 0)")
      ->capture_default_str();
  svnav::PoseCorrectionParams& pc = params.correction;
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
  bool no_topology = false;
  cli.add_flag("--no-topology", no_topology,
               "No topology.json and no places drawn on map.png (the topological map of the 2D "
               "map: rooms, junctions, corners, corridor ends and the links between them)");
  cli.add_option("--topology-robot-radius", params.topology.graph.robot_radius_m,
                 "Topology: the rover's radius; places and links keep this far from anything not "
                 "free, m")
      ->capture_default_str();
  cli.add_flag("--no-progress", opt.no_progress,
               "No progress bar (it is shown only when stdout is a terminal anyway)");
  return svnav::app::run(cli, argc, argv, [&] {
    params.build_cloud = !no_cloud;
    params.build_topology = !no_topology;
    params.pose_source = pose == "truth" ? svnav::PoseSource::kTruth : svnav::PoseSource::kOdometry;
    params.sonar_source = sonar_source == "status"   ? svnav::SonarSource::kStatus
                          : sonar_source == "frames" ? svnav::SonarSource::kFrames
                                                     : svnav::SonarSource::kAuto;
    params.grid.sonar.beam_width_rad = svnav::deg_to_rad(sonar_beam_deg);
    params.sonar_update_angle_rad = svnav::deg_to_rad(update_angle_deg);
    pc.search_theta_rad = svnav::deg_to_rad(match_angle_deg);
    pc.obstacle_min_height_m = pl.obstacle_min_height_m;  // one height band for both
    pc.obstacle_max_height_m = pl.obstacle_max_height_m;
    params.correct_poses = pose_correction && !no_pose_correction;
    return reconstruct(opt);
  });
}
