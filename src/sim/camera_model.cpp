#include "svnav/sim/camera_model.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include <cmath>

#include "svnav/error.hpp"
#include "util.hpp"

namespace svnav::sim {

using detail::fmt;

void SimCameraParams::validate() const {
  const std::string p = "SimCameraParams.";
  require(width_px >= 64 && width_px <= 4096,
          p + "width_px must be in 64..4096, got " + std::to_string(width_px));
  require(height_px >= 48 && height_px <= 4096,
          p + "height_px must be in 48..4096, got " + std::to_string(height_px));
  require(std::isfinite(focal_px) && focal_px > 0.0,
          p + "focal_px must be > 0, got " + fmt(focal_px));
  require(baseline_m >= 0.01 && baseline_m <= 0.5,
          p + "baseline_m must be in 0.01..0.5, got " + fmt(baseline_m));
  require(height_m >= 0.05 && height_m <= 2.0,
          p + "height_m must be in 0.05..2, got " + fmt(height_m));
  require(tilt_down_deg >= -30.0 && tilt_down_deg <= 60.0,
          p + "tilt_down_deg must be in -30..60, got " + fmt(tilt_down_deg));
  require(std::isfinite(forward_m) && std::abs(forward_m) <= 1.0,
          p + "forward_m must be within +-1, got " + fmt(forward_m));
  require(std::isfinite(lateral_m) && std::abs(lateral_m) <= 1.0,
          p + "lateral_m must be within +-1, got " + fmt(lateral_m));
  require(noise_sigma >= 0.0 && noise_sigma <= 30.0,
          p + "noise_sigma must be in 0..30, got " + fmt(noise_sigma));
  require(right_gain >= 0.5 && right_gain <= 2.0,
          p + "right_gain must be in 0.5..2, got " + fmt(right_gain));
  for (int i = 0; i < 5; ++i) {
    require(std::isfinite(distortion_left[i]) && std::abs(distortion_left[i]) <= 2.0,
            p + "distortion_left[" + std::to_string(i) + "] must be within +-2, got " +
                fmt(distortion_left[i]));
    require(std::isfinite(distortion_right[i]) && std::abs(distortion_right[i]) <= 2.0,
            p + "distortion_right[" + std::to_string(i) + "] must be within +-2, got " +
                fmt(distortion_right[i]));
  }
  require(right_rotation_deg.allFinite() && right_rotation_deg.cwiseAbs().maxCoeff() <= 5.0,
          p + "right_rotation_deg must be within +-5 in each axis, got " +
              fmt(Eigen::Vector3d(right_rotation_deg)));
  require(right_offset_m.allFinite() && right_offset_m.cwiseAbs().maxCoeff() <= 0.01,
          p + "right_offset_m must be within +-0.01 in each axis, got " +
              fmt(Eigen::Vector3d(right_offset_m)));
}

bool SimCameraParams::ideal() const {
  for (int i = 0; i < 5; ++i) {
    if (distortion_left[i] != 0.0 || distortion_right[i] != 0.0) return false;
  }
  return right_rotation_deg.isZero(0.0) && right_offset_m.isZero(0.0);
}

Eigen::Isometry3d left_camera_mount(const SimCameraParams& p) {
  return camera_mount(p.height_m, deg_to_rad(p.tilt_down_deg), p.forward_m,
                      p.lateral_m + 0.5 * p.baseline_m);
}

Eigen::Isometry3d right_in_left(const SimCameraParams& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(deg_to_rad(p.right_rotation_deg.x()), Eigen::Vector3d::UnitX()) *
                Eigen::AngleAxisd(deg_to_rad(p.right_rotation_deg.y()), Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(deg_to_rad(p.right_rotation_deg.z()), Eigen::Vector3d::UnitZ()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(p.baseline_m, 0, 0) + p.right_offset_m;
  return T;
}

StereoRig true_rig(const SimCameraParams& p) {
  p.validate();
  const cv::Size size(p.width_px, p.height_px);
  const cv::Point2d c((p.width_px - 1) * 0.5, (p.height_px - 1) * 0.5);
  if (p.ideal()) {
    StereoRig rig = StereoRig::ideal(size, p.focal_px, p.baseline_m, c);
    rig.T_robot_cam = left_camera_mount(p);
    return rig;
  }
  StereoRig rig;
  rig.image_size = size;
  rig.K1 = (cv::Mat_<double>(3, 3) << p.focal_px, 0, c.x, 0, p.focal_px, c.y, 0, 0, 1);
  rig.K2 = rig.K1.clone();
  rig.D1 = cv::Mat(1, 5, CV_64F);
  rig.D2 = cv::Mat(1, 5, CV_64F);
  for (int i = 0; i < 5; ++i) {
    rig.D1.at<double>(i) = p.distortion_left[i];
    rig.D2.at<double>(i) = p.distortion_right[i];
  }
  // p_right = R * p_left + T with T_leftcam_rightcam = [R_lr | t_lr].
  const Eigen::Isometry3d T_lr = right_in_left(p);
  const Eigen::Matrix3d R = T_lr.linear().transpose();
  const Eigen::Vector3d t = -R * T_lr.translation();
  cv::eigen2cv(R, rig.R);
  cv::eigen2cv(t, rig.T);
  const cv::Mat Tx =
      (cv::Mat_<double>(3, 3) << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0);
  rig.E = Tx * rig.R;
  rig.F = rig.K2.inv().t() * rig.E * rig.K1.inv();
  cv::stereoRectify(rig.K1, rig.D1, rig.K2, rig.D2, size, rig.R, rig.T, rig.R1, rig.R2, rig.P1,
                    rig.P2, rig.Q, cv::CALIB_ZERO_DISPARITY, 0.0, size);
  rig.baseline_m = t.norm();
  rig.rectify = true;
  Eigen::Matrix3d R1;
  cv::cv2eigen(rig.R1, R1);
  Eigen::Isometry3d T_raw_rect = Eigen::Isometry3d::Identity();
  T_raw_rect.linear() = R1.transpose();  // p_rect = R1 * p_raw
  rig.T_robot_cam = left_camera_mount(p) * T_raw_rect;
  return rig;
}

}  // namespace svnav::sim
