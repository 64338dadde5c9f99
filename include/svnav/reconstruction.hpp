// Offline 3D reconstruction: per-frame coloured point clouds from disparity maps, filtered
// (range cut, Euclidean clusters below a minimum size dropped, optional statistical outlier
// removal), placed in the world by the robot pose and the camera mount, and merged into a voxel
// map; PLY/PCD output and a rendered preview image.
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

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "svnav/geometry.hpp"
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

}  // namespace svnav
