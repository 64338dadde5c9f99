// Disparity <-> depth for a rectified stereo pair, and the disparity encoding every matcher uses.
//
// Disparity maps are CV_16S in 1/16 pixel (kDisparityScale), the layout OpenCV's StereoBM and
// StereoSGBM produce, so implementations can be swapped. Pixels without a match hold
// kInvalidDisparity16.
#pragma once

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

}  // namespace svnav
