// Odometry: differential-drive dead reckoning from cumulative wheel-encoder ticks, fused with
// the compass heading in a 3-state extended Kalman filter (x, y, theta).
//
// Why an EKF rather than a complementary filter: the pose needs a covariance anyway, and the
// EKF derives the compass gain from the two noise models (it trusts the compass more the
// further the encoders have run since the last fix) instead of a hand-tuned blend constant;
// the cross-covariance also lets a heading fix correct the position it bent. For the heading
// alone, its steady state is a complementary filter. Derivation in docs/navigation.md.
//
// Angle conventions:
//  - theta (Pose2D::theta_rad): world frame, radians, counter-clockwise from the world x axis
//    (z up; geometry.hpp).
//  - compass heading: radians, clockwise from magnetic north, in [0, 2 pi), as a magnetometer
//    reports it (HMC5883L atan2 heading).
//  - theta = north_theta - heading, where north_theta is the world angle of magnetic north
//    (pi/2 for an east-north-up world: x east, y north). theta_from_compass / compass_from_theta
//    convert.
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "svnav/geometry.hpp"

namespace svnav {

/// World theta (CCW from world x, rad, wrapped to (-pi, pi]) of a compass heading (clockwise
/// from magnetic north, rad), given the world angle of magnetic north `north_theta_rad`.
inline double theta_from_compass(double compass_heading_rad, double north_theta_rad) {
  return wrap_angle(north_theta_rad - compass_heading_rad);
}

/// Compass heading (clockwise from magnetic north, rad, in [0, 2 pi)) of a world theta.
inline double compass_from_theta(double theta_rad, double north_theta_rad) {
  double h = std::fmod(north_theta_rad - theta_rad, 2.0 * kPi);
  if (h < 0.0) h += 2.0 * kPi;
  return h >= 2.0 * kPi ? 0.0 : h;
}

/// How the world frame is tied to magnetic north.
enum class CompassAlignment : uint8_t {
  /// The world frame is the start pose's frame: the first compass reading defines north_theta so
  /// that it agrees with the initial theta. Use when north's direction in the map is unknown.
  AlignToStart,
  /// Magnetic north is at OdometryParams::north_theta_rad in the world: the first compass
  /// reading sets theta (and its variance) directly.
  FixedNorth,
};

/// Parameters of Odometry (the paper's rover: 400-pulse encoders on free wheels).
struct OdometryParams {
  int ticks_per_rev = 400;          ///< encoder pulses per wheel revolution; > 0
  double wheel_diameter_m = 0.085;  ///< diameter of the encoder wheels, m; > 0
  double track_width_m = 0.25;      ///< distance between the left and right encoder wheels, m; > 0
  /// Wheel motion faster than this between two samples is a counter jump (board reset, corrupt
  /// frame), not motion: the sample is rejected, m/s; > 0. The rover drives at ~0.2 m/s.
  double max_wheel_speed_mps = 1.0;
  double jump_margin_m =
      0.05;  ///< travel always allowed per sample on top of the speed limit, m; >= 0
  /// Variance added to each wheel's travel per metre it rolls, m^2/m; >= 0 (slip, wheel wear).
  double wheel_variance_per_m = 1e-4;
  bool use_compass = true;  ///< fuse compass headings (false: update_compass ignores them)
  double compass_sigma_rad = deg_to_rad(2.0);  ///< compass noise (1 sigma), rad; > 0
  /// Compass readings whose innovation exceeds this many sigmas of its predicted spread are
  /// rejected as magnetic disturbances; 0 disables the gate; >= 0.
  double compass_gate_sigmas = 3.0;
  /// Magnetic disturbances by field strength: steel furniture and radiators bend the field the
  /// compass measures, and a bend slow enough passes the innovation gate (the filter follows it
  /// a reading at a time). When the horizontal field strength (update_compass's
  /// `field_strength`, averaged over the last compass_field_smoothing readings against the noise)
  /// differs from the usual one by more than this fraction, readings are rejected as
  /// CompassStatus::Disturbed until it is back within half of it. The usual strength is the median
  /// of the strengths sampled every compass_field_sample_m of path over the last
  /// compass_field_window samples, disturbed ones included, so that a start inside a disturbance
  /// heals once the robot drove out of it. A bend at right angles to the earth's field changes the
  /// strength least (a 10 degree bend by 1.5 %), so this catches most disturbances, not all. Needs
  /// the robot's own (hard-iron) field calibrated out, as the heading does. 0 disables; in [0, 1).
  double compass_field_tolerance = 0.015;
  int compass_field_smoothing = 5;       ///< readings averaged for the check; >= 1
  double compass_field_sample_m = 0.05;  ///< path between samples of the usual strength, m; > 0
  int compass_field_window = 100;        ///< samples in the usual strength's median; >= 1
  /// Re-acquisition: the innovation gate rejects a good compass once the encoders alone carried
  /// the heading beyond it (a disturbed stretch, wheel errors), and then it would reject every
  /// reading after. So a reading whose field strength was checked and is the usual one resets
  /// the heading variance to its innovation (the update then takes most of it) right after a
  /// disturbed stretch, and after this many such readings in a row failed the gate. 0: only
  /// after a disturbed stretch; >= 0. Readings without a strength never re-acquire.
  int compass_reacquire_readings = 20;
  CompassAlignment compass_alignment = CompassAlignment::AlignToStart;  ///< see CompassAlignment
  double north_theta_rad = kPi / 2.0;  ///< world angle of magnetic north (FixedNorth), rad

  /// Throws svnav::Error naming the first field that breaks its rule.
  void validate() const;
};

/// Outcome of Odometry::update_ticks.
enum class TickStatus : uint8_t {
  Integrated,  ///< the motion since the previous sample was added to the pose
  Baseline,    ///< first sample: taken as the reference, no motion
  Jump,        ///< implausible counter change: sample rejected, counters re-referenced
  StaleStamp,  ///< stamp not after the previous sample's: ignored
};

/// Outcome of Odometry::update_compass.
enum class CompassStatus : uint8_t {
  Fused,     ///< heading corrected by the reading
  Aligned,   ///< first reading: aligned north (AlignToStart) or set theta (FixedNorth)
  Rejected,  ///< failed the innovation gate (magnetic disturbance); pose unchanged
  /// field strength off the usual one (OdometryParams::compass_field_tolerance); pose unchanged
  Disturbed,
  Disabled,  ///< OdometryParams::use_compass is false
};

/// Differential-drive odometry with compass fusion. Counters are the boards' cumulative,
/// signed int32 tick counts (forward rotation counts up); they may wrap around.
class Odometry {
 public:
  /// Starts at `initial_pose` with covariance `initial_covariance` (3x3 over x, y, theta; m^2,
  /// m*rad, rad^2). Throws svnav::Error for invalid params or a covariance that is not symmetric
  /// positive semi-definite.
  explicit Odometry(const OdometryParams& params = {}, const Pose2D& initial_pose = {},
                    const Eigen::Matrix3d& initial_covariance = Eigen::Matrix3d::Zero());

  /// Integrates the encoder board's cumulative counts sampled at `stamp_ns` (ns; the board's
  /// own clock converted to ns is best, host receive time works). The first sample only sets
  /// the reference. Differences are taken modulo 2^32, so wrap-around is seamless; a change
  /// faster than max_wheel_speed_mps (+ jump_margin_m) is rejected as TickStatus::Jump.
  TickStatus update_ticks(int64_t stamp_ns, int32_t left_ticks, int32_t right_ticks);

  /// Fuses a compass heading (clockwise from magnetic north, rad; see the header comment).
  /// `field_strength`: the horizontal field's strength measured with it, in any unit that stays
  /// the same (proto::Status::compass_field counts); NaN or <= 0: not measured (no strength
  /// check for this reading).
  CompassStatus update_compass(double compass_heading_rad,
                               double field_strength = std::numeric_limits<double>::quiet_NaN());

  /// The encoder board restarted (it sent HELLO mid-run): its counters began again at 0, so the
  /// next sample is taken relative to 0 (ticks since the reset are kept) and still jump-checked.
  void board_reset();

  /// Moves the estimate to `pose` with `covariance` (keeps the tick reference and alignment).
  void reset_pose(const Pose2D& pose, const Eigen::Matrix3d& covariance = Eigen::Matrix3d::Zero());

  const Pose2D& pose() const { return pose_; }
  /// Covariance of (x_m, y_m, theta_rad).
  const Eigen::Matrix3d& covariance() const { return covariance_; }
  /// Path length integrated so far (sum of |centre travel|), m.
  double distance_m() const { return distance_m_; }
  /// World angle of magnetic north in use (after alignment), rad.
  double north_theta_rad() const { return north_theta_rad_; }
  /// Whether a compass reading has aligned the filter yet.
  bool compass_aligned() const { return compass_aligned_; }
  int jumps() const { return jumps_; }                            ///< samples rejected as jumps
  int compass_rejections() const { return compass_rejections_; }  ///< readings gated out
  /// Readings rejected for their field strength (CompassStatus::Disturbed).
  int compass_disturbed() const { return compass_disturbed_; }
  /// Times the heading was re-acquired from the compass (see compass_reacquire_readings).
  int compass_reacquisitions() const { return compass_reacquisitions_; }
  /// The usual horizontal field strength (see compass_field_tolerance); NaN before any.
  double usual_field_strength() const { return usual_field_; }
  const OdometryParams& params() const { return params_; }

 private:
  void predict(double left_m, double right_m);
  /// Samples `field_strength` into the usual strength's window (every compass_field_sample_m)
  /// and updates usual_field_ when it took one.
  void sample_field(double field_strength);

  OdometryParams params_;
  double metres_per_tick_ = 0.0;
  Pose2D pose_;
  Eigen::Matrix3d covariance_ = Eigen::Matrix3d::Zero();
  bool have_reference_ = false;
  int32_t left_ref_ = 0;
  int32_t right_ref_ = 0;
  bool have_stamp_ = false;
  int64_t last_stamp_ns_ = 0;
  double north_theta_rad_ = 0.0;
  bool compass_aligned_ = false;
  double distance_m_ = 0.0;
  int jumps_ = 0;
  int compass_rejections_ = 0;
  int compass_disturbed_ = 0;
  std::vector<double> field_samples_;  ///< ring of compass_field_window strengths
  std::size_t field_next_ = 0;         ///< ring position of the next sample
  double field_sample_at_m_ = 0.0;     ///< distance_m_ of the last sample
  std::vector<double> field_scratch_;  ///< median's scratch
  double usual_field_ = std::numeric_limits<double>::quiet_NaN();  ///< median of the samples
  std::vector<double> field_recent_;   ///< ring of the last compass_field_smoothing
  std::size_t field_recent_next_ = 0;  ///< ring position of the next reading
  bool field_disturbed_ = false;       ///< rejecting until back within tolerance / 2
  bool reacquire_ = false;             ///< a disturbed stretch just ended
  int gate_run_ = 0;  ///< gate rejections in a row of readings with the usual strength
  int compass_reacquisitions_ = 0;
};

}  // namespace svnav
