// Developer benchmark (not a test): per-frame cost of Segmenter::segment + NavigationPolicy::decide
// on a real VGA disparity map (OpenCV's Aloe pair matched with cv::StereoBM, so the map has real
// matching noise and holes) and on a synthetic map. One thread. Prints one JSON line.
//   cmake --build build --target bench_segment_decide &&
//   build/tests/navigation/bench_segment_decide
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <string>
#include <vector>

#include "svnav/navigation.hpp"
#include "svnav/segmenter.hpp"
#include "svnav/triangulation.hpp"

using namespace svnav;

namespace {

struct Timing {
  double median_ms;      // wall clock
  double p95_ms;         // wall clock
  double cpu_median_ms;  // this thread's CPU time: robust against other load on the machine
};

double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

template <typename F>
Timing time_it(int runs, F&& f) {
  std::vector<double> wall, cpu;
  wall.reserve(runs);
  cpu.reserve(runs);
  for (int i = 0; i < runs; ++i) {
    const double c0 = thread_cpu_ms();
    const auto t0 = std::chrono::steady_clock::now();
    f(i);
    const auto t1 = std::chrono::steady_clock::now();
    cpu.push_back(thread_cpu_ms() - c0);
    wall.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
  }
  std::sort(wall.begin(), wall.end());
  std::sort(cpu.begin(), cpu.end());
  return {wall[wall.size() / 2], wall[wall.size() * 95 / 100], cpu[cpu.size() / 2]};
}

}  // namespace

int main(int argc, char** argv) {
  const int runs = argc > 1 ? std::stoi(argv[1]) : 500;
  cv::setNumThreads(1);
  const std::string dir = SVNAV_OPENCV_DATA_DIR;
  cv::Mat left = cv::imread(dir + "/aloeL.jpg", cv::IMREAD_GRAYSCALE);
  cv::Mat right = cv::imread(dir + "/aloeR.jpg", cv::IMREAD_GRAYSCALE);
  if (left.empty() || right.empty()) {
    std::fprintf(stderr, "bench_segment_decide: cannot read aloeL/R.jpg in %s\n", dir.c_str());
    return 1;
  }
  cv::resize(left, left, {640, 480}, 0, 0, cv::INTER_AREA);
  cv::resize(right, right, {640, 480}, 0, 0, cv::INTER_AREA);
  auto bm = cv::StereoBM::create(128, 9);
  cv::Mat disparity;
  bm->compute(left, right, disparity);
  disparity.setTo(cv::Scalar(kInvalidDisparity16), disparity < 0);

  // A rig whose 0.20-0.40 m band covers the Aloe's nearest leaves: disparity 40..80 px.
  const double baseline = 0.063, focal = 80.0 * 0.20 / baseline;
  StereoRig rig = StereoRig::ideal({640, 480}, focal, baseline);
  // The Aloe is a plant on a table, not a floor scene: no floor rejection (with this short focal
  // length the default mount would see the floor in the band). The per-pixel bound costs the
  // same as the scalar band.
  SegmenterParams params;
  params.reject_floor = false;
  Segmenter segmenter(rig, params);
  NavigationPolicy policy;
  SensorSnapshot sensors;
  std::size_t blobs = 0;
  int rejected = 0;
  const Timing aloe = time_it(runs, [&](int i) {
    sensors.stamp_ns = static_cast<int64_t>(i) * 33000000;
    const auto& b = segmenter.segment(disparity);
    policy.decide(b, sensors);
    blobs = b.size();
    rejected = segmenter.rejected_components();
  });
  const int band_pixels = cv::countNonZero(segmenter.band_mask());
  const Timing decide_only = time_it(runs, [&](int i) {
    sensors.stamp_ns = static_cast<int64_t>(runs + i) * 33000000;
    policy.decide(segmenter.blobs(), sensors);
  });

  // Synthetic: far background, two obstacles, 2 % random speckle in the band.
  cv::Mat synthetic(480, 640, CV_16S, cv::Scalar(16 * 20));
  cv::RNG rng(1);
  const int in_band = segmenter.band_min_disparity_px16() + 100;
  for (int k = 0; k < 480 * 640 / 50; ++k) {
    synthetic.at<int16_t>(rng.uniform(0, 480), rng.uniform(0, 640)) = static_cast<int16_t>(in_band);
  }
  synthetic(cv::Rect(100, 150, 80, 120)).setTo(cv::Scalar(in_band));
  synthetic(cv::Rect(420, 200, 120, 90)).setTo(cv::Scalar(in_band + 200));
  std::size_t synthetic_blobs = 0;
  const Timing synth = time_it(runs, [&](int i) {
    sensors.stamp_ns = static_cast<int64_t>(2 * runs + i) * 33000000;
    const auto& b = segmenter.segment(synthetic);
    policy.decide(b, sensors);
    synthetic_blobs = b.size();
  });

  // Nothing in the band (the usual frame while driving): background beyond 0.40 m only.
  cv::Mat far(480, 640, CV_16S, cv::Scalar(16 * 20));
  const Timing empty = time_it(runs, [&](int i) {
    sensors.stamp_ns = static_cast<int64_t>(3 * runs + i) * 33000000;
    policy.decide(segmenter.segment(far), sensors);
  });

  std::printf(
      "{\"bench\":\"segment_decide\",\"runs\":%d,\"aloe_median_ms\":%.3f,\"aloe_p95_ms\":%.3f,"
      "\"aloe_cpu_median_ms\":%.3f,"
      "\"aloe_band_pixels\":%d,\"aloe_blobs\":%zu,\"aloe_rejected_components\":%d,"
      "\"decide_median_ms\":%.4f,\"synthetic_median_ms\":%.3f,\"synthetic_p95_ms\":%.3f,"
      "\"synthetic_cpu_median_ms\":%.3f,\"synthetic_blobs\":%zu,\"empty_median_ms\":%.3f}\n",
      runs, aloe.median_ms, aloe.p95_ms, aloe.cpu_median_ms, band_pixels, blobs, rejected,
      decide_only.median_ms, synth.median_ms, synth.p95_ms, synth.cpu_median_ms, synthetic_blobs,
      empty.median_ms);
  return 0;
}
