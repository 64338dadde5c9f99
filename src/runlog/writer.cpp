// RunLogWriter: the control loop copies a record into a preallocated queue slot and returns; a
// background thread encodes (PNG, CRC) and appends it with one write() per record.
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <thread>

#include "record_format.hpp"
#include "run_files.hpp"
#include "svnav/error.hpp"
#include "svnav/runlog.hpp"

namespace svnav {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using namespace runlog;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// A queued record: frames point into the slot pool, small records are held in place.
struct Item {
  uint16_t type = 0;
  FrameRecord* frame = nullptr;
  OdometryRecord odometry;
  StatusRecord status;
  EventRecord event;
};

void copy_frame(const FrameRecord& src, FrameRecord& dst) {
  dst.stamp_ns = src.stamp_ns;
  dst.sequence = src.sequence;
  dst.T_world_robot = src.T_world_robot;
  dst.pose_covariance = src.pose_covariance;
  dst.decision_code = src.decision_code;
  dst.decision_name = src.decision_name;
  dst.decision_reason = src.decision_reason;
  dst.sonar_mm = src.sonar_mm;
  dst.cliff_flags = src.cliff_flags;
  // copyTo reuses the slot's buffers when the size and type are unchanged.
  if (src.disparity_px16.empty()) {
    dst.disparity_px16.release();
  } else {
    src.disparity_px16.copyTo(dst.disparity_px16);
  }
  if (src.left.empty()) {
    dst.left.release();
  } else {
    src.left.copyTo(dst.left);
  }
}

}  // namespace

void RunLogWriterParams::validate() const {
  require(max_queued_frames >= 1 && max_queued_frames <= 1024,
          "RunLogWriterParams.max_queued_frames must be in 1..1024, got " +
              std::to_string(max_queued_frames));
  require(max_queued_records >= 1 && max_queued_records <= 1000000,
          "RunLogWriterParams.max_queued_records must be in 1..1000000, got " +
              std::to_string(max_queued_records));
  require(image_codec == ImageCodec::kPng || image_codec == ImageCodec::kRaw,
          "RunLogWriterParams.image_codec must be kPng or kRaw, got " +
              std::to_string(static_cast<int>(image_codec)));
  require(png_compression_level >= 0 && png_compression_level <= 9,
          "RunLogWriterParams.png_compression_level must be in 0..9, got " +
              std::to_string(png_compression_level));
  require(sync_interval_ms >= 0, "RunLogWriterParams.sync_interval_ms must be >= 0, got " +
                                     std::to_string(sync_interval_ms));
}

struct RunLogWriter::Impl {
  std::string dir;
  std::string records_path;
  RunLogWriterParams params;
  int fd = -1;

  mutable std::mutex mutex;
  std::condition_variable work_cv;   // the thread waits for records
  std::condition_variable space_cv;  // blocked appenders wait for room
  std::vector<Item> ring;            // capacity max_queued_frames + max_queued_records
  std::size_t head = 0, count = 0, small_count = 0;
  std::vector<std::unique_ptr<FrameRecord>> frame_pool;
  std::vector<FrameRecord*> free_frames;
  bool closing = false;
  bool closed = false;
  bool error_thrown = false;
  RunLogWriterStats stats;
  double encode_ms_total = 0.0;
  std::thread thread;

  // Background thread state (touched only by the thread).
  std::vector<uint8_t> record_bytes;
  EncodeScratch scratch;
  Item current;
  Clock::time_point last_sync = Clock::now();

  // The free ring slot a new record is written into (mutex held, room checked), then commit().
  Item& back_slot() { return ring[(head + count) % ring.size()]; }
  void commit(uint16_t type) {
    ++count;
    if (type != kTypeFrame) ++small_count;
    work_cv.notify_one();
  }

  // Waits for room under block_when_full; false when the record must be dropped.
  bool wait_for_room(std::unique_lock<std::mutex>& lock, bool frame) {
    auto has_room = [&] {
      return closing || stats.failed ||
             (frame ? !free_frames.empty() : small_count < params.max_queued_records);
    };
    if (!has_room() && params.block_when_full) {
      const auto t0 = Clock::now();
      space_cv.wait(lock, has_room);
      stats.blocked_ns +=
          std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - t0).count();
    }
    if (closing || stats.failed) return false;
    return frame ? !free_frames.empty() : small_count < params.max_queued_records;
  }

  template <typename Record, typename Member>
  bool append_small(const Record& record, uint16_t type, Member member) {
    std::unique_lock<std::mutex> lock(mutex);
    if (!wait_for_room(lock, false)) {
      if (!closing) ++stats.records_dropped;
      return false;
    }
    Item& slot = back_slot();  // assignment reuses the slot's string/vector capacity
    slot.type = type;
    slot.frame = nullptr;
    slot.*member = record;
    commit(type);
    return true;
  }

  void fail(const std::string& message) {  // mutex held
    if (!stats.failed) {
      stats.failed = true;
      stats.error = message;
    }
    space_cv.notify_all();
  }

  bool write_record() {  // background thread, mutex not held
    const char* p = reinterpret_cast<const char*>(record_bytes.data());
    std::size_t left = record_bytes.size();
    const auto t0 = Clock::now();
    while (left > 0) {
      const ssize_t n = ::write(fd, p, left);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) {
        const std::string why = std::strerror(errno);
        std::lock_guard<std::mutex> lock(mutex);
        fail(records_path + ": write failed: " + why);
        return false;
      }
      p += n;
      left -= static_cast<std::size_t>(n);
    }
    const double ms = ms_since(t0);
    if (params.sync_interval_ms > 0 &&
        Clock::now() - last_sync >= std::chrono::milliseconds(params.sync_interval_ms)) {
      ::fdatasync(fd);
      last_sync = Clock::now();
    }
    std::lock_guard<std::mutex> lock(mutex);
    stats.bytes_written += static_cast<int64_t>(record_bytes.size());
    stats.write_ms_max = std::max(stats.write_ms_max, ms);
    return true;
  }

  void process_current() {  // background thread
    std::string error;
    bool encoded = false;
    const auto t0 = Clock::now();
    switch (current.type) {
      case kTypeFrame:
        encoded = frame_record(kTypeFrame, record_bytes, [&](ByteWriter& w) {
          return encode_frame(*current.frame, params.image_codec, params.png_compression_level,
                              scratch, w, error);
        });
        break;
      case kTypeOdometry:
        encoded = frame_record(kTypeOdometry, record_bytes, [&](ByteWriter& w) {
          encode_odometry(current.odometry, w);
          return true;
        });
        break;
      case kTypeStatus:
        encoded = frame_record(kTypeStatus, record_bytes, [&](ByteWriter& w) {
          encode_status(current.status, w);
          return true;
        });
        break;
      default:
        encoded = frame_record(kTypeEvent, record_bytes, [&](ByteWriter& w) {
          encode_event(current.event, w);
          return true;
        });
        break;
    }
    const double encode_ms = ms_since(t0);
    if (!encoded) {
      std::lock_guard<std::mutex> lock(mutex);
      fail(records_path + ": " + error);
      return;
    }
    if (!write_record()) return;
    std::lock_guard<std::mutex> lock(mutex);
    if (current.type == kTypeFrame) {
      ++stats.frames_written;
      encode_ms_total += encode_ms;
      stats.encode_ms_mean = encode_ms_total / static_cast<double>(stats.frames_written);
      stats.encode_ms_max = std::max(stats.encode_ms_max, encode_ms);
    } else {
      ++stats.records_written;
    }
  }

  void run() {
    for (;;) {
      {
        std::unique_lock<std::mutex> lock(mutex);
        work_cv.wait(lock, [&] { return count > 0 || closing; });
        if (count == 0) break;  // closing and drained
        Item& slot = ring[head];
        current.type = slot.type;
        current.frame = slot.frame;
        std::swap(current.odometry, slot.odometry);
        std::swap(current.status, slot.status);
        std::swap(current.event, slot.event);
        head = (head + 1) % ring.size();
        --count;
        if (current.type != kTypeFrame) --small_count;
      }
      // After a failure the queue is still drained (records discarded) so appenders never hang.
      bool failed;
      {
        std::lock_guard<std::mutex> lock(mutex);
        failed = stats.failed;
      }
      if (!failed) process_current();
      std::lock_guard<std::mutex> lock(mutex);
      if (current.type == kTypeFrame) free_frames.push_back(current.frame);
      space_cv.notify_all();
    }
    finish_file();
  }

  void finish_file() {  // background thread, after the queue is drained
    bool failed;
    EndSummary summary;
    {
      std::lock_guard<std::mutex> lock(mutex);
      failed = stats.failed;
      summary = {stats.frames_written, stats.records_written, stats.frames_dropped,
                 stats.records_dropped};
    }
    if (!failed) {
      frame_record(kTypeEnd, record_bytes, [&](ByteWriter& w) {
        encode_end(summary, w);
        return true;
      });
      if (write_record() && ::fsync(fd) != 0) {
        const std::string why = std::strerror(errno);
        std::lock_guard<std::mutex> lock(mutex);
        fail(records_path + ": fsync failed: " + why);
      }
    }
    if (::close(fd) != 0 && !failed) {
      const std::string why = std::strerror(errno);
      std::lock_guard<std::mutex> lock(mutex);
      fail(records_path + ": close failed: " + why);
    }
    fd = -1;
  }
};

RunLogWriter::RunLogWriter(const std::string& run_dir, const Manifest& manifest,
                           const RunLogWriterParams& params)
    : impl_(std::make_unique<Impl>()) {
  params.validate();
  Impl& d = *impl_;
  d.dir = run_dir;
  d.params = params;
  const std::string manifest_text = manifest_to_json(manifest);  // validates the JSON texts
  const std::string rig_text = manifest.rig ? stereo_rig_to_yaml(*manifest.rig) : std::string();

  const fs::path dir(run_dir);
  std::error_code ec;
  if (fs::exists(dir / kManifestFileName, ec) || fs::exists(dir / kRecordsFileName, ec))
    throw Error(run_dir + ": already holds a run log; choose a new directory");
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir)) throw Error(run_dir + ": cannot create run directory");

  // The records file exists (with its header) before the manifest, so a directory with a
  // manifest is always readable.
  d.records_path = (dir / kRecordsFileName).string();
  d.fd = ::open(d.records_path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_APPEND | O_CLOEXEC, 0644);
  if (d.fd < 0) throw Error(d.records_path + ": cannot create: " + std::strerror(errno));
  try {
    const std::array<uint8_t, kFileHeaderSize> header = file_header();
    if (::write(d.fd, header.data(), header.size()) != static_cast<ssize_t>(header.size()))
      throw Error(d.records_path + ": cannot write the file header: " + std::strerror(errno));
    d.stats.bytes_written = static_cast<int64_t>(kFileHeaderSize);
    if (manifest.rig) write_file_durably((dir / kRigFileName).string(), rig_text);
    write_file_durably((dir / kManifestFileName).string(), manifest_text);
  } catch (...) {
    ::close(d.fd);
    fs::remove(dir / kRecordsFileName, ec);
    fs::remove(dir / kRigFileName, ec);
    throw;
  }

  d.ring.resize(params.max_queued_frames + params.max_queued_records);
  for (std::size_t i = 0; i < params.max_queued_frames; ++i) {
    d.frame_pool.push_back(std::make_unique<FrameRecord>());
    d.free_frames.push_back(d.frame_pool.back().get());
  }
  d.thread = std::thread([&d] { d.run(); });
}

RunLogWriter::~RunLogWriter() {
  try {
    close();
  } catch (const Error&) {
    // Kept in stats(); a destructor must not throw.
  }
}

bool RunLogWriter::append(const FrameRecord& frame) {
  require(frame.disparity_px16.empty() || frame.disparity_px16.type() == CV_16SC1,
          "FrameRecord.disparity_px16 must be CV_16S (1/16 px) or empty, got type " +
              std::to_string(frame.disparity_px16.type()));
  require(frame.left.empty() || frame.left.type() == CV_8UC3 || frame.left.type() == CV_8UC1,
          "FrameRecord.left must be CV_8UC3 or CV_8UC1 or empty, got type " +
              std::to_string(frame.left.type()));
  Impl& d = *impl_;
  FrameRecord* slot;
  {
    std::unique_lock<std::mutex> lock(d.mutex);
    if (!d.wait_for_room(lock, true)) {
      if (!d.closing) ++d.stats.frames_dropped;
      return false;
    }
    slot = d.free_frames.back();
    d.free_frames.pop_back();
  }
  copy_frame(frame, *slot);  // outside the lock: the thread keeps writing meanwhile
  std::lock_guard<std::mutex> lock(d.mutex);
  Item& item = d.back_slot();
  item.type = kTypeFrame;
  item.frame = slot;
  d.commit(kTypeFrame);
  const std::size_t frames_queued = d.params.max_queued_frames - d.free_frames.size();
  d.stats.max_queued_frames_seen = std::max(d.stats.max_queued_frames_seen, frames_queued);
  return true;
}

bool RunLogWriter::append(const OdometryRecord& record) {
  return impl_->append_small(record, kTypeOdometry, &Item::odometry);
}

bool RunLogWriter::append(const StatusRecord& record) {
  return impl_->append_small(record, kTypeStatus, &Item::status);
}

bool RunLogWriter::append(const EventRecord& record) {
  return impl_->append_small(record, kTypeEvent, &Item::event);
}

void RunLogWriter::close() {
  Impl& d = *impl_;
  {
    std::lock_guard<std::mutex> lock(d.mutex);
    if (!d.closed) {
      d.closing = true;
      d.work_cv.notify_one();
      d.space_cv.notify_all();
    }
  }
  if (d.thread.joinable()) d.thread.join();
  std::lock_guard<std::mutex> lock(d.mutex);
  d.closed = true;
  if (d.stats.failed && !d.error_thrown) {
    d.error_thrown = true;
    throw Error(d.stats.error);
  }
}

RunLogWriterStats RunLogWriter::stats() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->stats;
}

const std::string& RunLogWriter::directory() const {
  return impl_->dir;
}

}  // namespace svnav
