// Live capture logic: which stereo pairs to keep for a calibration, and saving them.
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <system_error>
#include <utility>

#include "svnav/calibration.hpp"
#include "svnav/error.hpp"

namespace fs = std::filesystem;

namespace svnav {
namespace {

ChessboardParams with_fast_check(ChessboardParams p) {
  p.fast_check = true;  // most live frames show no board: reject them quickly
  return p;
}

double mean_motion_px(const std::vector<cv::Point2f>& a, const std::vector<cv::Point2f>& b) {
  double sum = 0.0;
  for (size_t i = 0; i < a.size(); ++i) sum += cv::norm(a[i] - b[i]);
  return sum / static_cast<double>(a.size());
}

// Writes through a temporary name and renames, so a crash never leaves a truncated image
// under the final name.
void write_image(const std::string& path, const cv::Mat& image) {
  const fs::path final_path(path);
  const fs::path tmp = final_path.parent_path() /
                       (final_path.stem().string() + ".partial" + final_path.extension().string());
  bool ok = false;
  try {
    ok = cv::imwrite(tmp.string(), image);
  } catch (const cv::Exception&) {
    ok = false;
  }
  std::error_code ec;
  if (ok) fs::rename(tmp, final_path, ec);
  if (!ok || ec) {
    fs::remove(tmp, ec);
    throw Error("'" + path + "': cannot write the captured image");
  }
}

}  // namespace

void CaptureParams::validate() const {
  board.validate();
  require(min_view_distance > 0.0,
          "CaptureParams.min_view_distance must be > 0, got " + std::to_string(min_view_distance));
  require(std::isfinite(max_board_motion_px), "CaptureParams.max_board_motion_px must be finite");
  require(min_pairs >= 3, "CaptureParams.min_pairs must be >= 3, got " + std::to_string(min_pairs));
  require(max_pairs >= min_pairs, "CaptureParams.max_pairs must be >= min_pairs (" +
                                      std::to_string(min_pairs) + "), got " +
                                      std::to_string(max_pairs));
  coverage_ranges.validate();
}

const char* to_string(CaptureVerdict verdict) {
  switch (verdict) {
    case CaptureVerdict::kAccepted:
      return "accepted";
    case CaptureVerdict::kNoBoard:
      return "no board";
    case CaptureVerdict::kNoBoardLeft:
      return "no board in the left image";
    case CaptureVerdict::kNoBoardRight:
      return "no board in the right image";
    case CaptureVerdict::kBoardMoving:
      return "board moving";
    case CaptureVerdict::kNoNewCoverage:
      return "too close to an accepted view";
    case CaptureVerdict::kWrongSize:
      return "image size differs";
  }
  return "unknown";
}

CalibrationCapture::CalibrationCapture(const CaptureParams& params, std::string save_dir)
    : params_(params), save_dir_(std::move(save_dir)), detector_(with_fast_check(params.board)) {
  params_.validate();
  if (!save_dir_.empty()) {
    std::error_code ec;
    fs::create_directories(save_dir_, ec);
    if (ec || !fs::is_directory(save_dir_))
      throw Error("'" + save_dir_ + "': cannot create the folder for captured pairs" +
                  (ec ? " (" + ec.message() + ")" : std::string()));
  }
}

CaptureEvent CalibrationCapture::offer(const StereoFrame& frame) {
  CaptureEvent ev;
  ev.sequence = frame.sequence;
  ev.stamp_ns = frame.stamp_ns;
  ev.accepted = static_cast<int>(views_.size());
  ev.coverage = coverage();
  if (frame.left.empty() || frame.left.size() != frame.right.size() ||
      (!image_size_.empty() && frame.left.size() != image_size_)) {
    ev.verdict = CaptureVerdict::kWrongSize;
    return ev;
  }
  image_size_ = frame.left.size();

  detect_stereo_view(detector_, frame.left, frame.right, current_);
  // Motion is measured on the left board between consecutive frames.
  const bool had_previous = previous_left_px_.size() == current_.left_px.size();
  const double motion = had_previous && !current_.left_px.empty()
                            ? mean_motion_px(current_.left_px, previous_left_px_)
                            : 0.0;
  previous_left_px_ = current_.left_px;

  if (!current_.found()) {
    ev.verdict =
        current_.left_px.empty()
            ? (current_.right_px.empty() ? CaptureVerdict::kNoBoard : CaptureVerdict::kNoBoardLeft)
            : CaptureVerdict::kNoBoardRight;
    return ev;
  }
  ev.params = view_params(current_.left_px, params_.board.inner_corners, image_size_);
  for (const ViewParams& p : view_params_) {
    if (view_distance(p, ev.params) <= params_.min_view_distance) {
      ev.verdict = CaptureVerdict::kNoNewCoverage;
      return ev;
    }
  }
  if (params_.max_board_motion_px > 0.0 &&
      (!had_previous || motion > params_.max_board_motion_px)) {
    ev.verdict = CaptureVerdict::kBoardMoving;  // no previous detection: motion unknown
    return ev;
  }

  char index[16];
  std::snprintf(index, sizeof index, "%03d", static_cast<int>(views_.size()));
  current_.name = "frame " + std::to_string(frame.sequence);
  if (!save_dir_.empty()) {
    ev.saved_left = (fs::path(save_dir_) / ("left_" + std::string(index) + ".png")).string();
    ev.saved_right = (fs::path(save_dir_) / ("right_" + std::string(index) + ".png")).string();
    write_image(ev.saved_left, frame.left);
    write_image(ev.saved_right, frame.right);
    current_.name = fs::path(ev.saved_left).filename().string() + " / " +
                    fs::path(ev.saved_right).filename().string();
  }
  views_.push_back(current_);
  view_params_.push_back(ev.params);
  ev.verdict = CaptureVerdict::kAccepted;
  ev.accepted = static_cast<int>(views_.size());
  ev.coverage = coverage();
  return ev;
}

Coverage CalibrationCapture::coverage() const {
  return svnav::coverage(view_params_, params_.coverage_ranges);
}

bool CalibrationCapture::done() const {
  const int n = static_cast<int>(views_.size());
  return n >= params_.max_pairs || (n >= params_.min_pairs && coverage().complete());
}

StereoCalibration CalibrationCapture::calibrate(const CalibrationParams& params) const {
  require(views_.size() >= 3, "only " + std::to_string(views_.size()) +
                                  " pair(s) were accepted; at least 3 are needed: show the whole "
                                  "board to both cameras, still, at different places and angles");
  return calibrate_stereo(views_, image_size_, params_.board, params);
}

CaptureEnd run_capture(StereoSource& source, CalibrationCapture& capture,
                       const std::atomic<bool>& stop, const CaptureCallback& on_event) {
  StereoFrame frame;
  while (true) {
    if (stop.load()) return CaptureEnd::kStopRequested;
    if (!source.read(frame)) return CaptureEnd::kSourceEnded;
    const CaptureEvent ev = capture.offer(frame);
    if (on_event) on_event(frame, ev);
    if (capture.done()) return CaptureEnd::kDone;
  }
}

}  // namespace svnav
