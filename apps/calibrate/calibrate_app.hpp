// svnav-calibrate: options and the modes (app-only).
#pragma once

#include <chrono>
#include <string>
#include <vector>

#include "svnav/calibration.hpp"

namespace svnav::calibrate_app {

/// Everything the command line sets, already converted to library parameters.
struct Options {
  std::vector<std::string> left, right;  ///< image set specifications (file and check modes)
  std::string camera;                    ///< "L,R" devices (live mode)
  std::string video;                     ///< "L,R" video files (live mode on recordings)
  std::string check;                     ///< rig to evaluate (check mode)
  std::string output = "rig.yaml";
  std::string report, ros_dir, ros_name = "stereo", preview;
  std::string save_dir = "calibration_pairs";
  bool show = false;
  ChessboardParams board;
  CalibrationParams calib;
  CaptureParams capture;
  WebcamParams webcam;
  double mount_height_m = 0.20, mount_tilt_deg = 0.0, mount_forward_m = 0.10, mount_left_m = 0.0;
  std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
};

/// Seconds since the run started.
double elapsed_s(const Options& o);

/// Prints the summary and writes rig, report, ROS files and preview (from the images at
/// preview_left/preview_right with `view`'s corners, when a preview is requested).
void finish_calibration(const Options& o, StereoCalibration& calib, const std::string& preview_left,
                        const std::string& preview_right, const StereoView* view);

/// --make-board: writes a printable PNG of o.board at `dpi`. Returns the exit code.
int write_board(const Options& o, const std::string& path, double dpi);

/// Live mode (--camera, or --video for recordings): capture, then finish_calibration. Returns
/// the exit code.
int run_live(const Options& o);

}  // namespace svnav::calibrate_app
