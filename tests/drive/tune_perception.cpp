// Tuning tool (not a test): scores Perception's decision quality on rendered frames of a set of
// worlds for one set of parameters, so defaults can be chosen on tuning seeds before the test
// asserts them on other seeds. Usage:
//   tune_perception [key=value ...]
//   keys: worlds=office,corridor,...  seed=11  want=60  presmooth=F  prefilter=sobel|norm
//         prefilter_size=N  prefilter_cap=N  texture=N  uniqueness=N  lr=N  window=N  speckle=N
//         min_area=N  dilation=N  support=F  support_window=N  cell_valid=F  strips=N
//         min_fraction=F real_camera=0|1  verbose=0|1  dump=DIR (with verbose: PNGs of the printed
//         frames) latency=1 (Perception against cv::StereoBM instead of quality)
// Each world gets two lines: the whole decision (vision + sonars + cliff through the policy)
// and vision alone (decision_quality.hpp defines both); then the same two for all worlds.
#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "decision_quality.hpp"

using namespace svnav;

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

// Decision latency of Perception (rectify + match + segment + decide) against cv::StereoBM alone
// (same rectified grey pair, same disparities, window, texture, uniqueness, left-right and
// speckle settings), both on 1 thread, interleaved frame by frame in the same run so machine
// load hits both alike. Frames: `want` free poses of the world under the real camera.
int latency(const test::DqSetup& setup) {
  cv::setNumThreads(1);
  sim::SimParams sp = setup.sim;
  sp.seed = setup.seed;
  sp.realism = setup.real_camera ? sim::Realism::kReal : sim::Realism::kIdeal;
  sim::Simulator sim(sim::resolve_world(setup.world), sp);
  Perception perception(sim.rig(), setup.perception);
  cv::Ptr<cv::StereoBM> bm = make_opencv_stereo_bm(setup.perception.matcher);
  sim::StereoRender r;
  std::vector<StereoFrame> frames;
  for (const Pose2D& p : sim.random_free_poses(setup.want, setup.seed)) {
    sim.teleport(p);
    sim.render(r);
    StereoFrame f;
    r.left_bgr.copyTo(f.left);
    r.right_bgr.copyTo(f.right);
    frames.push_back(std::move(f));
  }
  std::vector<double> ours, opencv;
  cv::Mat bm_out, left, right;
  SensorSnapshot s;
  for (int round = 0; round < 3; ++round) {
    for (const StereoFrame& f : frames) {
      s.stamp_ns += 100'000'000;
      perception.process(f, s);
      ours.push_back(perception.timings().total_ms);
      perception.rectified_grey().left.copyTo(left);
      perception.rectified_grey().right.copyTo(right);
      const auto t0 = std::chrono::steady_clock::now();
      bm->compute(left, right, bm_out);
      opencv.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
  }
  const double a = median(ours), b = median(opencv);
  std::printf(
      "latency %s: %zu frames, Perception median %.2f ms, cv::StereoBM median %.2f ms, "
      "ratio %.3f (SIMD %s)\n",
      setup.world.c_str(), ours.size(), a, b, a / b, perception.matcher().simd_target().c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  test::DqSetup setup;
  std::vector<std::string> worlds = {"office",
                                     "corridor",
                                     "person",
                                     "ledge",
                                     SVNAV_DRIVE_WORLDS "/plain_room.yaml",
                                     SVNAV_DRIVE_WORLDS "/thin_legs.yaml"};
  setup.want = 60;
  setup.seed = 11;
  bool measure_latency = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto eq = a.find('=');
    if (eq == std::string::npos) {
      std::fprintf(stderr, "tune_perception: expected key=value, got '%s'\n", a.c_str());
      return 2;
    }
    const std::string k = a.substr(0, eq), v = a.substr(eq + 1);
    MatcherParams& m = setup.perception.matcher;
    SegmenterParams& sg = setup.perception.segmenter;
    if (k == "worlds") {
      worlds.clear();
      std::stringstream ss(v);
      std::string w;
      while (std::getline(ss, w, ',')) {
        worlds.push_back(w.find(".yaml") == std::string::npos && w.rfind("dev:", 0) == 0
                             ? std::string(SVNAV_DRIVE_WORLDS) + "/" + w.substr(4) + ".yaml"
                             : w);
      }
    } else if (k == "seed") {
      setup.seed = std::stoull(v);
    } else if (k == "want") {
      setup.want = std::stoi(v);
    } else if (k == "texture") {
      m.texture_threshold = std::stoi(v);
    } else if (k == "prefilter") {
      m.prefilter = v == "norm" ? Prefilter::kNormalizedResponse : Prefilter::kXSobel;
    } else if (k == "presmooth") {
      m.presmooth_sigma_px = std::stod(v);
    } else if (k == "prefilter_size") {
      m.prefilter_size = std::stoi(v);
    } else if (k == "prefilter_cap") {
      m.prefilter_cap = std::stoi(v);
    } else if (k == "uniqueness") {
      m.uniqueness_ratio = std::stoi(v);
    } else if (k == "lr") {
      m.lr_max_diff = std::stoi(v);
    } else if (k == "window") {
      m.window = std::stoi(v);
    } else if (k == "speckle") {
      m.speckle_window = std::stoi(v);
    } else if (k == "min_area") {
      sg.min_area_px = std::stoi(v);
    } else if (k == "dilation") {
      sg.dilation_size_px = std::stoi(v);
    } else if (k == "support") {
      sg.min_support = std::stod(v);
    } else if (k == "support_window") {
      sg.support_window_px = std::stoi(v);
    } else if (k == "cell_valid") {
      sg.coverage_min_valid = std::stod(v);
    } else if (k == "strips") {
      sg.coverage_strips = std::stoi(v);
    } else if (k == "min_fraction") {
      setup.perception.navigation.min_confident_fraction = std::stod(v);
    } else if (k == "real_camera") {
      setup.real_camera = v == "1";
    } else if (k == "latency") {
      measure_latency = v == "1";
    } else if (k == "dump") {
      setup.dump_dir = v;
    } else if (k == "verbose") {
      setup.verbose = v == "1";
    } else {
      std::fprintf(stderr, "tune_perception: unknown key '%s'\n", k.c_str());
      return 2;
    }
  }
  try {
    if (measure_latency) {
      for (const std::string& w : worlds) {
        setup.world = w;
        latency(setup);
      }
      return 0;
    }
    test::DqScore all;
    for (const std::string& w : worlds) {
      setup.world = w;
      const test::DqScore s = test::score_world(setup);
      const std::string name = w.substr(w.find_last_of('/') + 1);
      test::print_score(name.c_str(), s);
      all.add(s);
    }
    test::print_score("all", all);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tune_perception: %s\n", e.what());
    return 1;
  }
  return 0;
}
