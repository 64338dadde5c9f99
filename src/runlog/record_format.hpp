// Byte layout of records.svlog (specified for users in docs/runlog.md). Private to the runlog
// module: little-endian field encoding, record framing, CRC-32 and payload codecs.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "svnav/runlog.hpp"

namespace svnav::runlog {

// ---- file and record framing ----

/// File header: magic (8 bytes) + u32 format version + u32 header size.
inline constexpr char kFileMagic[8] = {'S', 'V', 'N', 'A', 'V', 'L', 'O', 'G'};
inline constexpr std::size_t kFileHeaderSize = 16;
/// The file header this library writes.
std::array<uint8_t, kFileHeaderSize> file_header();

/// Record header: sync (4) + u16 type + u16 flags + u32 payload length + u32 payload CRC +
/// u32 header CRC (over the 16 bytes before it).
inline constexpr uint8_t kRecordSync[4] = {0xA5, 'S', 'V', 'R'};
inline constexpr std::size_t kRecordHeaderSize = 20;
/// Largest payload the reader accepts (a VGA frame stored raw is ~1.5 MB).
inline constexpr uint32_t kMaxPayloadBytes = 256u << 20;

enum RecordType : uint16_t {
  kTypeFrame = 1,
  kTypeOdometry = 2,
  kTypeStatus = 3,
  kTypeEvent = 4,
  kTypeEnd = 0x7FFF,
};

/// CRC-32 (ISO-HDLC, as zlib's crc32 and Python's zlib.crc32 compute it).
uint32_t crc32_of(const uint8_t* data, std::size_t size);

// ---- little-endian encoding ----

/// Appends little-endian fields to a byte buffer (capacity is reused across records).
class ByteWriter {
 public:
  explicit ByteWriter(std::vector<uint8_t>& out) : out_(out) {}
  void u8(uint8_t v) { out_.push_back(v); }
  void u16(uint16_t v) { uint_le(v, 2); }
  void u32(uint32_t v) { uint_le(v, 4); }
  void u64(uint64_t v) { uint_le(v, 8); }
  void i32(int32_t v) { u32(static_cast<uint32_t>(v)); }
  void i64(int64_t v) { u64(static_cast<uint64_t>(v)); }
  void f64(double v) {
    uint64_t bits;
    std::memcpy(&bits, &v, 8);
    u64(bits);
  }
  void bytes(const void* data, std::size_t n) {
    const auto* p = static_cast<const uint8_t*>(data);
    out_.insert(out_.end(), p, p + n);
  }
  /// u32 length + UTF-8 bytes.
  void str(const std::string& s) {
    u32(static_cast<uint32_t>(s.size()));
    bytes(s.data(), s.size());
  }
  // Field-list interface shared with ByteReader (see the *_fields templates in the .cpp).
  void operator()(uint8_t v) { u8(v); }
  void operator()(uint32_t v) { u32(v); }
  void operator()(int32_t v) { i32(v); }
  void operator()(int64_t v) { i64(v); }
  void operator()(double v) { f64(v); }
  void operator()(const std::string& s) { str(s); }
  void operator()(const std::vector<uint8_t>& b) {
    u32(static_cast<uint32_t>(b.size()));
    bytes(b.data(), b.size());
  }
  template <std::size_t N>
  void operator()(const std::array<int32_t, N>& a) {
    for (int32_t v : a) i32(v);
  }
  std::size_t size() const { return out_.size(); }
  /// Overwrites a u32 written earlier at `pos`.
  void patch_u32(std::size_t pos, uint32_t v) {
    for (int i = 0; i < 4; ++i) out_[pos + i] = static_cast<uint8_t>(v >> (8 * i));
  }
  std::vector<uint8_t>& buffer() { return out_; }

 private:
  void uint_le(uint64_t v, int n) {
    for (int i = 0; i < n; ++i) out_.push_back(static_cast<uint8_t>(v >> (8 * i)));
  }
  std::vector<uint8_t>& out_;
};

/// Reads little-endian fields; every read checks the remaining length and sets ok() = false
/// instead of reading past the end (a payload that lies about its lengths is just "corrupt").
class ByteReader {
 public:
  ByteReader(const uint8_t* data, std::size_t size) : p_(data), end_(data + size) {}
  bool ok() const { return ok_; }
  bool at_end() const { return p_ == end_; }
  std::size_t remaining() const { return static_cast<std::size_t>(end_ - p_); }
  uint8_t u8() { return static_cast<uint8_t>(uint_le(1)); }
  uint16_t u16() { return static_cast<uint16_t>(uint_le(2)); }
  uint32_t u32() { return static_cast<uint32_t>(uint_le(4)); }
  uint64_t u64() { return uint_le(8); }
  int32_t i32() { return static_cast<int32_t>(u32()); }
  int64_t i64() { return static_cast<int64_t>(u64()); }
  double f64() {
    const uint64_t bits = u64();
    double v;
    std::memcpy(&v, &bits, 8);
    return v;
  }
  /// Returns a pointer to the next n bytes and skips them, or nullptr (and !ok()) if short.
  const uint8_t* take(std::size_t n) {
    if (!ok_ || remaining() < n) {
      ok_ = false;
      return nullptr;
    }
    const uint8_t* p = p_;
    p_ += n;
    return p;
  }
  void str(std::string& s) {
    const uint32_t n = u32();
    const uint8_t* p = take(n);
    if (p) s.assign(reinterpret_cast<const char*>(p), n);
  }
  // Field-list interface shared with ByteWriter.
  void operator()(uint8_t& v) { v = u8(); }
  void operator()(uint32_t& v) { v = u32(); }
  void operator()(int32_t& v) { v = i32(); }
  void operator()(int64_t& v) { v = i64(); }
  void operator()(double& v) { v = f64(); }
  void operator()(std::string& s) { str(s); }
  void operator()(std::vector<uint8_t>& b) {
    const uint32_t n = u32();
    const uint8_t* p = take(n);
    if (p) b.assign(p, p + n);
  }
  template <std::size_t N>
  void operator()(std::array<int32_t, N>& a) {
    for (int32_t& v : a) v = i32();
  }

 private:
  uint64_t uint_le(int n) {
    const uint8_t* p = take(static_cast<std::size_t>(n));
    if (!p) return 0;
    uint64_t v = 0;
    for (int i = 0; i < n; ++i) v |= static_cast<uint64_t>(p[i]) << (8 * i);
    return v;
  }
  const uint8_t* p_;
  const uint8_t* end_;
  bool ok_ = true;
};

// ---- payloads ----

/// Summary written in the end-of-log record.
struct EndSummary {
  int64_t frames_written = 0;
  int64_t records_written = 0;
  int64_t frames_dropped = 0;
  int64_t records_dropped = 0;
};

/// Scratch state of the frame encoder (PNG buffers reused across frames).
struct EncodeScratch {
  std::vector<uint8_t> png;
  std::vector<uint8_t> rows;
};

/// Appends the frame payload. Returns false (with `error`) when image encoding failed.
bool encode_frame(const FrameRecord& f, ImageCodec codec, int png_level, EncodeScratch& scratch,
                  ByteWriter& w, std::string& error);
void encode_odometry(const OdometryRecord& r, ByteWriter& w);
void encode_status(const StatusRecord& r, ByteWriter& w);
void encode_event(const EventRecord& r, ByteWriter& w);
void encode_end(const EndSummary& s, ByteWriter& w);

/// Decoders return false when the payload is malformed (wrong lengths, undecodable image).
bool decode_frame(const uint8_t* data, std::size_t size, bool decode_images, FrameRecord& f);
bool decode_odometry(const uint8_t* data, std::size_t size, OdometryRecord& r);
bool decode_status(const uint8_t* data, std::size_t size, StatusRecord& r);
bool decode_event(const uint8_t* data, std::size_t size, EventRecord& r);
bool decode_end(const uint8_t* data, std::size_t size, EndSummary& s);

/// Writes a complete record (header with both CRCs + payload) into `out`, replacing its content.
/// `fill_payload` appends the payload through the ByteWriter it is given.
template <typename Fill>
bool frame_record(uint16_t type, std::vector<uint8_t>& out, Fill&& fill_payload) {
  out.clear();
  out.resize(kRecordHeaderSize);
  ByteWriter w(out);
  if (!fill_payload(w)) return false;
  const std::size_t payload = out.size() - kRecordHeaderSize;
  out[0] = kRecordSync[0];
  out[1] = kRecordSync[1];
  out[2] = kRecordSync[2];
  out[3] = kRecordSync[3];
  out[4] = static_cast<uint8_t>(type);
  out[5] = static_cast<uint8_t>(type >> 8);
  out[6] = 0;
  out[7] = 0;
  w.patch_u32(8, static_cast<uint32_t>(payload));
  w.patch_u32(12, crc32_of(out.data() + kRecordHeaderSize, payload));
  w.patch_u32(16, crc32_of(out.data(), 16));
  return true;
}

/// A parsed record header.
struct RecordHeader {
  uint16_t type = 0;
  uint16_t flags = 0;
  uint32_t payload_bytes = 0;
  uint32_t payload_crc = 0;
};

/// Parses a 20-byte header; false when the sync word or the header CRC is wrong, or the length
/// exceeds kMaxPayloadBytes.
bool parse_record_header(const uint8_t* bytes, RecordHeader& h);

}  // namespace svnav::runlog
