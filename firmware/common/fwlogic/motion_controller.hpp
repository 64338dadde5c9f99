// Motion board (board B) logic, free of any AVR header: protocol handling, the motion state
// machine, e-stop, host watchdog, heading PID, compass-based turns and sonar round-robin
// scheduling. The firmware's main.cpp feeds it pins and clocks; the simulator's host-side rover
// model feeds it simulated sensors. Both get the same outputs for the same inputs.
//
// Inputs:  time (ms, any monotonic uint32 that wraps), bytes from the host, sonar echo times,
//          cliff mask, compass heading.
// Outputs: PWM + direction per motor side, which sonar to trigger, bytes to send to the host
//          (link().tx()).
//
// Call pattern (every loop, at least once per ms):
//   receive(byte, now)...; sonar_echo(...) when a measurement ends; set_cliff(); set_heading();
//   update(now); int8_t s = take_sonar_trigger(); apply outputs(); drain link().tx().
#ifndef SVNAV_FWLOGIC_MOTION_CONTROLLER_HPP_
#define SVNAV_FWLOGIC_MOTION_CONTROLLER_HPP_

#include <stdint.h>

#include "fwlogic/frame_link.hpp"
#include "fwlogic/heading_pid.hpp"
#include "svnav/protocol.h"

namespace svnav {
namespace fw {

/// Command for one motor driver channel.
struct MotorOutput {
  uint8_t pwm;  ///< duty 0..255 on the enable pin
  int8_t dir;   ///< +1 forward (IN1 high), -1 reverse (IN2 high), 0 off (both low)
};

/// Both channels.
struct MotionOutputs {
  MotorOutput left;
  MotorOutput right;
};

class MotionController {
 public:
  /// sonar_echo() value: the echo pin was still high when the slot ended (nothing in range).
  static constexpr uint16_t kEchoNone = 0xFFFF;
  /// sonar_echo() value: the echo pin never went high (sensor missing or broken).
  static constexpr uint16_t kEchoAbsent = 0;
  /// Heading PID / turn control period.
  static constexpr uint16_t kControlPeriodMs = 20;
  /// Ranges beyond this are reported as kRangeNoEcho (HC-SR04 limit).
  static constexpr uint16_t kMaxRangeMm = 4000;
  /// A cliff must be gone this long before the cliff flag clears (debounce).
  static constexpr uint16_t kCliffClearMs = 50;
  /// Consecutive readings of one sonar below stop_distance_mm that e-stop forward motion (a new
  /// FORWARD is refused on the latest reading alone). Two: a single false short reading (electrical
  /// noise, a spurious early echo) does not stop the rover; a real obstacle stops it one sonar
  /// cycle (3 x sonar_slot_ms) later than on its first reading. A reading with no echo between two
  /// short ones (a missed ping) neither confirms nor clears; a second one in a row, or any range at
  /// or above the stop distance, clears.
  static constexpr uint8_t kStopReadings = 2;

  MotionController();

  /// Factory defaults (the values documented in proto::Config).
  static proto::Config default_config();
  /// 0 when `c` is acceptable, else the 1-based index of the first field out of range.
  static uint8_t validate(const proto::Config& c);

  /// Starts after a reset: defaults, idle, and a HELLO queued. `reset_flags` = AVR MCUSR.
  void begin(uint32_t now_ms, uint8_t reset_flags);

  /// One byte from the host.
  void receive(uint8_t byte, uint32_t now_ms);

  /// Result of the measurement started by the last trigger of sonar `index`: echo pulse length
  /// in microseconds (range_mm = echo_us * 10 / 58), or kEchoNone / kEchoAbsent. The
  /// kStopReadings-th consecutive reading below the stop distance while driving forward
  /// e-stops; the e-stop takes effect in outputs() immediately.
  void sonar_echo(uint8_t index, uint16_t echo_us, uint32_t now_ms);

  /// Current cliff sensor states (proto::CliffBit mask, 1 = no floor).
  void set_cliff(uint8_t mask, uint32_t now_ms);

  /// Latest compass heading in centidegrees, or proto::kHeadingInvalid when the compass failed,
  /// with the horizontal field's strength in counts (fw::field_strength; 0 = not measured).
  void set_heading(uint16_t heading_cdeg, uint32_t now_ms, uint16_t field_counts = 0);

  /// Runs watchdog, control step, sonar schedule and STATUS timing.
  void update(uint32_t now_ms);

  /// Sonar to trigger now (0..2), or -1. Each index is returned once per slot; the caller
  /// reports its result with sonar_echo() before it triggers the next one.
  int8_t take_sonar_trigger();

  /// Motor commands to apply now.
  const MotionOutputs& outputs() const { return out_; }

  /// Frames to the host.
  FrameLink& link() { return link_; }

  // Introspection (tests, telemetry).
  uint8_t state() const { return state_; }
  uint8_t flags() const;
  uint16_t sonar_mm(uint8_t i) const { return sonar_mm_[i]; }
  uint16_t target_heading() const { return target_; }
  const proto::Config& config() const { return cfg_; }
  uint16_t event_count() const { return event_count_; }

 private:
  void on_frame(const proto::Frame& f, uint32_t now_ms);
  void on_drive(const proto::Drive& d, uint32_t now_ms);
  void on_config(const proto::Config& c);
  void start_command(const proto::Drive& d, uint32_t now_ms, bool report);
  void refuse(uint8_t action, uint8_t reason, uint32_t now_ms, bool report);
  void resume(uint32_t now_ms);
  void accept(uint8_t action, uint8_t speed, uint16_t target, uint8_t state, uint32_t now_ms);
  void enter(uint8_t state, uint32_t now_ms);
  void estop(uint8_t kind, uint8_t detail, uint16_t value, uint32_t now_ms);
  void clear_estop(uint32_t now_ms);
  void stop_motors();
  void control_step(uint32_t now_ms);
  void turn_step(uint32_t now_ms);
  bool path_blocked() const;
  bool heading_valid() const { return heading_ != proto::kHeadingInvalid; }
  void emit(uint8_t kind, uint8_t detail, uint16_t value, uint32_t now_ms);
  void send_status(uint32_t now_ms);

  FrameLink link_;
  HeadingPid pid_;
  proto::Config cfg_;
  MotionOutputs out_;

  uint8_t state_;
  uint8_t action_;    ///< action of the current command
  uint8_t speed_;     ///< speed of the current command
  uint16_t target_;   ///< heading held / turned to, kHeadingInvalid for none
  uint16_t cmd_id_;   ///< id of the last command acted on
  bool has_cmd_;      ///< cmd_id_ is meaningful
  bool cmd_refused_;  ///< the command cmd_id_ was refused (re-evaluated on repeat)
  bool estop_latched_;
  bool watchdog_tripped_;
  uint8_t interrupted_;  ///< state the watchdog stopped (resumed when the host repeats its command)
  bool configured_;
  uint16_t turn_remaining_;  ///< last remaining rotation of a heading turn, centidegrees

  uint16_t heading_;
  uint16_t field_ = 0;  ///< horizontal field strength of the heading, counts (0 = none)
  uint8_t cliff_raw_;
  uint8_t cliff_;  ///< debounced
  uint32_t cliff_seen_ms_;

  uint16_t sonar_mm_[proto::kSonarCount];
  uint8_t sonar_short_[proto::kSonarCount];  ///< consecutive readings below the stop distance
  uint8_t sonar_miss_[proto::kSonarCount];   ///< no-echo readings since the last short one
  uint8_t sonar_fault_;  ///< bit per sensor that did not answer its last trigger
  uint8_t sonar_next_;
  int8_t sonar_trigger_;
  uint32_t sonar_slot_ms_;

  uint32_t last_rx_ms_;
  uint32_t last_host_ms_;
  uint32_t last_control_ms_;
  uint32_t last_status_ms_;
  uint16_t event_count_;
};

}  // namespace fw
}  // namespace svnav

#endif  // SVNAV_FWLOGIC_MOTION_CONTROLLER_HPP_
