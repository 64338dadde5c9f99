// Frames, poses and small geometry helpers shared by every module.
//
// Frame conventions (used in names such as T_world_robot = pose of the robot in the world):
//  - world: fixed, z up; the 2D map lives in its x-y plane.
//  - robot: base frame on the floor between the drive wheels, x forward, y left, z up.
//  - cam:   rectified left camera, OpenCV convention: x right, y down, z forward (optical axis).
// T_a_b maps coordinates in frame b to frame a: p_a = T_a_b * p_b.
#pragma once

#include <Eigen/Geometry>
#include <cmath>

namespace svnav {

inline constexpr double kPi = 3.14159265358979323846;

/// Wraps an angle to (-pi, pi].
inline double wrap_angle(double angle_rad) {
  angle_rad = std::fmod(angle_rad + kPi, 2.0 * kPi);
  if (angle_rad <= 0.0) angle_rad += 2.0 * kPi;
  return angle_rad - kPi;
}

inline constexpr double deg_to_rad(double deg) {
  return deg * kPi / 180.0;
}
inline constexpr double rad_to_deg(double rad) {
  return rad * 180.0 / kPi;
}

/// Planar pose of the robot in the world (x, y in metres, heading theta in radians,
/// counter-clockwise from the world x axis).
struct Pose2D {
  double x_m = 0.0;
  double y_m = 0.0;
  double theta_rad = 0.0;

  /// This pose as a 3D rigid transform (rotation about z, z = 0).
  Eigen::Isometry3d to_isometry() const {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(theta_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    T.translation() = Eigen::Vector3d(x_m, y_m, 0.0);
    return T;
  }

  /// Composition: (*this) * other, i.e. `other` expressed in this pose's frame, mapped out.
  Pose2D operator*(const Pose2D& other) const {
    const double c = std::cos(theta_rad), s = std::sin(theta_rad);
    return {x_m + c * other.x_m - s * other.y_m, y_m + s * other.x_m + c * other.y_m,
            wrap_angle(theta_rad + other.theta_rad)};
  }

  /// Inverse pose.
  Pose2D inverse() const {
    const double c = std::cos(theta_rad), s = std::sin(theta_rad);
    return {-c * x_m - s * y_m, s * x_m - c * y_m, wrap_angle(-theta_rad)};
  }
};

/// Pose of the rectified left camera on the robot (T_robot_cam) for a camera `height_m` above
/// the floor, `forward_m` ahead of the robot origin, `left_m` to its left, pitched down by
/// `tilt_down_rad`. With zero tilt the optical axis (cam z) is the robot's x axis.
inline Eigen::Isometry3d camera_mount(double height_m, double tilt_down_rad, double forward_m = 0.0,
                                      double left_m = 0.0) {
  Eigen::Matrix3d R_robot_cam0;
  // Columns: cam x (right) = -robot y, cam y (down) = -robot z, cam z (forward) = robot x.
  R_robot_cam0 << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R_robot_cam0 * Eigen::AngleAxisd(-tilt_down_rad, Eigen::Vector3d::UnitX());
  T.translation() = Eigen::Vector3d(forward_m, left_m, height_m);
  return T;
}

}  // namespace svnav
