// StereoSource implementations: UVC webcam pair (V4L2), video file pair, image sequence pair.
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "svnav/camera.hpp"
#include "svnav/error.hpp"

namespace svnav {
namespace {

int64_t steady_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// Frame number -> nanoseconds at `fps`, in integer arithmetic for integral rates.
int64_t frame_stamp_ns(int64_t sequence, double fps) {
  return static_cast<int64_t>(std::llround(static_cast<double>(sequence) * 1e9 / fps));
}

std::string size_text(cv::Size s) {
  return std::to_string(s.width) + "x" + std::to_string(s.height);
}

std::string fourcc_text(double fourcc) {
  const int v = static_cast<int>(fourcc);
  std::string s;
  for (int i = 0; i < 4; ++i) {
    const char c = static_cast<char>((v >> (8 * i)) & 0xff);
    s += (c >= 32 && c < 127) ? c : '?';
  }
  return s;
}

bool is_index(const std::string& device) {
  return !device.empty() && device.size() < 4 &&
         std::all_of(device.begin(), device.end(), [](unsigned char c) { return std::isdigit(c); });
}

class WebcamPairSource final : public StereoSource {
 public:
  WebcamPairSource(const std::string& left, const std::string& right, const WebcamParams& params)
      : names_{left, right} {
    params.validate();
    require(device_path(left) != device_path(right),
            "open_webcam_pair: left and right are the same device '" + device_path(left) + "'");
    for (int i = 0; i < 2; ++i) {
      open(cams_[i], names_[i], params);
      sizes_[i] = {static_cast<int>(cams_[i].get(cv::CAP_PROP_FRAME_WIDTH)),
                   static_cast<int>(cams_[i].get(cv::CAP_PROP_FRAME_HEIGHT))};
      formats_[i] = fourcc_text(cams_[i].get(cv::CAP_PROP_FOURCC));
    }
    require(sizes_[0] == sizes_[1], "open_webcam_pair: camera '" + names_[0] + "' delivers " +
                                        size_text(sizes_[0]) + " but '" + names_[1] +
                                        "' delivers " + size_text(sizes_[1]));
    fps_ = params.fps;
  }

  bool read(StereoFrame& frame) override {
    const int64_t t0 = steady_now_ns();
    if (!cams_[0].grab()) throw Error("camera '" + names_[0] + "': grab failed (unplugged?)");
    const int64_t t1 = steady_now_ns();
    if (!cams_[1].grab()) throw Error("camera '" + names_[1] + "': grab failed (unplugged?)");
    const int64_t t2 = steady_now_ns();
    if (!cams_[0].retrieve(frame.left) || frame.left.empty())
      throw Error("camera '" + names_[0] + "': cannot decode the frame");
    if (!cams_[1].retrieve(frame.right) || frame.right.empty())
      throw Error("camera '" + names_[1] + "': cannot decode the frame");
    if (frame.left.size() != sizes_[0] || frame.right.size() != sizes_[0])
      throw Error("open_webcam_pair: frame size changed to " + size_text(frame.left.size()) +
                  " / " + size_text(frame.right.size()));
    // Each grab returns once its frame is dequeued; the midpoint of the two dequeues is the
    // best common estimate without driver timestamps.
    frame.stamp_ns = t0 + ((t1 - t0) + (t2 - t0)) / 4;
    frame.sequence = sequence_++;
    return true;
  }

  cv::Size image_size() const override { return sizes_[0]; }

  std::string description() const override {
    return "webcams '" + names_[0] + "' (" + formats_[0] + ") + '" + names_[1] + "' (" +
           formats_[1] + "), " + size_text(sizes_[0]) + " @ " +
           std::to_string(static_cast<int>(fps_)) + " Hz requested";
  }

 private:
  // V4L2 index N is /dev/videoN.
  static std::string device_path(const std::string& device) {
    return is_index(device) ? "/dev/video" + std::to_string(std::stoi(device)) : device;
  }

  static void open(cv::VideoCapture& cap, const std::string& device, const WebcamParams& params) {
    const std::string path = device_path(device);
    std::error_code ec;
    if (!std::filesystem::exists(path, ec))
      throw Error("camera '" + device + "': no such device" +
                  (path != device ? " (" + path + ")" : std::string()));
    if (!cap.open(path, cv::CAP_V4L2) || !cap.isOpened())
      throw Error("camera '" + device + "': cannot open it with V4L2 (not a camera, or busy)");
    // V4L2 applies settings in this order: format, then size, then rate.
    if (params.prefer_mjpg)
      cap.set(cv::CAP_PROP_FOURCC, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'));
    cap.set(cv::CAP_PROP_FRAME_WIDTH, params.size.width);
    cap.set(cv::CAP_PROP_FRAME_HEIGHT, params.size.height);
    cap.set(cv::CAP_PROP_FPS, params.fps);
    cap.set(cv::CAP_PROP_BUFFERSIZE, params.buffer_frames);
  }

  std::string names_[2];
  cv::VideoCapture cams_[2];
  cv::Size sizes_[2];
  std::string formats_[2];
  double fps_ = 0.0;
  int64_t sequence_ = 0;
};

class VideoPairSource final : public StereoSource {
 public:
  VideoPairSource(const std::string& left, const std::string& right) : names_{left, right} {
    cv::Size sizes[2];
    for (int i = 0; i < 2; ++i) {
      std::error_code ec;
      if (!std::filesystem::is_regular_file(names_[i], ec))
        throw Error("video '" + names_[i] + "': no such file");
      if (!caps_[i].open(names_[i]) || !caps_[i].isOpened())
        throw Error("video '" + names_[i] + "': cannot open it (not a video OpenCV can decode)");
      sizes[i] = {static_cast<int>(caps_[i].get(cv::CAP_PROP_FRAME_WIDTH)),
                  static_cast<int>(caps_[i].get(cv::CAP_PROP_FRAME_HEIGHT))};
    }
    require(sizes[0] == sizes[1], "open_video_pair: '" + names_[0] + "' is " + size_text(sizes[0]) +
                                      " but '" + names_[1] + "' is " + size_text(sizes[1]));
    size_ = sizes[0];
    fps_ = caps_[0].get(cv::CAP_PROP_FPS);
    if (!(fps_ > 0.0 && fps_ < 1000.0)) fps_ = 30.0;
  }

  bool read(StereoFrame& frame) override {
    if (!caps_[0].read(frame.left) || frame.left.empty()) return false;
    if (!caps_[1].read(frame.right) || frame.right.empty()) return false;
    if (frame.left.size() != size_ || frame.right.size() != size_)
      throw Error("open_video_pair: frame " + std::to_string(sequence_) + " is " +
                  size_text(frame.left.size()) + " / " + size_text(frame.right.size()) +
                  ", expected " + size_text(size_));
    frame.stamp_ns = frame_stamp_ns(sequence_, fps_);
    frame.sequence = sequence_++;
    return true;
  }

  cv::Size image_size() const override { return size_; }

  std::string description() const override {
    return "videos '" + names_[0] + "' + '" + names_[1] + "', " + size_text(size_);
  }

 private:
  std::string names_[2];
  cv::VideoCapture caps_[2];
  cv::Size size_;
  double fps_ = 30.0;
  int64_t sequence_ = 0;
};

class ImageSequencePairSource final : public StereoSource {
 public:
  ImageSequencePairSource(const std::string& left, const std::string& right, double fps)
      : specs_{left, right}, fps_(fps) {
    require(fps > 0.0 && std::isfinite(fps),
            "open_image_sequence_pair: fps must be > 0, got " + std::to_string(fps));
    paths_[0] = expand_image_paths(left);
    paths_[1] = expand_image_paths(right);
    require(paths_[0].size() == paths_[1].size(),
            "open_image_sequence_pair: " + std::to_string(paths_[0].size()) + " left images ('" +
                left + "') but " + std::to_string(paths_[1].size()) + " right images ('" + right +
                "')");
    // The first pair fixes the size (and checks that the sequence is readable at all).
    load(0, first_);
    size_ = first_.left.size();
  }

  bool read(StereoFrame& frame) override {
    if (next_ >= paths_[0].size()) return false;
    const size_t i = next_++;  // a pair that fails to load is skipped by the next read
    if (i == 0) {
      first_.left.copyTo(frame.left);
      first_.right.copyTo(frame.right);
      first_ = StereoFrame{};  // release: it is only needed once
    } else {
      load(i, frame);
    }
    frame.stamp_ns = frame_stamp_ns(static_cast<int64_t>(i), fps_);
    frame.sequence = static_cast<int64_t>(i);
    return true;
  }

  cv::Size image_size() const override { return size_; }

  std::string description() const override {
    return "image sequences '" + specs_[0] + "' + '" + specs_[1] + "' (" +
           std::to_string(paths_[0].size()) + " pairs), " + size_text(size_);
  }

 private:
  void load(size_t i, StereoFrame& frame) const {
    // imread allocates per image; decoding dominates, so a copy into reused buffers would
    // only add work.
    frame.left = read_image(paths_[0][i]);
    frame.right = read_image(paths_[1][i]);
    if (frame.left.size() != frame.right.size() || (!size_.empty() && frame.left.size() != size_))
      throw Error("image sequence pair " + std::to_string(i) + ": '" + paths_[0][i] + "' is " +
                  size_text(frame.left.size()) + ", '" + paths_[1][i] + "' is " +
                  size_text(frame.right.size()) +
                  (size_.empty() ? std::string() : ", expected " + size_text(size_)));
    if (frame.left.channels() != frame.right.channels()) {
      cv::Mat& grey = frame.left.channels() == 1 ? frame.left : frame.right;
      cv::cvtColor(grey, grey, cv::COLOR_GRAY2BGR);
    }
  }

  static cv::Mat read_image(const std::string& path) {
    cv::Mat m = cv::imread(path, cv::IMREAD_ANYCOLOR);
    if (m.empty()) throw Error("image '" + path + "': cannot read it (missing or not an image)");
    if (m.depth() != CV_8U) m.convertTo(m, CV_8U, m.depth() == CV_16U ? 1.0 / 256.0 : 1.0);
    return m;
  }

  std::string specs_[2];
  double fps_;
  std::vector<std::string> paths_[2];
  StereoFrame first_;
  cv::Size size_;
  size_t next_ = 0;
};

}  // namespace

void WebcamParams::validate() const {
  require(size.width >= 16 && size.height >= 16,
          "WebcamParams.size must be at least 16x16, got " + size_text(size));
  require(fps > 0.0 && fps <= 240.0,
          "WebcamParams.fps must be in (0, 240], got " + std::to_string(fps));
  require(buffer_frames >= 1 && buffer_frames <= 10,
          "WebcamParams.buffer_frames must be in 1..10, got " + std::to_string(buffer_frames));
}

std::unique_ptr<StereoSource> open_webcam_pair(const std::string& left_device,
                                               const std::string& right_device,
                                               const WebcamParams& params) {
  return std::make_unique<WebcamPairSource>(left_device, right_device, params);
}

std::unique_ptr<StereoSource> open_video_pair(const std::string& left_path,
                                              const std::string& right_path) {
  return std::make_unique<VideoPairSource>(left_path, right_path);
}

std::unique_ptr<StereoSource> open_image_sequence_pair(const std::string& left_spec,
                                                       const std::string& right_spec, double fps) {
  return std::make_unique<ImageSequencePairSource>(left_spec, right_spec, fps);
}

}  // namespace svnav
