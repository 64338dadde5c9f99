// StereoRig: the calibration of a two-camera rig and where the rig sits on the robot.
//
// A value type every module reads: the matcher works on images the Rectifier produced from it,
// the segmenter turns its depth band into disparities with focal_px() and baseline_m, Q
// reprojection uses Q, and reconstruction places clouds with T_robot_cam.
#pragma once

#include <opencv2/core.hpp>

#include <Eigen/Geometry>

#include <string>

#include "svnav/geometry.hpp"

namespace svnav {

/// Calibration of a stereo rig (OpenCV conventions; all matrices CV_64F).
struct StereoRig {
  cv::Size image_size{640, 480};  ///< pixels; both cameras share it
  cv::Mat K1;                     ///< left camera matrix (3x3, px)
  cv::Mat D1;                     ///< left distortion (1xN, OpenCV order k1 k2 p1 p2 [k3 ...])
  cv::Mat K2;                     ///< right camera matrix (3x3, px)
  cv::Mat D2;                     ///< right distortion (1xN)
  cv::Mat R;                      ///< rotation left->right camera (3x3): p_right = R * p_left + T
  cv::Mat T;   ///< translation left->right camera (3x1, metres); about (-baseline, 0, 0)
  cv::Mat E;   ///< essential matrix (3x3)
  cv::Mat F;   ///< fundamental matrix (3x3, px)
  cv::Mat R1;  ///< rectifying rotation of the left camera (3x3)
  cv::Mat R2;  ///< rectifying rotation of the right camera (3x3)
  cv::Mat P1;  ///< rectified left projection (3x4, px)
  cv::Mat P2;  ///< rectified right projection (3x4, px); P2(0,3) = -f * baseline
  cv::Mat Q;   ///< disparity-to-depth reprojection (4x4): [X Y Z W]^T = Q [x y d 1]^T
  double baseline_m = 0.063;  ///< distance between the optical centres, metres
  /// Whether images must be rectified before matching. false when the measured vertical
  /// misalignment of the unrectified pair is negligible (the Rectifier then passes through).
  /// R1, R2, P1, P2 and Q always describe the images the Rectifier outputs: for a rig that
  /// skips rectification (calibrate_stereo) R1 = R2 = I and P1/P2/Q model the raw images.
  bool rectify = true;
  /// Pose of the rectified left camera on the robot (see geometry.hpp for the frames).
  Eigen::Isometry3d T_robot_cam = camera_mount(0.20, 0.0, 0.10);

  /// Focal length of the rectified pair (P1(0,0)), pixels.
  double focal_px() const { return P1.at<double>(0, 0); }
  /// Principal point of the rectified left image (P1(0,2), P1(1,2)), pixels.
  cv::Point2d principal_point_px() const { return {P1.at<double>(0, 2), P1.at<double>(1, 2)}; }

  /// An ideal, already rectified rig: identical pinhole cameras with focal length `focal_px`,
  /// principal point `c_px` (image centre when negative), no distortion, parallel axes,
  /// baseline `baseline_m` along x. Every matrix is filled consistently (E, F, P1, P2, Q).
  /// rectify is false. Throws Error for a non-positive size, focal length or baseline.
  static StereoRig ideal(cv::Size image_size, double focal_px, double baseline_m,
                         cv::Point2d c_px = {-1.0, -1.0});

  /// Throws Error naming the first field that is missing or has the wrong shape.
  void validate() const;
};

/// Current version of the rig file format written by save_stereo_rig.
inline constexpr int kStereoRigFormatVersion = 1;

/// Writes the rig as OpenCV FileStorage YAML (format_version, image size, every matrix,
/// baseline_m, rectify, T_robot_cam). Throws Error when the file cannot be written.
void save_stereo_rig(const StereoRig& rig, const std::string& path);

/// Reads a rig written by save_stereo_rig. Throws Error naming the file and the field when a
/// field is missing or malformed, or the format version is newer than this library's.
StereoRig load_stereo_rig(const std::string& path);

/// The same YAML as save_stereo_rig, as a string (for embedding in run logs).
std::string stereo_rig_to_yaml(const StereoRig& rig);
/// Parses YAML produced by stereo_rig_to_yaml; `origin` names the source in error messages.
StereoRig stereo_rig_from_yaml(const std::string& yaml, const std::string& origin = "rig");

}  // namespace svnav
