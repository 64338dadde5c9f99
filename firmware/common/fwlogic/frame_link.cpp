#include "fwlogic/frame_link.hpp"

#include "fwlogic/version.hpp"

namespace svnav {
namespace fw {

FrameLink::FrameLink(uint8_t board_id)
    : board_id_(board_id), reset_flags_(0), seq_(0), rx_frames_(0), rx_errors_(0), tx_dropped_(0) {}

void FrameLink::begin(uint32_t now_ms, uint8_t reset_flags) {
  reset_flags_ = reset_flags;
  seq_ = 0;
  rx_frames_ = rx_errors_ = tx_dropped_ = 0;
  decoder_ = proto::FrameDecoder();
  tx_.clear();
  send_hello(now_ms);
}

const proto::Frame* FrameLink::receive(uint8_t byte, uint32_t now_ms) {
  const proto::FrameDecoder::Result r = decoder_.push(byte);
  if (r == proto::FrameDecoder::kError) {
    ++rx_errors_;
    return nullptr;
  }
  if (r != proto::FrameDecoder::kFrame) return nullptr;
  ++rx_frames_;
  const proto::Frame& f = decoder_.frame();
  if (f.msg_id() == proto::kMsgHelloRequest) send_hello(now_ms);
  return f.version() == proto::kVersion ? &f : nullptr;
}

bool FrameLink::send_hello(uint32_t now_ms) {
  proto::Hello h;
  h.board_id = board_id_;
  h.protocol_version = proto::kVersion;
  h.schema_hash = proto::kSchemaHash;
  h.fw_major = kFirmwareMajor;
  h.fw_minor = kFirmwareMinor;
  h.reset_flags = reset_flags_;
  h.reserved = 0;
  h.board_ms = now_ms;
  return send(h);
}

bool FrameLink::queue(const uint8_t* wire, uint8_t n) {
  if (tx_.free() < n) {
    ++tx_dropped_;
    return false;
  }
  for (uint8_t i = 0; i < n; ++i) tx_.push(wire[i]);
  ++seq_;
  return true;
}

}  // namespace fw
}  // namespace svnav
