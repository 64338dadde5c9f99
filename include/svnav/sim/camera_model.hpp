// The simulated stereo camera: the paper's rig (two 640x480 webcams, 63 mm apart) on the rover,
// with optional sensor noise, lens distortion and a small misalignment of the right camera, and
// the imperfections of two cheap webcams (gain, vignetting, defocus, signal-dependent noise,
// MJPG compression; real_camera() draws a rig's set from a seed).
#pragma once

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <array>
#include <cstdint>
#include <string>

#include "svnav/stereo_rig.hpp"

namespace svnav::sim {

/// Imperfections of one webcam's sensor and optics, applied to its raw image after the scene is
/// rendered (and distorted): defocus, then gain and vignetting, then noise. Every default is
/// "off" (an ideal camera). Typical values of a cheap 640x480 UVC webcam, and where they come
/// from, are in docs/simulation.md ("Real camera").
struct SimSensorParams {
  double gain = 1.0;              ///< exposure x analogue gain: multiplies the rendered grey
                                  ///< levels, 0.5..2
  double vignetting = 0.0;        ///< brightness lost in the image corners: the image is
                                  ///< multiplied by 1 - vignetting * (r / r_corner)^2, 0..0.8
  double defocus_sigma_px = 0.0;  ///< Gaussian blur of the optics, px (0 = sharp), 0..3
  double read_noise = 0.0;        ///< signal-independent noise (std), grey levels, 0..20
  double shot_noise = 0.0;        ///< signal-dependent noise: variance grows by this many grey
                                  ///< levels^2 per grey level of signal (photon shot noise
                                  ///< after gain), 0..2

  /// Throws Error naming `where` and the first field that breaks its rule.
  void validate(const std::string& where) const;
  /// True when every effect is off (gain 1, no vignetting, no defocus, no noise).
  bool ideal() const;
};

/// Parameters of the simulated rig. The default reproduces the paper's rover: cameras 20 cm above
/// the floor looking straight ahead, so the floor closer than about 0.46 m to the cameras is
/// below the image (a 20-40 cm obstacle band never sees the floor).
struct SimCameraParams {
  int width_px = 640;          ///< image width, 64..4096
  int height_px = 480;         ///< image height, 48..4096
  double focal_px = 550.0;     ///< focal length of both cameras (fx = fy), > 0
  double baseline_m = 0.063;   ///< distance between the optical centres, 0.01..0.5
  double height_m = 0.20;      ///< optical centres above the floor, 0.05..2
  double tilt_down_deg = 0.0;  ///< pitch of both cameras below horizontal, -30..60
  double forward_m = 0.10;     ///< optical centres ahead of the robot origin
  double lateral_m = 0.0;      ///< rig centre to the left of the robot's x axis
  double noise_sigma = 1.5;    ///< Gaussian sensor noise per channel, grey levels, 0..30
  double right_gain = 1.0;     ///< exposure of the right camera relative to the left, 0.5..2
  /// Lens distortion of each camera, OpenCV order (k1, k2, p1, p2, k3); zero = ideal pinhole.
  std::array<double, 5> distortion_left{0, 0, 0, 0, 0};
  std::array<double, 5> distortion_right{0, 0, 0, 0, 0};
  /// Misalignment of the right camera: rotation about its own x (pitch), y (yaw) and z (roll)
  /// axes, degrees, each within +-5.
  Eigen::Vector3d right_rotation_deg{0, 0, 0};
  /// Extra offset of the right camera centre in the left camera frame (x right, y down, z
  /// forward) on top of the baseline, metres, each within +-0.01.
  Eigen::Vector3d right_offset_m{0, 0, 0};
  /// Sensor and optics of each camera (all off by default; see SimSensorParams).
  SimSensorParams sensor_left{};
  SimSensorParams sensor_right{};
  /// MJPG compression of each raw image: cv::imencode JPEG quality 1..100, 0 = none (default).
  int jpeg_quality = 0;
  /// Webcam auto exposure: each camera's gain is multiplied by 1 / World::lighting (within
  /// 0.25..4), so a dim room looks as bright as a lit one but noisier (above unit gain the read
  /// and shot noise scale with it, as an analogue amplifier's do). Off by default.
  bool auto_exposure = false;
  /// Surfaces as real rooms show them (false: the procedural textures of the world file as
  /// given). True: painted and plain materials are nearly uniform (faint large-scale gradients,
  /// no fine texture), textured ones (wood, brick, carpet, fabric, cardboard, ...) carry the
  /// contrast measured in real photographs (docs/simulation.md, "Real materials").
  bool real_materials = false;

  /// Throws Error naming the first field that breaks its rule.
  void validate() const;
  /// True when there is no distortion and no misalignment: raw images are already rectified.
  bool ideal() const;
};

/// The same rig with the imperfections of two cheap webcams, drawn from `rig_seed` (the same
/// seed gives the same rig): per-camera gain (left/right within +-10 %), vignetting, defocus,
/// shot and read noise, MJPG compression, lens distortion (k1 in -0.3..-0.1), misalignment of
/// the right camera (a few tenths of a degree per axis, about a millimetre of offset), and
/// auto_exposure and real_materials on. Geometry of `base` (size, focal length, baseline, mount) is
/// kept; its noise_sigma and right_gain are replaced by the sensor model (set to 0 and 1). The
/// ranges are listed in docs/simulation.md. Throws Error when `base` is invalid.
SimCameraParams real_camera(SimCameraParams base, uint64_t rig_seed);

/// Applies one camera's sensor model to an image rendered elsewhere (e.g. synthetic
/// calibration chessboards), as the renderer does to its raw images: defocus, gain x vignetting,
/// read + shot noise (drawn from `noise_seed`), rounding, then JPEG at `jpeg_quality` (0: none).
/// `image` is CV_8UC1 or CV_8UC3 and is modified in place. Allocates (not for per-frame use).
/// Throws Error for another image type or invalid parameters.
void apply_sensor(const SimSensorParams& sensor, int jpeg_quality, uint64_t noise_seed,
                  cv::Mat& image);

/// Pose of the raw left camera on the robot (T_robot_leftcam).
Eigen::Isometry3d left_camera_mount(const SimCameraParams& params);
/// Pose of the raw right camera in the raw left camera frame (T_leftcam_rightcam).
Eigen::Isometry3d right_in_left(const SimCameraParams& params);

/// The true calibration of the simulated rig: what a perfect calibration would recover (K1, D1,
/// K2, D2, R, T, E, F) and its rectification (R1, R2, P1, P2, Q from cv::stereoRectify with
/// CALIB_ZERO_DISPARITY and alpha 0; for an ideal rig StereoRig::ideal with rectify = false).
/// T_robot_cam is the pose of the *rectified* left camera: the frame of the renderer's
/// ground-truth depth and disparity.
StereoRig true_rig(const SimCameraParams& params);

}  // namespace svnav::sim
