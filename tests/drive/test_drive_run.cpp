// run_drive (drive_run.hpp) with the simulated boards in simulated time: the log it writes,
// callbacks, the stop flag, the summary and config JSON, bad input.
#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include <atomic>
#include <filesystem>
#include <memory>
#include <string>

#include <unistd.h>

#include "svnav/drive_run.hpp"
#include "svnav/error.hpp"
#include "svnav/sim/sim.hpp"

namespace fs = std::filesystem;
using namespace svnav;

namespace {

// The pieces svnav-drive --sim composes.
struct SimPieces {
  sim::Simulator sim{sim::resolve_world("office"), sim::SimParams{}};
  sim::SimulatedBoards boards{sim};
  RobotLink link{boards.ports()};
  sim::SimStereoSource camera{sim, [] {
                                sim::SimStereoSourceParams p;
                                p.advance_time = false;
                                return p;
                              }()};
  SimulatedDriveClock clock{[this] { return boards.time_ns(); },
                            [this](int64_t t) { boards.advance_to(t); }};
  StereoRig rig = sim.rig();
  DriveRig pieces() { return {&rig, &camera, &clock, &link}; }
};

DriveRunParams seconds(double s) {
  DriveRunParams p;
  p.loop.duration_ns = static_cast<int64_t>(s * 1e9);
  return p;
}

}  // namespace

TEST_CASE("run_drive runs the loop, logs the run and reports it", "[drive_run]") {
  const fs::path dir = fs::temp_directory_path() / ("svnav-drive-run-" + std::to_string(getpid()));
  fs::remove_all(dir);
  SimPieces s;
  DriveRunParams params = seconds(2.0);
  params.session.initial_pose = s.sim.true_pose();
  params.log_dir = (dir / "run").string();
  params.log_block_when_full = true;
  params.config_json = drive_config_json(params.session, R"({"mode": "test"})");
  params.manifest_sections["sim"] = R"({"world": "office"})";
  params.status_period_s = 1e-9;  // a status after every frame
  int64_t frames_seen = 0, statuses = 0;
  bool started = false;
  DriveRunCallbacks callbacks;
  callbacks.on_start = [&] { started = true; };
  callbacks.on_frame = [&](const FrameResult& r, DriveSession& session) {
    CHECK(started);
    ++frames_seen;
    session.log_event(r.stamp_ns, 7, "test.event", "{}");
  };
  callbacks.on_status = [&](const DriveStatus& st) {
    ++statuses;
    CHECK(st.frame != nullptr);
    CHECK(st.frames == frames_seen);
    CHECK(st.link == "up");
  };
  const DriveRunResult r = run_drive(s.pieces(), params, callbacks);
  CHECK(r.error.empty());
  CHECK(r.end == LoopEnd::Duration);
  CHECK(r.stats.frames == 20);  // 2 s at the simulated camera's 10 Hz
  CHECK(frames_seen == 20);
  CHECK(statuses == 20);
  CHECK(r.elapsed_s >= 2.0);
  CHECK(r.link_errors == uint64_t{0});
  REQUIRE(r.log.has_value());
  CHECK(r.log->frames_dropped == 0);
  CHECK(r.latency_ms.p50 > 0.0);
  CHECK(r.latency_ms.p50 <= r.latency_ms.max);

  // The log: the manifest carries the config and the section; every frame and event is there.
  RunLogReader reader((dir / "run").string());
  const nlohmann::json config = nlohmann::json::parse(reader.manifest().config_json);
  CHECK(config["mode"] == "test");
  CHECK(config["matcher"]["num_disparities"] == params.session.perception.matcher.num_disparities);
  CHECK(reader.manifest().sections_json.count("sim") == 1);
  RunLogRecord record;
  int64_t frames = 0, events = 0;
  while (reader.next(record)) {
    frames += std::holds_alternative<FrameRecord>(record);
    if (const auto* e = std::get_if<EventRecord>(&record)) events += e->name == "test.event";
  }
  CHECK(frames == 20);
  CHECK(events == 20);
  CHECK(reader.stats().closed_cleanly);

  // The summary: the run's numbers, extras winning.
  const nlohmann::json summary =
      nlohmann::json::parse(drive_summary_json(r, R"({"mode": "test", "collisions": 0})"));
  CHECK(summary["frames"] == 20);
  CHECK(summary["end"] == "duration");
  CHECK(summary["mode"] == "test");
  CHECK(summary["collisions"] == 0);
  CHECK(summary["distance_travelled_m"].get<double>() == r.odometry_distance_m);
  CHECK(drive_summary_json(r, "{}", -1).find('\n') == drive_summary_json(r, "{}", -1).size() - 1);

  // A second run into the same directory is refused (it holds a run).
  SimPieces again;
  CHECK_THROWS_AS(run_drive(again.pieces(), params), Error);
  fs::remove_all(dir);
}

TEST_CASE("run_drive stops when the flag is set", "[drive_run]") {
  SimPieces s;
  std::atomic<bool> stop{false};
  DriveRunCallbacks callbacks;
  callbacks.on_frame = [&](const FrameResult&, DriveSession& session) {
    if (session.stats().frames == 5) stop = true;  // as SIGINT would
  };
  const DriveRunResult r = run_drive(s.pieces(), seconds(10.0), callbacks, &stop);
  CHECK(r.end == LoopEnd::StopRequested);
  CHECK(r.error.empty());
  CHECK(r.stats.frames == 5);
  CHECK(r.elapsed_s < 1.0);
  CHECK_FALSE(r.log.has_value());
}

TEST_CASE("run_drive and its JSON helpers reject bad input", "[drive_run]") {
  SimPieces s;
  DriveRig missing = s.pieces();
  missing.source = nullptr;
  CHECK_THROWS_AS(run_drive(missing, seconds(1.0)), Error);
  DriveRunParams bad = seconds(1.0);
  bad.status_period_s = -1.0;
  CHECK_THROWS_WITH(run_drive(s.pieces(), bad), Catch::Contains("status_period_s"));
  bad = seconds(1.0);
  bad.session.log_images_every = 0;
  CHECK_THROWS_AS(run_drive(s.pieces(), bad), Error);
  CHECK_THROWS_WITH(drive_config_json({}, "[1, 2]"), Catch::Contains("JSON object"));
  CHECK_THROWS_WITH(drive_summary_json({}, "not json"), Catch::Contains("JSON object"));
  const Percentiles p = percentiles({5.0, 1.0, 3.0, 2.0, 4.0});
  CHECK(p.p50 == 3.0);
  CHECK(p.max == 5.0);
  CHECK(p.mean == 3.0);
}
