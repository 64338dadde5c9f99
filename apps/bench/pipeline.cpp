// svnav-bench pipeline: decision latency of svnav::Perception (rectify + match + segment +
// decide) on VGA stereo pairs rendered by the simulator, 1 thread by default.
#include <nlohmann/json.hpp>

#include <opencv2/core/utility.hpp>

#include <algorithm>
#include <ctime>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "app.hpp"
#include "bench.hpp"
#include "svnav/drive.hpp"
#include "svnav/error.hpp"
#include "svnav/sim/sim.hpp"

namespace svnav::bench {

namespace {

struct PipelineOptions {
  std::string world;  // "" = default world
  int frames = 300;
  int scenes = 30;
  int warmup = 10;
  int threads = 1;
  int min_disparity = drive_matcher_params().min_disparity;
  int num_disparities = drive_matcher_params().num_disparities;
  int speckle_window = drive_matcher_params().speckle_window;
  int window = drive_matcher_params().window;
  std::string realism = "real";
  std::string simd;  // "" = best this CPU supports
  uint64_t seed = 1;
};

double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

double median_of(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

double quantile_of(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

int run_pipeline(const PipelineOptions& o) {
  require(o.frames >= 1 && o.scenes >= 1 && o.warmup >= 0 && o.threads >= 1,
          "--frames, --scenes, --threads must be >= 1 and --warmup >= 0");
  cv::setNumThreads(o.threads);
  sim::SimParams sp;
  sp.seed = o.seed;
  sp.realism = sim::parse_realism(o.realism);
  if (sp.realism == sim::Realism::kReal && sim::effective_camera(sp).ideal()) {
    // A real pair needs rectification: when the profile's camera has no lens model of its own,
    // lens distortion and a slightly misaligned right camera, so the Rectifier remaps both
    // images as it does on the robot.
    sp.camera.distortion_left = {-0.2, 0.05, 0.0008, -0.0005, 0.0};
    sp.camera.distortion_right = {-0.18, 0.04, -0.0006, 0.0007, 0.0};
    sp.camera.right_rotation_deg = {0.3, -0.4, 0.2};
  }
  sim::Simulator sim(sim::resolve_world(o.world), sp);
  // The timing does not depend on the calibration's small errors: the true rig stands in for it.
  // Scenes: free poses, half of them with an obstacle in the band (segmentation work).
  std::vector<StereoFrame> scenes;
  const std::vector<Pose2D> poses = sim.random_free_poses(o.scenes * 20, o.seed);
  int with_band = 0;
  sim::StereoRender render;
  for (const Pose2D& p : poses) {
    if (static_cast<int>(scenes.size()) >= o.scenes) break;
    sim.teleport(p);
    sim.render(render);
    const bool band = !sim::obstacles_in_band(render, sim.renderer().objects()).empty();
    if (band && with_band >= (o.scenes + 1) / 2) continue;
    if (!band && static_cast<int>(scenes.size()) - with_band >= o.scenes / 2) continue;
    with_band += band ? 1 : 0;
    StereoFrame f;
    render.left_bgr.copyTo(f.left);
    render.right_bgr.copyTo(f.right);
    scenes.push_back(std::move(f));
  }
  require(!scenes.empty(), "no scenes rendered");

  PerceptionParams pp;
  pp.matcher.threads = o.threads;
  pp.matcher.min_disparity = o.min_disparity;
  pp.matcher.num_disparities = o.num_disparities;
  pp.matcher.speckle_window = o.speckle_window;
  pp.matcher.window = o.window;
  pp.matcher.simd_target = o.simd;  // validated by Perception: unknown names throw
  pp.rectifier.simd_target = o.simd;
  Perception perception(sim.rig(), pp);
  SensorSnapshot s;
  std::vector<double> total, rectify, match, segment, decide, cpu;
  int64_t blobs = 0;
  for (int i = 0; i < o.warmup + o.frames; ++i) {
    StereoFrame& f = scenes[static_cast<std::size_t>(i) % scenes.size()];
    s.stamp_ns = static_cast<int64_t>(i) * 100'000'000;
    const double cpu0 = thread_cpu_ms();
    perception.process(f, s);
    const double cpu_ms = thread_cpu_ms() - cpu0;
    if (i < o.warmup) continue;
    cpu.push_back(cpu_ms);
    const StageTimings& t = perception.timings();
    total.push_back(t.total_ms);
    rectify.push_back(t.rectify_ms);
    match.push_back(t.match_ms);
    segment.push_back(t.segment_ms);
    decide.push_back(t.decide_ms);
    blobs += static_cast<int64_t>(perception.blobs().size());
  }
  const nlohmann::json out = {
      {"world", sim.world().name},
      {"width", sim.rig().image_size.width},
      {"height", sim.rig().image_size.height},
      {"frames", o.frames},
      {"scenes", scenes.size()},
      {"scenes_with_band_obstacle", with_band},
      {"threads", o.threads},
      {"realism", sim::to_string(sp.realism)},
      {"rectified", sim.rig().rectify},
      {"min_disparity", o.min_disparity},
      {"num_disparities", o.num_disparities},
      {"speckle_window", o.speckle_window},
      {"window", o.window},
      {"simd", perception.matcher().simd_target()},
      {"median_ms", median_of(total)},
      {"p90_ms", quantile_of(total, 0.9)},
      {"max_ms", *std::max_element(total.begin(), total.end())},
      {"cpu_median_ms", median_of(cpu)},
      {"rectify_median_ms", median_of(rectify)},
      {"match_median_ms", median_of(match)},
      {"segment_median_ms", median_of(segment)},
      {"decide_median_ms", median_of(decide)},
      {"blobs_per_frame", static_cast<double>(blobs) / o.frames},
      {"target_median_ms", 8.0},
  };
  std::cout << out.dump() << std::endl;
  return 0;
}

}  // namespace

Runner add_pipeline(CLI::App& root) {
  auto* cmd = root.add_subcommand(
      "pipeline",
      "Decision latency: rectify + match + segment + decide (svnav::Perception) on "
      "rendered VGA pairs");
  auto o = std::make_shared<PipelineOptions>();
  cmd->add_option("--world", o->world, "Simulated world (name or YAML file; empty = default)")
      ->capture_default_str();
  cmd->add_option("--frames", o->frames, "Timed frames")->capture_default_str();
  cmd->add_option("--scenes", o->scenes,
                  "Distinct rendered pairs cycled through (half with an obstacle in the band)")
      ->capture_default_str();
  cmd->add_option("--warmup", o->warmup, "Untimed frames first")->capture_default_str();
  cmd->add_option("--threads", o->threads, "Matcher and OpenCV threads")->capture_default_str();
  cmd->add_option("--min-disparity", o->min_disparity, "Matcher: smallest disparity, px")
      ->capture_default_str();
  cmd->add_option("--num-disparities", o->num_disparities, "Matcher: disparities searched")
      ->capture_default_str();
  cmd->add_option("--speckle-window", o->speckle_window, "Matcher: speckle filter (0 = off), px")
      ->capture_default_str();
  cmd->add_option("--window", o->window, "Matcher: SAD window side, px (odd)")
      ->capture_default_str();
  cmd->add_option("--realism", o->realism,
                  "Simulation profile: real (camera imperfections, lens distortion and "
                  "misalignment: the Rectifier remaps as on the robot) or ideal (ideal rig: "
                  "rectification passes through and costs nothing)")
      ->check(CLI::IsMember({"real", "ideal"}))
      ->capture_default_str();
  cmd->add_option("--simd", o->simd,
                  "SIMD instruction set of the matcher and rectifier kernels (e.g. AVX2; empty = "
                  "the best this CPU supports)")
      ->capture_default_str();
  cmd->add_option("--seed", o->seed, "Scene seed")->capture_default_str();
  return [o] { return run_pipeline(*o); };
}

}  // namespace svnav::bench
