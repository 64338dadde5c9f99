// The simulated rover: six-wheel skid-steer differential drive (front and rear wheels driven by
// 45 RPM gear motors, free middle wheels carrying the encoders), a rectangular footprint for
// collisions and six wheel contact points for falls.
#pragma once

#include <cstdint>

#include "svnav/geometry.hpp"

namespace svnav::sim {

/// What one side's motor driver (L298N-style H-bridge) receives: PWM duty and direction.
struct MotorDriverInput {
  uint8_t pwm = 0;       ///< duty cycle 0..255 on the enable pin
  bool reverse = false;  ///< direction pins: false = forward, true = backward
};

/// Rover geometry and drive parameters. Wheels: three axles at x = +wheelbase/2, 0 and
/// -wheelbase/2, each with a wheel at y = +-track/2.
struct RoverParams {
  double motor_rpm = 45.0;              ///< wheel speed at full duty, > 0
  double wheel_diameter_m = 0.085;      ///< driven wheels (45 RPM -> 0.200 m/s), > 0
  double track_m = 0.25;                ///< distance between left and right wheels, > 0
  double wheelbase_m = 0.22;            ///< front to rear axle (middle axle at the origin), > 0
  double skid_factor = 1.3;             ///< effective / geometric track when turning (skid
                                        ///< steering turns slower than ideal), 1..3
  double motor_time_constant_s = 0.10;  ///< first-order response of wheel speed to PWM, > 0
  int pwm_deadband = 20;                ///< duty below which the motor does not turn, 0..200
  double left_gain = 1.0;               ///< left motor speed relative to nominal, 0.5..1.5
  double right_gain = 0.98;             ///< right motor (motors never match), 0.5..1.5
  double speed_noise = 0.01;            ///< relative ground speed variation (1 sigma), 0..0.2
  double front_m = 0.16;                ///< footprint front edge ahead of the origin, > 0
  double rear_m = 0.16;                 ///< footprint rear edge behind the origin, > 0
  double width_m = 0.28;                ///< footprint width, > 0
  double body_z_min_m = 0.02;           ///< ground clearance: lower obstacles are driven over
  double body_z_max_m = 0.35;           ///< top of the rover (incl. laptop); higher overhangs
                                        ///< (table tops) are driven under
  double com_x_m = 0.02;                ///< centre of mass ahead of the origin (laptop, battery)

  /// Ground speed at full duty (motor_rpm * pi * wheel_diameter_m / 60), m/s.
  double top_speed_mps() const { return motor_rpm * kPi * wheel_diameter_m / 60.0; }
  /// Throws Error naming the first field that breaks its rule.
  void validate() const;
};

/// True state of the rover at the current simulated time.
struct RoverState {
  Pose2D T_world_robot;       ///< true pose of the robot origin (middle axle centre)
  double v_left_mps = 0.0;    ///< left wheels' ground speed (motor response), m/s
  double v_right_mps = 0.0;   ///< right wheels' ground speed, m/s
  double v_mps = 0.0;         ///< forward speed of the robot origin actually moved, m/s
  double omega_radps = 0.0;   ///< yaw rate actually moved, rad/s (CCW positive)
  bool in_contact = false;    ///< blocked by an obstacle and not yet 5 mm clear of it
  int wheels_over_ledge = 0;  ///< wheels (of 6) whose contact point is over a drop-off
  bool fallen = false;        ///< the centre of mass left the support of the wheels still on the
                              ///< floor: the rover tipped over the edge and no longer moves
};

}  // namespace svnav::sim
