#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>

#include "runlog_test_util.hpp"
#include "svnav/error.hpp"
#include "svnav/runlog.hpp"

using namespace svnav;
using namespace svnav::test;

namespace {

Manifest small_manifest() {
  Manifest m;
  m.config_json = R"({"speed": 0.2})";
  return m;
}

// Writes frames, odometry, status and event records interleaved; returns what was written.
std::vector<RunLogRecord> write_mixed_log(const std::string& dir, const RunLogWriterParams& p) {
  std::vector<RunLogRecord> written;
  RunLogWriter writer(dir, small_manifest(), p);
  for (int64_t i = 0; i < 6; ++i) {
    FrameRecord f = make_frame(i, i == 3 ? cv::Size() : cv::Size(64, 48), i == 4);
    REQUIRE(writer.append(f));
    written.emplace_back(std::move(f));
    REQUIRE(writer.append(make_odometry(i)));
    written.emplace_back(make_odometry(i));
    if (i % 2 == 0) {
      REQUIRE(writer.append(make_status(i)));
      written.emplace_back(make_status(i));
    }
    if (i == 5) {
      REQUIRE(writer.append(make_event(i)));
      written.emplace_back(make_event(i));
    }
  }
  writer.close();
  const RunLogWriterStats s = writer.stats();
  CHECK(s.frames_written == 6);
  CHECK(s.records_written == static_cast<int64_t>(written.size()) - 6);
  CHECK(s.frames_dropped == 0);
  CHECK(s.records_dropped == 0);
  CHECK_FALSE(s.failed);
  CHECK(s.bytes_written ==
        static_cast<int64_t>(std::filesystem::file_size(dir + "/" + kRecordsFileName)));
  return written;
}

void check_log_matches(const std::string& dir, const std::vector<RunLogRecord>& written,
                       bool images) {
  RunLogReadOptions options;
  options.decode_images = images;
  RunLogReader reader(dir, options);
  RunLogRecord record;
  std::size_t n = 0;
  while (reader.next(record)) {
    REQUIRE(n < written.size());
    REQUIRE(record.index() == written[n].index());
    std::visit(
        [&](const auto& got) {
          using T = std::decay_t<decltype(got)>;
          if constexpr (std::is_same_v<T, FrameRecord>) {
            check_same(got, std::get<FrameRecord>(written[n]), images);
          } else {
            check_same(got, std::get<T>(written[n]));
          }
        },
        record);
    ++n;
  }
  CHECK(n == written.size());
  const RunLogReadStats& s = reader.stats();
  CHECK(s.frames == 6);
  CHECK(s.odometry == 6);
  CHECK(s.status == 3);
  CHECK(s.events == 1);
  CHECK(s.corrupt.empty());
  CHECK_FALSE(s.tail.has_value());
  CHECK(s.closed_cleanly);
  CHECK(s.writer_frames_dropped == 0);
  CHECK(s.writer_records_dropped == 0);
  CHECK_FALSE(reader.next(record));  // stays at the end
}

}  // namespace

TEST_CASE("run log round trip: every field of every record type, PNG images", "[runlog]") {
  const std::string dir = fresh_dir("roundtrip_png");
  const auto written = write_mixed_log(dir, {});
  check_log_matches(dir, written, true);
}

TEST_CASE("run log round trip with raw images, and a pass without decoding images", "[runlog]") {
  const std::string dir = fresh_dir("roundtrip_raw");
  RunLogWriterParams p;
  p.image_codec = ImageCodec::kRaw;
  const auto written = write_mixed_log(dir, p);
  check_log_matches(dir, written, true);
  check_log_matches(dir, written, false);
}

TEST_CASE("PNG storage is lossless for VGA disparity and colour, and smaller than raw",
          "[runlog]") {
  const std::string png_dir = fresh_dir("vga_png"), raw_dir = fresh_dir("vga_raw");
  // A smooth disparity ramp with invalid holes and a colour gradient: compressible content.
  FrameRecord f = make_frame(1, {640, 480});
  for (int y = 0; y < 480; ++y)
    for (int x = 0; x < 640; ++x) {
      f.disparity_px16.at<int16_t>(y, x) =
          (x / 40 + y / 30) % 7 == 0 ? kInvalidDisparity16 : static_cast<int16_t>(16 * y / 5 - x);
      f.left.at<cv::Vec3b>(y, x) = cv::Vec3b(uint8_t(x), uint8_t(y), uint8_t(x + y));
    }
  RunLogWriterParams raw;
  raw.image_codec = ImageCodec::kRaw;
  for (const auto& [dir, params] : {std::pair{png_dir, RunLogWriterParams{}}, {raw_dir, raw}}) {
    RunLogWriter w(dir, small_manifest(), params);
    REQUIRE(w.append(f));
    w.close();
    RunLogReader r(dir);
    RunLogRecord rec;
    REQUIRE(r.next(rec));
    check_same(std::get<FrameRecord>(rec), f);
  }
  const auto png_bytes = std::filesystem::file_size(png_dir + "/" + kRecordsFileName);
  const auto raw_bytes = std::filesystem::file_size(raw_dir + "/" + kRecordsFileName);
  CHECK(raw_bytes > 640u * 480u * 5u);
  CHECK(png_bytes * 4 < raw_bytes);
}

TEST_CASE("a full queue drops frames instead of stalling, and says so", "[runlog]") {
  const std::string dir = fresh_dir("backpressure");
  RunLogWriterParams p;
  p.max_queued_frames = 1;
  p.png_compression_level = 9;  // slow encoder, fast producer
  const int n = 40;
  std::vector<FrameRecord> frames;
  for (int i = 0; i < n; ++i) frames.push_back(make_frame(i, {320, 240}));
  int accepted = 0;
  {
    RunLogWriter w(dir, small_manifest(), p);
    for (const FrameRecord& f : frames) accepted += w.append(f) ? 1 : 0;
    w.close();
    const RunLogWriterStats s = w.stats();
    CHECK(s.frames_dropped > 0);
    CHECK(s.frames_written == accepted);
    CHECK(s.frames_written + s.frames_dropped == n);
    CHECK(s.max_queued_frames_seen == 1);
    CHECK(s.encode_ms_mean > 0.0);
    CHECK(s.encode_ms_max >= s.encode_ms_mean);
  }
  RunLogReader r(dir);
  RunLogRecord rec;
  int read = 0;
  int64_t last_seq = -1;
  while (r.next(rec)) {
    const auto& f = std::get<FrameRecord>(rec);
    CHECK(f.sequence > last_seq);
    last_seq = f.sequence;
    check_same(f, frames[static_cast<std::size_t>(f.sequence)]);
    ++read;
  }
  CHECK(read == accepted);
  CHECK(r.stats().writer_frames_dropped == n - accepted);
}

TEST_CASE("block_when_full waits for room and loses nothing", "[runlog]") {
  const std::string dir = fresh_dir("blocking");
  RunLogWriterParams p;
  p.max_queued_frames = 1;
  p.max_queued_records = 2;
  p.block_when_full = true;
  RunLogWriter w(dir, small_manifest(), p);
  for (int i = 0; i < 20; ++i) {
    REQUIRE(w.append(make_frame(i, {160, 120})));
    REQUIRE(w.append(make_odometry(i)));
    REQUIRE(w.append(make_odometry(i)));
  }
  w.close();
  const RunLogWriterStats s = w.stats();
  CHECK(s.frames_written == 20);
  CHECK(s.records_written == 40);
  CHECK(s.frames_dropped == 0);
  CHECK(s.records_dropped == 0);
  CHECK(s.blocked_ns > 0);
  RunLogReader r(dir);
  RunLogRecord rec;
  int frames = 0;
  while (r.next(rec)) frames += std::holds_alternative<FrameRecord>(rec) ? 1 : 0;
  CHECK(frames == 20);
  CHECK(r.stats().odometry == 40);
}

TEST_CASE("close is idempotent and append after close is refused", "[runlog]") {
  const std::string dir = fresh_dir("close_twice");
  RunLogWriter w(dir, small_manifest());
  REQUIRE(w.append(make_odometry(1)));
  w.close();
  w.close();
  CHECK_FALSE(w.append(make_odometry(2)));
  CHECK_FALSE(w.append(make_frame(2)));
  CHECK(w.stats().records_written == 1);
  CHECK(w.stats().records_dropped == 0);
}

TEST_CASE("RunLogWriterParams and FrameRecord images are validated", "[runlog][badarg]") {
  RunLogWriterParams p;
  p.max_queued_frames = 0;
  CHECK_THROWS_WITH(p.validate(), Catch::Contains("max_queued_frames"));
  p = {};
  p.max_queued_records = 0;
  CHECK_THROWS_WITH(p.validate(), Catch::Contains("max_queued_records"));
  p = {};
  p.png_compression_level = 10;
  CHECK_THROWS_WITH(p.validate(), Catch::Contains("png_compression_level must be in 0..9"));
  p = {};
  p.image_codec = static_cast<ImageCodec>(7);
  CHECK_THROWS_WITH(p.validate(), Catch::Contains("image_codec"));
  p = {};
  p.sync_interval_ms = -1;
  CHECK_THROWS_WITH(p.validate(), Catch::Contains("sync_interval_ms"));
  p.sync_interval_ms = -1;
  const std::string dir = fresh_dir("badparams");
  CHECK_THROWS_AS(RunLogWriter(dir, small_manifest(), p), Error);
  CHECK_FALSE(std::filesystem::exists(dir + "/" + kManifestFileName));

  const std::string dir2 = fresh_dir("badimages");
  RunLogWriter w(dir2, small_manifest());
  FrameRecord f = make_frame(1);
  f.disparity_px16.convertTo(f.disparity_px16, CV_32F);
  CHECK_THROWS_WITH(w.append(f), Catch::Contains("FrameRecord.disparity_px16 must be CV_16S"));
  f = make_frame(1);
  f.left = cv::Mat(4, 4, CV_16UC3);
  CHECK_THROWS_WITH(w.append(f), Catch::Contains("FrameRecord.left"));
}

TEST_CASE("the writer refuses a directory that already holds a run, or a file path",
          "[runlog][badarg]") {
  const std::string dir = fresh_dir("existing");
  { RunLogWriter w(dir, small_manifest()); }
  CHECK_THROWS_WITH(RunLogWriter(dir, small_manifest()), Catch::Contains("already holds a run"));
  const std::string file = fresh_dir("plainfile");
  std::ofstream(file) << "x";
  CHECK_THROWS_AS(RunLogWriter(file, small_manifest()), Error);
}
