// Offline 3D reconstruction: per-frame coloured point clouds from disparity maps, filtered
// (range cut, Euclidean clusters below a minimum size dropped, optional statistical outlier
// removal), placed in the world by the robot pose and the camera mount, and merged into a voxel
// map; PLY/PCD output and a rendered preview image. reconstruct_run does all of it for a run
// directory (svnav-reconstruct is that call with options): cloud, 2D occupancy grid from the
// sonar and the stereo layer, optional pose correction.
//
// Target svnav::reconstruction (libsvnav_reconstruction.a). PCL does the filtering and the file
// I/O, but no PCL header is included here: robot code that links only svnav::svnav does not
// need PCL, and users of this header need PCL only at link time (the CMake package finds it).
//
// Frames: points come out of the rectified left camera (cam: x right, y down, z forward) and are
// stored in the world frame (z up): p_world = T_world_robot * T_robot_cam * p_cam.
#pragma once

#include <opencv2/core.hpp>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "svnav/geometry.hpp"
#include "svnav/map2d.hpp"
#include "svnav/planning.hpp"
#include "svnav/runlog.hpp"
#include "svnav/stereo_rig.hpp"

namespace svnav {

/// Parameters of CloudReconstructor.
struct ReconstructionParams {
  /// Points deeper than this (Z along the camera's optical axis) are dropped, metres, in
  /// (0, 50]. The depth error grows with Z^2 / (f * baseline): about 3 cm at 2 m for the
  /// paper's rig and a quarter-pixel disparity error.
  double max_range_m = 2.0;
  /// Every pixel_stride-th pixel in x and y is reprojected, 1..8. 2 keeps the pixel footprint
  /// (stride * Z / f: 7 mm at 2 m for f = 550 px) below the default 1 cm voxel, so the merged map
  /// loses nothing, at a quarter of the work.
  int pixel_stride = 2;
  /// Euclidean cluster extraction: neighbouring image points closer than
  /// cluster_tolerance_m * (Z / 1 m)^2 belong to one cluster (the tolerance grows with the
  /// depth noise), metres at 1 m depth, in (0, 1].
  double cluster_tolerance_m = 0.02;
  /// Clusters with fewer points (after the stride) are dropped as noise; 1 keeps every point.
  /// >= 1.
  int min_cluster_points = 50;
  /// Statistical outlier removal (PCL): drop points whose mean distance to their
  /// outlier_neighbours nearest neighbours exceeds the mean over the frame by more than
  /// outlier_stddev standard deviations. Off by default: cluster filtering removes most
  /// outliers and this step costs a k-d tree per frame.
  bool remove_outliers = false;
  int outlier_neighbours = 20;  ///< neighbours of the outlier statistics, 2..1000
  double outlier_stddev = 2.0;  ///< threshold in standard deviations, > 0
  /// Edge length of the merge voxels, metres, in [0.001, 1]. Each voxel keeps one point: the
  /// mean of the points that fell into it, weighted by 1 / Z^4 (the inverse depth variance), and
  /// their mean colour.
  double voxel_size_m = 0.01;

  /// Throws Error naming the first field that breaks its rule.
  void validate() const;
};

/// A coloured point set (world frame unless said otherwise), structure of arrays.
struct ColouredCloud {
  std::vector<Eigen::Vector3f> xyz_m;  ///< positions, metres
  std::vector<cv::Vec3b> bgr;          ///< colour per point, BGR (OpenCV order)
  /// Distance from the camera to the point when it was observed, metres (for a merged voxel:
  /// the nearest observation). Empty when unknown (e.g. a cloud loaded from PLY).
  std::vector<float> range_m;

  std::size_t size() const { return xyz_m.size(); }
  bool empty() const { return xyz_m.empty(); }
  void clear() {
    xyz_m.clear();
    bgr.clear();
    range_m.clear();
  }
};

/// Point counts of one frame through the filter chain (after the pixel stride).
struct FrameCloudStats {
  int64_t valid_disparities = 0;    ///< sampled pixels with a valid, positive disparity
  int64_t in_range = 0;             ///< of those, points within max_range_m
  int64_t clusters = 0;             ///< clusters found among the in-range points
  int64_t clusters_kept = 0;        ///< clusters with at least min_cluster_points points
  int64_t after_clusters = 0;       ///< points in the kept clusters
  int64_t after_outliers = 0;       ///< points after outlier removal (= after_clusters when off)
  int64_t new_voxels = 0;           ///< voxels this frame created in the map
  int64_t map_voxels = 0;           ///< voxels in the map after this frame
  double reproject_ms = 0.0;        ///< time of reprojection and range cut, ms
  double cluster_ms = 0.0;          ///< time of cluster extraction, ms
  double outlier_ms = 0.0;          ///< time of outlier removal, ms
  double transform_merge_ms = 0.0;  ///< time of the transform into the world and the merge, ms
  double total_ms = 0.0;            ///< the whole add_frame call (wall clock), ms
  /// CPU time of the calling thread in add_frame, ms: unlike total_ms, not inflated by other
  /// processes competing for the core.
  double cpu_ms = 0.0;
};

/// Turns disparity maps into a merged, coloured world-frame point map. Keeps its scratch
/// buffers between frames. Not thread-safe.
class CloudReconstructor {
 public:
  /// `rig` supplies Q (reprojection) and T_robot_cam (camera mount). Throws Error when the rig
  /// or the parameters are invalid.
  explicit CloudReconstructor(const StereoRig& rig, const ReconstructionParams& params = {});
  ~CloudReconstructor();
  CloudReconstructor(CloudReconstructor&&) noexcept;
  CloudReconstructor& operator=(CloudReconstructor&&) noexcept;
  CloudReconstructor(const CloudReconstructor&) = delete;
  CloudReconstructor& operator=(const CloudReconstructor&) = delete;

  /// Adds one frame: `disparity_px16` (CV_16S, 1/16 px, of the rectified left image),
  /// `left` (CV_8UC3 BGR or CV_8UC1, same size; empty = grey points) and the robot pose when the
  /// pair was taken. Throws Error for wrong image types or sizes (size must match rig.image_size).
  FrameCloudStats add_frame(const cv::Mat& disparity_px16, const cv::Mat& left,
                            const Pose2D& T_world_robot);
  /// The same with the camera pose given directly (p_world = T_world_cam * p_cam).
  FrameCloudStats add_frame(const cv::Mat& disparity_px16, const cv::Mat& left,
                            const Eigen::Isometry3d& T_world_cam);

  /// add_frame in two steps, so the pose can be corrected from the frame's own points
  /// (PoseCorrector) before they are merged: filter_frame reprojects and filters (the returned
  /// stats have no merge part yet), filtered_points_cam() holds the kept points (camera frame,
  /// metres), merge_filtered places them at the pose and merges them (returns the full stats of
  /// the frame, as add_frame). Throws Error as add_frame; merge_filtered throws Error when no
  /// filtered frame is waiting.
  FrameCloudStats filter_frame(const cv::Mat& disparity_px16, const cv::Mat& left);
  /// The points filter_frame kept, camera frame, metres.
  const std::vector<Eigen::Vector3f>& filtered_points_cam() const;
  /// See filter_frame.
  FrameCloudStats merge_filtered(const Pose2D& T_world_robot);

  /// The points of the last frame that passed the filters, world frame (range_m filled).
  const ColouredCloud& last_frame() const;
  /// Voxels in the map.
  std::size_t voxel_count() const;
  /// The merged map: one point per voxel (weighted mean position, mean colour, nearest range),
  /// in voxel-key order (deterministic).
  void merged_cloud(ColouredCloud& out) const;
  /// Empties the map (keeps the buffers).
  void clear();

  const ReconstructionParams& params() const;
  const StereoRig& rig() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Parameters of PoseCorrector: a 2D correlative scan-to-map matcher (the local matcher of
/// Hector SLAM / Cartographer, Olson's "real-time correlative scan matching") on the stereo
/// obstacle points of each frame.
struct PoseCorrectionParams {
  /// Cell of the reference map and of its likelihood field, metres, in [0.005, 0.2].
  double resolution_m = 0.02;
  double obstacle_min_height_m = 0.03;  ///< lowest point used, m above the floor
  double obstacle_max_height_m = 0.35;  ///< highest point used (robot height), m
  /// Frame points farther than this from the robot are not matched, metres (> 0): the stereo
  /// depth error grows with the square of the range.
  double max_range_m = 1.5;
  /// A frame cell needs this many of the frame's points to be matched, >= 1.
  int min_points_per_cell = 2;
  /// Translation search: +- this around the pose predicted from the odometry, metres (>= 0).
  double search_xy_m = 0.06;
  double step_xy_m = 0.01;  ///< translation step, metres (> 0)
  /// Rotation search: +- this around the predicted heading, radians (>= 0).
  double search_theta_rad = deg_to_rad(3.0);
  double step_theta_rad = deg_to_rad(0.5);  ///< rotation step, radians (> 0)
  /// The windows grow with the odometry since the last registered frame (the unchecked
  /// odometry): + search_growth * (metres + radians) in translation and + search_growth *
  /// radians in rotation, up to max_search_xy_m and max_search_theta_rad; the search then runs
  /// coarse to fine. >= 0.
  double search_growth = 0.1;
  double max_search_xy_m = 0.3;                    ///< translation window limit, metres
  double max_search_theta_rad = deg_to_rad(12.0);  ///< rotation window limit, radians
  /// Frames after more unchecked odometry than this (metres or radians) are corrected but not
  /// added to the reference map: a drift the matcher could not see (a turn in a corner where
  /// the camera sees nothing) would otherwise be built into the map and locked in.
  double max_unchecked_m = 0.5;
  double max_unchecked_rad = deg_to_rad(45.0);  ///< see max_unchecked_m, radians
  /// Width of the likelihood field exp(-d^2 / (2 sigma^2)) around the map's cells, metres (> 0).
  double sigma_m = 0.03;
  /// Cost of leaving the prediction, in units of the mean likelihood, at the edge of the
  /// search window (quadratic in between), >= 0. Along a single wall the likelihood is flat;
  /// the odometry then decides.
  double prior_weight = 0.05;
  /// The best pose must beat the prediction by this much (mean likelihood, in [0, 1]), else the
  /// prediction stands: on a flat likelihood (one wall, few points) the maximum is noise.
  double min_gain = 0.08;
  /// The optimum must be a peak: 2 sigma away from it in every direction the mean likelihood
  /// must be lower by this, in [0, 1]; else (one wall: the position along it is unobservable)
  /// the prediction stands.
  double min_peak = 0.1;
  /// A correction is accepted only with at least this many matched frame cells, >= 1 ...
  int min_cells = 30;
  /// ... and when at least this share of them lies within 2 sigma of a map cell at the best
  /// pose, in (0, 1]. Otherwise the frame keeps the odometry pose (composed onto the last
  /// corrected one).
  double min_overlap = 0.6;
  /// Map cells count after this many frames put points in them, >= 1 (a one-frame stereo
  /// mismatch is not a surface).
  int map_min_frames = 2;

  /// Throws Error naming the first field that breaks its rule.
  void validate() const;
};

/// Outcome of PoseCorrector::correct for one frame.
struct PoseCorrection {
  Pose2D T_world_robot;  ///< the corrected pose (= predicted when not accepted)
  Pose2D predicted;      ///< last corrected pose composed with the odometry increment
  /// The frame registered: at the chosen pose at least min_overlap of its cells lie on the
  /// map. The chosen pose is the prediction itself unless a pose in the window beat it by
  /// min_gain and passed the peak test.
  bool accepted = false;
  int cells = 0;                  ///< distinct frame cells matched
  double overlap = 0.0;           ///< share of them within 2 sigma of the map at the chosen pose
  double score = 0.0;             ///< mean likelihood at the chosen pose, [0, 1]
  double search_xy_m = 0.0;       ///< translation window used, +- metres
  double search_theta_rad = 0.0;  ///< rotation window used, +- radians
  double ms = 0.0;                ///< time of the call (matching and map update), ms
};

/// Corrects odometry poses frame by frame by registering each frame's stereo obstacle points
/// (projected to the floor) against a map of the earlier frames' points placed at their
/// corrected poses (scan-to-map). Not thread-safe; keeps its buffers between frames.
class PoseCorrector {
 public:
  /// Throws Error for invalid params.
  explicit PoseCorrector(const PoseCorrectionParams& params = {});
  ~PoseCorrector();
  PoseCorrector(PoseCorrector&&) noexcept;
  PoseCorrector& operator=(PoseCorrector&&) noexcept;
  PoseCorrector(const PoseCorrector&) = delete;
  PoseCorrector& operator=(const PoseCorrector&) = delete;

  /// One frame: `odometry` is the logged pose (any drifting odometry, world frame),
  /// `points_robot_m` the frame's points in the robot frame (z up from the floor; may be
  /// empty). The prediction is the last corrected pose times the odometry increment since the
  /// last call; an exhaustive search over the window around it maximises the points' mean
  /// likelihood in the map's field (minus the prior cost). The frame's points are then added to
  /// the map at the returned pose.
  PoseCorrection correct(const Pose2D& odometry,
                         const std::vector<Eigen::Vector3f>& points_robot_m);

  const PoseCorrectionParams& params() const;
  /// Map cells with at least map_min_frames frames (for tests and reports).
  int64_t map_cells() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Writes `cloud` as binary little-endian PLY: vertex properties float x, y, z and uchar red,
/// green, blue (what PCL, Open3D, MeshLab and CloudCompare read). Written to a temporary name
/// and renamed. Throws Error when the file cannot be written.
void save_cloud_ply(const ColouredCloud& cloud, const std::string& path);
/// Writes `cloud` as binary PCD (PCL's format): fields x y z rgb (PCL's packed float rgb), plus
/// a float `range` field when cloud.range_m is filled. Temporary name, then rename. Throws
/// Error when the file cannot be written.
void save_cloud_pcd(const ColouredCloud& cloud, const std::string& path);
/// Reads a PCD or PLY file (by extension) with PCL's readers: positions, colour (grey when the
/// file has none) and the `range` field when present. Throws Error naming the file.
ColouredCloud load_cloud(const std::string& path);

/// How render_cloud_views draws the preview.
struct CloudRenderParams {
  int view_width_px = 640;   ///< width of each of the two views, 64..4096
  int view_height_px = 480;  ///< height of each view, 64..4096
  /// Top view: points higher than this above the floor are not drawn (the ceiling would hide
  /// the room), metres; > 0.
  double top_view_max_height_m = 1.5;
  /// Perspective view: camera elevation above the horizon and azimuth (CCW from world x) of
  /// the view direction towards the cloud's centre, degrees.
  double perspective_elevation_deg = 35.0;
  double perspective_azimuth_deg = -60.0;
  double perspective_fov_deg = 60.0;  ///< horizontal field of view, in (10, 150)
  int point_radius_px = 1;            ///< drawn point size, 0..5 (0 = one pixel)
  cv::Vec3b background{40, 40, 40};   ///< BGR

  /// Throws Error naming the first field that breaks its rule.
  void validate() const;
};

/// Renders the cloud as one BGR image: a top view (orthographic, looking down, world x to the
/// right, y up, with a 1 m grid and the trajectory in red) next to a perspective view (z-buffered
/// splats). Nothing but OpenCV drawing: no viewer or GPU needed. An empty cloud gives two empty
/// views with a note. Throws Error for invalid params.
cv::Mat render_cloud_views(const ColouredCloud& cloud, const std::vector<Pose2D>& trajectory,
                           const CloudRenderParams& params = {});
/// render_cloud_views written as PNG (temporary name, then rename). Throws Error.
void save_cloud_png(const ColouredCloud& cloud, const std::vector<Pose2D>& trajectory,
                    const std::string& path, const CloudRenderParams& params = {});

// ---- the whole offline reconstruction of a run directory ----------------------------------------

/// Where reconstruct_run takes the robot's pose of each frame from.
enum class PoseSource {
  kOdometry,  ///< the pose logged in the frame record (odometry)
  kTruth,     ///< the simulator's "sim.truth" event after each frame (simulated runs only)
};

/// Where reconstruct_run takes the sonar readings of the 2D map from.
enum class SonarSource {
  /// STATUS records when the log has any and at least half of them lie within max_pose_gap_s
  /// of a frame (else the frame records, with a warning); the frame records otherwise.
  kAuto,
  kFrames,  ///< the three readings stored in each frame record, at the frame's pose
  kStatus,  ///< every STATUS record, at the pose interpolated between the frames around it
};

/// How map_topology turns the 2D map into the free space of build_topology.
struct MapTopologyParams {
  TopologyParams graph;  ///< build_topology's parameters (robot_radius_m: the rover's)
  /// The rover was there: cells within this of a pose of the trajectory count as free unless
  /// the map holds them occupied, metres (>= 0; 0 = off). Joins the places along the route
  /// where the sonar never looked (under and behind the rover).
  double footprint_radius_m = 0.15;
  /// Unknown gaps in the free space up to this wide (between neighbouring sonar cones) are
  /// filled (morphological closing) unless occupied, metres (>= 0; 0 = off).
  double fill_gaps_m = 0.1;

  /// Throws Error naming the first field out of range (graph's included).
  void validate() const;
};

/// Parameters of reconstruct_run: the existing components' parameters plus the rules that
/// join them. Defaults are svnav-reconstruct's (docs/reconstruction.md says why).
struct RunReconstructionParams {
  /// false: the 2D sonar map only (no images decoded; runs without calibration work).
  bool build_cloud = true;
  PoseSource pose_source = PoseSource::kOdometry;  ///< poses of the frames
  ReconstructionParams cloud;  ///< 3D filters and merge voxel (CloudReconstructor)
  /// The 2D grid: resolution, sonar model, stereo point layer (points.obstacle_min_height_m ..
  /// obstacle_max_height_m is also the height band of the merged cloud's points drawn as the
  /// overlay of map.png, points.min_points the overlay's points per cell). Its mounts are used
  /// only when auto_sonar_mounts is false.
  OccupancyGridParams grid;
  /// true: the simulator's sonar mounts (sim::SonarParams) for simulated runs (manifest section
  /// "sim"), map2d's default_sonar_mounts() for others; false: grid.mounts (three sensors:
  /// left, centre, right).
  bool auto_sonar_mounts = true;
  SonarSource sonar_source = SonarSource::kAuto;  ///< readings of the 2D map
  /// STATUS readings farther in time than this from every frame get no pose and are skipped,
  /// seconds, >= 0 (also the largest gap between two frames a pose is interpolated across: 2x).
  double max_pose_gap_s = 1.0;
  /// A sensor's reading is integrated only after the robot moved this far since that sensor's
  /// last integrated reading, or turned sonar_update_angle_rad, or the range changed by more
  /// than one grid cell: readings repeated from the same pose are not independent evidence.
  /// Metres, >= 0; 0 (with angle 0) integrates every reading.
  double sonar_update_distance_m = 0.05;
  double sonar_update_angle_rad = deg_to_rad(5.0);  ///< see sonar_update_distance_m, rad, >= 0
  /// Correct each frame's odometry pose by registering its stereo obstacle points against the
  /// map of the earlier frames (PoseCorrector); only with build_cloud and kOdometry (ignored
  /// otherwise). The sonar layer then uses the corrected poses too.
  bool correct_poses = false;
  PoseCorrectionParams correction;  ///< the pose corrector's parameters
  /// Build the topological map of the 2D map (map_topology: the fused map with build_cloud,
  /// else the sonar map); save_reconstruction writes it as topology.json and draws it on
  /// map.png.
  bool build_topology = true;
  MapTopologyParams topology;  ///< map_topology's parameters

  /// Throws Error naming the first field that breaks its rule (nested structs included).
  void validate() const;
};

/// Which part of reconstruct_run a progress call reports.
enum class ReconstructionStage {
  kCloud,  ///< decoding frames: the 3D cloud, the stereo layer, the pose correction
  kSonar,  ///< integrating the sonar readings into the grid
};

/// Called by reconstruct_run after each frame of kCloud and each reading set of kSonar with
/// the units done and the total of the stage. Runs on the calling thread; keep it short.
using ReconstructionProgress =
    std::function<void(ReconstructionStage stage, int64_t done, int64_t total)>;

/// Per-call times reconstruct_run measured (milliseconds, wall clock unless said), one entry
/// per call, in run order.
struct ReconstructionTimings {
  std::vector<double> cloud_per_frame;      ///< CloudReconstructor filter + merge of a frame
  std::vector<double> cloud_per_frame_cpu;  ///< the same, CPU time of the thread
  std::vector<double> reproject, clusters, outliers, transform_merge;  ///< its stages
  std::vector<double> map2d_per_sonar_reading;        ///< OccupancyGrid::integrate, one reading
  std::vector<double> map2d_per_frame_of_3_readings;  ///< one set of three readings
  std::vector<double> map2d_per_stereo_frame;         ///< OccupancyGrid::integrate_points
  std::vector<double> pose_correction_per_frame;      ///< PoseCorrector::correct
  std::vector<double> topology;                       ///< map_topology, once
};

/// Order statistics of a list of measurements (e.g. ReconstructionTimings' entries).
struct TimingSummary {
  int64_t count = 0;  ///< values
  double median = 0;  ///< the value at rank round(0.5 * (count - 1)) in ascending order
  double p95 = 0;     ///< the value at rank round(0.95 * (count - 1))
  double mean = 0;    ///< arithmetic mean
  double max = 0;     ///< largest value
};
/// The summary of `values` (all zero when empty), in the units of the values.
TimingSummary summarize(const std::vector<double>& values);

/// What the pose correction did over the run (RunReconstructionParams::correct_poses).
struct PoseCorrectionSummary {
  bool enabled = false;          ///< the correction ran (correct_poses, build_cloud, kOdometry)
  int64_t frames = 0;            ///< frames with images passed to the corrector
  int64_t accepted = 0;          ///< of those, registered (PoseCorrection::accepted)
  int64_t moved = 0;             ///< of those, the pose differs from the prediction
  std::vector<double> step_m;    ///< per accepted frame: |corrected - predicted| position, m
  std::vector<double> step_deg;  ///< per accepted frame: |heading change|, degrees
  std::vector<double> overlap;   ///< per frame: PoseCorrection::overlap, 0..1
  int64_t map_cells = 0;         ///< PoseCorrector::map_cells() at the end
};

/// Everything reconstruct_run built, and how.
struct ReconstructionResult {
  /// *cancel was set: the passes stopped early and the rest is partial (save nothing from it).
  bool cancelled = false;
  std::filesystem::path run_dir;      ///< as passed
  RunReconstructionParams params;     ///< as passed
  bool simulated = false;             ///< the manifest has a "sim" section
  RunLogReadStats log;                ///< what the reader saw: damaged tail, corrupt ranges
  int64_t frames_read = 0;            ///< complete frame records
  int64_t status_records_read = 0;    ///< STATUS records
  int64_t frames_3d = 0;              ///< frames with images added to the cloud
  int64_t frames_without_images = 0;  ///< frame records without disparity
  /// The merged cloud, world frame, one point per voxel (empty without build_cloud).
  ColouredCloud cloud;
  /// Sums over the frames of the filter chain's counts (FrameCloudStats; new_voxels and
  /// map_voxels unused: see cloud.size()).
  FrameCloudStats points;
  /// The 2D grid: sonar log-odds, the stereo point layer (save_map_server with
  /// fuse_point_layer gives the fused map) and the overlay of the cloud's points in the
  /// obstacle height band. empty() when the run has no sonar readings.
  OccupancyGrid grid;
  int64_t stereo_obstacle_points = 0;  ///< cloud points in the overlay (obstacle height band)
  std::vector<Pose2D> poses;           ///< pose of each frame the maps were built with
  std::vector<Pose2D> logged_poses;    ///< pose of each frame from pose_source, uncorrected
  /// The simulator's true pose of each frame (nullopt without a sim.truth event).
  std::vector<std::optional<Pose2D>> true_poses;
  SonarSource sonar_source = SonarSource::kFrames;  ///< the source used (kFrames or kStatus)
  int64_t sonar_updates = 0;                        ///< reading sets (of three) looked at
  int64_t sonar_updates_without_pose = 0;  ///< STATUS records with no pose (max_pose_gap_s)
  int64_t sonar_repeats_skipped = 0;       ///< readings skipped by the update rule
  PoseCorrectionSummary pose_correction;
  /// Places and links of the 2D map (params.build_topology; empty without, or without a grid).
  TopologicalMap topology;
  ReconstructionTimings timing_ms;
  /// Notes about the input a user should see: damaged or truncated records, the STATUS
  /// fallback of kAuto, a run without sonar readings. One sentence each, no prefix.
  std::vector<std::string> warnings;
};

/// Rebuilds the maps of the run directory `run_dir` (RunLogReader's format, e.g. written by
/// svnav-drive --log). Pass 1 reads poses and sonar without decoding images; pass 2 (with
/// build_cloud) decodes each frame: filters and merges its points (CloudReconstructor), adds
/// them to the grid's stereo layer, and corrects its pose first when asked; then the sonar
/// readings are integrated at the (corrected) poses, the stereo layer blocking the cones, with
/// the update rule of sonar_update_distance_m. Deterministic: the same run and params give
/// bit-identical grids and clouds.
///
/// `progress` (may be empty) is called as described at ReconstructionProgress; `cancel` (may
/// be null) is polled between frames and readings: once it is true the call returns soon with
/// `cancelled` set. A damaged or truncated log is not an error: every complete record is used
/// and `warnings` says what was skipped.
///
/// Throws Error for invalid params, a path that is not a run directory (missing, unreadable
/// manifest), build_cloud on a run without stereo calibration (manifest rig), kTruth on a
/// frame without a sim.truth event, and what the components throw (a non-finite pose, a grid
/// growing beyond OccupancyGridParams::max_extent_m).
ReconstructionResult reconstruct_run(const std::filesystem::path& run_dir,
                                     const RunReconstructionParams& params,
                                     const ReconstructionProgress& progress = {},
                                     const std::atomic<bool>* cancel = nullptr);

/// The topological map of the map svnav-reconstruct writes: build_topology on the cells
/// map_server_cells marks free (the fused map when `fused`, the sonar layer's otherwise), plus
/// the trajectory's footprint and the filled gaps (MapTopologyParams), never an occupied cell;
/// unknown cells are not places. Throws Error for an empty grid or bad params.
TopologicalMap map_topology(const OccupancyGrid& grid, bool fused,
                            const std::vector<Pose2D>& trajectory,
                            const MapTopologyParams& params = {});
/// The free space map_topology builds on (CV_8UC1 in grid layout, the grid's full extent,
/// nonzero = free). Throws Error as map_topology does.
cv::Mat map_topology_free_mask(const OccupancyGrid& grid, bool fused,
                               const std::vector<Pose2D>& trajectory,
                               const MapTopologyParams& params = {});

/// Draws `map` on a render_map image whose frame is `frame`: each link's path, each place as a
/// dot inside a thin circle of its free radius, labelled R1, J2, C3, E4 ... (room_1,
/// junction_2, corner_3, end_4: the kind's initial and the number of its name).
void draw_topology(cv::Mat& image_bgr, const TopologicalMap& map, const MapImageFrame& frame);

/// Files written by save_reconstruction: key -> path, keys cloud_ply, cloud_pcd, cloud_png,
/// map_yaml, map_pgm, map_fused_yaml, map_fused_pgm, map_png, topology, report (those that
/// were written).
struct ReconstructionFiles {
  std::map<std::string, std::string> paths;
  /// false when *cancel stopped the writing: the files listed are complete, the others (and
  /// report.json) were not written.
  bool complete = true;
};

/// Writes svnav-reconstruct's outputs of `result` into `out_dir` (created if missing; existing
/// files replaced): cloud.ply, cloud.pcd, cloud.png (with a cloud), map.yaml + map.pgm (sonar
/// layer), map_fused.yaml + .pgm (sonar + stereo layer, with a cloud), map.png (when the grid
/// is not empty; with the topological map drawn when params.build_topology), topology.json
/// (topology_to_json, with params.build_topology and a grid), and last report.json (statistics,
/// parameters, timing summaries, the files; docs/reconstruction.md lists its keys). Each file goes
/// to a temporary name and is renamed, so a file is complete or absent; `cancel` is polled between
/// files. Throws Error for a cancelled `result`, an out_dir that is not a directory or cannot be
/// created, and files that cannot be written.
ReconstructionFiles save_reconstruction(const ReconstructionResult& result,
                                        const std::filesystem::path& out_dir,
                                        const std::atomic<bool>* cancel = nullptr);

/// The report.json text of `result` (JSON, 2-space indented, newline-terminated) listing
/// `files` as its "outputs" and `out_dir` as "output_dir"; save_reconstruction writes it.
std::string reconstruction_report_json(const ReconstructionResult& result,
                                       const std::filesystem::path& out_dir,
                                       const ReconstructionFiles& files);

}  // namespace svnav
