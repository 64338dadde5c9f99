// Shared helpers of the calibration tests.
#pragma once

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "svnav/calibration.hpp"

namespace svnav::test {

/// The 13 chessboard pairs OpenCV lists in stereo_calib.xml (left01..14 without 10).
inline std::vector<int> opencv_pair_ids() {
  return {1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14};
}

inline std::string opencv_image(const char* side, int id) {
  char name[32];
  std::snprintf(name, sizeof name, "%s%02d.jpg", side, id);
  return std::string(SVNAV_OPENCV_DATA_DIR) + "/" + name;
}

inline std::vector<std::string> opencv_images(const char* side) {
  std::vector<std::string> out;
  for (int id : opencv_pair_ids()) out.push_back(opencv_image(side, id));
  return out;
}

/// A fresh, empty folder under the build tree for one test.
inline std::string fresh_dir(const std::string& name) {
  const std::filesystem::path p = std::filesystem::path(SVNAV_BINARY_DIR) / "tests" / "tmp" / name;
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p.string();
}

/// The whole content of a text file ("" when it cannot be read).
inline std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Detection of the 13 OpenCV pairs with the default 9x6 board (computed once per process: each
/// test case runs in its own process, its sections share it).
inline const DetectedViews& opencv_views() {
  static const DetectedViews views =
      detect_stereo_views(opencv_images("left"), opencv_images("right"), ChessboardParams{});
  return views;
}

/// Calibration of opencv_views() with default parameters (computed once per process).
inline const StereoCalibration& opencv_calibration() {
  static const StereoCalibration calibration = calibrate_stereo(
      opencv_views().views, opencv_views().image_size, ChessboardParams{}, CalibrationParams{});
  return calibration;
}

}  // namespace svnav::test
