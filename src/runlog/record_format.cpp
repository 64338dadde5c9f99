#include "record_format.hpp"

#include <opencv2/imgcodecs.hpp>

#include <zlib.h>

#include <limits>

#include "png_codec.hpp"

namespace svnav::runlog {
namespace {

enum ImageTag : uint8_t { kImageAbsent = 0, kImagePng = 1, kImageRaw = 2 };

constexpr int kMaxImageSide = 32767;

bool host_is_little_endian() {
  const uint16_t one = 1;
  uint8_t first;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

// Raw samples are little-endian, rows packed without padding.
void append_raw_samples(const cv::Mat& image, ByteWriter& w) {
  const std::size_t row_bytes = static_cast<std::size_t>(image.cols) * image.elemSize();
  const bool swap = image.elemSize1() == 2 && !host_is_little_endian();
  for (int r = 0; r < image.rows; ++r) {
    const uint8_t* p = image.ptr<uint8_t>(r);
    if (!swap) {
      w.bytes(p, row_bytes);
    } else {
      for (std::size_t i = 0; i < row_bytes; i += 2) {
        w.u8(p[i + 1]);
        w.u8(p[i]);
      }
    }
  }
}

void read_raw_samples(const uint8_t* data, cv::Mat& image) {
  const std::size_t row_bytes = static_cast<std::size_t>(image.cols) * image.elemSize();
  const bool swap = image.elemSize1() == 2 && !host_is_little_endian();
  for (int r = 0; r < image.rows; ++r) {
    uint8_t* dst = image.ptr<uint8_t>(r);
    const uint8_t* src = data + r * row_bytes;
    if (!swap) {
      std::memcpy(dst, src, row_bytes);
    } else {
      for (std::size_t i = 0; i < row_bytes; i += 2) {
        dst[i] = src[i + 1];
        dst[i + 1] = src[i];
      }
    }
  }
}

bool encode_image(const cv::Mat& image, ImageCodec codec, int png_level, EncodeScratch& scratch,
                  ByteWriter& w, std::string& error) {
  if (image.empty()) {
    w.u8(kImageAbsent);
    return true;
  }
  w.u8(codec == ImageCodec::kPng ? kImagePng : kImageRaw);
  w.i32(image.type());
  w.i32(image.rows);
  w.i32(image.cols);
  if (codec == ImageCodec::kPng) {
    if (!encode_png(image, png_level, scratch.png, error)) return false;
    w.u32(static_cast<uint32_t>(scratch.png.size()));
    w.bytes(scratch.png.data(), scratch.png.size());
  } else {
    w.u32(static_cast<uint32_t>(image.total() * image.elemSize()));
    append_raw_samples(image, w);
  }
  return true;
}

bool decode_image(ByteReader& r, bool decode, cv::Mat& image) {
  const uint8_t tag = r.u8();
  if (!r.ok()) return false;
  if (tag == kImageAbsent) {
    image.release();
    return true;
  }
  const int type = r.i32(), rows = r.i32(), cols = r.i32();
  const uint32_t n = r.u32();
  const uint8_t* data = r.take(n);
  if (!data) return false;
  if ((tag != kImagePng && tag != kImageRaw) ||
      (type != CV_8UC1 && type != CV_8UC3 && type != CV_16SC1) || rows < 1 || cols < 1 ||
      rows > kMaxImageSide || cols > kMaxImageSide) {
    return false;
  }
  if (!decode) {
    image.release();
    return true;
  }
  image.create(rows, cols, type);
  if (tag == kImageRaw) {
    if (n != image.total() * image.elemSize()) return false;
    read_raw_samples(data, image);
    return true;
  }
  // Decode straight into `image`'s buffer; a 16-bit grey PNG holds the CV_16S bit patterns.
  cv::Mat target = type == CV_16SC1 ? cv::Mat(rows, cols, CV_16UC1, image.data, image.step) : image;
  const cv::Mat encoded(1, static_cast<int>(n), CV_8UC1, const_cast<uint8_t*>(data));
  try {
    cv::imdecode(encoded, cv::IMREAD_UNCHANGED, &target);
  } catch (const cv::Exception&) {
    return false;
  }
  // A PNG of another size or type would have been decoded into a new buffer.
  return target.data == image.data && target.rows == rows && target.cols == cols;
}

// One field list per record type, used for both directions: `io` is a ByteWriter (fields
// const) or a ByteReader (fields written), so encoder and decoder cannot disagree.
template <typename Io, typename Frame>
void frame_fields(Io& io, Frame& f) {  // everything but the covariance and the images
  io(f.stamp_ns);
  io(f.sequence);
  io(f.T_world_robot.x_m);
  io(f.T_world_robot.y_m);
  io(f.T_world_robot.theta_rad);
}

template <typename Io, typename Frame>
void decision_fields(Io& io, Frame& f) {
  io(f.decision_code);
  io(f.decision_name);
  io(f.decision_reason);
  io(f.sonar_mm);
  io(f.cliff_flags);
}

template <typename Io, typename Odometry>
void odometry_fields(Io& io, Odometry& o) {
  io(o.host_stamp_ns);
  io(o.board_time_ms);
  io(o.board);
  io(o.left_ticks);
  io(o.right_ticks);
}

template <typename Io, typename Status>
void status_fields(Io& io, Status& s) {
  io(s.host_stamp_ns);
  io(s.board_time_ms);
  io(s.board);
  io(s.sonar_mm);
  io(s.cliff_flags);
  io(s.heading_rad);
  io(s.motor_pwm);
  io(s.state);
  io(s.flags);
  io(s.raw_payload);
}

template <typename Io, typename Event>
void event_fields(Io& io, Event& e) {
  io(e.stamp_ns);
  io(e.code);
  io(e.name);
  io(e.text);
}

template <typename Io, typename End>
void end_fields(Io& io, End& s) {
  io(s.frames_written);
  io(s.records_written);
  io(s.frames_dropped);
  io(s.records_dropped);
}

template <typename Record, typename Fields>
bool decode_with(const uint8_t* data, std::size_t size, Record& record, Fields fields) {
  ByteReader r(data, size);
  fields(r, record);
  return r.ok();
}

}  // namespace

std::array<uint8_t, kFileHeaderSize> file_header() {
  std::array<uint8_t, kFileHeaderSize> h{};
  std::memcpy(h.data(), kFileMagic, sizeof kFileMagic);
  const uint32_t fields[2] = {static_cast<uint32_t>(kRunLogFormatVersion), kFileHeaderSize};
  for (int f = 0; f < 2; ++f)
    for (int i = 0; i < 4; ++i) h[8 + 4 * f + i] = static_cast<uint8_t>(fields[f] >> (8 * i));
  return h;
}

uint32_t crc32_of(const uint8_t* data, std::size_t size) {
  uLong crc = crc32(0L, Z_NULL, 0);
  // zlib takes uInt lengths; feed large buffers in chunks.
  while (size > 0) {
    const uInt n = static_cast<uInt>(std::min<std::size_t>(size, 1u << 30));
    crc = crc32(crc, data, n);
    data += n;
    size -= n;
  }
  return static_cast<uint32_t>(crc);
}

bool parse_record_header(const uint8_t* bytes, RecordHeader& h) {
  if (std::memcmp(bytes, kRecordSync, 4) != 0) return false;
  ByteReader r(bytes + 4, kRecordHeaderSize - 4);
  h.type = r.u16();
  h.flags = r.u16();
  h.payload_bytes = r.u32();
  h.payload_crc = r.u32();
  const uint32_t header_crc = r.u32();
  return header_crc == crc32_of(bytes, 16) && h.payload_bytes <= kMaxPayloadBytes;
}

bool encode_frame(const FrameRecord& f, ImageCodec codec, int png_level, EncodeScratch& scratch,
                  ByteWriter& w, std::string& error) {
  frame_fields(w, f);
  w.u8(f.pose_covariance ? 1 : 0);
  if (f.pose_covariance) {
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) w.f64((*f.pose_covariance)(r, c));
  }
  decision_fields(w, f);
  return encode_image(f.disparity_px16, codec, png_level, scratch, w, error) &&
         encode_image(f.left, codec, png_level, scratch, w, error);
}

bool decode_frame(const uint8_t* data, std::size_t size, bool decode_images, FrameRecord& f) {
  ByteReader r(data, size);
  frame_fields(r, f);
  const uint8_t has_cov = r.u8();
  if (has_cov > 1) return false;
  if (has_cov) {
    Eigen::Matrix3d cov;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) cov(i, j) = r.f64();
    f.pose_covariance = cov;
  } else {
    f.pose_covariance.reset();
  }
  decision_fields(r, f);
  if (!r.ok()) return false;
  if (!decode_image(r, decode_images, f.disparity_px16)) return false;
  if (!decode_image(r, decode_images, f.left)) return false;
  if (!f.disparity_px16.empty() && f.disparity_px16.type() != CV_16SC1) return false;
  if (!f.left.empty() && f.left.type() == CV_16SC1) return false;
  return r.ok();
}

void encode_odometry(const OdometryRecord& o, ByteWriter& w) {
  odometry_fields(w, o);
}
bool decode_odometry(const uint8_t* data, std::size_t size, OdometryRecord& o) {
  return decode_with(data, size, o,
                     [](ByteReader& r, OdometryRecord& x) { odometry_fields(r, x); });
}

void encode_status(const StatusRecord& s, ByteWriter& w) {
  status_fields(w, s);
}
bool decode_status(const uint8_t* data, std::size_t size, StatusRecord& s) {
  return decode_with(data, size, s, [](ByteReader& r, StatusRecord& x) { status_fields(r, x); });
}

void encode_event(const EventRecord& e, ByteWriter& w) {
  event_fields(w, e);
}
bool decode_event(const uint8_t* data, std::size_t size, EventRecord& e) {
  return decode_with(data, size, e, [](ByteReader& r, EventRecord& x) { event_fields(r, x); });
}

void encode_end(const EndSummary& s, ByteWriter& w) {
  end_fields(w, s);
}
bool decode_end(const uint8_t* data, std::size_t size, EndSummary& s) {
  return decode_with(data, size, s, [](ByteReader& r, EndSummary& x) { end_fields(r, x); });
}

}  // namespace svnav::runlog
