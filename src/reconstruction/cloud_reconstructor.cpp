// CloudReconstructor: reprojection (svnav triangulation), Euclidean clusters on the organised
// cloud (PCL), optional statistical outlier removal (PCL), world transform and voxel merge.
#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/segmentation/euclidean_cluster_comparator.h>
#include <pcl/segmentation/organized_connected_component_segmentation.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <limits>
#include <sstream>

#include "svnav/error.hpp"
#include "svnav/reconstruction.hpp"
#include "svnav/triangulation.hpp"
#include "voxel_map.hpp"

namespace svnav {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// CPU time of the calling thread, ms.
double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

template <typename T>
void check_range(bool ok, const char* field, const char* rule, T value) {
  if (!ok) {
    std::ostringstream msg;
    msg << "ReconstructionParams." << field << " must be " << rule << ", got " << value;
    throw Error(msg.str());
  }
}

}  // namespace

void ReconstructionParams::validate() const {
  check_range(max_range_m > 0.0 && max_range_m <= 50.0, "max_range_m", "in (0, 50] m", max_range_m);
  check_range(pixel_stride >= 1 && pixel_stride <= 8, "pixel_stride", "in 1..8", pixel_stride);
  check_range(cluster_tolerance_m > 0.0 && cluster_tolerance_m <= 1.0, "cluster_tolerance_m",
              "in (0, 1] m", cluster_tolerance_m);
  check_range(min_cluster_points >= 1, "min_cluster_points", ">= 1", min_cluster_points);
  check_range(outlier_neighbours >= 2 && outlier_neighbours <= 1000, "outlier_neighbours",
              "in 2..1000", outlier_neighbours);
  check_range(outlier_stddev > 0.0 && std::isfinite(outlier_stddev), "outlier_stddev", "> 0",
              outlier_stddev);
  check_range(voxel_size_m >= 0.001 && voxel_size_m <= 1.0, "voxel_size_m", "in [0.001, 1] m",
              voxel_size_m);
}

struct CloudReconstructor::Impl {
  using Point = pcl::PointXYZRGB;
  using Cloud = pcl::PointCloud<Point>;

  StereoRig rig;
  ReconstructionParams params;
  OrganizedCloud full;  // full-resolution reprojection
  Cloud::Ptr organised{new Cloud};
  Cloud::Ptr kept{new Cloud};
  Cloud::Ptr inliers{new Cloud};
  pcl::PointCloud<pcl::Label> labels;
  std::vector<pcl::PointIndices> label_indices;
  pcl::EuclideanClusterComparator<Point, pcl::Label>::Ptr comparator{
      new pcl::EuclideanClusterComparator<Point, pcl::Label>};
  pcl::StatisticalOutlierRemoval<Point> outlier_filter;
  VoxelMap map;
  ColouredCloud last;
  std::vector<Eigen::Vector3f> filtered_cam;  // the filtered frame, camera frame
  const Cloud* pending_cloud = nullptr;       // the filtered frame awaiting merge()
  FrameCloudStats pending;                    // its statistics so far

  Impl(const StereoRig& r, const ReconstructionParams& p) : rig(r), params(p), map(p.voxel_size_m) {
    rig.validate();
    params.validate();
    comparator->setDistanceThreshold(static_cast<float>(params.cluster_tolerance_m), true);
    outlier_filter.setMeanK(params.outlier_neighbours);
    outlier_filter.setStddevMulThresh(params.outlier_stddev);
  }

  FrameCloudStats add(const cv::Mat& disparity, const cv::Mat& left,
                      const Eigen::Isometry3d& T_world_cam);
  FrameCloudStats filter(const cv::Mat& disparity, const cv::Mat& left);
  FrameCloudStats merge(const Eigen::Isometry3d& T_world_cam);
  void sample(const cv::Mat& disparity, FrameCloudStats& stats);
  void cluster(FrameCloudStats& stats);
};

// Builds the strided organised PCL cloud from the full-resolution reprojection.
void CloudReconstructor::Impl::sample(const cv::Mat& disparity, FrameCloudStats& stats) {
  const int s = params.pixel_stride;
  const int rows = disparity.rows / s, cols = disparity.cols / s;
  organised->resize(static_cast<std::size_t>(rows) * cols);
  organised->width = static_cast<uint32_t>(cols);
  organised->height = static_cast<uint32_t>(rows);
  organised->is_dense = false;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const bool colour = !full.colour.empty();
  int64_t valid = 0, in_range = 0;
  for (int r = 0; r < rows; ++r) {
    const int16_t* d = disparity.ptr<int16_t>(r * s);
    const cv::Vec3f* xyz = full.xyz.ptr<cv::Vec3f>(r * s);
    const cv::Vec3b* bgr = colour ? full.colour.ptr<cv::Vec3b>(r * s) : nullptr;
    Point* out = &(*organised)[static_cast<std::size_t>(r) * cols];
    for (int c = 0; c < cols; ++c) {
      const int x = c * s;
      valid += d[x] != kInvalidDisparity16 && d[x] > 0;
      Point& p = out[c];
      const cv::Vec3f& q = xyz[x];
      if (std::isnan(q[2])) {
        p.x = p.y = p.z = nan;
      } else {
        ++in_range;
        p.x = q[0];
        p.y = q[1];
        p.z = q[2];
      }
      if (bgr) {
        p.b = bgr[x][0];
        p.g = bgr[x][1];
        p.r = bgr[x][2];
      } else {
        p.r = p.g = p.b = 160;
      }
      p.a = 255;
    }
  }
  stats.valid_disparities = valid;
  stats.in_range = in_range;
}

// Connected components of the image grid whose 3D neighbours are within the depth-dependent
// tolerance (PCL's organised Euclidean clustering: linear in the pixels, no k-d tree).
void CloudReconstructor::Impl::cluster(FrameCloudStats& stats) {
  kept->clear();
  if (stats.in_range == 0) return;
  comparator->setInputCloud(organised);
  pcl::OrganizedConnectedComponentSegmentation<Point, pcl::Label> segmentation(comparator);
  segmentation.setInputCloud(organised);
  label_indices.clear();
  // segment() only resize()s the label cloud, so labels left from the previous frame would
  // survive as stale cluster ids (PCL 1.13); start from an empty one (capacity is kept).
  labels.clear();
  segmentation.segment(labels, label_indices);
  for (const pcl::PointIndices& cluster : label_indices) {
    if (cluster.indices.empty()) continue;
    ++stats.clusters;
    if (static_cast<int>(cluster.indices.size()) < params.min_cluster_points) continue;
    ++stats.clusters_kept;
    for (int index : cluster.indices) kept->push_back((*organised)[index]);
  }
  stats.after_clusters = static_cast<int64_t>(kept->size());
}

FrameCloudStats CloudReconstructor::Impl::add(const cv::Mat& disparity, const cv::Mat& left,
                                              const Eigen::Isometry3d& T_world_cam) {
  filter(disparity, left);
  return merge(T_world_cam);
}

FrameCloudStats CloudReconstructor::Impl::filter(const cv::Mat& disparity, const cv::Mat& left) {
  const Clock::time_point t0 = Clock::now();
  const double cpu0 = thread_cpu_ms();
  FrameCloudStats stats;
  require(disparity.type() == CV_16SC1,
          "CloudReconstructor: disparity must be CV_16S (1/16 px), got type " +
              std::to_string(disparity.type()));
  require(disparity.size() == rig.image_size,
          "CloudReconstructor: disparity is " + std::to_string(disparity.cols) + "x" +
              std::to_string(disparity.rows) + " but the rig's images are " +
              std::to_string(rig.image_size.width) + "x" + std::to_string(rig.image_size.height));
  require(left.empty() || ((left.type() == CV_8UC3 || left.type() == CV_8UC1) &&
                           left.size() == disparity.size()),
          "CloudReconstructor: left image must be CV_8UC3 or CV_8UC1 of the disparity's size");
  reproject_to_cloud(disparity, rig.Q, full, params.max_range_m, left);
  sample(disparity, stats);
  stats.reproject_ms = ms_since(t0);

  const Clock::time_point t1 = Clock::now();
  cluster(stats);
  stats.cluster_ms = ms_since(t1);

  const Clock::time_point t2 = Clock::now();
  const Cloud* chosen = kept.get();
  if (params.remove_outliers &&
      kept->size() > static_cast<std::size_t>(params.outlier_neighbours)) {
    outlier_filter.setInputCloud(kept);
    outlier_filter.filter(*inliers);
    chosen = inliers.get();
  }
  stats.after_outliers = static_cast<int64_t>(chosen->size());
  stats.outlier_ms = params.remove_outliers ? ms_since(t2) : 0.0;
  filtered_cam.resize(chosen->size());
  for (std::size_t i = 0; i < chosen->size(); ++i) {
    const Point& p = (*chosen)[i];
    filtered_cam[i] = Eigen::Vector3f(p.x, p.y, p.z);
  }
  pending_cloud = chosen;
  stats.total_ms = ms_since(t0);
  stats.cpu_ms = thread_cpu_ms() - cpu0;
  pending = stats;
  return stats;
}

FrameCloudStats CloudReconstructor::Impl::merge(const Eigen::Isometry3d& T_world_cam) {
  require(pending_cloud != nullptr,
          "CloudReconstructor::merge_filtered: no filtered frame to merge");
  const Cloud* chosen = pending_cloud;
  const Clock::time_point t3 = Clock::now();
  const double cpu0 = thread_cpu_ms();
  FrameCloudStats stats = pending;
  last.xyz_m.resize(chosen->size());
  last.bgr.resize(chosen->size());
  last.range_m.resize(chosen->size());
  const Eigen::Matrix3f R = T_world_cam.linear().cast<float>();
  const Eigen::Vector3f t = T_world_cam.translation().cast<float>();
  const std::size_t voxels_before = map.size();
  for (std::size_t i = 0; i < chosen->size(); ++i) {
    const Point& p = (*chosen)[i];
    const Eigen::Vector3f p_cam(p.x, p.y, p.z);
    const Eigen::Vector3f p_world = R * p_cam + t;
    const float range = p_cam.norm();
    const cv::Vec3b bgr(p.b, p.g, p.r);
    last.xyz_m[i] = p_world;
    last.bgr[i] = bgr;
    last.range_m[i] = range;
    // Inverse depth variance: sigma_Z = Z^2 * sigma_d / (f * B).
    const float z2 = std::max(p.z, 0.05f) * std::max(p.z, 0.05f);
    map.add(p_world, bgr, range, 1.0f / (z2 * z2));
  }
  stats.new_voxels = static_cast<int64_t>(map.size() - voxels_before);
  stats.map_voxels = static_cast<int64_t>(map.size());
  stats.transform_merge_ms = ms_since(t3);
  stats.total_ms += stats.transform_merge_ms;
  stats.cpu_ms += thread_cpu_ms() - cpu0;
  pending_cloud = nullptr;
  return stats;
}

CloudReconstructor::CloudReconstructor(const StereoRig& rig, const ReconstructionParams& params)
    : impl_(std::make_unique<Impl>(rig, params)) {}
CloudReconstructor::~CloudReconstructor() = default;
CloudReconstructor::CloudReconstructor(CloudReconstructor&&) noexcept = default;
CloudReconstructor& CloudReconstructor::operator=(CloudReconstructor&&) noexcept = default;

FrameCloudStats CloudReconstructor::add_frame(const cv::Mat& disparity_px16, const cv::Mat& left,
                                              const Pose2D& T_world_robot) {
  return impl_->add(disparity_px16, left, T_world_robot.to_isometry() * impl_->rig.T_robot_cam);
}

FrameCloudStats CloudReconstructor::add_frame(const cv::Mat& disparity_px16, const cv::Mat& left,
                                              const Eigen::Isometry3d& T_world_cam) {
  return impl_->add(disparity_px16, left, T_world_cam);
}

FrameCloudStats CloudReconstructor::filter_frame(const cv::Mat& disparity_px16,
                                                 const cv::Mat& left) {
  return impl_->filter(disparity_px16, left);
}

const std::vector<Eigen::Vector3f>& CloudReconstructor::filtered_points_cam() const {
  return impl_->filtered_cam;
}

FrameCloudStats CloudReconstructor::merge_filtered(const Pose2D& T_world_robot) {
  return impl_->merge(T_world_robot.to_isometry() * impl_->rig.T_robot_cam);
}

const ColouredCloud& CloudReconstructor::last_frame() const {
  return impl_->last;
}
std::size_t CloudReconstructor::voxel_count() const {
  return impl_->map.size();
}
void CloudReconstructor::merged_cloud(ColouredCloud& out) const {
  impl_->map.extract(out);
}
void CloudReconstructor::clear() {
  impl_->map.clear();
  impl_->last.clear();
  impl_->filtered_cam.clear();
  impl_->pending_cloud = nullptr;
}
const ReconstructionParams& CloudReconstructor::params() const {
  return impl_->params;
}
const StereoRig& CloudReconstructor::rig() const {
  return impl_->rig;
}

}  // namespace svnav
