// Test helpers around the firmware logic compiled for the host: drain a board's outgoing bytes
// into decoded frames, build host frames.
#pragma once

#include <cstdint>
#include <vector>

#include "fwlogic/frame_link.hpp"
#include "svnav/link.hpp"

namespace svnav::test {

/// A DRIVE message.
inline proto::Drive drive(std::uint8_t action, std::uint8_t speed, std::uint16_t id,
                          std::uint16_t target = proto::kHeadingInvalid) {
  proto::Drive d;
  d.action = action;
  d.speed = speed;
  d.target_heading_cdeg = target;
  d.command_id = id;
  return d;
}

/// Moves every byte queued in `link` out and decodes it.
inline std::vector<proto::Frame> drain(fw::FrameLink& link, FrameStreamDecoder& decoder) {
  std::vector<std::uint8_t> bytes;
  std::uint8_t b;
  while (link.tx().pop(b)) bytes.push_back(b);
  std::vector<proto::Frame> frames;
  decoder.feed(bytes.data(), bytes.size(), frames);
  return frames;
}

/// All messages of type M among `frames`.
template <class M>
std::vector<M> messages(const std::vector<proto::Frame>& frames) {
  std::vector<M> out;
  for (const proto::Frame& f : frames) {
    M m;
    if (f.as(m)) out.push_back(m);
  }
  return out;
}

/// Feeds a message to a board logic object (anything with receive(byte, now_ms)).
template <class Board, class M>
void deliver(Board& board, const M& m, std::uint32_t now_ms, std::uint8_t seq = 0) {
  for (std::uint8_t b : encode_frame(seq, m)) board.receive(b, now_ms);
}

}  // namespace svnav::test
