// svnav-bench render: how long the simulator takes to render one VGA stereo pair with its ground
// truth (left/right colour and grey, depth, disparity, object ids), over many poses of a world.
#include <nlohmann/json.hpp>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <iostream>
#include <string>
#include <vector>

#include "app.hpp"
#include "bench.hpp"
#include "svnav/sim/sim.hpp"
#include "svnav/triangulation.hpp"

namespace svnav::bench {

namespace {

struct RenderOptions {
  std::string world;  // empty: default world
  int frames = 200;
  int warmup = 10;
  int threads = 0;
  uint64_t seed = 1;
  bool distortion = false;
  bool no_noise = false;
  bool stereo_check = false;
  bool physics = false;
  std::string realism = "real";
};

/// Wall-clock seconds to simulate 240 s (the paper's run) of physics: the rover circling at
/// moderate speed in 1 ms steps, all five range sensors and the compass read every 100 ms.
double physics_seconds(sim::Simulator& sim) {
  sim.set_motor_inputs({180, false}, {120, false});
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < 2400; ++k) {
    sim.advance(100'000'000);
    for (int i = 0; i < 3; ++i) sim.sonar(i);
    for (int i = 0; i < 2; ++i) sim.cliff(i);
    sim.compass();
  }
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// OpenCV's StereoBM (9x9 SAD, 192 disparities: the paper's matcher) on a rendered pair, scored
/// against the ground truth on textured pixels visible in both images. Accumulates counts.
void stereo_check(cv::StereoBM& bm, const sim::StereoRenderer& renderer, const sim::StereoRender& r,
                  int64_t& evaluated, int64_t& matched, double& bad2_pixels) {
  cv::Mat disparity, visible, textured;
  bm.compute(r.left_grey, r.right_grey, disparity);
  disparity.setTo(kInvalidDisparity16, disparity < 0);
  sim::visible_in_right_mask(r.disparity_px16, visible);
  renderer.textured_mask(r, textured);
  const sim::DisparityScore s =
      sim::score_disparity(disparity, r.disparity_px16, visible & textured);
  evaluated += s.evaluated_pixels;
  matched += s.matched_pixels;
  bad2_pixels += s.bad2 * static_cast<double>(s.matched_pixels);
}

double process_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

int run_render(const RenderOptions& o) {
  if (o.threads > 0) cv::setNumThreads(o.threads);
  sim::SimParams params;
  params.seed = o.seed;
  params.realism = sim::parse_realism(o.realism);
  if (o.no_noise) params.camera.noise_sigma = 0.0;
  if (o.distortion) {
    params.camera.distortion_left = {-0.2, 0.05, 0.0008, -0.0005, 0.0};
    params.camera.distortion_right = {-0.18, 0.04, -0.0006, 0.0007, 0.0};
    params.camera.right_rotation_deg = {0.3, -0.4, 0.2};
  }
  sim::Simulator sim(sim::resolve_world(o.world), params);
  const auto poses = sim.random_free_poses(o.frames, o.seed);
  sim::StereoRenderer& renderer = sim.renderer();  // textures are generated here, not timed
  sim::StereoRender out;
  for (int i = 0; i < o.warmup; ++i)
    renderer.render(poses[static_cast<std::size_t>(i) % poses.size()], sim.people(), i, out);
  // Wall-clock time per pair, and the CPU time the process spent on it (all threads): on a
  // shared machine the latter shows the cost independently of other load.
  std::vector<double> ms, cpu_ms;
  int64_t evaluated = 0, matched = 0;
  double bad2_pixels = 0.0;
  const cv::Ptr<cv::StereoBM> bm = cv::StereoBM::create(192, 9);
  for (int i = 0; i < o.frames; ++i) {
    const double c0 = process_cpu_ms();
    const auto t0 = std::chrono::steady_clock::now();
    renderer.render(poses[static_cast<std::size_t>(i) % poses.size()], sim.people(),
                    int64_t{i} * 100'000'000, out);
    const auto t1 = std::chrono::steady_clock::now();
    cpu_ms.push_back(process_cpu_ms() - c0);
    ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    if (o.stereo_check) stereo_check(*bm, renderer, out, evaluated, matched, bad2_pixels);
  }
  std::sort(ms.begin(), ms.end());
  std::sort(cpu_ms.begin(), cpu_ms.end());
  auto pct = [&](double q) {
    return ms[std::min(ms.size() - 1, static_cast<std::size_t>(q * (ms.size() - 1) + 0.5))];
  };
  nlohmann::ordered_json j;
  j["bench"] = "render";
  j["world"] = sim.world().name;
  j["realism"] = sim::to_string(params.realism);
  j["width"] = params.camera.width_px;
  j["height"] = params.camera.height_px;
  j["outputs"] = "left+right BGR and grey, depth, disparity, object ids";
  j["noise_sigma"] = params.camera.noise_sigma;
  j["distortion"] = o.distortion;
  j["threads"] = cv::getNumThreads();
  j["frames"] = o.frames;
  j["median_ms"] = pct(0.5);
  j["p90_ms"] = pct(0.9);
  j["min_ms"] = ms.front();
  j["max_ms"] = ms.back();
  j["cpu_median_ms"] = cpu_ms[cpu_ms.size() / 2];
  j["goal_median_ms"] = 15.0;
  if (o.physics) {
    sim::Simulator fresh(sim.world(), params);
    j["physics_240s_wall_s"] = physics_seconds(fresh);
  }
  if (o.stereo_check) {
    j["stereobm_density"] = evaluated ? static_cast<double>(matched) / evaluated : 0.0;
    j["stereobm_bad2"] = matched ? bad2_pixels / matched : 0.0;
  }
  std::cout << j.dump() << std::endl;
  return 0;
}

}  // namespace

Runner add_render(CLI::App& root) {
  auto* cmd = root.add_subcommand(
      "render", "Simulator rendering speed: ms per VGA stereo pair with ground truth");
  auto o = std::make_shared<RenderOptions>();
  cmd->add_option("--world", o->world, "World file or built-in name (default: the default world)")
      ->capture_default_str();
  cmd->add_option("--frames", o->frames, "Timed pairs, count (poses spread over the world)")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  cmd->add_option("--warmup", o->warmup, "Untimed pairs first, count")
      ->check(CLI::Range(0, 1000))
      ->capture_default_str();
  cmd->add_option("--threads", o->threads, "OpenCV worker threads (0: OpenCV's default)")
      ->check(CLI::Range(0, 256))
      ->capture_default_str();
  cmd->add_option("--seed", o->seed, "Seed of the poses and the sensor noise")
      ->capture_default_str();
  cmd->add_flag("--distortion", o->distortion,
                "Render with lens distortion and a misaligned right camera (off by default)");
  cmd->add_flag("--no-noise", o->no_noise, "Render without sensor noise (off by default)");
  cmd->add_option("--realism", o->realism,
                  "Simulation profile: real (the robot's camera imperfections on top) or ideal")
      ->check(CLI::IsMember({"real", "ideal"}))
      ->capture_default_str();
  cmd->add_flag("--physics", o->physics,
                "Also time 240 s of simulated physics, 1 ms steps, sensors read at 10 Hz (off by "
                "default)");
  cmd->add_flag(
      "--stereo-check", o->stereo_check,
      "Also match each pair with OpenCV StereoBM (9x9, 192 disparities) and report its "
      "density and bad2 (> 2 px) on textured pixels visible in both images (off by default)");
  return [o] { return run_render(*o); };
}

}  // namespace svnav::bench
