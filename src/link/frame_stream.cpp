#include "svnav/link.hpp"

namespace svnav {

std::size_t FrameStreamDecoder::feed(const std::uint8_t* data, std::size_t n,
                                     std::vector<proto::Frame>& out) {
  std::size_t frames = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (decoder_.push(data[i]) == proto::FrameDecoder::kFrame) {
      out.push_back(decoder_.frame());
      ++frames;
    }
  }
  bytes_ += n;
  return frames;
}

FrameStats FrameStreamDecoder::stats() const {
  FrameStats s;
  s.bytes = bytes_;
  s.frames = decoder_.frames();
  s.crc_errors = decoder_.crc_errors();
  s.format_errors = decoder_.format_errors();
  s.overruns = decoder_.overruns();
  return s;
}

}  // namespace svnav
