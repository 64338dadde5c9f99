// RunLogReader: walks records.svlog record by record. A record is accepted only when its header
// CRC and payload CRC match; after a damaged range the reader scans forward for the next valid
// record (resync); damage that reaches the end of the file is reported as the tail.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "record_format.hpp"
#include "run_files.hpp"
#include "svnav/error.hpp"
#include "svnav/runlog.hpp"

namespace svnav {
namespace {

using namespace runlog;

constexpr std::size_t kScanChunk = 1u << 20;

template <typename T>
T& hold(RunLogRecord& record) {
  if (!std::holds_alternative<T>(record)) record.emplace<T>();
  return std::get<T>(record);
}

}  // namespace

struct RunLogReader::Impl {
  std::string dir;
  std::string path;
  RunLogReadOptions options;
  Manifest manifest;
  RunLogReadStats stats;
  int fd = -1;
  int64_t pos = 0;
  bool done = false;
  std::vector<uint8_t> payload;
  std::vector<uint8_t> scan;

  ~Impl() {
    if (fd >= 0) ::close(fd);
  }

  // Reads exactly n bytes at offset (the caller checked they lie inside the file).
  void read_at(int64_t offset, uint8_t* out, std::size_t n) {
    while (n > 0) {
      const ssize_t got = ::pread(fd, out, n, static_cast<off_t>(offset));
      if (got < 0 && errno == EINTR) continue;
      if (got < 0) throw Error(path + ": read failed: " + std::strerror(errno));
      if (got == 0) throw Error(path + ": file shrank while reading");
      out += got;
      offset += got;
      n -= static_cast<std::size_t>(got);
    }
  }

  bool payload_intact(int64_t offset, const RecordHeader& h) {
    payload.resize(h.payload_bytes);
    read_at(offset + static_cast<int64_t>(kRecordHeaderSize), payload.data(), h.payload_bytes);
    return crc32_of(payload.data(), payload.size()) == h.payload_crc;
  }

  // First offset after `from` that starts a valid record header whose record is either intact
  // or runs past the end of the file (a truncated last record); -1 when there is none.
  int64_t find_next_record(int64_t from) {
    int64_t q = from;
    while (stats.file_bytes - q >= static_cast<int64_t>(kRecordHeaderSize)) {
      const std::size_t n =
          static_cast<std::size_t>(std::min<int64_t>(kScanChunk, stats.file_bytes - q));
      scan.resize(n);
      read_at(q, scan.data(), n);
      for (std::size_t i = 0; i + kRecordHeaderSize <= n; ++i) {
        if (scan[i] != kRecordSync[0]) continue;
        RecordHeader h;
        if (!parse_record_header(&scan[i], h)) continue;
        const int64_t at = q + static_cast<int64_t>(i);
        const int64_t end = at + static_cast<int64_t>(kRecordHeaderSize) + h.payload_bytes;
        if (end > stats.file_bytes || payload_intact(at, h)) return at;
      }
      q += static_cast<int64_t>(n - kRecordHeaderSize + 1);
    }
    return -1;
  }

  // Skips the damaged range starting at `pos`; records it as corrupt or as the tail.
  void resync(const std::string& reason) {
    const int64_t next = find_next_record(pos + 1);
    if (next < 0) {
      stats.tail = LogDamage{pos, stats.file_bytes - pos, reason + "; no valid record after it"};
      done = true;
      return;
    }
    stats.corrupt.push_back(LogDamage{pos, next - pos, reason});
    pos = next;
  }

  // Decodes the payload as a T held by `record` and counts it.
  template <typename T, typename Decode>
  bool decode_as(RunLogRecord& record, int64_t& counter, Decode decode_payload) {
    if (!decode_payload(payload.data(), payload.size(), hold<T>(record))) return false;
    ++counter;
    return true;
  }

  bool decode(const RecordHeader& h, RunLogRecord& record) {
    switch (h.type) {
      case kTypeFrame:
        return decode_as<FrameRecord>(record, stats.frames,
                                      [&](const uint8_t* p, std::size_t n, FrameRecord& f) {
                                        return decode_frame(p, n, options.decode_images, f);
                                      });
      case kTypeOdometry:
        return decode_as<OdometryRecord>(record, stats.odometry, decode_odometry);
      case kTypeStatus:
        return decode_as<StatusRecord>(record, stats.status, decode_status);
      case kTypeEvent:
        return decode_as<EventRecord>(record, stats.events, decode_event);
      default:
        return false;
    }
  }

  bool next(RunLogRecord& record) {
    uint8_t header_bytes[kRecordHeaderSize];
    while (!done) {
      const int64_t left = stats.file_bytes - pos;
      if (left == 0) {
        done = true;
        break;
      }
      if (left < static_cast<int64_t>(kRecordHeaderSize)) {
        read_at(pos, header_bytes, static_cast<std::size_t>(left));
        if (find_sync_prefix(header_bytes, static_cast<std::size_t>(left))) {
          stats.tail = LogDamage{pos, left,
                                 "truncated record header (" + std::to_string(left) + " of " +
                                     std::to_string(kRecordHeaderSize) + " bytes)"};
        } else {
          stats.tail = LogDamage{pos, left, "trailing bytes that are not a record"};
        }
        done = true;
        break;
      }
      read_at(pos, header_bytes, kRecordHeaderSize);
      RecordHeader h;
      if (!parse_record_header(header_bytes, h)) {
        resync("invalid record header");
        continue;
      }
      const int64_t size = static_cast<int64_t>(kRecordHeaderSize) + h.payload_bytes;
      if (size > left) {
        stats.tail = LogDamage{pos, left,
                               "truncated record (header announces " +
                                   std::to_string(h.payload_bytes) + " payload bytes, " +
                                   std::to_string(left - static_cast<int64_t>(kRecordHeaderSize)) +
                                   " present)"};
        done = true;
        break;
      }
      if (!payload_intact(pos, h)) {
        resync("payload CRC mismatch");
        continue;
      }
      if (h.type == kTypeEnd) {
        EndSummary s;
        if (decode_end(payload.data(), payload.size(), s)) {
          stats.closed_cleanly = true;
          stats.writer_frames_dropped = s.frames_dropped;
          stats.writer_records_dropped = s.records_dropped;
        }
        pos += size;
        continue;
      }
      const bool known = h.type == kTypeFrame || h.type == kTypeOdometry || h.type == kTypeStatus ||
                         h.type == kTypeEvent;
      const int64_t at = pos;
      pos += size;
      if (!known) {
        ++stats.unknown_skipped;  // a newer writer's record type: intact, just not ours
        continue;
      }
      if (decode(h, record)) return true;
      stats.corrupt.push_back(LogDamage{at, size, "malformed payload (CRC intact)"});
    }
    return false;
  }

  // Whether the partial header at the end of the file starts like a record (sync prefix).
  static bool find_sync_prefix(const uint8_t* bytes, std::size_t n) {
    return std::memcmp(bytes, kRecordSync, std::min<std::size_t>(n, 4)) == 0;
  }
};

RunLogReader::RunLogReader(const std::string& run_dir, const RunLogReadOptions& options)
    : impl_(std::make_unique<Impl>()) {
  Impl& d = *impl_;
  d.dir = run_dir;
  d.options = options;
  d.manifest = read_manifest(run_dir);
  d.path = (std::filesystem::path(run_dir) / kRecordsFileName).string();
  d.fd = ::open(d.path.c_str(), O_RDONLY | O_CLOEXEC);
  if (d.fd < 0) throw Error(d.path + ": cannot open the records file: " + std::strerror(errno));
  struct stat st;
  if (::fstat(d.fd, &st) != 0) throw Error(d.path + ": cannot stat: " + std::strerror(errno));
  if (!S_ISREG(st.st_mode)) throw Error(d.path + ": not a regular file");
  d.stats.file_bytes = static_cast<int64_t>(st.st_size);

  uint8_t header[kFileHeaderSize];
  const std::size_t have =
      static_cast<std::size_t>(std::min<int64_t>(d.stats.file_bytes, kFileHeaderSize));
  d.read_at(0, header, have);
  const std::size_t magic = std::min(have, sizeof kFileMagic);
  if (std::memcmp(header, kFileMagic, magic) != 0)
    throw Error(d.path + ": not a svnav records file (bad magic)");
  if (have < kFileHeaderSize) {
    d.stats.tail = LogDamage{0, d.stats.file_bytes, "truncated file header"};
    d.done = true;
    return;
  }
  ByteReader r(header + sizeof kFileMagic, kFileHeaderSize - sizeof kFileMagic);
  const uint32_t version = r.u32();
  const uint32_t header_size = r.u32();
  if (version < 1 || version > static_cast<uint32_t>(kRunLogFormatVersion))
    throw Error(d.path + ": records format version " + std::to_string(version) +
                " is not supported (this library reads 1.." + std::to_string(kRunLogFormatVersion) +
                ")");
  if (header_size < kFileHeaderSize || header_size > static_cast<uint64_t>(d.stats.file_bytes))
    throw Error(d.path + ": invalid file header size " + std::to_string(header_size));
  d.pos = header_size;
}

RunLogReader::~RunLogReader() = default;

bool RunLogReader::next(RunLogRecord& record) {
  return impl_->next(record);
}

const Manifest& RunLogReader::manifest() const {
  return impl_->manifest;
}

const RunLogReadStats& RunLogReader::stats() const {
  return impl_->stats;
}

const std::string& RunLogReader::directory() const {
  return impl_->dir;
}

}  // namespace svnav
