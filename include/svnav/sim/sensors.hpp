// Simulated robot sensors: three front ultrasound rangers (HC-SR04), two downward IR cliff
// sensors, a three-axis compass (HMC5883L) and two free-wheel optical encoders.
//
// Each reading gives the physical quantity and what the board's pins or registers would see
// (echo pulse width, cliff level, magnetic field registers, encoder channel edges), so a host
// model and a firmware-in-the-loop bridge can both be built on them. Mount positions are in the
// robot frame (x forward, y left, z up; metres); angles are CCW from the robot's x axis.
#pragma once

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <vector>

namespace svnav::sim {

/// Where one ultrasound sensor sits and looks.
struct SonarMount {
  double x_m = 0.16;     ///< forward of the robot origin
  double y_m = 0.0;      ///< left of the robot origin
  double z_m = 0.10;     ///< above the floor
  double yaw_deg = 0.0;  ///< pointing direction, CCW from the robot's x axis
};

/// HC-SR04-like ultrasound model: the echo comes from the nearest surface inside the cone whose
/// incidence angle (between the ray and the surface normal) is below `glancing_deg`.
struct SonarParams {
  /// Default: left (index 0, +30 deg), centre (1, 0 deg) and right (2, -30 deg) at the front
  /// bumper (the order of svnav::SonarIndex in navigation.hpp).
  std::vector<SonarMount> mounts{
      {0.15, 0.07, 0.10, 30.0}, {0.16, 0.0, 0.10, 0.0}, {0.15, -0.07, 0.10, -30.0}};
  double cone_deg = 15.0;             ///< full opening angle of the beam, 1..60
  double min_range_m = 0.02;          ///< closer surfaces read as min_range_m, >= 0
  double max_range_m = 4.0;           ///< farther surfaces give no echo, > min_range_m
  double glancing_deg = 40.0;         ///< no echo from surfaces hit more obliquely, 1..89
  double noise_m = 0.003;             ///< Gaussian range noise, >= 0
  double dropout_probability = 0.0;   ///< chance a reading has no echo, 0..1
  double speed_of_sound_mps = 343.0;  ///< converts range to echo time, > 0
  double no_echo_pulse_us = 38000.0;  ///< echo pulse width the module outputs without echo

  /// Throws Error naming the first field that breaks its rule.
  void validate() const;
};

/// One ultrasound reading.
struct SonarReading {
  bool echo = false;           ///< false: nothing within max_range_m (or a dropout)
  double range_m = 0.0;        ///< measured range (noisy, clamped to min_range_m); valid if echo
  double echo_pulse_us = 0.0;  ///< HC-SR04 echo pin high time: 2 * range / c, or
                               ///< no_echo_pulse_us without echo
};

/// Where one IR cliff sensor sits (it looks straight down).
struct CliffMount {
  double x_m = 0.16;  ///< forward of the robot origin (ahead of the front wheels)
  double y_m = 0.0;   ///< left of the robot origin
  double z_m = 0.03;  ///< height of the sensor above the floor the rover stands on
};

/// Downward IR distance sensors with a threshold (TCRT5000/Sharp-style cliff detector).
struct CliffParams {
  /// Left and right, ahead of and just outside the front wheels (so they see an edge before a
  /// wheel reaches it, also when the rover skims along it).
  std::vector<CliffMount> mounts{{0.16, 0.13, 0.03}, {0.16, -0.13, 0.03}};
  double threshold_m = 0.06;  ///< floor farther than this reads as a cliff, > 0
  double noise_m = 0.002;     ///< Gaussian distance noise, >= 0
  double max_range_m = 0.3;   ///< distance reported when the floor is farther, > threshold_m

  void validate() const;
};

/// One cliff-sensor reading.
struct CliffReading {
  double floor_distance_m = 0.0;  ///< measured distance to the floor below (noisy, clamped)
  bool cliff = false;             ///< floor_distance_m > threshold_m (the digital output)
};

/// Three-axis magnetometer (HMC5883L) mounted level with its x axis forward, y left, z up.
struct CompassParams {
  double noise_deg = 0.5;  ///< heading noise (1 sigma) at the undisturbed field, >= 0
  double bias_deg = 0.0;   ///< constant heading offset (mounting error), within +-180
  Eigen::Vector3d hard_iron_gauss{0, 0, 0};  ///< field of the robot's own magnets, sensor frame
  bool disturbances = true;                  ///< apply the world's magnetic disturbances
  double gain_lsb_per_gauss = 1090.0;        ///< HMC5883L gain (1090 = default +-1.3 Ga range), > 0

  void validate() const;
};

/// One compass reading.
struct CompassReading {
  /// Heading computed from the measured field with the world's magnetic north, in the world
  /// convention of Pose2D::theta_rad (CCW from world x), wrapped to (-pi, pi].
  double heading_rad = 0.0;
  Eigen::Vector3d field_gauss{0, 0, 0};  ///< measured field in the sensor frame
  std::array<int16_t, 3> raw{0, 0, 0};   ///< data registers as counts: x, y, z (saturate at
                                         ///< -4096 like the chip's overflow value)
};

/// The six HMC5883L data output registers 0x03..0x08 (X MSB, X LSB, Z MSB, Z LSB, Y MSB, Y LSB:
/// the chip's order) for raw counts {x, y, z}.
std::array<uint8_t, 6> hmc5883l_data_registers(const std::array<int16_t, 3>& raw);

/// Free-wheel optical encoders (one per side, on the middle axle at the robot origin).
struct EncoderParams {
  int pulses_per_rev = 400;         ///< channel A cycles per wheel revolution, 1..10000
  double wheel_diameter_m = 0.085;  ///< free-wheel diameter, > 0
  double track_m = 0.25;            ///< distance between the two free wheels, > 0
  double slip_sigma = 0.005;        ///< relative wheel slip (1 sigma, slowly varying), 0..0.2
  double slip_correlation_s = 1.0;  ///< time constant of the slip variation, > 0
  std::array<double, 2> scale_error{0.0, 0.0};  ///< left, right: wheel diameter error (relative)

  void validate() const;
};

/// Encoder state: index 0 = left wheel, 1 = right wheel.
struct EncoderState {
  std::array<int64_t, 2> ticks{0, 0};  ///< signed cumulative count: floor(revolutions * ppr),
                                       ///< i.e. rising edges of channel A (forward positive)
  std::array<double, 2> wheel_angle_rad{0, 0};  ///< cumulative wheel rotation
  std::array<bool, 2> a{true, true};            ///< channel A level (high for the first half cycle)
  std::array<bool, 2> b{false, false};  ///< channel B level (quadrature: lags A by 1/4 cycle
                                        ///< when rolling forward)
};

/// One level change on an encoder output.
struct EncoderEdge {
  int64_t stamp_ns = 0;  ///< simulated time of the edge (interpolated within the step)
  int wheel = 0;         ///< 0 left, 1 right
  int channel = 0;       ///< 0 = A, 1 = B
  bool level = false;    ///< new level
};

}  // namespace svnav::sim
