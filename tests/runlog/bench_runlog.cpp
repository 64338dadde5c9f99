// Run log writer micro benchmark (not a test): VGA frames at a fixed rate, reports the time the
// control loop spends in append(), the background encode time and the bytes per frame.
//   bench_runlog [IMAGE] [RATE_HZ] [FRAMES] [png|raw]    (IMAGE "" = default)
// IMAGE defaults to the Aloe left image shipped by opencv-doc (a textured real scene).
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "svnav/runlog.hpp"

int main(int argc, char** argv) {
  using Clock = std::chrono::steady_clock;
  const std::string image_path =
      argc > 1 && argv[1][0] ? argv[1] : std::string(SVNAV_BENCH_DATA_DIR) + "/aloeL.jpg";
  const double rate_hz = argc > 2 ? std::stod(argv[2]) : 30.0;
  const int frames = argc > 3 ? std::stoi(argv[3]) : 150;
  const bool raw = argc > 4 && std::string(argv[4]) == "raw";

  cv::Mat left = cv::imread(image_path, cv::IMREAD_COLOR);
  if (left.empty()) {
    std::fprintf(stderr, "bench_runlog: cannot read %s\n", image_path.c_str());
    return 1;
  }
  cv::resize(left, left, {640, 480}, 0, 0, cv::INTER_AREA);
  cv::Mat grey;
  cv::cvtColor(left, grey, cv::COLOR_BGR2GRAY);
  svnav::FrameRecord f;
  grey.convertTo(f.disparity_px16, CV_16S, 4.0);  // a disparity-like 16-bit image
  f.disparity_px16.setTo(cv::Scalar(-32768), grey < 40);
  f.left = left;
  f.decision_name = "FORWARD";
  f.decision_reason = "no blob in band";

  const std::string dir = (std::filesystem::temp_directory_path() / "svnav_bench_runlog").string();
  std::filesystem::remove_all(dir);
  svnav::RunLogWriterParams params;
  if (raw) params.image_codec = svnav::ImageCodec::kRaw;
  std::vector<double> append_ms;
  svnav::RunLogWriterStats stats;
  {
    svnav::RunLogWriter writer(dir, svnav::Manifest{}, params);
    const auto period = std::chrono::duration<double>(1.0 / rate_hz);
    auto next = Clock::now();
    for (int i = 0; i < frames; ++i) {
      f.sequence = i;
      const auto t0 = Clock::now();
      writer.append(f);
      append_ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      next += std::chrono::duration_cast<Clock::duration>(period);
      std::this_thread::sleep_until(next);
    }
    writer.close();
    stats = writer.stats();
  }
  std::sort(append_ms.begin(), append_ms.end());
  std::printf(
      "{\"codec\": \"%s\", \"rate_hz\": %.1f, \"frames\": %d, \"written\": %lld, "
      "\"dropped\": %lld, \"append_ms_median\": %.3f, \"append_ms_max\": %.3f, "
      "\"encode_ms_mean\": %.2f, \"encode_ms_max\": %.2f, \"write_ms_max\": %.2f, "
      "\"bytes_per_frame\": %.0f}\n",
      raw ? "raw" : "png", rate_hz, frames, static_cast<long long>(stats.frames_written),
      static_cast<long long>(stats.frames_dropped), append_ms[append_ms.size() / 2],
      append_ms.back(), stats.encode_ms_mean, stats.encode_ms_max, stats.write_ms_max,
      static_cast<double>(stats.bytes_written) / std::max<int64_t>(1, stats.frames_written));
  std::filesystem::remove_all(dir);
  return 0;
}
