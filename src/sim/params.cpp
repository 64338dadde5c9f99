// validate() of the simulator's parameter structs.
#include <cmath>
#include <string>

#include "svnav/error.hpp"
#include "svnav/sim/ground_truth.hpp"
#include "svnav/sim/rover.hpp"
#include "svnav/sim/sensors.hpp"
#include "svnav/sim/simulator.hpp"
#include "svnav/sim/stereo_source.hpp"
#include "util.hpp"

namespace svnav::sim {

using detail::fmt;
using detail::in_range;
using detail::positive;

namespace {

void mount_in_body(double x, double y, double z, const std::string& field) {
  require(std::isfinite(x) && std::isfinite(y) && std::isfinite(z) && std::abs(x) <= 1.0 &&
              std::abs(y) <= 1.0 && z >= 0.0 && z <= 1.0,
          field + " must be within 1 m of the robot origin and 0..1 m above the floor");
}

}  // namespace

void SonarParams::validate() const {
  require(!mounts.empty() && mounts.size() <= 16,
          "SonarParams.mounts must hold 1..16 sensors, got " + std::to_string(mounts.size()));
  for (std::size_t i = 0; i < mounts.size(); ++i) {
    const SonarMount& m = mounts[i];
    mount_in_body(m.x_m, m.y_m, m.z_m, "SonarParams.mounts[" + std::to_string(i) + "]");
    in_range(m.yaw_deg, -180.0, 180.0, "SonarParams.mounts[" + std::to_string(i) + "].yaw_deg");
  }
  in_range(cone_deg, 1.0, 60.0, "SonarParams.cone_deg");
  require(std::isfinite(min_range_m) && min_range_m >= 0.0,
          "SonarParams.min_range_m must be >= 0, got " + fmt(min_range_m));
  require(std::isfinite(max_range_m) && max_range_m > min_range_m,
          "SonarParams.max_range_m must be > min_range_m, got " + fmt(max_range_m));
  in_range(glancing_deg, 1.0, 89.0, "SonarParams.glancing_deg");
  in_range(noise_m, 0.0, 1.0, "SonarParams.noise_m");
  in_range(dropout_probability, 0.0, 1.0, "SonarParams.dropout_probability");
  positive(speed_of_sound_mps, "SonarParams.speed_of_sound_mps");
  positive(no_echo_pulse_us, "SonarParams.no_echo_pulse_us");
}

void CliffParams::validate() const {
  require(mounts.size() <= 16, "CliffParams.mounts must hold at most 16 sensors");
  for (std::size_t i = 0; i < mounts.size(); ++i)
    mount_in_body(mounts[i].x_m, mounts[i].y_m, mounts[i].z_m,
                  "CliffParams.mounts[" + std::to_string(i) + "]");
  positive(threshold_m, "CliffParams.threshold_m");
  in_range(noise_m, 0.0, 0.1, "CliffParams.noise_m");
  require(std::isfinite(max_range_m) && max_range_m > threshold_m,
          "CliffParams.max_range_m must be > threshold_m, got " + fmt(max_range_m));
}

void CompassParams::validate() const {
  in_range(noise_deg, 0.0, 45.0, "CompassParams.noise_deg");
  in_range(bias_deg, -180.0, 180.0, "CompassParams.bias_deg");
  require(hard_iron_gauss.allFinite() && hard_iron_gauss.norm() < 2.0,
          "CompassParams.hard_iron_gauss must be below 2 gauss");
  in_range(gain_lsb_per_gauss, 100.0, 2000.0, "CompassParams.gain_lsb_per_gauss");
}

void EncoderParams::validate() const {
  require(
      pulses_per_rev >= 1 && pulses_per_rev <= 10000,
      "EncoderParams.pulses_per_rev must be in 1..10000, got " + std::to_string(pulses_per_rev));
  in_range(wheel_diameter_m, 0.005, 1.0, "EncoderParams.wheel_diameter_m");
  in_range(track_m, 0.01, 2.0, "EncoderParams.track_m");
  in_range(slip_sigma, 0.0, 0.2, "EncoderParams.slip_sigma");
  positive(slip_correlation_s, "EncoderParams.slip_correlation_s");
  in_range(scale_error[0], -0.2, 0.2, "EncoderParams.scale_error[0]");
  in_range(scale_error[1], -0.2, 0.2, "EncoderParams.scale_error[1]");
}

void RoverParams::validate() const {
  in_range(motor_rpm, 1.0, 1000.0, "RoverParams.motor_rpm");
  in_range(wheel_diameter_m, 0.01, 1.0, "RoverParams.wheel_diameter_m");
  in_range(track_m, 0.02, 2.0, "RoverParams.track_m");
  in_range(wheelbase_m, 0.02, 2.0, "RoverParams.wheelbase_m");
  in_range(skid_factor, 1.0, 3.0, "RoverParams.skid_factor");
  in_range(motor_time_constant_s, 0.001, 5.0, "RoverParams.motor_time_constant_s");
  require(pwm_deadband >= 0 && pwm_deadband <= 200,
          "RoverParams.pwm_deadband must be in 0..200, got " + std::to_string(pwm_deadband));
  in_range(left_gain, 0.5, 1.5, "RoverParams.left_gain");
  in_range(right_gain, 0.5, 1.5, "RoverParams.right_gain");
  in_range(speed_noise, 0.0, 0.2, "RoverParams.speed_noise");
  in_range(front_m, 0.01, 2.0, "RoverParams.front_m");
  in_range(rear_m, 0.01, 2.0, "RoverParams.rear_m");
  in_range(width_m, 0.02, 2.0, "RoverParams.width_m");
  require(std::isfinite(body_z_min_m) && body_z_min_m >= 0.0 && body_z_max_m > body_z_min_m,
          "RoverParams.body_z_min_m must be >= 0 and below body_z_max_m");
  require(std::isfinite(com_x_m) && std::abs(com_x_m) < 0.5 * wheelbase_m,
          "RoverParams.com_x_m must lie between the front and rear axles, got " + fmt(com_x_m));
  require(0.5 * wheelbase_m <= std::min(front_m, rear_m) && 0.5 * track_m <= 0.5 * width_m,
          "RoverParams: the wheels must lie inside the footprint (wheelbase_m / 2 <= front_m, "
          "rear_m and track_m <= width_m)");
}

void SimParams::validate() const {
  require(realism == Realism::kIdeal || realism == Realism::kReal,
          "SimParams.realism must be kIdeal or kReal");
  real.validate();
  camera.validate();
  rover.validate();
  sonar.validate();
  cliff.validate();
  compass.validate();
  encoders.validate();
  require(physics_step_ns >= 100'000 && physics_step_ns <= 10'000'000,
          "SimParams.physics_step_ns must be in 100000..10000000 (0.1..10 ms), got " +
              std::to_string(physics_step_ns));
}

void OccupancyParams::validate() const {
  in_range(resolution_m, 0.005, 1.0, "OccupancyParams.resolution_m");
  require(std::isfinite(z_min_m) && std::isfinite(z_max_m) && z_max_m > z_min_m,
          "OccupancyParams.z_max_m must be > z_min_m");
  in_range(margin_m, 0.0, 10.0, "OccupancyParams.margin_m");
}

void BandParams::validate() const {
  positive(near_m, "BandParams.near_m");
  require(std::isfinite(far_m) && far_m > near_m,
          "BandParams.far_m must be > near_m, got " + fmt(far_m));
  require(min_pixels >= 1, "BandParams.min_pixels must be >= 1, got " + std::to_string(min_pixels));
}

void SimStereoSourceParams::validate() const {
  in_range(frame_rate_hz, 0.1, 120.0, "SimStereoSourceParams.frame_rate_hz");
  require(max_frames >= -1,
          "SimStereoSourceParams.max_frames must be >= -1, got " + std::to_string(max_frames));
}

std::array<uint8_t, 6> hmc5883l_data_registers(const std::array<int16_t, 3>& raw) {
  auto hi = [](int16_t v) { return static_cast<uint8_t>((static_cast<uint16_t>(v) >> 8) & 0xFF); };
  auto lo = [](int16_t v) { return static_cast<uint8_t>(static_cast<uint16_t>(v) & 0xFF); };
  return {hi(raw[0]), lo(raw[0]), hi(raw[2]), lo(raw[2]), hi(raw[1]), lo(raw[1])};
}

}  // namespace svnav::sim
