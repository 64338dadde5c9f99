// Inverse lens distortion for every pixel of an image (private).
#pragma once

#include <opencv2/core.hpp>

namespace svnav::sim::detail {

/// Normalised undistorted ray (x/z, y/z) of every pixel centre of a camera with matrix K and
/// distortion D, as CV_64FC2 of `size`. Exact (iterative) inversion on a 4-pixel grid,
/// bicubically interpolated in between (the distortion is smooth: error well below 1e-3 px).
cv::Mat undistorted_rays(const cv::Mat& K, const cv::Mat& D, cv::Size size);

}  // namespace svnav::sim::detail
