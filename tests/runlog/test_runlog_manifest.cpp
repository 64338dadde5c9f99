#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "runlog_test_util.hpp"
#include "svnav/error.hpp"
#include "svnav/runlog.hpp"
#include "svnav/version.hpp"

using namespace svnav;
using namespace svnav::test;
namespace fs = std::filesystem;

namespace {

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
}

// A valid run directory with the given manifest text (records file from a real writer).
std::string run_with_manifest(const std::string& name, const std::string& manifest_text) {
  const std::string dir = fresh_dir(name);
  { RunLogWriter w(dir, Manifest{}); }
  write_text(dir + "/" + kManifestFileName, manifest_text);
  return dir;
}

}  // namespace

TEST_CASE("manifest round trip: rig, version, start time, config and extra sections",
          "[runlog][manifest]") {
  const std::string dir = fresh_dir("manifest");
  Manifest m;
  StereoRig rig = StereoRig::ideal({640, 480}, 550.0, 0.063);
  rig.T_robot_cam = camera_mount(0.25, deg_to_rad(10.0), 0.12);
  m.rig = rig;
  m.config_json = R"({"matcher": {"window": 9, "max_disparity": 64}, "band_m": [0.2, 0.4]})";
  m.sections_json["sim"] = R"({"world": "data/worlds/office.yaml", "seed": 7})";
  m.sections_json["note"] = R"("first run")";
  { RunLogWriter w(dir, m); }

  const Manifest got = read_manifest(dir);
  CHECK(got.format_version == kRunLogFormatVersion);
  CHECK(got.software_version == kVersion);
  CHECK(std::regex_match(got.start_time_utc,
                         std::regex(R"(\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}Z)")));
  REQUIRE(got.rig.has_value());
  CHECK(cv::norm(got.rig->Q, rig.Q, cv::NORM_INF) == 0.0);
  CHECK(cv::norm(got.rig->P2, rig.P2, cv::NORM_INF) == 0.0);
  CHECK(got.rig->baseline_m == rig.baseline_m);
  CHECK(got.rig->T_robot_cam.matrix().isApprox(rig.T_robot_cam.matrix(), 1e-12));
  using nlohmann::json;
  CHECK(json::parse(got.config_json) == json::parse(m.config_json));
  REQUIRE(got.sections_json.size() == 2);
  CHECK(json::parse(got.sections_json.at("sim")) == json::parse(m.sections_json.at("sim")));
  CHECK(json::parse(got.sections_json.at("note")) == "first run");

  // The same through the reader, and the calibration copy loads with load_stereo_rig.
  RunLogReader reader(dir);
  CHECK(reader.manifest().start_time_utc == got.start_time_utc);
  const StereoRig copy = load_stereo_rig(dir + "/" + kRigFileName);
  CHECK(cv::norm(copy.Q, rig.Q, cv::NORM_INF) == 0.0);

  // The file is plain JSON a scorer can read without svnav.
  const json j = json::parse(read_text(dir + "/" + kManifestFileName));
  CHECK(j.at("format") == "svnav-runlog");
  CHECK(j.at("sections").at("sim").at("seed") == 7);
  CHECK(j.at("records_file") == kRecordsFileName);
}

TEST_CASE("manifest without a rig, with the caller's version and start time",
          "[runlog][manifest]") {
  const std::string dir = fresh_dir("manifest_norig");
  Manifest m;
  m.software_version = "9.9.9-test";
  m.start_time_utc = "2024-05-01T12:34:56.789Z";
  { RunLogWriter w(dir, m); }
  const Manifest got = read_manifest(dir);
  CHECK_FALSE(got.rig.has_value());
  CHECK(got.software_version == "9.9.9-test");
  CHECK(got.start_time_utc == "2024-05-01T12:34:56.789Z");
  CHECK(got.config_json == "{}");
  CHECK(got.sections_json.empty());
  CHECK_FALSE(fs::exists(dir + "/" + kRigFileName));
}

TEST_CASE("format_iso8601_utc formats UTC with milliseconds", "[runlog][manifest]") {
  CHECK(format_iso8601_utc(0) == "1970-01-01T00:00:00.000Z");
  CHECK(format_iso8601_utc(1'700'000'000'123'456'789) == "2023-11-14T22:13:20.123Z");
  CHECK(format_iso8601_utc(951'782'400'999'000'000) == "2000-02-29T00:00:00.999Z");
  CHECK(format_iso8601_utc(-1'000'000) == "1969-12-31T23:59:59.999Z");
}

TEST_CASE("writer rejects manifest JSON that does not parse and leaves no run behind",
          "[runlog][manifest][badarg]") {
  const std::string dir = fresh_dir("manifest_badjson");
  Manifest m;
  m.config_json = "{speed: 0.2}";
  CHECK_THROWS_WITH(RunLogWriter(dir, m),
                    Catch::Contains("Manifest.config_json is not valid JSON"));
  CHECK_FALSE(fs::exists(dir + "/" + kManifestFileName));
  m = {};
  m.sections_json["sim"] = "[1, 2";
  CHECK_THROWS_WITH(RunLogWriter(dir, m), Catch::Contains("sections_json[\"sim\"]"));
  m = {};
  m.sections_json[""] = "1";
  CHECK_THROWS_WITH(RunLogWriter(dir, m), Catch::Contains("non-empty"));
  m = {};
  m.rig = StereoRig{};  // no matrices
  CHECK_THROWS_WITH(RunLogWriter(dir, m), Catch::Contains("StereoRig.K1"));
  CHECK_FALSE(fs::exists(dir + "/" + kRecordsFileName));
}

TEST_CASE("reader rejects what is not a run directory with a clear message",
          "[runlog][manifest][badarg]") {
  const std::string missing = fresh_dir("nope");
  CHECK_THROWS_WITH(RunLogReader(missing), Catch::Contains("does not exist"));

  const std::string file = fresh_dir("a_file");
  write_text(file, "hello");
  CHECK_THROWS_WITH(RunLogReader(file), Catch::Contains("not a directory"));

  const std::string empty = fresh_dir("empty");
  fs::create_directories(empty);
  CHECK_THROWS_WITH(RunLogReader(empty), Catch::Contains("not a svnav run directory"));
  CHECK_THROWS_WITH(read_manifest(empty), Catch::Contains("manifest.json"));

  CHECK_THROWS_WITH(RunLogReader(run_with_manifest("garbled", "{\"format\": \"svnav-run")),
                    Catch::Contains("not valid JSON"));
  CHECK_THROWS_WITH(RunLogReader(run_with_manifest("array", "[1, 2]")),
                    Catch::Contains("must hold a JSON object"));
  CHECK_THROWS_WITH(RunLogReader(run_with_manifest("other", R"({"format": "rosbag"})")),
                    Catch::Contains("not a svnav run manifest"));
  CHECK_THROWS_WITH(
      RunLogReader(run_with_manifest("newer", R"({"format": "svnav-runlog", "format_version": 99,
                       "software_version": "x", "start_time_utc": "t"})")),
      Catch::Contains("newer than this library"));
  CHECK_THROWS_WITH(RunLogReader(run_with_manifest(
                        "noversion", R"({"format": "svnav-runlog", "format_version": 1})")),
                    Catch::Contains("'software_version' is missing"));
  CHECK_THROWS_WITH(RunLogReader(run_with_manifest(
                        "badtype", R"({"format": "svnav-runlog", "format_version": "one"})")),
                    Catch::Contains("'format_version' must be an integer"));
  CHECK_THROWS_WITH(
      RunLogReader(run_with_manifest("badrig", R"({"format": "svnav-runlog", "format_version": 1,
                                      "software_version": "x", "start_time_utc": "t",
                                      "rig_yaml": "%YAML:1.0\nformat_version: 1\n"})")),
      Catch::Contains("rig_yaml"));

  // A manifest without its records file, and a records file that is something else.
  const std::string no_records = fresh_dir("norecords");
  { RunLogWriter w(no_records, Manifest{}); }
  fs::remove(no_records + "/" + kRecordsFileName);
  CHECK_THROWS_WITH(RunLogReader(no_records), Catch::Contains("cannot open the records file"));
  write_text(no_records + "/" + kRecordsFileName, "PK\x03\x04 definitely a zip file");
  CHECK_THROWS_WITH(RunLogReader(no_records), Catch::Contains("bad magic"));
}
