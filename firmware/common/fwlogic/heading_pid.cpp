#include "fwlogic/heading_pid.hpp"

#include "fwlogic/heading.hpp"

namespace svnav {
namespace fw {

HeadingPid::HeadingPid()
    : kp_(0), ki_(0), kd_(0), limit_(0), integ_(0), prev_heading_(0), has_prev_(false) {}

void HeadingPid::configure(uint16_t kp_centi, uint16_t ki_centi, uint16_t kd_centi, uint8_t limit) {
  kp_ = kp_centi;
  ki_ = ki_centi;
  kd_ = kd_centi;
  limit_ = limit;
  reset();
}

void HeadingPid::reset() {
  integ_ = 0;
  has_prev_ = false;
}

int16_t HeadingPid::step(int16_t error_cdeg, uint16_t heading_cdeg, uint16_t dt_ms) {
  if (dt_ms == 0) dt_ms = 1;
  if (dt_ms > 100) dt_ms = 100;  // bounds the integrator step after a stall
  // P: kp/100 [counts/deg] * e/100 [deg]. |kp * e| <= 65535 * 18000 < 2^31.
  const int32_t p = static_cast<int32_t>(kp_) * error_cdeg / 10000;
  // I in 1e-4 counts: ki/100 * e/100 * dt/1000 * 1e4 = ki * e * dt / 1000.
  integ_ += static_cast<int32_t>(ki_) * error_cdeg / 1000 * dt_ms;
  const int32_t integ_max = static_cast<int32_t>(limit_) * 10000;
  if (integ_ > integ_max) integ_ = integ_max;
  if (integ_ < -integ_max) integ_ = -integ_max;
  // D on the measurement: -kd/100 * rate, rate [deg/s] = dh/100 / (dt/1000).
  int32_t d = 0;
  if (has_prev_) {
    const int32_t dh = heading_error_cdeg(heading_cdeg, prev_heading_);
    d = -static_cast<int32_t>(kd_) * dh / (10 * static_cast<int32_t>(dt_ms));
  }
  prev_heading_ = heading_cdeg;
  has_prev_ = true;
  int32_t u = p + integ_ / 10000 + d;
  if (u > limit_) u = limit_;
  if (u < -static_cast<int32_t>(limit_)) u = -static_cast<int32_t>(limit_);
  return static_cast<int16_t>(u);
}

}  // namespace fw
}  // namespace svnav
