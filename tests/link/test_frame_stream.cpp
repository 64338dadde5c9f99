// FrameStreamDecoder: split and merged reads, garbage, overruns, and random corruption.
#include <catch2/catch.hpp>

#include <cstring>
#include <random>

#include "svnav/link.hpp"

using namespace svnav;

namespace {

struct SentFrame {
  std::vector<std::uint8_t> wire;
  std::vector<std::uint8_t> raw;  // version..crc as the decoder reconstructs it
};

SentFrame random_frame(std::mt19937& rng, std::uint8_t seq) {
  std::uint8_t payload[proto::kMaxPayload];
  const std::uint8_t len = static_cast<std::uint8_t>(rng() % (proto::kMaxPayload + 1));
  for (std::uint8_t i = 0; i < len; ++i) {
    // Plenty of zeros and 0xFF so COBS has work to do.
    const std::uint32_t r = rng();
    payload[i] = (r & 7) == 0 ? 0 : ((r & 7) == 1 ? 0xFF : static_cast<std::uint8_t>(r >> 8));
  }
  SentFrame f;
  std::uint8_t wire[proto::kMaxWireFrame];
  const std::size_t n =
      proto::write_frame(seq, static_cast<std::uint8_t>(rng() % 0x40), payload, len, wire);
  f.wire.assign(wire, wire + n);
  std::uint8_t raw[proto::kMaxRawFrame];
  std::size_t raw_n = 0;
  REQUIRE(proto::cobs_decode(wire + 1, n - 2, raw, sizeof raw, &raw_n));
  f.raw.assign(raw, raw + raw_n);
  return f;
}

std::vector<std::uint8_t> raw_of(const proto::Frame& f) {
  return std::vector<std::uint8_t>(f.raw, f.raw + proto::kHeaderSize + f.len() + proto::kCrcSize);
}

}  // namespace

TEST_CASE("frames split and merged across reads of every size are all decoded", "[link]") {
  std::mt19937 rng(11);
  std::vector<SentFrame> sent;
  std::vector<std::uint8_t> stream;
  for (int i = 0; i < 300; ++i) {
    sent.push_back(random_frame(rng, static_cast<std::uint8_t>(i)));
    stream.insert(stream.end(), sent.back().wire.begin(), sent.back().wire.end());
  }
  for (std::size_t chunk : {1, 2, 3, 7, 13, 56, 57, 64, 1000, 100000}) {
    INFO("chunk " << chunk);
    FrameStreamDecoder dec;
    std::vector<proto::Frame> out;
    for (std::size_t i = 0; i < stream.size(); i += chunk) {
      dec.feed(stream.data() + i, std::min(chunk, stream.size() - i), out);
    }
    REQUIRE(out.size() == sent.size());
    for (std::size_t i = 0; i < out.size(); ++i) CHECK(raw_of(out[i]) == sent[i].raw);
    const FrameStats s = dec.stats();
    CHECK(s.frames == sent.size());
    CHECK(s.resyncs() == 0);
    CHECK(s.bytes == stream.size());
  }
}

TEST_CASE("garbage between frames costs no frame and is counted", "[link]") {
  std::mt19937 rng(12);
  std::vector<SentFrame> sent;
  std::vector<std::uint8_t> stream;
  int garbage_blocks = 0;
  for (int i = 0; i < 500; ++i) {
    if (i % 3 == 0) {  // 1..80 bytes of line noise, no zero inside: one block to drop
      const std::size_t n = 1 + rng() % 80;
      for (std::size_t k = 0; k < n; ++k)
        stream.push_back(static_cast<std::uint8_t>(1 + rng() % 255));
      ++garbage_blocks;
    }
    sent.push_back(random_frame(rng, static_cast<std::uint8_t>(i)));
    stream.insert(stream.end(), sent.back().wire.begin(), sent.back().wire.end());
  }
  FrameStreamDecoder dec;
  std::vector<proto::Frame> out;
  dec.feed(stream.data(), stream.size(), out);
  REQUIRE(out.size() == sent.size());
  for (std::size_t i = 0; i < out.size(); ++i) CHECK(raw_of(out[i]) == sent[i].raw);
  CHECK(dec.stats().resyncs() == static_cast<std::uint64_t>(garbage_blocks));
}

TEST_CASE("an overlong block is an overrun and the next frame decodes", "[link]") {
  std::vector<std::uint8_t> stream(300, 0x55);
  const auto f = encode_frame(3, proto::Heartbeat{77});
  stream.insert(stream.end(), f.begin(), f.end());
  FrameStreamDecoder dec;
  std::vector<proto::Frame> out;
  dec.feed(stream.data(), stream.size(), out);
  REQUIRE(out.size() == 1);
  proto::Heartbeat hb;
  CHECK(out[0].as(hb));
  CHECK(hb.host_ms == 77);
  CHECK(dec.stats().overruns == 1);
}

TEST_CASE("a flipped payload bit is a CRC error, a bad length a format error", "[link]") {
  // Builds a frame from raw bytes (header, payload, crc) the way write_frame() does.
  const auto wire_of = [](std::vector<std::uint8_t> raw) {
    std::vector<std::uint8_t> w(raw.size() + 3, 0);
    const std::size_t n = proto::cobs_encode(raw.data(), raw.size(), w.data() + 1);
    w.resize(n + 2);
    w.back() = 0;
    return w;
  };
  std::vector<std::uint8_t> raw = {proto::kVersion, 0, proto::kMsgHeartbeat, 4, 1, 2, 3, 4, 0, 0};
  proto::put_u16(raw.data() + 8, proto::crc16_mcrf4xx(raw.data(), 8));
  FrameStreamDecoder dec;
  std::vector<proto::Frame> out;
  const auto good = wire_of(raw);
  dec.feed(good.data(), good.size(), out);
  CHECK(out.size() == 1);
  std::vector<std::uint8_t> flipped = raw;
  flipped[5] ^= 0x10;
  const auto bad_crc = wire_of(flipped);
  dec.feed(bad_crc.data(), bad_crc.size(), out);
  CHECK(out.size() == 1);
  CHECK(dec.stats().crc_errors == 1);
  // The len field disagrees with the size (CRC correct): a format error.
  std::vector<std::uint8_t> wrong_len = raw;
  wrong_len[3] = 3;
  proto::put_u16(wrong_len.data() + 8, proto::crc16_mcrf4xx(wrong_len.data(), 8));
  const auto bad_len = wire_of(wrong_len);
  dec.feed(bad_len.data(), bad_len.size(), out);
  CHECK(out.size() == 1);
  CHECK(dec.stats().format_errors == 1);
  CHECK(dec.stats().resyncs() == 2);
}

TEST_CASE("random corruption: every frame not touched by it is decoded", "[link]") {
  std::mt19937 rng(20240611);
  const int kFrames = 5000;
  std::vector<SentFrame> sent;
  std::vector<bool> touched(kFrames, false);
  std::vector<std::uint8_t> stream;
  int corruptions = 0, garbage = 0;
  for (int i = 0; i < kFrames; ++i) {
    sent.push_back(random_frame(rng, static_cast<std::uint8_t>(i)));
    std::vector<std::uint8_t> w = sent.back().wire;
    if (rng() % 100 < 15) {  // corrupt this frame (its delimiters included)
      touched[i] = true;
      ++corruptions;
      const std::size_t at = rng() % w.size();
      switch (rng() % 5) {
        case 0:
          w[at] ^= static_cast<std::uint8_t>(1u << (rng() % 8));
          break;  // bit flip
        case 1:
          w.erase(w.begin() + static_cast<std::ptrdiff_t>(at));
          break;  // lost byte
        case 2:
          w.insert(w.begin() + static_cast<std::ptrdiff_t>(at),  // extra byte
                   static_cast<std::uint8_t>(rng()));
          break;
        case 3:
          w.insert(w.begin() + static_cast<std::ptrdiff_t>(at), w[at]);
          break;  // doubled
        default:
          w[at] = 0;
          break;  // stray 0x00
      }
    }
    stream.insert(stream.end(), w.begin(), w.end());
    if (rng() % 100 < 5) {  // noise between frames, zeros included
      ++garbage;
      const std::size_t n = 1 + rng() % 40;
      for (std::size_t k = 0; k < n; ++k) stream.push_back(static_cast<std::uint8_t>(rng()));
    }
  }
  // Fed in random chunk sizes, as reads would return it.
  FrameStreamDecoder dec;
  std::vector<proto::Frame> out;
  for (std::size_t i = 0; i < stream.size();) {
    const std::size_t n = std::min<std::size_t>(1 + rng() % 300, stream.size() - i);
    dec.feed(stream.data() + i, n, out);
    i += n;
  }
  // Match decoded frames against the sent ones in order.
  std::size_t next = 0;
  int phantoms = 0, missed_untouched = 0, decoded_touched = 0;
  for (const proto::Frame& f : out) {
    const std::vector<std::uint8_t> raw = raw_of(f);
    std::size_t j = next;
    while (j < sent.size() && sent[j].raw != raw) ++j;
    if (j == sent.size()) {
      ++phantoms;  // passed the CRC but was never sent
      continue;
    }
    for (std::size_t k = next; k < j; ++k) missed_untouched += touched[k] ? 0 : 1;
    decoded_touched += touched[j] ? 1 : 0;
    next = j + 1;
  }
  for (std::size_t k = next; k < sent.size(); ++k) missed_untouched += touched[k] ? 0 : 1;
  INFO(corruptions << " corrupted frames, " << garbage << " noise bursts, " << out.size()
                   << " decoded, " << decoded_touched << " corrupted but still decoded");
  CHECK(corruptions > 600);
  CHECK(missed_untouched == 0);
  CHECK(phantoms == 0);  // a CRC-16 collision would be ~1 in 65536 per damaged frame
  CHECK(out.size() == dec.stats().frames);
  CHECK(dec.stats().resyncs() >= static_cast<std::uint64_t>(corruptions / 2));
}
