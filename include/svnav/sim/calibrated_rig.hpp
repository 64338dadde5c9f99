// The calibration a simulated robot drives with: under the `real` profile, what svnav's own
// calibration module computes from chessboard pairs rendered through the robot's (distorted,
// misaligned, noisy) cameras, not the truth; cached per rig so a run does not recalibrate.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include "svnav/sim/simulator.hpp"
#include "svnav/stereo_rig.hpp"

namespace svnav::sim {

/// How a calibrated rig differs from the true one, measured on points seen by both cameras:
/// points on a grid over the left image at a given depth, projected through the true raw
/// cameras and rectified and triangulated with the calibrated rig.
struct RigCalibrationError {
  double focal_rel = 0.0;            ///< |rectified focal / true - 1|
  double baseline_rel = 0.0;         ///< |baseline / true - 1|
  double epipolar_rms_px = 0.0;      ///< RMS y(left) - y(right) after rectification, px
  double depth_rms_rel_0_3m = 0.0;   ///< RMS relative depth error of points at 0.3 m
  double depth_rms_rel_1m = 0.0;     ///< RMS relative depth error of points at 1 m
  double position_rms_m_0_3m = 0.0;  ///< RMS 3D position error of points at 0.3 m, m
};

/// Measures `calibrated` against `truth` (true_rig of the same camera). Throws Error when the
/// rigs differ in image size.
RigCalibrationError calibration_error(const StereoRig& calibrated, const StereoRig& truth);

/// The chessboard session behind a simulated calibration.
struct SimCalibrationParams {
  int pairs = 20;     ///< rendered chessboard pairs, 6..60
  uint64_t seed = 7;  ///< board poses and noise of the session
  /// Throws Error naming the field.
  void validate() const;
};

/// Result of calibrate_sim_rig.
struct SimCalibration {
  StereoRig rig;               ///< the rig to drive with (T_robot_cam from the mount)
  StereoRig truth;             ///< true_rig(effective_camera(params))
  RigCalibrationError error;   ///< rig against truth
  bool calibrated = false;     ///< false under kIdeal: rig is the truth
  bool from_cache = false;     ///< read from the cache instead of calibrated now
  double rms_px = 0.0;         ///< stereo reprojection RMS (0 when read from the cache), px
  int pairs_used = 0;          ///< pairs the calibration used (0 when from the cache)
  std::filesystem::path file;  ///< cache file (empty without a cache dir or under kIdeal)
  std::string key;             ///< cache key: hash of the camera and session parameters
};

/// The default cache directory: $SVNAV_CACHE_DIR, else $XDG_CACHE_HOME/svnav, else
/// $HOME/.cache/svnav; empty when none of them is set.
std::filesystem::path default_cache_dir();

/// Under kReal: renders `session.pairs` chessboard pairs through effective_camera(params),
/// calibrates them with calibrate_stereo (k1 k2 p1 p2, always rectified) and returns the rig
/// with T_robot_cam = the left camera mount x the calibration's rectifying rotation. With a
/// non-empty `cache_dir` the rig is read from cache_dir/sim_rig_<key>.yaml when present, else
/// calibrated and written there atomically (temporary file + rename). Under kIdeal: the true
/// rig. Throws Error when the calibration fails or the cache cannot be written.
SimCalibration calibrate_sim_rig(const SimParams& params, const std::filesystem::path& cache_dir,
                                 const SimCalibrationParams& session = {});

/// calibrate_sim_rig(params, cache_dir).rig.
StereoRig calibrated_rig(const SimParams& params, const std::filesystem::path& cache_dir);

}  // namespace svnav::sim
