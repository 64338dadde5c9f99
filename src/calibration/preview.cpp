// Rectified side-by-side preview with guide lines and the detected corners.
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <vector>

#include "svnav/calibration.hpp"
#include "svnav/error.hpp"
#include "svnav/rectify.hpp"

namespace svnav {

cv::Mat render_rectified_pair(const StereoRig& rig, const cv::Mat& left, const cv::Mat& right,
                              const StereoView* view, cv::Size inner_corners, int line_spacing_px) {
  require(line_spacing_px >= 2, "render_rectified_pair: line_spacing_px must be >= 2");
  Rectifier rectifier(rig);
  cv::Mat rl, rr;
  rectifier.rectify(left, right, rl, rr);
  const cv::Size s = rig.image_size;
  cv::Mat canvas(s.height, 2 * s.width, CV_8UC3);
  cv::Mat halves[2] = {canvas.colRange(0, s.width), canvas.colRange(s.width, 2 * s.width)};
  const cv::Mat* images[2] = {&rl, &rr};
  for (int i = 0; i < 2; ++i) {
    const cv::Mat& img = *images[i];
    cv::Mat bgr8;
    if (img.depth() != CV_8U)
      img.convertTo(bgr8, CV_8U);
    else
      bgr8 = img;
    if (bgr8.channels() == 1)
      cv::cvtColor(bgr8, halves[i], cv::COLOR_GRAY2BGR);
    else if (bgr8.channels() == 4)
      cv::cvtColor(bgr8, halves[i], cv::COLOR_BGRA2BGR);
    else
      bgr8.copyTo(halves[i]);
  }
  for (int y = line_spacing_px / 2; y < s.height; y += line_spacing_px)
    cv::line(canvas, {0, y}, {canvas.cols - 1, y}, cv::Scalar(0, 255, 0), 1, cv::LINE_8);
  if (view != nullptr && view->found()) {
    std::vector<cv::Point2f> pts[2];
    to_rectifier_output(rig, false, view->left_px, pts[0]);
    to_rectifier_output(rig, true, view->right_px, pts[1]);
    for (cv::Point2f& p : pts[1]) p.x += static_cast<float>(s.width);
    // Without the board layout the corners are drawn as one row.
    const cv::Size board = static_cast<size_t>(inner_corners.area()) == pts[0].size()
                               ? inner_corners
                               : cv::Size(static_cast<int>(pts[0].size()), 1);
    for (int i = 0; i < 2; ++i) cv::drawChessboardCorners(canvas, board, pts[i], true);
  }
  cv::line(canvas, {s.width, 0}, {s.width, s.height - 1}, cv::Scalar(255, 255, 255), 1);
  return canvas;
}

}  // namespace svnav
