// svnav-drive outputs: latency percentiles, atomic file writes, annotated frames.
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numeric>

#include "drive_app.hpp"
#include "svnav/error.hpp"

namespace svnav::drive_app {

Percentiles percentiles(std::vector<double> v) {
  Percentiles p;
  if (v.empty()) return p;
  std::sort(v.begin(), v.end());
  const auto rank = [&](double q) {
    const std::size_t i = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())));
    return v[std::min(v.size() - 1, i == 0 ? 0 : i - 1)];
  };
  p.p50 = rank(0.50);
  p.p90 = rank(0.90);
  p.p99 = rank(0.99);
  p.max = v.back();
  p.mean = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
  return p;
}

void write_file_atomic(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    require(static_cast<bool>(f), "cannot write " + tmp + ": " + std::strerror(errno));
    f << text;
    f.flush();
    require(static_cast<bool>(f), "cannot write " + tmp + ": " + std::strerror(errno));
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  require(!ec, "cannot rename " + tmp + " to " + path + ": " + ec.message());
}

Annotator::Annotator(const std::string& dir, const std::string& video_path, int every, double fps)
    : dir_(dir), video_path_(video_path), every_(every), fps_(fps) {
  if (!dir_.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(dir_, ec);
    require(!ec, "--annotate: cannot create " + dir_ + ": " + ec.message());
  }
}

void Annotator::add(const DriveSession& session, Perception& perception, const FrameResult& r) {
  (void)session;
  if (count_++ % every_ != 0) return;
  annotate_frame(
      perception.disparity_px16(), perception.segmenter().band_mask(), perception.blobs(),
      perception.segmenter().split_column_px(), r.decision,
      perception.params().matcher.min_disparity + perception.params().matcher.num_disparities,
      image_);
  if (!dir_.empty()) {
    char name[64];
    std::snprintf(name, sizeof name, "/frame_%06lld.png", static_cast<long long>(r.sequence));
    require(cv::imwrite(dir_ + name, image_), "--annotate: cannot write " + dir_ + name);
  }
  if (!video_path_.empty()) {
    if (!video_.isOpened()) {
      video_.open(video_path_, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps_ / every_,
                  image_.size());
      require(video_.isOpened(), "--annotate-video: cannot write " + video_path_ +
                                     " (use an .avi name; needs OpenCV's video backend)");
    }
    video_.write(image_);
  }
  ++written_;
}

void Annotator::close() {
  if (video_.isOpened()) video_.release();
}

}  // namespace svnav::drive_app
