// libFuzzer target for the host frame decoder (FrameStreamDecoder over proto::FrameDecoder).
// The first input byte picks the read chunk size, the rest is the byte stream. Checks, beyond
// "no crash / no sanitizer report": every frame handed out has a correct CRC and length and
// re-encodes to a frame that decodes to the same bytes, and the counters add up.
#include <cassert>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "svnav/link.hpp"

namespace {

void check(bool ok) {
  if (!ok) std::abort();  // libFuzzer reports and saves the input
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::size_t chunk = 1 + data[0] % 97;
  data += 1;
  size -= 1;
  svnav::FrameStreamDecoder dec;
  std::vector<svnav::proto::Frame> frames;
  for (std::size_t i = 0; i < size; i += chunk) {
    dec.feed(data + i, size - i < chunk ? size - i : chunk, frames);
  }
  std::size_t delimiters = 0;
  for (std::size_t i = 0; i < size; ++i) delimiters += data[i] == 0 ? 1 : 0;
  const svnav::FrameStats s = dec.stats();
  check(s.bytes == size);
  check(s.frames == frames.size());
  check(s.frames + s.resyncs() <= delimiters);
  for (const svnav::proto::Frame& f : frames) {
    const std::size_t body = svnav::proto::kHeaderSize + f.len();
    check(f.len() <= svnav::proto::kMaxPayload);
    check(svnav::proto::crc16_mcrf4xx(f.raw, body) == svnav::proto::get_u16(f.raw + body));
    std::uint8_t wire[svnav::proto::kMaxWireFrame];
    const std::size_t n =
        svnav::proto::write_frame(f.seq(), f.msg_id(), f.payload(), f.len(), wire);
    svnav::FrameStreamDecoder again;
    std::vector<svnav::proto::Frame> out;
    again.feed(wire, n, out);
    check(out.size() == 1);
    check(std::memcmp(out[0].payload(), f.payload(), f.len()) == 0);
    check(out[0].msg_id() == f.msg_id() && out[0].seq() == f.seq());
  }
  return 0;
}

#ifdef SVNAV_FUZZ_STANDALONE
// Without libFuzzer (no clang): replay a fixed-seed stream of random inputs, some built from
// valid frames with damage, through the same entry point.
#include <random>
int main(int argc, char** argv) {
  const long runs = argc > 1 ? std::atol(argv[1]) : 20000;
  std::mt19937 rng(1);
  std::vector<std::uint8_t> in;
  for (long r = 0; r < runs; ++r) {
    in.clear();
    in.push_back(static_cast<std::uint8_t>(rng()));
    const int parts = 1 + static_cast<int>(rng() % 8);
    for (int p = 0; p < parts; ++p) {
      if (rng() % 2) {
        std::uint8_t payload[svnav::proto::kMaxPayload];
        const std::uint8_t len = static_cast<std::uint8_t>(rng() % 49);
        for (auto& b : payload) b = static_cast<std::uint8_t>(rng());
        std::uint8_t wire[svnav::proto::kMaxWireFrame];
        const std::size_t n = svnav::proto::write_frame(
            static_cast<std::uint8_t>(rng()), static_cast<std::uint8_t>(rng()), payload, len, wire);
        if (rng() % 3 == 0) wire[rng() % n] ^= static_cast<std::uint8_t>(rng());
        in.insert(in.end(), wire, wire + n);
      } else {
        const std::size_t n = rng() % 120;
        for (std::size_t k = 0; k < n; ++k) in.push_back(static_cast<std::uint8_t>(rng()));
      }
    }
    LLVMFuzzerTestOneInput(in.data(), in.size());
  }
  return 0;
}
#endif
