// Encoder board (board A) logic, free of any AVR header: quadrature decoding rule and the
// ODOMETRY reporting schedule. The firmware counts edges in its interrupt handlers with
// quadrature_step() and hands snapshots of the counters to update(); the simulator's host-side
// rover model hands it ticks computed from wheel motion.
#ifndef SVNAV_FWLOGIC_ENCODER_REPORTER_HPP_
#define SVNAV_FWLOGIC_ENCODER_REPORTER_HPP_

#include <stdint.h>

#include "fwlogic/frame_link.hpp"

namespace svnav {
namespace fw {

/// Tick increment for a rising edge of channel A given the level of channel B: B low means A
/// leads B (forward, +1), B high means B leads A (reverse, -1). One tick per encoder pulse, so
/// a 400-pulse encoder gives 400 ticks per revolution.
inline int8_t quadrature_step(bool b_high) {
  return b_high ? -1 : 1;
}

class EncoderReporter {
 public:
  /// ODOMETRY period (50 Hz).
  static constexpr uint16_t kPeriodMs = 20;

  EncoderReporter();

  /// Starts after a reset; queues a HELLO. `reset_flags` = AVR MCUSR.
  void begin(uint32_t now_ms, uint8_t reset_flags);

  /// One byte from the host (HELLO_REQUEST is answered; other frames are counted and ignored).
  void receive(uint8_t byte, uint32_t now_ms);

  /// Call every loop with a consistent snapshot of both cumulative counters; queues ODOMETRY
  /// every kPeriodMs. Returns true when a frame was queued.
  bool update(uint32_t now_ms, int32_t left_ticks, int32_t right_ticks);

  /// Frames to the host.
  FrameLink& link() { return link_; }

 private:
  FrameLink link_;
  uint32_t last_report_ms_;
};

}  // namespace fw
}  // namespace svnav

#endif  // SVNAV_FWLOGIC_ENCODER_REPORTER_HPP_
