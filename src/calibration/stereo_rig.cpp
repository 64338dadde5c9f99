#include "svnav/stereo_rig.hpp"

#include "svnav/error.hpp"

namespace svnav {

StereoRig StereoRig::ideal(cv::Size image_size, double focal_px, double baseline_m,
                           cv::Point2d c_px) {
  require(image_size.width > 0 && image_size.height > 0,
          "StereoRig::ideal: image size must be positive");
  require(focal_px > 0.0, "StereoRig::ideal: focal_px must be > 0");
  require(baseline_m > 0.0, "StereoRig::ideal: baseline_m must be > 0");
  if (c_px.x < 0.0 || c_px.y < 0.0) {
    c_px = {(image_size.width - 1) * 0.5, (image_size.height - 1) * 0.5};
  }
  StereoRig rig;
  rig.image_size = image_size;
  rig.K1 = (cv::Mat_<double>(3, 3) << focal_px, 0, c_px.x, 0, focal_px, c_px.y, 0, 0, 1);
  rig.K2 = rig.K1.clone();
  rig.D1 = cv::Mat::zeros(1, 5, CV_64F);
  rig.D2 = cv::Mat::zeros(1, 5, CV_64F);
  rig.R = cv::Mat::eye(3, 3, CV_64F);
  rig.T = (cv::Mat_<double>(3, 1) << -baseline_m, 0, 0);
  // E = [T]x R, F = K2^-T E K1^-1.
  const cv::Mat Tx = (cv::Mat_<double>(3, 3) << 0, 0, 0, 0, 0, baseline_m, 0, -baseline_m, 0);
  rig.E = Tx * rig.R;
  rig.F = rig.K2.inv().t() * rig.E * rig.K1.inv();
  rig.R1 = cv::Mat::eye(3, 3, CV_64F);
  rig.R2 = cv::Mat::eye(3, 3, CV_64F);
  rig.P1 = (cv::Mat_<double>(3, 4) << focal_px, 0, c_px.x, 0, 0, focal_px, c_px.y, 0, 0, 0, 1, 0);
  rig.P2 = rig.P1.clone();
  rig.P2.at<double>(0, 3) = -focal_px * baseline_m;
  // Q as cv::stereoRectify builds it, with Tx = -baseline and equal principal points.
  rig.Q = (cv::Mat_<double>(4, 4) << 1, 0, 0, -c_px.x, 0, 1, 0, -c_px.y, 0, 0, 0, focal_px, 0, 0,
           1.0 / baseline_m, 0);
  rig.baseline_m = baseline_m;
  rig.rectify = false;
  return rig;
}

}  // namespace svnav
