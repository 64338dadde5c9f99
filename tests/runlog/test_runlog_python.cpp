// The documented format is enough to read a log: the Python reference reader
// (tests/runlog/svlog_reader.py, standard library only) agrees with RunLogReader on a damaged log.
#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "runlog_test_util.hpp"
#include "svnav/runlog.hpp"

using namespace svnav;
using namespace svnav::test;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string run_command(const std::string& command) {
  std::string out;
  FILE* pipe = ::popen(command.c_str(), "r");
  REQUIRE(pipe != nullptr);
  char buf[65536];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, pipe)) > 0) out.append(buf, n);
  REQUIRE(::pclose(pipe) == 0);
  return out;
}

}  // namespace

TEST_CASE("the Python reference reader agrees with RunLogReader on a damaged log",
          "[runlog][format]") {
  const std::string dir = fresh_dir("python");
  RunLogWriterParams p;
  p.image_codec = ImageCodec::kRaw;  // so the script can check sample sums without numpy
  {
    RunLogWriter w(dir, Manifest{}, p);
    for (int i = 0; i < 5; ++i) {
      REQUIRE(w.append(make_frame(i, {20, 10}, i == 1)));
      REQUIRE(w.append(make_odometry(i)));
      REQUIRE(w.append(make_status(i)));
      REQUIRE(w.append(make_event(i)));
    }
  }
  // Damage: flip a byte inside record 6 (status 1) and cut the file inside the last frame.
  const std::string path = dir + "/" + kRecordsFileName;
  std::vector<uint8_t> bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  const std::vector<RecordSpan> spans = record_spans(bytes);
  REQUIRE(spans.size() == 21);
  bytes[static_cast<std::size_t>(spans[6].offset + 30)] ^= 1;
  bytes.resize(static_cast<std::size_t>(spans[16].offset + 100));
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
  }

  const json py = json::parse(run_command("/usr/bin/python3 " + std::string(SVNAV_SOURCE_DIR) +
                                          "/tests/runlog/svlog_reader.py " + dir));
  RunLogReader reader(dir);
  RunLogRecord record;
  std::size_t i = 0;
  const json& records = py.at("records");
  while (reader.next(record)) {
    REQUIRE(i < records.size());
    const json& r = records[i++];
    if (const auto* f = std::get_if<FrameRecord>(&record)) {
      CHECK(r.at("type") == "frame");
      CHECK(r.at("sequence") == f->sequence);
      CHECK(r.at("stamp_ns") == f->stamp_ns);
      CHECK(r.at("pose")[2].get<double>() == f->T_world_robot.theta_rad);
      CHECK(r.at("covariance").is_null() == !f->pose_covariance.has_value());
      CHECK(r.at("decision_name") == f->decision_name);
      CHECK(r.at("decision_reason") == f->decision_reason);
      CHECK(r.at("sonar_mm").get<std::vector<int32_t>>() ==
            std::vector<int32_t>(f->sonar_mm.begin(), f->sonar_mm.end()));
      CHECK(r.at("disparity").at("sample_sum").get<double>() == cv::sum(f->disparity_px16)[0]);
      const cv::Scalar s = cv::sum(f->left);
      CHECK(r.at("left").at("sample_sum").get<double>() == s[0] + s[1] + s[2]);
      CHECK(r.at("left").at("cv_type") == f->left.type());
    } else if (const auto* o = std::get_if<OdometryRecord>(&record)) {
      CHECK(r.at("type") == "odometry");
      CHECK(r.at("left_ticks") == o->left_ticks);
      CHECK(r.at("right_ticks") == o->right_ticks);
      CHECK(r.at("board_time_ms") == o->board_time_ms);
    } else if (const auto* s = std::get_if<StatusRecord>(&record)) {
      CHECK(r.at("type") == "status");
      CHECK(r.at("heading_rad").get<double>() == s->heading_rad);
      CHECK(r.at("raw_payload").get<std::string>().size() == 2 * s->raw_payload.size());
    } else {
      const auto& e = std::get<EventRecord>(record);
      CHECK(r.at("type") == "event");
      CHECK(r.at("text") == e.text);
    }
  }
  CHECK(i == records.size());
  CHECK(i == 15);  // 16 records before the cut, one of them corrupt
  const RunLogReadStats& s = reader.stats();
  REQUIRE(s.corrupt.size() == 1);
  REQUIRE(py.at("corrupt").size() == 1);
  CHECK(py.at("corrupt")[0].at("offset") == s.corrupt[0].offset);
  CHECK(py.at("corrupt")[0].at("bytes") == s.corrupt[0].bytes);
  REQUIRE(s.tail.has_value());
  CHECK(py.at("tail").at("offset") == s.tail->offset);
  CHECK(py.at("tail").at("bytes") == s.tail->bytes);
  CHECK(py.at("closed_cleanly") == false);
}
