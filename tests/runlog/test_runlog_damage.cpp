// Damaged logs: truncation at every kind of offset, corruption in the middle, and real crashes
// (a child process killed with SIGKILL while it writes).
#include <catch2/catch.hpp>

#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <random>
#include <thread>

#include "runlog_test_util.hpp"
#include "svnav/error.hpp"
#include "svnav/runlog.hpp"

using namespace svnav;
using namespace svnav::test;
namespace fs = std::filesystem;

namespace {

const cv::Size kReferenceSize(24, 16);  // image size of the reference log's frames

std::vector<uint8_t> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_bytes(const std::string& path, const std::vector<uint8_t>& bytes, std::size_t n) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(n));
}

// A copy of `dir` whose records file holds `bytes` (first n of them).
std::string damaged_copy(const std::string& dir, const std::string& name,
                         const std::vector<uint8_t>& bytes, std::size_t n) {
  const std::string copy = fresh_dir(name);
  fs::create_directories(copy);
  fs::copy_file(dir + "/" + kManifestFileName, copy + "/" + kManifestFileName);
  write_bytes(copy + "/" + kRecordsFileName, bytes, n);
  return copy;
}

// Record k of the reference log: frame k/2 for even k, odometry (k-1)/2 for odd k.
void check_reference_record(const RunLogRecord& record, int64_t k) {
  if (k % 2 == 0) {
    REQUIRE(std::holds_alternative<FrameRecord>(record));
    check_same(std::get<FrameRecord>(record), make_frame(k / 2, kReferenceSize));
  } else {
    REQUIRE(std::holds_alternative<OdometryRecord>(record));
    check_same(std::get<OdometryRecord>(record), make_odometry(k / 2));
  }
}

// Reads a log written by write_reference_log; returns the indices of the records returned.
std::vector<int64_t> read_reference_log(const std::string& dir, const RunLogReadStats** stats,
                                        std::unique_ptr<RunLogReader>& reader) {
  reader = std::make_unique<RunLogReader>(dir);
  std::vector<int64_t> got;
  RunLogRecord record;
  while (reader->next(record)) {
    const int64_t k = std::holds_alternative<FrameRecord>(record)
                          ? 2 * std::get<FrameRecord>(record).sequence
                          : 2 *
                                    (std::get<OdometryRecord>(record).host_stamp_ns -
                                     make_odometry(0).host_stamp_ns) /
                                    20'000'000 +
                                1;
    check_reference_record(record, k);
    got.push_back(k);
  }
  *stats = &reader->stats();
  return got;
}

std::string write_reference_log(const std::string& name, int frames) {
  const std::string dir = fresh_dir(name);
  RunLogWriter w(dir, Manifest{});
  for (int i = 0; i < frames; ++i) {
    REQUIRE(w.append(make_frame(i, kReferenceSize)));
    REQUIRE(w.append(make_odometry(i)));
  }
  w.close();
  return dir;
}

}  // namespace

TEST_CASE("truncation at any offset: every complete record is read, the tail is reported",
          "[runlog][damage]") {
  const std::string dir = write_reference_log("truncate_src", 4);
  const std::vector<uint8_t> bytes = read_bytes(dir + "/" + kRecordsFileName);
  const std::vector<RecordSpan> spans = record_spans(bytes);
  REQUIRE(spans.size() == 9);  // 4 frames, 4 odometry, end marker
  REQUIRE(spans.back().offset + spans.back().size == static_cast<int64_t>(bytes.size()));

  // Every offset in the file header, in each record header and around each boundary, every
  // offset of the last odometry record and the end marker, and a stride through the payloads.
  std::vector<std::size_t> cuts;
  for (std::size_t c = 0; c <= 16; ++c) cuts.push_back(c);
  for (const RecordSpan& s : spans) {
    const auto begin = static_cast<std::size_t>(s.offset);
    const auto end = static_cast<std::size_t>(s.offset + s.size);
    for (std::size_t c = begin; c <= std::min(end, begin + 24); ++c) cuts.push_back(c);
    for (std::size_t c = begin + 25; c + 3 < end; c += s.offset >= spans[7].offset ? 1 : 97)
      cuts.push_back(c);
    for (std::size_t c = end - 3; c <= end; ++c) cuts.push_back(c);
  }

  for (std::size_t cut : cuts) {
    INFO("cut at " << cut << " of " << bytes.size());
    const std::string copy = damaged_copy(dir, "truncate_cut", bytes, cut);
    if (cut < 8) {
      // Even the magic is incomplete: still a (damaged) records file, never an exception.
      RunLogReader r(copy);
      RunLogRecord rec;
      CHECK_FALSE(r.next(rec));
      REQUIRE(r.stats().tail.has_value());
      CHECK(r.stats().tail->offset == 0);
      continue;
    }
    const RunLogReadStats* stats = nullptr;
    std::unique_ptr<RunLogReader> reader;
    const std::vector<int64_t> got = read_reference_log(copy, &stats, reader);

    int64_t complete = 0, boundary = 16;
    for (const RecordSpan& s : spans) {
      if (s.offset + s.size <= static_cast<int64_t>(cut)) {
        boundary = s.offset + s.size;
        if (s.type != 0x7FFF) ++complete;
      }
    }
    if (cut < 16) boundary = 0;
    REQUIRE(static_cast<int64_t>(got.size()) == complete);
    for (std::size_t i = 0; i < got.size(); ++i) CHECK(got[i] == static_cast<int64_t>(i));
    CHECK(stats->corrupt.empty());
    CHECK(stats->closed_cleanly == (cut == bytes.size()));
    if (boundary == static_cast<int64_t>(cut)) {
      CHECK_FALSE(stats->tail.has_value());
    } else {
      REQUIRE(stats->tail.has_value());
      CHECK(stats->tail->offset == boundary);
      CHECK(stats->tail->bytes == static_cast<int64_t>(cut) - boundary);
      CHECK_THAT(stats->tail->reason, Catch::Contains("truncated"));
    }
  }
}

TEST_CASE("corruption in the middle: the reader reports it and resyncs to the next record",
          "[runlog][damage]") {
  const std::string dir = write_reference_log("corrupt_src", 5);
  const std::vector<uint8_t> clean = read_bytes(dir + "/" + kRecordsFileName);
  const std::vector<RecordSpan> spans = record_spans(clean);
  REQUIRE(spans.size() == 11);
  const RecordSpan victim = spans[4];  // frame 2

  struct Case {
    const char* what;
    std::size_t byte;  // offset of the flipped byte
    const char* reason;
  };
  const Case cases[] = {
      {"payload byte", static_cast<std::size_t>(victim.offset + 20 + victim.size / 2),
       "payload CRC mismatch"},
      {"length field", static_cast<std::size_t>(victim.offset + 9), "invalid record header"},
      {"sync word", static_cast<std::size_t>(victim.offset), "invalid record header"},
      {"payload CRC field", static_cast<std::size_t>(victim.offset + 13), "invalid record header"},
  };
  for (const Case& c : cases) {
    SECTION(c.what) {
      std::vector<uint8_t> bytes = clean;
      bytes[c.byte] ^= 0x5A;
      const std::string copy = damaged_copy(dir, "corrupt_flip", bytes, bytes.size());
      const RunLogReadStats* stats = nullptr;
      std::unique_ptr<RunLogReader> reader;
      const std::vector<int64_t> got = read_reference_log(copy, &stats, reader);
      std::vector<int64_t> want;
      for (int64_t k = 0; k < 10; ++k)
        if (k != 4) want.push_back(k);
      CHECK(got == want);
      REQUIRE(stats->corrupt.size() == 1);
      CHECK(stats->corrupt[0].offset == victim.offset);
      CHECK(stats->corrupt[0].bytes == victim.size);
      CHECK_THAT(stats->corrupt[0].reason, Catch::Contains(c.reason));
      CHECK_FALSE(stats->tail.has_value());
      CHECK(stats->closed_cleanly);
    }
  }

  SECTION("garbage inserted between records") {
    std::vector<uint8_t> bytes(clean.begin(), clean.begin() + spans[7].offset);
    const std::vector<uint8_t> garbage = {0xA5, 'S', 'V', 'R', 1, 0, 0, 0, 9, 9, 9, 0x00, 0xA5};
    bytes.insert(bytes.end(), garbage.begin(), garbage.end());
    bytes.insert(bytes.end(), clean.begin() + spans[7].offset, clean.end());
    const std::string copy = damaged_copy(dir, "corrupt_insert", bytes, bytes.size());
    const RunLogReadStats* stats = nullptr;
    std::unique_ptr<RunLogReader> reader;
    const std::vector<int64_t> got = read_reference_log(copy, &stats, reader);
    CHECK(got.size() == 10);
    REQUIRE(stats->corrupt.size() == 1);
    CHECK(stats->corrupt[0].offset == spans[7].offset);
    CHECK(stats->corrupt[0].bytes == static_cast<int64_t>(garbage.size()));
    CHECK(stats->closed_cleanly);
  }

  SECTION("a corrupt last record becomes the tail") {
    std::vector<uint8_t> bytes = clean;
    bytes[static_cast<std::size_t>(spans[9].offset + 24)] ^= 0xFF;  // odometry 4
    const std::string copy = damaged_copy(dir, "corrupt_last", bytes, bytes.size());
    // Cut away the end marker so the damaged record is the last one.
    fs::resize_file(copy + "/" + kRecordsFileName, static_cast<uintmax_t>(spans[10].offset));
    const RunLogReadStats* stats = nullptr;
    std::unique_ptr<RunLogReader> reader;
    const std::vector<int64_t> got = read_reference_log(copy, &stats, reader);
    CHECK(got.size() == 9);
    CHECK(stats->corrupt.empty());
    REQUIRE(stats->tail.has_value());
    CHECK(stats->tail->offset == spans[9].offset);
    CHECK(stats->tail->bytes == spans[9].size);
    CHECK_THAT(stats->tail->reason, Catch::Contains("payload CRC mismatch"));
    CHECK_FALSE(stats->closed_cleanly);
  }
}

TEST_CASE("kill -9 while writing: every complete record survives intact, the tail is reported",
          "[runlog][damage][crash]") {
  std::mt19937 rng(20240501);
  int kills = 0, mid_record = 0, attempts = 0;
  // Keep killing until a kill has landed inside a record several times (most kills land
  // between writes), with a bounded number of attempts.
  while (attempts < 60 && (attempts < 5 || mid_record < 3)) {
    ++attempts;
    const std::string dir = fresh_dir("crash");
    RunLogWriterParams p;
    p.block_when_full = true;  // no drops: the records are exactly 0, 1, 2, ... up to the crash
    p.image_codec = attempts % 3 == 0 ? ImageCodec::kPng : ImageCodec::kRaw;
    const cv::Size size = attempts % 2 == 0 ? cv::Size(640, 480) : cv::Size(320, 240);
    // Prepared before fork so the child only appends.
    std::vector<FrameRecord> frames;
    for (int i = 0; i < 8; ++i) frames.push_back(make_frame(i, size));
    const pid_t pid = fork();
    REQUIRE(pid >= 0);
    if (pid == 0) {
      try {
        RunLogWriter w(dir, Manifest{}, p);
        for (int64_t i = 0; i < 100000; ++i) {
          FrameRecord& f = frames[static_cast<std::size_t>(i % 8)];
          f.sequence = i;
          w.append(f);
          w.append(make_odometry(i));
        }
        w.close();
      } catch (...) {
        _exit(2);
      }
      _exit(0);
    }
    // Start the clock once the child has created the run (manifest written, records open).
    for (int i = 0; i < 5000 && !fs::exists(dir + "/" + kManifestFileName); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    std::uniform_int_distribution<int> delay_us(2000, 60000);
    std::this_thread::sleep_for(std::chrono::microseconds(delay_us(rng)));
    if (attempts % 4 != 1) {
      // Aim inside a write(): kill as soon as the file is seen growing (a 0.3-1.5 MB record
      // takes a few hundred microseconds to copy into the page cache). Every fourth attempt
      // kills blind.
      const std::string records = dir + "/" + kRecordsFileName;
      std::error_code ec;
      const auto size0 = fs::file_size(records, ec);
      const auto t0 = std::chrono::steady_clock::now();
      while (fs::file_size(records, ec) == size0 &&
             std::chrono::steady_clock::now() - t0 < std::chrono::milliseconds(300)) {
      }
    }
    ::kill(pid, SIGKILL);
    int status = 0;
    ::waitpid(pid, &status, 0);
    REQUIRE(WIFSIGNALED(status));
    ++kills;

    RunLogReader reader(dir);  // the manifest was written before the first record
    RunLogRecord record;
    int64_t k = 0;
    while (reader.next(record)) {
      INFO("attempt " << attempts << " record " << k);
      if (k % 2 == 0) {
        REQUIRE(std::holds_alternative<FrameRecord>(record));
        FrameRecord want = frames[static_cast<std::size_t>((k / 2) % 8)];
        want.sequence = k / 2;
        check_same(std::get<FrameRecord>(record), want);
      } else {
        REQUIRE(std::holds_alternative<OdometryRecord>(record));
        check_same(std::get<OdometryRecord>(record), make_odometry(k / 2));
      }
      ++k;
    }
    const RunLogReadStats& s = reader.stats();
    CHECK(s.corrupt.empty());
    CHECK_FALSE(s.closed_cleanly);
    if (s.tail) {
      ++mid_record;
      CHECK(s.tail->offset + s.tail->bytes == s.file_bytes);
      CHECK_THAT(s.tail->reason, Catch::Contains("truncated"));
      // Cut at the reported offset, the log reads the same records with no damage at all.
      fs::resize_file(dir + "/" + kRecordsFileName, static_cast<uintmax_t>(s.tail->offset));
      RunLogReader again(dir);
      int64_t n = 0;
      while (again.next(record)) ++n;
      CHECK(n == k);
      CHECK_FALSE(again.stats().tail.has_value());
      CHECK(again.stats().corrupt.empty());
    }
  }
  INFO(kills << " kills, " << mid_record << " inside a record");
  CHECK(mid_record >= 3);
}

TEST_CASE("a write error stops the writer, is reported, and keeps what was written",
          "[runlog][damage]") {
  const std::string dir = fresh_dir("write_error");
  // The child runs with a 100 kB file size limit: write() fails with EFBIG part-way.
  const pid_t pid = fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    ::signal(SIGXFSZ, SIG_IGN);
    rlimit limit{100 * 1024, 100 * 1024};
    ::setrlimit(RLIMIT_FSIZE, &limit);
    int code = 10;
    try {
      RunLogWriterParams p;
      p.block_when_full = true;
      p.image_codec = ImageCodec::kRaw;
      RunLogWriter w(dir, Manifest{}, p);
      int refused = 0;
      for (int i = 0; i < 200 && refused == 0; ++i)
        refused += w.append(make_frame(i, {80, 60})) ? 0 : 1;
      const RunLogWriterStats s = w.stats();
      code = refused == 1 && s.failed ? 11 : 12;
      try {
        w.close();
        code = 13;  // close() must report the error
      } catch (const Error& e) {
        if (std::string(e.what()).find("write failed") == std::string::npos) code = 14;
      }
      w.close();  // reported once; a second close is quiet
    } catch (...) {
      code = 15;
    }
    _exit(code);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 11);

  RunLogReader reader(dir);
  RunLogRecord record;
  int64_t n = 0;
  while (reader.next(record)) {
    check_same(std::get<FrameRecord>(record), make_frame(n, {80, 60}));
    ++n;
  }
  CHECK(n == 4);  // 24 kB per frame: four fit below the limit, the fifth is cut short
  CHECK(reader.stats().file_bytes == 100 * 1024);
  REQUIRE(reader.stats().tail.has_value());
  CHECK_THAT(reader.stats().tail->reason, Catch::Contains("truncated"));
  CHECK_FALSE(reader.stats().closed_cleanly);
  CHECK(reader.stats().corrupt.empty());
}
