// Integer PID on the compass heading for straight-line driving (fixed point, no float: identical
// on the AVR and the host). Output is a differential PWM correction: positive = turn clockwise
// (left side faster).
#ifndef SVNAV_FWLOGIC_HEADING_PID_HPP_
#define SVNAV_FWLOGIC_HEADING_PID_HPP_

#include <stdint.h>

namespace svnav {
namespace fw {

class HeadingPid {
 public:
  HeadingPid();

  /// Gains in CONFIG units: kp PWM counts per degree x100, ki per degree-second x100, kd per
  /// degree/s x100; |output| <= limit.
  void configure(uint16_t kp_centi, uint16_t ki_centi, uint16_t kd_centi, uint8_t limit);

  /// Clears the integrator and the derivative history (start of a new command).
  void reset();

  /// One control step: error = heading_error_cdeg(target, heading) (positive: target is
  /// clockwise), heading in centidegrees, dt_ms > 0. Derivative acts on the measured heading, so
  /// a target change does not kick. Returns the correction in PWM counts.
  int16_t step(int16_t error_cdeg, uint16_t heading_cdeg, uint16_t dt_ms);

  /// Integral term in PWM counts (for tests and telemetry).
  int16_t integral_pwm() const { return static_cast<int16_t>(integ_ / 10000); }

 private:
  uint16_t kp_, ki_, kd_;
  uint8_t limit_;
  int32_t integ_;  ///< integral term in 1e-4 PWM counts
  uint16_t prev_heading_;
  bool has_prev_;
};

}  // namespace fw
}  // namespace svnav

#endif  // SVNAV_FWLOGIC_HEADING_PID_HPP_
