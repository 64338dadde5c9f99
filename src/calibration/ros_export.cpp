// ROS camera_info YAML export (the format camera_calibration_parsers reads and writes).
#include <cstdio>
#include <string>

#include "svnav/calibration.hpp"
#include "svnav/error.hpp"

namespace svnav {
namespace {

// ROS's own writer prints matrices as {rows, cols, data: [...]} blocks; written by hand because
// cv::FileStorage adds "%YAML:1.0" and "!!opencv-matrix" tags the ROS parser rejects.
std::string matrix_block(const char* name, const cv::Mat& m) {
  std::string s = std::string(name) + ":\n  rows: " + std::to_string(m.rows) +
                  "\n  cols: " + std::to_string(m.cols) + "\n  data: [";
  char buf[40];
  for (int r = 0; r < m.rows; ++r) {
    for (int c = 0; c < m.cols; ++c) {
      std::snprintf(buf, sizeof buf, "%s%.17g", (r || c) ? ", " : "", m.at<double>(r, c));
      s += buf;
    }
  }
  return s + "]\n";
}

}  // namespace

std::string ros_camera_info_yaml(const StereoRig& rig, bool right_camera,
                                 const std::string& camera_name) {
  rig.validate();
  require(!camera_name.empty() && camera_name.find_first_of("\n\"'") == std::string::npos,
          "ros_camera_info_yaml: camera_name must be non-empty, without quotes or newlines");
  const cv::Mat& D_in = right_camera ? rig.D2 : rig.D1;
  cv::Mat D;
  std::string model;
  if (D_in.cols <= 5) {
    model = "plumb_bob";
    D = cv::Mat::zeros(1, 5, CV_64F);
    D_in.copyTo(D.colRange(0, D_in.cols));
  } else if (D_in.cols == 8) {
    model = "rational_polynomial";
    D = D_in;
  } else {
    throw Error("ros_camera_info_yaml: " + std::to_string(D_in.cols) +
                " distortion coefficients have no ROS distortion model (5 or 8 do)");
  }
  std::string s;
  s += "image_width: " + std::to_string(rig.image_size.width) + "\n";
  s += "image_height: " + std::to_string(rig.image_size.height) + "\n";
  s += "camera_name: " + camera_name + "\n";
  s += matrix_block("camera_matrix", right_camera ? rig.K2 : rig.K1);
  s += "distortion_model: " + model + "\n";
  s += matrix_block("distortion_coefficients", D);
  s += matrix_block("rectification_matrix", right_camera ? rig.R2 : rig.R1);
  // OpenCV's P2(0,3) is already ROS's Tx = -fx' * baseline.
  s += matrix_block("projection_matrix", right_camera ? rig.P2 : rig.P1);
  return s;
}

}  // namespace svnav
