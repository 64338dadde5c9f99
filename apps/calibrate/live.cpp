// svnav-calibrate --camera / --video: live capture from two webcams (or two recordings). Ctrl-C or
// Enter calibrates with the pairs accepted so far; a second Ctrl-C aborts.
#include <poll.h>
#include <unistd.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/highgui.hpp>
#include <opencv2/imgproc.hpp>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <string>

#include "calibrate_app.hpp"
#include "calibrate_io.hpp"
#include "svnav/calibration.hpp"
#include "svnav/error.hpp"

namespace svnav::calibrate_app {
namespace {

// Set from the SIGINT handler (lock-free atomic: async-signal-safe).
std::atomic<bool> g_stop{false};
static_assert(std::atomic<bool>::is_always_lock_free);

void on_sigint(int) {
  g_stop.store(true);
}

void install_sigint() {
  struct sigaction sa {};
  sa.sa_handler = on_sigint;
  sa.sa_flags = SA_RESETHAND;  // a second Ctrl-C terminates as usual
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
}

// True once a line was typed on stdin (Enter); false at end of input or when nothing waits.
bool enter_pressed(bool& stdin_open) {
  if (!stdin_open) return false;
  pollfd p{STDIN_FILENO, POLLIN, 0};
  if (::poll(&p, 1, 0) <= 0 || !(p.revents & (POLLIN | POLLHUP))) return false;
  char buf[256];
  const ssize_t n = ::read(STDIN_FILENO, buf, sizeof buf);
  if (n <= 0) {
    stdin_open = false;  // closed or not a terminal: only Ctrl-C remains
    return false;
  }
  for (ssize_t i = 0; i < n; ++i)
    if (buf[i] == '\n') return true;
  return false;
}

std::string coverage_text(const Coverage& c) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "coverage x %.2f y %.2f size %.2f skew %.2f", c.x, c.y, c.size,
                c.skew);
  return buf;
}

void show(const StereoFrame& frame, const CalibrationCapture& capture, const CaptureEvent& ev,
          cv::Size board, cv::Mat& canvas) {
  const cv::Size s = frame.left.size();
  canvas.create(s.height, 2 * s.width, CV_8UC3);
  const cv::Mat* images[2] = {&frame.left, &frame.right};
  const StereoView& v = capture.last_detection();
  const std::vector<cv::Point2f>* corners[2] = {&v.left_px, &v.right_px};
  for (int i = 0; i < 2; ++i) {
    cv::Mat half = canvas.colRange(i * s.width, (i + 1) * s.width);
    if (images[i]->channels() == 1)
      cv::cvtColor(*images[i], half, cv::COLOR_GRAY2BGR);
    else
      images[i]->copyTo(half);
    if (!corners[i]->empty()) cv::drawChessboardCorners(half, board, *corners[i], true);
  }
  cv::putText(canvas, std::string(to_string(ev.verdict)) + " | " + coverage_text(ev.coverage),
              {8, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 255, 255), 1, cv::LINE_AA);
  cv::imshow("svnav-calibrate", canvas);
}

}  // namespace

int run_live(const Options& o) {
  // Qt aborts the process when it cannot reach a display: check before opening a window.
  if (o.show && std::getenv("DISPLAY") == nullptr && std::getenv("WAYLAND_DISPLAY") == nullptr)
    throw Error("--show needs a display (neither DISPLAY nor WAYLAND_DISPLAY is set)");
  std::unique_ptr<StereoSource> source;
  if (!o.camera.empty()) {
    const std::vector<std::string> devices =
        parse_pair(o.camera, "--camera",
                   "devices 'LEFT,RIGHT' (indices or paths, e.g. 0,1 or /dev/video0,/dev/video2)");
    source = open_webcam_pair(devices[0], devices[1], o.webcam);
  } else {
    const std::vector<std::string> files =
        parse_pair(o.video, "--video", "video files 'LEFT,RIGHT'");
    source = open_video_pair(files[0], files[1]);
  }
  CalibrationCapture capture(o.capture, o.save_dir);
  std::cout << "Capturing from " << source->description() << "\n"
            << "Show the " << o.board.inner_corners.width << "x" << o.board.inner_corners.height
            << " board to both cameras, still, at different places, distances and angles.\n"
            << "Accepted pairs go to " << o.save_dir << "/. Press Enter or Ctrl-C to calibrate "
            << "with the pairs so far.\n";
  install_sigint();
  bool stdin_open = true;
  std::atomic<bool> stop{false};
  int64_t last_status_ns = 0;
  cv::Mat canvas;
  // run_capture() owns the loop policy; the callback adds logging, Enter and the window.
  const CaptureEnd end =
      run_capture(*source, capture, stop, [&](const StereoFrame& frame, const CaptureEvent& ev) {
        if (ev.verdict == CaptureVerdict::kAccepted) {
          std::printf("accepted pair %d (frame %lld): x %.2f y %.2f size %.2f skew %.2f | %s\n",
                      ev.accepted, static_cast<long long>(ev.sequence), ev.params.x, ev.params.y,
                      ev.params.size, ev.params.skew, coverage_text(ev.coverage).c_str());
          std::fflush(stdout);
          last_status_ns = ev.stamp_ns;
        } else if (ev.stamp_ns - last_status_ns > 3'000'000'000LL) {
          std::printf("waiting: %s (%d accepted, %s)\n", to_string(ev.verdict), ev.accepted,
                      coverage_text(ev.coverage).c_str());
          std::fflush(stdout);
          last_status_ns = ev.stamp_ns;
        }
        if (o.show) {
          show(frame, capture, ev, o.board.inner_corners, canvas);
          const int key = cv::waitKey(1);
          if (key == 13 || key == 10 || key == 'c') stop.store(true);
        }
        if (enter_pressed(stdin_open) || g_stop.load()) stop.store(true);
      });
  std::signal(SIGINT, SIG_DFL);
  std::cout << (end == CaptureEnd::kDone            ? "Coverage complete"
                : end == CaptureEnd::kStopRequested ? "Calibration requested"
                                                    : "The stream ended")
            << " with " << capture.views().size() << " pairs; calibrating...\n";
  StereoCalibration calib = capture.calibrate(o.calib);
  const std::string first_left = o.save_dir + "/left_000.png";
  const std::string first_right = o.save_dir + "/right_000.png";
  finish_calibration(o, calib, first_left, first_right, &capture.views().front());
  std::cout << "Rerun from the saved pairs: svnav-calibrate --left '" << o.save_dir
            << "/left_*.png' --right '" << o.save_dir << "/right_*.png' --board "
            << o.board.inner_corners.width << "x" << o.board.inner_corners.height << " --square "
            << o.board.square_m << "\n";
  return 0;
}

}  // namespace svnav::calibrate_app
