// Rectification of stereo pairs with precomputed fixed-point maps, and the point mappings and
// vertical-misalignment measures that go with it.
#pragma once

#include <opencv2/core.hpp>

#include <vector>

#include "svnav/camera.hpp"
#include "svnav/stereo_rig.hpp"

namespace svnav {

/// Remaps raw stereo pairs into the rectified geometry of a StereoRig (undistortion plus the
/// rectifying rotations R1/R2 and projections P1/P2). The maps are computed once, in OpenCV's
/// fixed-point form (CV_16SC2 + CV_16UC1 interpolation table: half the memory of float maps and
/// the fast remap path). When the rig says rectification is skipped (StereoRig::rectify false)
/// it passes the images through unchanged. Outputs are written into the caller's buffers, which
/// are reused: after the first pair of a given size nothing is allocated.
class Rectifier {
 public:
  /// Throws Error when the rig is invalid.
  explicit Rectifier(const StereoRig& rig);

  /// Rectifies `left`/`right` (the rig's image size, any depth/channels remap accepts) into
  /// `left_out`/`right_out` (bilinear). The outputs must not alias the inputs (assert). Throws
  /// Error when an image's size differs from the rig's.
  void rectify(const cv::Mat& left, const cv::Mat& right, cv::Mat& left_out, cv::Mat& right_out);

  /// Same for a StereoFrame; copies stamp_ns and sequence.
  void rectify(const StereoFrame& in, StereoFrame& out);

  /// True when images pass through unchanged (the rig skips rectification).
  bool pass_through() const { return pass_through_; }
  /// Image size the rig was calibrated for, px.
  cv::Size image_size() const { return image_size_; }

 private:
  cv::Size image_size_;
  bool pass_through_;
  cv::Mat map1_left_, map2_left_, map1_right_, map2_right_;
};

/// Maps raw pixel coordinates of the left (right_camera false) or right camera through the
/// rig's rectification: undistorted and rectified with R1/P1 (R2/P2), whatever
/// StereoRig::rectify says. `out` may be `in`.
void rectify_points(const StereoRig& rig, bool right_camera, const std::vector<cv::Point2f>& in,
                    std::vector<cv::Point2f>& out);

/// Maps raw pixel coordinates to the images a Rectifier built from `rig` produces: as
/// rectify_points, or unchanged when the rig passes through. `out` may be `in`.
void to_rectifier_output(const StereoRig& rig, bool right_camera,
                         const std::vector<cv::Point2f>& in, std::vector<cv::Point2f>& out);

/// Statistics of y(left) - y(right) over matching points, pixels.
struct VerticalMisalignment {
  double rms_px = 0.0;      ///< root mean square
  double mean_px = 0.0;     ///< mean (a constant offset: one camera sits higher or is pitched)
  double max_abs_px = 0.0;  ///< largest magnitude
  int points = 0;           ///< number of point pairs
};

/// Accumulates y(left) - y(right) of matching point sets (e.g. chessboard corners).
class VerticalMisalignmentAccumulator {
 public:
  /// Adds one set of matching points (same length, assert).
  void add(const std::vector<cv::Point2f>& left_px, const std::vector<cv::Point2f>& right_px);
  /// Statistics of everything added so far (all zero when nothing was added).
  VerticalMisalignment result() const;

 private:
  double sum_ = 0.0, sum_sq_ = 0.0, max_abs_ = 0.0;
  int n_ = 0;
};

}  // namespace svnav
