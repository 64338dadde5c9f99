#include "fwlogic/motion_controller.hpp"

#include "fwlogic/heading.hpp"

namespace svnav {
namespace fw {

namespace {

uint8_t clamp_pwm(int32_t v) {
  return static_cast<uint8_t>(v < 0 ? 0 : (v > 255 ? 255 : v));
}

bool in_range(uint16_t v, uint16_t lo, uint16_t hi) {
  return v >= lo && v <= hi;
}

// Remaining rotation from `heading` to `target` in the turn direction, 0..35999 cdeg.
uint16_t remaining_turn(bool counter_clockwise, uint16_t heading, uint16_t target) {
  const int32_t r = counter_clockwise ? static_cast<int32_t>(heading) - target
                                      : static_cast<int32_t>(target) - heading;
  return heading_add_cdeg(0, r);
}

}  // namespace

MotionController::MotionController() : link_(proto::kBoardMotion) {
  begin(0, 0);
}

proto::Config MotionController::default_config() {
  proto::Config c;
  c.kp_centi = 400;
  c.ki_centi = 50;
  c.kd_centi = 20;
  c.stop_distance_mm = 200;
  c.watchdog_ms = 500;
  c.sonar_slot_ms = 25;
  c.status_period_ms = 50;
  c.turn_tolerance_cdeg = 300;
  c.max_correction = 80;
  c.min_turn_pwm = 90;
  return c;
}

uint8_t MotionController::validate(const proto::Config& c) {
  if (!in_range(c.stop_distance_mm, 50, 1000)) return 4;
  if (!in_range(c.watchdog_ms, 100, 5000)) return 5;
  if (!in_range(c.sonar_slot_ms, 10, 100)) return 6;
  if (!in_range(c.status_period_ms, 10, 100)) return 7;
  if (!in_range(c.turn_tolerance_cdeg, 50, 2000)) return 8;
  return 0;  // gains, max_correction and min_turn_pwm: every value is usable
}

void MotionController::begin(uint32_t now_ms, uint8_t reset_flags) {
  cfg_ = default_config();
  pid_.configure(cfg_.kp_centi, cfg_.ki_centi, cfg_.kd_centi, cfg_.max_correction);
  state_ = proto::kStateIdle;
  action_ = proto::kActionStop;
  speed_ = 0;
  target_ = proto::kHeadingInvalid;
  cmd_id_ = 0;
  has_cmd_ = false;
  cmd_refused_ = false;
  estop_latched_ = false;
  watchdog_tripped_ = false;
  interrupted_ = proto::kStateIdle;
  configured_ = false;
  turn_remaining_ = 0;
  heading_ = proto::kHeadingInvalid;
  cliff_raw_ = cliff_ = 0;
  cliff_seen_ms_ = now_ms;
  for (uint8_t i = 0; i < proto::kSonarCount; ++i) {
    sonar_mm_[i] = proto::kRangeNone;
    sonar_short_[i] = 0;
    sonar_miss_[i] = 0;
  }
  sonar_fault_ = 0;
  sonar_next_ = 0;
  sonar_trigger_ = -1;
  sonar_slot_ms_ = now_ms - cfg_.sonar_slot_ms;  // first trigger at the first update()
  last_rx_ms_ = now_ms;
  last_host_ms_ = 0;
  last_control_ms_ = now_ms;
  last_status_ms_ = now_ms;
  event_count_ = 0;
  stop_motors();
  link_.begin(now_ms, reset_flags);
}

uint8_t MotionController::flags() const {
  uint8_t f = 0;
  if (estop_latched_) f |= proto::kFlagEStop;
  if (cliff_) f |= proto::kFlagCliff;
  if (watchdog_tripped_) f |= proto::kFlagWatchdog;
  if (!heading_valid()) f |= proto::kFlagCompassFault;
  if (sonar_fault_) f |= proto::kFlagSonarFault;
  if (configured_) f |= proto::kFlagConfigured;
  return f;
}

// ---- host frames -------------------------------------------------------------------------

void MotionController::receive(uint8_t byte, uint32_t now_ms) {
  const proto::Frame* f = link_.receive(byte, now_ms);
  if (f) on_frame(*f, now_ms);
}

void MotionController::on_frame(const proto::Frame& f, uint32_t now_ms) {
  last_rx_ms_ = now_ms;
  if (watchdog_tripped_) {
    watchdog_tripped_ = false;
    state_ = estop_latched_ ? proto::kStateEStop : proto::kStateIdle;
    emit(proto::kEventWatchdogCleared, 0, 0, now_ms);
  }
  proto::Heartbeat hb;
  proto::Drive drive;
  proto::Config config;
  if (f.as(hb)) {
    last_host_ms_ = hb.host_ms;
  } else if (f.as(drive)) {
    on_drive(drive, now_ms);
  } else if (f.as(config)) {
    on_config(config);
  }
}

void MotionController::on_drive(const proto::Drive& d, uint32_t now_ms) {
  const bool repeat = has_cmd_ && d.command_id == cmd_id_;
  if (repeat && interrupted_ != proto::kStateIdle) {
    resume(now_ms);  // the host is back and still wants the command the watchdog stopped
    return;
  }
  if (repeat && !cmd_refused_) return;  // the host repeating the running (or e-stopped) command
  cmd_id_ = d.command_id;
  has_cmd_ = true;
  // A refused command is re-evaluated whenever it is repeated, but reported only once.
  start_command(d, now_ms, !repeat);
}

void MotionController::start_command(const proto::Drive& d, uint32_t now_ms, bool report) {
  const uint8_t a = d.action;
  interrupted_ = proto::kStateIdle;
  if (a >= proto::kActionCount || (d.target_heading_cdeg >= proto::kFullTurnCdeg &&
                                   d.target_heading_cdeg != proto::kHeadingInvalid)) {
    refuse(a, proto::kRefuseBadAction, now_ms, report);
    return;
  }
  if (a == proto::kActionStop) {
    accept(a, 0, proto::kHeadingInvalid, proto::kStateIdle, now_ms);
    return;
  }
  if (a == proto::kActionForward) {
    if (path_blocked()) {
      refuse(a, proto::kRefusePathBlocked, now_ms, report);
      return;
    }
    const uint16_t target =
        d.target_heading_cdeg != proto::kHeadingInvalid ? d.target_heading_cdeg : heading_;
    accept(a, d.speed, target, proto::kStateForward, now_ms);
    return;
  }
  const bool ccw = a == proto::kActionTurnLeft || a == proto::kActionTurn90Left;
  const bool turn90 = a == proto::kActionTurn90Left || a == proto::kActionTurn90Right;
  if ((turn90 || d.target_heading_cdeg != proto::kHeadingInvalid) && !heading_valid()) {
    refuse(a, proto::kRefuseNoCompass, now_ms, report);
    return;
  }
  const uint16_t target =
      turn90 ? heading_add_cdeg(heading_, ccw ? -9000 : 9000) : d.target_heading_cdeg;
  turn_remaining_ = target != proto::kHeadingInvalid ? remaining_turn(ccw, heading_, target) : 0;
  accept(a, d.speed, target, ccw ? proto::kStateTurnLeft : proto::kStateTurnRight, now_ms);
}

void MotionController::accept(uint8_t action, uint8_t speed, uint16_t target, uint8_t state,
                              uint32_t now_ms) {
  cmd_refused_ = false;
  clear_estop(now_ms);
  action_ = action;
  speed_ = speed;
  target_ = target;
  enter(state, now_ms);
}

void MotionController::enter(uint8_t state, uint32_t now_ms) {
  state_ = state;
  pid_.reset();
  last_control_ms_ = now_ms;
  if (state == proto::kStateForward) {  // cruise at once, the PID corrects from the next step
    out_.left.pwm = out_.right.pwm = speed_;
    out_.left.dir = out_.right.dir = 1;
  } else if (state == proto::kStateTurnLeft || state == proto::kStateTurnRight) {
    turn_step(now_ms);
  } else {
    stop_motors();
  }
}

void MotionController::resume(uint32_t now_ms) {
  const uint8_t s = interrupted_;
  interrupted_ = proto::kStateIdle;
  if (s == proto::kStateForward && path_blocked()) {
    refuse(action_, proto::kRefusePathBlocked, now_ms, true);
  } else if (s != proto::kStateForward && target_ != proto::kHeadingInvalid && !heading_valid()) {
    refuse(action_, proto::kRefuseNoCompass, now_ms, true);
  } else {
    enter(s, now_ms);  // heading turns keep their original target
  }
}

void MotionController::refuse(uint8_t action, uint8_t reason, uint32_t now_ms, bool report) {
  // A refused command stops whatever ran before: the host asked for something else.
  cmd_refused_ = true;
  stop_motors();
  state_ = estop_latched_ ? proto::kStateEStop : proto::kStateIdle;
  if (report) emit(proto::kEventCommandRefused, action, reason, now_ms);
}

void MotionController::on_config(const proto::Config& c) {
  proto::ConfigAck ack;
  ack.result = validate(c);
  ack.reserved = 0;
  if (ack.result == 0) {
    cfg_ = c;
    pid_.configure(cfg_.kp_centi, cfg_.ki_centi, cfg_.kd_centi, cfg_.max_correction);
    configured_ = true;
  }
  ack.config = cfg_;
  link_.send(ack);
}

// ---- sensors -------------------------------------------------------------------------------

bool MotionController::path_blocked() const {
  if (cliff_) return true;
  // Starting is refused on the latest reading alone (a refused command is re-checked when the
  // host repeats it); only stopping a running drive waits for kStopReadings.
  for (uint8_t i = 0; i < proto::kSonarCount; ++i) {
    const uint16_t r = sonar_mm_[i];
    if (r != proto::kRangeNone && r != proto::kRangeNoEcho && r < cfg_.stop_distance_mm) {
      return true;
    }
  }
  return false;
}

void MotionController::sonar_echo(uint8_t index, uint16_t echo_us, uint32_t now_ms) {
  if (index >= proto::kSonarCount) return;
  const uint8_t bit = static_cast<uint8_t>(1u << index);
  uint16_t mm;
  if (echo_us == kEchoAbsent) {
    mm = proto::kRangeNone;
    sonar_fault_ |= bit;
  } else {
    sonar_fault_ &= static_cast<uint8_t>(~bit);
    const uint32_t v = static_cast<uint32_t>(echo_us) * 10u / 58u;  // HC-SR04: us / 58 = cm
    mm = (echo_us == kEchoNone || v > kMaxRangeMm) ? proto::kRangeNoEcho : static_cast<uint16_t>(v);
  }
  sonar_mm_[index] = mm;
  // Debounce (kStopReadings): count consecutive short readings of this sensor.
  uint8_t& n = sonar_short_[index];
  if (mm == proto::kRangeNone || mm == proto::kRangeNoEcho) {
    if (n > 0 && ++sonar_miss_[index] > 1) n = 0;  // one missed ping is tolerated
  } else if (mm < cfg_.stop_distance_mm) {
    if (n < 255) ++n;
    sonar_miss_[index] = 0;
  } else {
    n = 0;
  }
  if (state_ == proto::kStateForward && n >= kStopReadings) {
    estop(proto::kEventEStopSonar, index, mm, now_ms);
  }
}

void MotionController::set_cliff(uint8_t mask, uint32_t now_ms) {
  mask &= proto::kCliffLeft | proto::kCliffRight;
  cliff_raw_ = mask;
  if (mask) cliff_seen_ms_ = now_ms;
  if (mask & static_cast<uint8_t>(~cliff_)) {
    cliff_ |= mask;
    emit(proto::kEventCliffOn, cliff_, 0, now_ms);
    if (state_ == proto::kStateForward || state_ == proto::kStateTurnLeft ||
        state_ == proto::kStateTurnRight) {
      estop(proto::kEventEStopCliff, cliff_, 0, now_ms);
    }
  } else if (cliff_ && !mask && now_ms - cliff_seen_ms_ >= kCliffClearMs) {
    cliff_ = 0;
    emit(proto::kEventCliffOff, 0, 0, now_ms);
  }
}

void MotionController::set_heading(uint16_t heading_cdeg, uint32_t now_ms, uint16_t field_counts) {
  if (heading_cdeg >= proto::kFullTurnCdeg) heading_cdeg = proto::kHeadingInvalid;
  const bool was_valid = heading_valid();
  heading_ = heading_cdeg;
  field_ = heading_valid() ? field_counts : 0;
  if (was_valid == heading_valid()) return;
  emit(heading_valid() ? proto::kEventCompassOk : proto::kEventCompassLost, 0, heading_, now_ms);
  if (!heading_valid() && target_ != proto::kHeadingInvalid &&
      (state_ == proto::kStateTurnLeft || state_ == proto::kStateTurnRight)) {
    refuse(action_, proto::kRefuseNoCompass, now_ms, true);
  }
}

// ---- control -------------------------------------------------------------------------------

void MotionController::stop_motors() {
  out_.left.pwm = out_.right.pwm = 0;
  out_.left.dir = out_.right.dir = 0;
  pid_.reset();
}

void MotionController::estop(uint8_t kind, uint8_t detail, uint16_t value, uint32_t now_ms) {
  estop_latched_ = true;
  interrupted_ = proto::kStateIdle;
  stop_motors();
  state_ = proto::kStateEStop;
  emit(kind, detail, value, now_ms);
}

void MotionController::clear_estop(uint32_t now_ms) {
  if (!estop_latched_) return;
  estop_latched_ = false;
  emit(proto::kEventEStopCleared, 0, cmd_id_, now_ms);
}

void MotionController::update(uint32_t now_ms) {
  if (!watchdog_tripped_ && now_ms - last_rx_ms_ >= cfg_.watchdog_ms) {
    watchdog_tripped_ = true;
    const bool moving = state_ == proto::kStateForward || state_ == proto::kStateTurnLeft ||
                        state_ == proto::kStateTurnRight;
    interrupted_ = moving ? state_ : static_cast<uint8_t>(proto::kStateIdle);
    stop_motors();
    state_ = proto::kStateWatchdog;
    const uint32_t silent = now_ms - last_rx_ms_;
    emit(proto::kEventWatchdogStop, 0, static_cast<uint16_t>(silent > 0xFFFF ? 0xFFFF : silent),
         now_ms);
  }
  if (now_ms - last_control_ms_ >= kControlPeriodMs) {
    // Fixed-rate steps; after a stall, restart the grid instead of bursting.
    last_control_ms_ = now_ms - last_control_ms_ >= 2u * kControlPeriodMs
                           ? now_ms
                           : last_control_ms_ + kControlPeriodMs;
    control_step(now_ms);
  }
  if (now_ms - sonar_slot_ms_ >= cfg_.sonar_slot_ms) {
    // Fixed grid, so the cycle is exactly 3 slots; restart it after a stall.
    sonar_slot_ms_ = now_ms - sonar_slot_ms_ >= 2u * cfg_.sonar_slot_ms
                         ? now_ms
                         : sonar_slot_ms_ + cfg_.sonar_slot_ms;
    sonar_trigger_ = static_cast<int8_t>(sonar_next_);
    sonar_next_ = static_cast<uint8_t>((sonar_next_ + 1) % proto::kSonarCount);
  }
  if (now_ms - last_status_ms_ >= cfg_.status_period_ms) {
    last_status_ms_ = now_ms - last_status_ms_ >= 2u * cfg_.status_period_ms
                          ? now_ms
                          : last_status_ms_ + cfg_.status_period_ms;
    send_status(now_ms);
  }
}

int8_t MotionController::take_sonar_trigger() {
  const int8_t s = sonar_trigger_;
  sonar_trigger_ = -1;
  return s;
}

void MotionController::control_step(uint32_t now_ms) {
  if (state_ == proto::kStateForward) {
    int16_t u = 0;
    if (heading_valid()) {
      if (target_ == proto::kHeadingInvalid) target_ = heading_;  // compass came back
      u = pid_.step(heading_error_cdeg(target_, heading_), heading_, kControlPeriodMs);
    }
    out_.left.pwm = clamp_pwm(static_cast<int32_t>(speed_) + u);
    out_.right.pwm = clamp_pwm(static_cast<int32_t>(speed_) - u);
    out_.left.dir = out_.right.dir = 1;
  } else if (state_ == proto::kStateTurnLeft || state_ == proto::kStateTurnRight) {
    turn_step(now_ms);
  } else {
    stop_motors();
  }
}

void MotionController::turn_step(uint32_t now_ms) {
  const bool ccw = state_ == proto::kStateTurnLeft;
  uint8_t pwm = speed_;
  if (target_ != proto::kHeadingInvalid && heading_valid()) {
    const uint16_t r = remaining_turn(ccw, heading_, target_);
    const bool crossed = turn_remaining_ < 9000 && r > 27000;  // overshot the target
    if (r <= cfg_.turn_tolerance_cdeg || crossed) {
      stop_motors();
      state_ = proto::kStateIdle;
      emit(proto::kEventTurnDone, action_, heading_, now_ms);
      return;
    }
    turn_remaining_ = r;
    const uint16_t slow_zone = 2000;  // slow down over the last 20 deg
    if (r < slow_zone) {
      uint32_t p = static_cast<uint32_t>(speed_) * r / slow_zone;
      if (p < cfg_.min_turn_pwm) p = cfg_.min_turn_pwm;
      if (p < pwm) pwm = static_cast<uint8_t>(p);
    }
  }
  out_.left.pwm = out_.right.pwm = pwm;
  out_.left.dir = static_cast<int8_t>(ccw ? -1 : 1);
  out_.right.dir = static_cast<int8_t>(ccw ? 1 : -1);
}

// ---- reports -------------------------------------------------------------------------------

void MotionController::emit(uint8_t kind, uint8_t detail, uint16_t value, uint32_t now_ms) {
  ++event_count_;
  proto::Event e;
  e.board_ms = now_ms;
  e.kind = kind;
  e.detail = detail;
  e.value = value;
  e.event_count = event_count_;
  e.state = state_;
  link_.send(e);
}

void MotionController::send_status(uint32_t now_ms) {
  proto::Status s;
  s.board_ms = now_ms;
  for (uint8_t i = 0; i < proto::kSonarCount; ++i) s.sonar_mm[i] = sonar_mm_[i];
  s.cliff = cliff_;
  s.state = state_;
  s.flags = flags();
  s.action = action_;
  s.heading_cdeg = heading_;
  s.target_heading_cdeg = target_;
  s.pwm_left = static_cast<int16_t>(out_.left.dir * out_.left.pwm);
  s.pwm_right = static_cast<int16_t>(out_.right.dir * out_.right.pwm);
  s.command_id = cmd_id_;
  s.event_count = event_count_;
  s.rx_frames = link_.rx_frames();
  s.rx_errors = link_.rx_errors();
  s.last_host_ms = last_host_ms_;
  s.compass_field = field_;
  link_.send(s);
}

}  // namespace fw
}  // namespace svnav
