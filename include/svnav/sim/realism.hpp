// The simulator's realism profile: `real` (the default) adds the imperfections of the real rover
// on top of the plain sensor, rover and camera parameters; `ideal` uses those parameters as they
// are (exact truth, for unit tests that need it).
//
// Design: the plain fields of SimParams (camera, rover, sonar, encoders, ...) are never changed
// by the profile. The magnitudes of the real-world effects live in their own struct,
// RealismParams, which the simulator reads only when SimParams::realism == Realism::kReal. So a
// user who sets, say, SonarParams::dropout_probability gets exactly that plus the profile's own
// dropouts (RealismParams::sonar_dropout_probability), and can zero a profile magnitude or choose
// kIdeal to switch the profile off; nothing set explicitly is silently overwritten. The rates and
// their sources are in docs/simulation.md.
#pragma once

#include <array>
#include <cstdint>
#include <string>

namespace svnav::sim {

/// Which world the simulation lives in.
enum class Realism {
  kIdeal,  ///< the parameters as given: exact geometry, no profile effects
  kReal,   ///< the parameters plus the RealismParams effects (default)
};

/// "ideal" or "real".
const char* to_string(Realism realism);
/// Parses "ideal" or "real"; throws svnav::Error naming the accepted values otherwise.
Realism parse_realism(const std::string& name);

/// The free encoder wheels as they are (Simulator::encoder_truth): what odometry would need to
/// know to be exact. Under kIdeal they equal EncoderParams.
struct EncoderTruth {
  std::array<double, 2> wheel_diameter_m{0.085, 0.085};  ///< left, right encoder wheel, m
  double track_m = 0.25;                                 ///< distance between the encoder wheels, m
  double turn_slip = 0.0;  ///< scrub fraction in a turn on the spot (see RealismParams)
};

/// Magnitudes of the `real` profile's effects (used only when SimParams::realism is kReal).
/// Per-robot errors are drawn once from SimParams::seed (a robot is one seed).
struct RealismParams {
  // ---- odometry: the free wheels the encoders sit on differ from what odometry assumes ----
  /// Largest relative error of each encoder wheel's diameter against
  /// EncoderParams::wheel_diameter_m: each wheel draws a magnitude uniform in [error / 2, error]
  /// with a random sign, once per robot (0.02: errors of 1-2 %), 0..0.1.
  double wheel_diameter_error = 0.02;
  /// Largest relative error of the encoder wheels' track against EncoderParams::track_m (drawn
  /// as wheel_diameter_error), 0..0.1.
  double track_error = 0.02;
  /// Skid-steer scrub of the free wheels while turning: in a turn on the spot the encoder wheels
  /// register this fraction less rotation than the body turned (in arcs in proportion to the
  /// turning share of the wheel speed), 0..0.3.
  double turn_slip = 0.04;
  /// Spread of the per-robot turning scrub (1 sigma around turn_slip), 0..0.1.
  double turn_slip_sigma = 0.01;

  // ---- sonar (HC-SR04) ----
  /// Smooth surfaces (plain paint, plastic, glossy ones) reflect specularly: no echo at
  /// incidence angles above this, degrees (rough surfaces keep SonarParams::glancing_deg), 1..89.
  double sonar_smooth_glancing_deg = 20.0;
  /// Chance that a reading has no echo at all (missed pulse), added to
  /// SonarParams::dropout_probability, 0..1.
  double sonar_dropout_probability = 0.02;
  /// Chance that a reading is a false short range (uniform in min_range_m..the true range or
  /// 0.5 m), 0..1.
  double sonar_false_short_probability = 0.002;
  /// Chance that a sensor reads its neighbour's echo instead of its own (crosstalk), 0..1.
  double sonar_crosstalk_probability = 0.005;

  // ---- camera ----
  /// Apply the camera realism (per-camera gain and exposure, vignetting, defocus, sensor noise,
  /// lens distortion and misalignment drawn for the robot) on top of SimParams::camera.
  bool camera = true;

  /// Throws Error naming the first field that breaks its rule.
  void validate() const;
};

}  // namespace svnav::sim
