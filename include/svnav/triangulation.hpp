// Disparity <-> depth for a rectified stereo pair, the disparity encoding every matcher uses, the
// horopter, and Q reprojection of a disparity map to an organised point cloud.
//
// Disparity maps are CV_16S in 1/16 pixel (kDisparityScale), the layout OpenCV's StereoBM and
// StereoSGBM produce, so implementations can be swapped. Pixels without a match hold
// kInvalidDisparity16.
//
// Points are in the rectified left camera frame (geometry.hpp: x right, y down, z forward along
// the optical axis), in metres.
#pragma once

#include <opencv2/core.hpp>

#include <cmath>
#include <cstdint>
#include <limits>

namespace svnav {

/// Fixed-point scale of disparity maps: value = disparity_px * 16.
inline constexpr int kDisparityScale = 16;
/// Value of a pixel that has no valid disparity (distinct from every valid value, also for
/// negative minimum disparities).
inline constexpr int16_t kInvalidDisparity16 = std::numeric_limits<int16_t>::min();

/// Depth along the optical axis of a point with disparity `disparity_px`: Z = f * T / d.
/// Non-positive disparities have no finite depth; returns +infinity for them.
inline double depth_from_disparity(double focal_px, double baseline_m, double disparity_px) {
  return disparity_px > 0.0 ? focal_px * baseline_m / disparity_px
                            : std::numeric_limits<double>::infinity();
}

/// Disparity (px) of a point at depth `depth_m`: d = f * T / Z (the inverse of the above).
inline double disparity_from_depth(double focal_px, double baseline_m, double depth_m) {
  return depth_m > 0.0 ? focal_px * baseline_m / depth_m : std::numeric_limits<double>::infinity();
}

/// Direct triangulation of pixel (x_px, y_px) with disparity `disparity_px` in a rectified pair
/// whose cameras share focal length `focal_px` and principal point `c_px`:
/// Z = f T / d, X = (x - cx) Z / f, Y = (y - cy) Z / f. Metres, rectified left camera frame.
/// Non-positive disparities give +infinity for Z (and X, Y accordingly).
inline cv::Point3d triangulate(double x_px, double y_px, double disparity_px, double focal_px,
                               cv::Point2d c_px, double baseline_m) {
  const double z = depth_from_disparity(focal_px, baseline_m, disparity_px);
  return {(x_px - c_px.x) * z / focal_px, (y_px - c_px.y) * z / focal_px, z};
}

/// The 3D volume a matcher searches (the paper's horopter): the integer disparities
/// min_disparity .. max_disparity() and the depths they cover.
struct Horopter {
  int min_disparity = 0;     ///< smallest disparity searched, px
  int num_disparities = 64;  ///< number of disparities searched, >= 1

  /// Largest disparity searched, px.
  int max_disparity() const { return min_disparity + num_disparities - 1; }
  /// Nearest depth the search covers: the depth of max_disparity(), metres (+infinity when
  /// max_disparity() <= 0).
  double near_depth_m(double focal_px, double baseline_m) const {
    return depth_from_disparity(focal_px, baseline_m, max_disparity());
  }
  /// Farthest depth the search covers: the depth of min_disparity, metres (+infinity when
  /// min_disparity <= 0).
  double far_depth_m(double focal_px, double baseline_m) const {
    return depth_from_disparity(focal_px, baseline_m, min_disparity);
  }

  /// The smallest horopter whose depth range contains [near_m, far_m]: min_disparity =
  /// floor(d(far_m)) (0 when far_m is +infinity), max_disparity >= ceil(d(near_m)), with
  /// num_disparities rounded up to a multiple of `multiple` (16 for the OpenCV backends).
  /// Throws Error unless focal_px, baseline_m > 0, 0 < near_m <= far_m and multiple >= 1, or when
  /// the range needs more than 32767 disparities.
  static Horopter for_depth_range(double focal_px, double baseline_m, double near_m, double far_m,
                                  int multiple = 1);
};

/// An organised point cloud: one point per pixel of the disparity map it came from, so image
/// neighbourhoods stay neighbourhoods (segmenters walk rows; PCL users can build an organised
/// pcl::PointCloud of width cols() and height rows()).
///
/// `xyz` is CV_32FC3 and continuous: point (row, col) is xyz.at<cv::Vec3f>(row, col) = (X, Y, Z)
/// in metres, rectified left camera frame; all three are NaN where there is no point. The whole
/// array can be viewed without copying, e.g.
/// Eigen::Map<const Eigen::Matrix3Xf>(cloud.xyz.ptr<float>(), 3, cloud.xyz.total()).
/// `colour` is empty or CV_8UC3 of the same size, BGR (OpenCV order) from the left image.
struct OrganizedCloud {
  cv::Mat xyz;     ///< CV_32FC3 points, metres; NaN = no point
  cv::Mat colour;  ///< empty, or CV_8UC3 BGR per point

  int rows() const { return xyz.rows; }
  int cols() const { return xyz.cols; }
  /// Whether pixel (row, col) has a point (Z is not NaN).
  bool has_point(int row, int col) const { return !std::isnan(xyz.at<cv::Vec3f>(row, col)[2]); }
  /// Number of pixels with a point.
  int count_points() const;
};

/// Reprojects a disparity map through the 4x4 reprojection matrix `Q` (StereoRig::Q):
/// [X Y Z W]^T = Q [x y d 1]^T, point = (X, Y, Z) / W, computed in single precision (agrees with
/// cv::reprojectImageTo3D to ~1e-7 relative). `disparity_px16` is CV_16S in 1/16 px; pixels
/// holding kInvalidDisparity16, points with Z <= 0 or not finite, and points farther than
/// `max_depth_m` (when > 0) get NaN. When `left_image` is given (CV_8UC1 grey, CV_8UC3 BGR or
/// CV_8UC4 BGRA, same size) cloud.colour holds its colour as BGR; otherwise cloud.colour is
/// released. The cloud's buffers are reallocated only when the size changes. Throws Error for a
/// wrong type or size, or a Q that is not 4x4.
void reproject_to_cloud(const cv::Mat& disparity_px16, const cv::Mat& Q, OrganizedCloud& cloud,
                        double max_depth_m = 0.0, const cv::Mat& left_image = cv::Mat());

}  // namespace svnav
