// svnav-drive internals shared by its source files (not part of the library API).
#pragma once

#include <opencv2/videoio.hpp>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "svnav/drive.hpp"

namespace svnav::drive_app {

/// Everything the command line sets.
struct Options {
  // modes
  bool sim = false;
  bool firmware_sim = false;
  std::string world;   ///< --sim / --firmware-sim argument ("" = default world)
  std::string camera;  ///< "L,R" webcam devices
  std::string calib;   ///< rig file (real cameras, replay)
  std::string serial;  ///< "A,B" serial ports
  std::string replay;  ///< "L,R" video files or image sequences
  double replay_fps = 30.0;
  bool dry_run = false;
  // run
  double duration_s = 240.0;
  std::string log_dir;
  std::string annotate_dir;
  std::string annotate_video;
  int annotate_every = 1;
  std::string summary_path;
  double status_period_s = 1.0;
  bool quiet = false;
  // simulation
  uint64_t seed = 1;
  double sim_frame_rate_hz = 10.0;
  std::string realism = "real";  ///< --realism: sim::parse_realism
  std::string latency;           ///< --latency: "" (profile default), none, measured or ms
  std::string calib_cache;       ///< --calib-cache ("" = sim::default_cache_dir())
  // robot
  int baud = 115200;
  DriveSessionParams session;
  std::vector<std::string> command_line;
};

/// Percentiles (nearest rank) of a sample, ms.
struct Percentiles {
  double p50 = 0, p90 = 0, p99 = 0, max = 0, mean = 0;
};
Percentiles percentiles(std::vector<double> values);

/// Writes `text` to `path` atomically (temporary name, then rename). Throws svnav::Error.
void write_file_atomic(const std::string& path, const std::string& text);

/// Per-frame annotation output (PNG files and/or a video).
class Annotator {
 public:
  Annotator(const std::string& dir, const std::string& video_path, int every, double fps);
  void add(const DriveSession& session, Perception& perception, const FrameResult& r);
  void close();
  int64_t written() const { return written_; }

 private:
  std::string dir_;
  std::string video_path_;
  int every_;
  double fps_;
  cv::VideoWriter video_;
  cv::Mat image_;
  int64_t count_ = 0;
  int64_t written_ = 0;
};

}  // namespace svnav::drive_app
