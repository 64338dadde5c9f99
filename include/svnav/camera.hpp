// Stereo image sources: the interface svnav-drive reads frames through.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <string>

namespace svnav {

/// One stereo pair. Buffers are reused by StereoSource::read (no reallocation when the size
/// does not change).
struct StereoFrame {
  cv::Mat left;          ///< left image, CV_8UC3 (BGR) or CV_8UC1
  cv::Mat right;         ///< right image, same size and type as left
  int64_t stamp_ns = 0;  ///< capture time in nanoseconds (steady clock, or simulated time)
  int64_t sequence = 0;  ///< frame counter from the source, starting at 0
};

/// A source of stereo pairs: webcams, video files, image sequences or the simulator.
class StereoSource {
 public:
  virtual ~StereoSource() = default;
  /// Reads the next pair into `frame`. Returns false at the end of a finite stream; throws
  /// svnav::Error when the device or file fails.
  virtual bool read(StereoFrame& frame) = 0;
  /// Size of the images this source delivers.
  virtual cv::Size image_size() const = 0;
  /// Human-readable description (device paths, file names) for logs.
  virtual std::string description() const = 0;
};

}  // namespace svnav
