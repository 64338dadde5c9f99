// Renders chessboard images with known corners for tests (pinhole camera, no distortion).
#pragma once

#include <opencv2/core.hpp>

#include <vector>

#include "svnav/stereo_rig.hpp"

namespace svnav::test {

/// Pose of the board in the left camera: p_cam = R * p_board + t (metres).
struct BoardPose {
  cv::Vec3d rvec;  ///< Rodrigues rotation
  cv::Vec3d tvec;  ///< metres
};

/// Grey image (CV_8UC1) of a board with `inner` corners and `square_m` squares (one white
/// square of margin around the pattern) seen by camera K at `pose`, rendered at 3x and
/// area-downsampled, slightly blurred (sigma `blur_px`) with Gaussian noise (`noise` grey levels,
/// seeded by `seed`). `corners_px` receives the exact projections of the inner corners.
cv::Mat render_board(const cv::Mat& K, cv::Size image_size, cv::Size inner, double square_m,
                     const BoardPose& pose, std::vector<cv::Point2f>& corners_px,
                     double blur_px = 0.6, double noise = 2.0, unsigned seed = 1);

/// Random board poses seen fully (with a 12 px margin) by both cameras of `rig` (left at the
/// origin, right at p_right = R p_left + T), spread over the image, distances, and tilts up
/// to `max_tilt_deg`.
std::vector<BoardPose> random_poses(const StereoRig& rig, cv::Size inner, double square_m, int n,
                                    double max_tilt_deg = 35.0, unsigned seed = 7);

/// `pose` expressed in the right camera of `rig`.
BoardPose to_right_camera(const StereoRig& rig, const BoardPose& pose);

/// Mean distance between corresponding points, px.
double mean_error_px(const std::vector<cv::Point2f>& a, const std::vector<cv::Point2f>& b);

}  // namespace svnav::test
