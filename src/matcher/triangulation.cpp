// Horopter and Q reprojection (triangulation.hpp). The reprojection kernel is SIMD
// (matcher/kernels.cpp): cv::reprojectImageTo3D works per pixel in double precision.
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <limits>
#include <string>

#include "matcher/kernels.hpp"
#include "svnav/error.hpp"
#include "svnav/triangulation.hpp"

namespace svnav {

Horopter Horopter::for_depth_range(double focal_px, double baseline_m, double near_m, double far_m,
                                   int multiple) {
  const std::string f = "Horopter::for_depth_range: ";
  require(focal_px > 0.0 && std::isfinite(focal_px),
          f + "focal_px must be positive, got " + std::to_string(focal_px));
  require(baseline_m > 0.0 && std::isfinite(baseline_m),
          f + "baseline_m must be positive, got " + std::to_string(baseline_m));
  require(near_m > 0.0 && near_m <= far_m && std::isfinite(near_m),
          f + "need 0 < near_m <= far_m, got near_m = " + std::to_string(near_m) +
              ", far_m = " + std::to_string(far_m));
  require(multiple >= 1, f + "multiple must be >= 1, got " + std::to_string(multiple));
  const double d_far = std::isinf(far_m) ? 0.0 : disparity_from_depth(focal_px, baseline_m, far_m);
  const double d_near = disparity_from_depth(focal_px, baseline_m, near_m);
  require(d_near <= 32767.0, f + "the range needs disparities up to " + std::to_string(d_near) +
                                 " px, more than 32767");
  Horopter h;
  h.min_disparity = static_cast<int>(std::floor(d_far));
  const int max_disparity = static_cast<int>(std::ceil(d_near));
  const int needed = max_disparity - h.min_disparity + 1;
  h.num_disparities = (needed + multiple - 1) / multiple * multiple;
  return h;
}

int OrganizedCloud::count_points() const {
  int count = 0;
  for (int y = 0; y < xyz.rows; ++y) {
    const cv::Vec3f* row = xyz.ptr<cv::Vec3f>(y);
    for (int x = 0; x < xyz.cols; ++x) count += std::isnan(row[x][2]) ? 0 : 1;
  }
  return count;
}

void reproject_to_cloud(const cv::Mat& disparity_px16, const cv::Mat& Q, OrganizedCloud& cloud,
                        double max_depth_m, const cv::Mat& left_image) {
  const std::string f = "reproject_to_cloud: ";
  require(disparity_px16.type() == CV_16SC1 && !disparity_px16.empty(),
          f + "disparity must be a non-empty CV_16S map, got type " +
              cv::typeToString(disparity_px16.type()));
  require(Q.rows == 4 && Q.cols == 4 && Q.channels() == 1 &&
              (Q.depth() == CV_64F || Q.depth() == CV_32F),
          f + "Q must be a 4x4 CV_64F or CV_32F matrix, got " + std::to_string(Q.rows) + "x" +
              std::to_string(Q.cols) + " " + cv::typeToString(Q.type()));
  require(max_depth_m >= 0.0,
          f + "max_depth_m must be >= 0 (0 = no limit), got " + std::to_string(max_depth_m));
  if (!left_image.empty()) {
    require(left_image.size() == disparity_px16.size(),
            f + "left image and disparity differ in size");
    require(
        left_image.depth() == CV_8U && (left_image.channels() == 1 || left_image.channels() == 3 ||
                                        left_image.channels() == 4),
        f + "left image must be 8-bit with 1, 3 or 4 channels, got type " +
            cv::typeToString(left_image.type()));
  }

  cloud.xyz.create(disparity_px16.size(), CV_32FC3);
  detail::ReprojectJob job;
  for (int i = 0; i < 4; ++i) {
    for (int k = 0; k < 4; ++k) {
      job.q[i][k] = Q.depth() == CV_64F ? Q.at<double>(i, k) : Q.at<float>(i, k);
    }
    job.q[i][2] /= kDisparityScale;  // the map holds 16 * d
  }
  job.disparity = disparity_px16.ptr<int16_t>(0);
  job.disparity_stride = static_cast<std::ptrdiff_t>(disparity_px16.step / sizeof(int16_t));
  job.xyz = cloud.xyz.ptr<float>(0);
  job.xyz_stride = static_cast<std::ptrdiff_t>(cloud.xyz.step / sizeof(float));
  job.width = disparity_px16.cols;
  job.y0 = 0;
  job.y1 = disparity_px16.rows;
  job.max_depth_m = static_cast<float>(max_depth_m);
  detail::kernels_for("").reproject(job);

  if (left_image.empty()) {
    cloud.colour.release();
  } else if (left_image.channels() == 3) {
    left_image.copyTo(cloud.colour);
  } else {
    cv::cvtColor(left_image, cloud.colour,
                 left_image.channels() == 1 ? cv::COLOR_GRAY2BGR : cv::COLOR_BGRA2BGR);
  }
}

}  // namespace svnav
