// reconstruct_run and save_reconstruction on a short simulated run: what the result holds,
// determinism, progress, cancellation through the flag, bad input.
#include <catch2/catch.hpp>

#include <atomic>
#include <filesystem>
#include <string>
#include <vector>

#include <unistd.h>

#include "sim_run.hpp"
#include "svnav/error.hpp"
#include "svnav/reconstruction.hpp"

namespace fs = std::filesystem;

namespace {

struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& name) {
    path = fs::temp_directory_path() / ("svnav-run-" + name + "-" + std::to_string(::getpid()));
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

// 3 s forward then spinning in the office, frames at 5 Hz (15 frames), STATUS at 20 Hz.
const fs::path& short_run() {
  static TempDir dir("short");
  static const fs::path run = [] {
    svnav::test::SimRunOptions o;
    o.duration_s = 3.0;
    o.frame_rate_hz = 5.0;
    o.forward_s = 1.5;
    svnav::test::write_sim_run((dir.path / "run").string(), o);
    return dir.path / "run";
  }();
  return run;
}

bool same(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::countNonZero(a != b) == 0;
}

}  // namespace

TEST_CASE("reconstruct_run builds the cloud and both grid layers of a run", "[reconstruct_run]") {
  svnav::RunReconstructionParams params;
  std::vector<int64_t> cloud_done;
  int64_t sonar_calls = 0, sonar_total = 0;
  const auto progress = [&](svnav::ReconstructionStage stage, int64_t done, int64_t total) {
    if (stage == svnav::ReconstructionStage::kCloud) {
      CHECK(total == 15);
      cloud_done.push_back(done);
    } else {
      ++sonar_calls;
      sonar_total = total;
      CHECK(done <= total);
    }
  };
  const svnav::ReconstructionResult r = svnav::reconstruct_run(short_run(), params, progress);
  CHECK_FALSE(r.cancelled);
  CHECK(r.simulated);
  CHECK(r.frames_read == 15);
  CHECK(r.frames_3d == 15);
  CHECK(r.status_records_read == 60);
  CHECK(r.log.closed_cleanly);
  CHECK(r.warnings.empty());
  CHECK(r.poses.size() == 15);
  CHECK(r.true_poses.size() == 15);
  CHECK(r.true_poses.back().has_value());
  // Without pose correction the maps are built at the logged poses.
  CHECK(r.poses.back().x_m == r.logged_poses.back().x_m);
  CHECK_FALSE(r.pose_correction.enabled);
  // Points shrink through the filters; the voxel merge reduces them further.
  CHECK(r.points.valid_disparities >= r.points.in_range);
  CHECK(r.points.in_range >= r.points.after_clusters);
  CHECK(r.cloud.size() > 1000);
  CHECK(static_cast<int64_t>(r.cloud.size()) < r.points.after_outliers);
  // Grid: sonar readings from STATUS, a stereo layer, an overlay from the cloud.
  CHECK(r.sonar_source == svnav::SonarSource::kStatus);
  CHECK(r.sonar_updates == 60);
  CHECK(r.sonar_updates + r.sonar_updates_without_pose == 60);
  CHECK(r.grid.readings() + r.sonar_repeats_skipped == 3 * r.sonar_updates);
  CHECK(cv::countNonZero(r.grid.point_observed()) > 0);
  CHECK(r.stereo_obstacle_points > 0);
  CHECK(r.timing_ms.cloud_per_frame.size() == 15);
  // Progress: every frame once, in order; the sonar stage up to its total.
  REQUIRE(cloud_done.size() == 15);
  for (std::size_t i = 0; i < cloud_done.size(); ++i) CHECK(cloud_done[i] == int64_t(i) + 1);
  CHECK(sonar_calls == 60);
  CHECK(sonar_total == 60);

  SECTION("deterministic: a second call gives the same grid and cloud") {
    const svnav::ReconstructionResult again = svnav::reconstruct_run(short_run(), params);
    CHECK(same(again.grid.log_odds(), r.grid.log_odds()));
    CHECK(same(again.grid.point_log_odds(), r.grid.point_log_odds()));
    CHECK(same(again.grid.overlay_counts(), r.grid.overlay_counts()));
    REQUIRE(again.cloud.size() == r.cloud.size());
    CHECK(again.cloud.xyz_m == r.cloud.xyz_m);
  }

  SECTION("save_reconstruction writes every output and a report") {
    TempDir out("save");
    const svnav::ReconstructionFiles files = svnav::save_reconstruction(r, out.path / "o");
    CHECK(files.complete);
    for (const char* key : {"cloud_ply", "cloud_pcd", "cloud_png", "map_yaml", "map_pgm",
                            "map_fused_yaml", "map_fused_pgm", "map_png", "topology", "report"}) {
      INFO(key);
      REQUIRE(files.paths.count(key) == 1);
      CHECK(fs::file_size(files.paths.at(key)) > 0);
    }
    // The PLY holds the result's cloud.
    CHECK(svnav::load_cloud(files.paths.at("cloud_ply")).size() == r.cloud.size());
  }

  SECTION("save_reconstruction stops between files when cancelled, report last") {
    TempDir out("save-cancel");
    std::atomic<bool> cancel{true};
    const svnav::ReconstructionFiles files = svnav::save_reconstruction(r, out.path, &cancel);
    CHECK_FALSE(files.complete);
    CHECK(files.paths.empty());
    CHECK(fs::is_empty(out.path));
  }
}

TEST_CASE("reconstruct_run stops at the frame the cancel flag was set", "[reconstruct_run]") {
  std::atomic<bool> cancel{false};
  int64_t last_done = 0;
  const auto progress = [&](svnav::ReconstructionStage stage, int64_t done, int64_t) {
    REQUIRE(stage == svnav::ReconstructionStage::kCloud);  // never reached the sonar stage
    last_done = done;
    if (done == 5) cancel = true;  // as a signal handler would, between two frames
  };
  const svnav::ReconstructionResult r =
      svnav::reconstruct_run(short_run(), svnav::RunReconstructionParams{}, progress, &cancel);
  CHECK(r.cancelled);
  CHECK(last_done == 5);
  CHECK(r.frames_3d == 5);
  CHECK(r.sonar_updates == 0);
  TempDir out("cancelled");
  CHECK_THROWS_AS(svnav::save_reconstruction(r, out.path / "o"), svnav::Error);
  CHECK_FALSE(fs::exists(out.path / "o"));

  // A flag already set: nothing is processed.
  const svnav::ReconstructionResult none =
      svnav::reconstruct_run(short_run(), svnav::RunReconstructionParams{}, {}, &cancel);
  CHECK(none.cancelled);
  CHECK(none.frames_3d == 0);
}

TEST_CASE("reconstruct_run options: no cloud, frame sonar, truth poses, pose correction",
          "[reconstruct_run]") {
  svnav::RunReconstructionParams params;
  params.build_cloud = false;
  params.sonar_source = svnav::SonarSource::kFrames;
  params.pose_source = svnav::PoseSource::kTruth;
  params.correct_poses = true;  // ignored without the cloud
  const svnav::ReconstructionResult r = svnav::reconstruct_run(short_run(), params);
  CHECK(r.cloud.empty());
  CHECK(r.frames_3d == 0);
  CHECK_FALSE(r.pose_correction.enabled);
  CHECK(r.sonar_source == svnav::SonarSource::kFrames);
  CHECK(r.sonar_updates == 15);
  CHECK(cv::countNonZero(r.grid.point_observed()) == 0);
  for (std::size_t i = 0; i < r.poses.size(); ++i) CHECK(r.poses[i].x_m == r.true_poses[i]->x_m);

  svnav::RunReconstructionParams corrected;
  corrected.correct_poses = true;
  const svnav::ReconstructionResult c = svnav::reconstruct_run(short_run(), corrected);
  CHECK(c.pose_correction.enabled);
  CHECK(c.pose_correction.frames == 15);
  CHECK(c.timing_ms.pose_correction_per_frame.size() == 15);
}

TEST_CASE("reconstruct_run rejects bad params and inputs with the rule", "[reconstruct_run]") {
  auto message_of = [](const svnav::RunReconstructionParams& p, const fs::path& run) {
    try {
      svnav::reconstruct_run(run, p);
    } catch (const svnav::Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  auto has = [](const std::string& text, const std::string& part) {
    INFO(text);
    return text.find(part) != std::string::npos;
  };
  svnav::RunReconstructionParams p;
  p.sonar_update_distance_m = -1.0;
  CHECK(has(message_of(p, short_run()), "RunReconstructionParams.sonar_update_distance_m"));
  p = {};
  p.max_pose_gap_s = -0.5;
  CHECK(has(message_of(p, short_run()), "RunReconstructionParams.max_pose_gap_s"));
  p = {};
  p.auto_sonar_mounts = false;
  p.grid.mounts.pop_back();
  CHECK(has(message_of(p, short_run()), "RunReconstructionParams.grid.mounts"));
  p = {};
  p.cloud.voxel_size_m = 0.0;
  CHECK(has(message_of(p, short_run()), "voxel_size_m"));
  p = {};
  p.grid.points.log_odds_miss = 0.5;
  CHECK(has(message_of(p, short_run()), "PointLayerParams.log_odds_miss"));
  p = {};
  p.correction.min_overlap = 2.0;
  CHECK(has(message_of(p, short_run()), "PoseCorrectionParams.min_overlap"));
  TempDir empty("empty");
  CHECK(message_of({}, empty.path) != "no error");
  CHECK(message_of({}, empty.path / "missing") != "no error");
}

TEST_CASE("summarize: order statistics of a list", "[reconstruct_run]") {
  const svnav::TimingSummary s = svnav::summarize({4.0, 1.0, 3.0, 2.0, 10.0});
  CHECK(s.count == 5);
  CHECK(s.median == 3.0);
  CHECK(s.p95 == 10.0);
  CHECK(s.mean == 4.0);
  CHECK(s.max == 10.0);
  CHECK(svnav::summarize({}).count == 0);
}
