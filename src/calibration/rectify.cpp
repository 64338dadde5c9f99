// Rectifier (fixed-point remap maps), point rectification and vertical misalignment.
#include "svnav/rectify.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <cassert>
#include <cmath>
#include <string>

#include "svnav/error.hpp"

namespace svnav {
namespace {

std::string size_text(cv::Size s) {
  return std::to_string(s.width) + "x" + std::to_string(s.height);
}

void check_size(const cv::Mat& image, cv::Size expected, const char* which) {
  if (image.size() != expected)
    throw Error(std::string("Rectifier: ") + which + " image is " + size_text(image.size()) +
                ", the rig was calibrated for " + size_text(expected));
}

}  // namespace

Rectifier::Rectifier(const StereoRig& rig)
    : image_size_(rig.image_size), pass_through_(!rig.rectify) {
  rig.validate();
  if (pass_through_) return;
  cv::initUndistortRectifyMap(rig.K1, rig.D1, rig.R1, rig.P1, image_size_, CV_16SC2, map1_left_,
                              map2_left_);
  cv::initUndistortRectifyMap(rig.K2, rig.D2, rig.R2, rig.P2, image_size_, CV_16SC2, map1_right_,
                              map2_right_);
}

void Rectifier::rectify(const cv::Mat& left, const cv::Mat& right, cv::Mat& left_out,
                        cv::Mat& right_out) {
  check_size(left, image_size_, "left");
  check_size(right, image_size_, "right");
  assert(left.data != left_out.data && right.data != right_out.data &&
         "Rectifier::rectify: outputs must not alias the inputs");
  if (pass_through_) {
    left.copyTo(left_out);
    right.copyTo(right_out);
    return;
  }
  // remap calls create() on the output: a no-op when size and type are unchanged.
  cv::remap(left, left_out, map1_left_, map2_left_, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  cv::remap(right, right_out, map1_right_, map2_right_, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
}

void Rectifier::rectify(const StereoFrame& in, StereoFrame& out) {
  rectify(in.left, in.right, out.left, out.right);
  out.stamp_ns = in.stamp_ns;
  out.sequence = in.sequence;
}

void rectify_points(const StereoRig& rig, bool right_camera, const std::vector<cv::Point2f>& in,
                    std::vector<cv::Point2f>& out) {
  if (in.empty()) {
    out.clear();
    return;
  }
  if (right_camera)
    cv::undistortPoints(in, out, rig.K2, rig.D2, rig.R2, rig.P2);
  else
    cv::undistortPoints(in, out, rig.K1, rig.D1, rig.R1, rig.P1);
}

void to_rectifier_output(const StereoRig& rig, bool right_camera,
                         const std::vector<cv::Point2f>& in, std::vector<cv::Point2f>& out) {
  if (rig.rectify) {
    rectify_points(rig, right_camera, in, out);
  } else if (&out != &in) {
    out = in;
  }
}

void VerticalMisalignmentAccumulator::add(const std::vector<cv::Point2f>& left_px,
                                          const std::vector<cv::Point2f>& right_px) {
  assert(left_px.size() == right_px.size());
  for (size_t i = 0; i < left_px.size(); ++i) {
    const double d = static_cast<double>(left_px[i].y) - right_px[i].y;
    sum_ += d;
    sum_sq_ += d * d;
    max_abs_ = std::max(max_abs_, std::abs(d));
    ++n_;
  }
}

VerticalMisalignment VerticalMisalignmentAccumulator::result() const {
  VerticalMisalignment m;
  if (n_ == 0) return m;
  m.rms_px = std::sqrt(sum_sq_ / n_);
  m.mean_px = sum_ / n_;
  m.max_abs_px = max_abs_;
  m.points = n_;
  return m;
}

}  // namespace svnav
