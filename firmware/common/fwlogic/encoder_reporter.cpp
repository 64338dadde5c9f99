#include "fwlogic/encoder_reporter.hpp"

namespace svnav {
namespace fw {

EncoderReporter::EncoderReporter() : link_(proto::kBoardEncoder), last_report_ms_(0) {}

void EncoderReporter::begin(uint32_t now_ms, uint8_t reset_flags) {
  link_.begin(now_ms, reset_flags);
  last_report_ms_ = now_ms - kPeriodMs;  // first report at the first update()
}

void EncoderReporter::receive(uint8_t byte, uint32_t now_ms) {
  link_.receive(byte, now_ms);
}

bool EncoderReporter::update(uint32_t now_ms, int32_t left_ticks, int32_t right_ticks) {
  if (now_ms - last_report_ms_ < kPeriodMs) return false;
  // Keep a fixed 20 ms grid; after a stall restart it rather than sending a burst.
  last_report_ms_ =
      now_ms - last_report_ms_ >= 2u * kPeriodMs ? now_ms : last_report_ms_ + kPeriodMs;
  proto::Odometry m;
  m.board_ms = now_ms;
  m.left_ticks = left_ticks;
  m.right_ticks = right_ticks;
  return link_.send(m);
}

}  // namespace fw
}  // namespace svnav
