// Stereo image sources: the interface svnav-drive reads frames through, and its
// implementations for two UVC webcams, a pair of video files and two image sequences (the
// simulator's source lives in svnav::sim).
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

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

/// Capture settings of a webcam pair.
struct WebcamParams {
  /// Requested frame size, px (both cameras); each side >= 16. The driver may pick another
  /// size: the source reports what it got and requires both cameras to agree.
  cv::Size size{640, 480};
  /// Requested frame rate, Hz; in (0, 240].
  double fps = 30.0;
  /// Ask for MJPG when the camera offers it: two uncompressed VGA streams at 30 Hz do not fit
  /// one USB 2.0 bus. When refused, the driver's format is used.
  bool prefer_mjpg = true;
  /// Driver-side buffers (V4L2 CAP_PROP_BUFFERSIZE); 1 keeps frames fresh; in 1..10.
  int buffer_frames = 1;

  /// Throws Error naming the first field that breaks its rule.
  void validate() const;
};

/// Two UVC webcams through cv::VideoCapture's V4L2 backend. A device is an index ("0", meaning
/// /dev/video0) or a path ("/dev/video2"). Each read() grabs both cameras before retrieving
/// either (so the two exposures are as close as the driver allows); stamp_ns is the
/// steady-clock midpoint of the two grabs. Throws Error when a device does not exist or cannot
/// be opened, both name the same device, the two deliver different sizes, or (in read) a grab
/// fails.
std::unique_ptr<StereoSource> open_webcam_pair(const std::string& left_device,
                                               const std::string& right_device,
                                               const WebcamParams& params = {});

/// Two video files read frame by frame (any container/codec OpenCV's backends decode).
/// stamp_ns = sequence / fps of the left file (30 Hz when unknown); the stream ends with the
/// shorter file. Throws Error when a file cannot be opened or the frame sizes differ.
std::unique_ptr<StereoSource> open_video_pair(const std::string& left_path,
                                              const std::string& right_path);

/// Two image sequences, each given as expand_image_paths accepts (glob, printf-style pattern,
/// directory or list file). stamp_ns = sequence / fps. Throws Error when a sequence is empty,
/// the counts differ, fps <= 0, or (in read) an image is unreadable or its size differs (that
/// pair is skipped: the next read() continues with the following one).
/// Images are decoded as 8-bit grey or BGR; a grey image paired with a colour one is
/// converted to BGR.
std::unique_ptr<StereoSource> open_image_sequence_pair(const std::string& left_spec,
                                                       const std::string& right_spec,
                                                       double fps = 30.0);

/// Expands an image set specification into file paths:
///  - a directory: every image file in it (jpg, jpeg, png, bmp, tif, tiff, pgm, ppm, pnm, webp);
///  - a glob ("dir/left*.jpg", wildcards * ? [...] in any component);
///  - a printf-style pattern with one integer conversion ("dir/left%02d.jpg"): every existing
///    file whose name matches, in numeric order, gaps allowed;
///  - a list file (a file that is not an image): one path per line, relative paths taken
///    relative to the list file's folder, blank lines and lines starting with # ignored;
///  - an image file: itself.
/// Globs and directories are sorted in natural order (left2 before left10). Throws Error when
/// nothing matches or a listed file does not exist.
std::vector<std::string> expand_image_paths(const std::string& spec);

}  // namespace svnav
