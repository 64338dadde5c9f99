#include "svnav/odometry.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <string>

#include "svnav/error.hpp"

namespace svnav {
namespace {

std::string real_rule(const char* field, const char* rule, double got) {
  return std::string("OdometryParams.") + field + " must be " + rule + ", got " +
         std::to_string(got);
}

void require_covariance(const Eigen::Matrix3d& P, const char* what) {
  require(P.allFinite(), std::string(what) + " must be finite");
  require((P - P.transpose()).cwiseAbs().maxCoeff() <= 1e-9 * (1.0 + P.cwiseAbs().maxCoeff()),
          std::string(what) + " must be symmetric");
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(P, Eigen::EigenvaluesOnly);
  require(eig.eigenvalues().minCoeff() >= -1e-12 * (1.0 + P.cwiseAbs().maxCoeff()),
          std::string(what) + " must be positive semi-definite");
}

// Writes v into a ring of at most `capacity` values (growing it until full) at `next`.
void ring_push(std::vector<double>& ring, std::size_t& next, std::size_t capacity, double v) {
  if (ring.size() < capacity) {
    ring.push_back(v);
  } else {
    ring[next] = v;
  }
  next = (next + 1) % capacity;
}

}  // namespace

void OdometryParams::validate() const {
  require(ticks_per_rev > 0,
          "OdometryParams.ticks_per_rev must be > 0, got " + std::to_string(ticks_per_rev));
  require(std::isfinite(wheel_diameter_m) && wheel_diameter_m > 0.0,
          real_rule("wheel_diameter_m", "> 0", wheel_diameter_m));
  require(std::isfinite(track_width_m) && track_width_m > 0.0,
          real_rule("track_width_m", "> 0", track_width_m));
  require(std::isfinite(max_wheel_speed_mps) && max_wheel_speed_mps > 0.0,
          real_rule("max_wheel_speed_mps", "> 0", max_wheel_speed_mps));
  require(std::isfinite(jump_margin_m) && jump_margin_m >= 0.0,
          real_rule("jump_margin_m", ">= 0", jump_margin_m));
  require(std::isfinite(wheel_variance_per_m) && wheel_variance_per_m >= 0.0,
          real_rule("wheel_variance_per_m", ">= 0", wheel_variance_per_m));
  require(std::isfinite(compass_sigma_rad) && compass_sigma_rad > 0.0,
          real_rule("compass_sigma_rad", "> 0", compass_sigma_rad));
  require(std::isfinite(compass_gate_sigmas) && compass_gate_sigmas >= 0.0,
          real_rule("compass_gate_sigmas", ">= 0 (0 disables the gate)", compass_gate_sigmas));
  require(std::isfinite(compass_field_tolerance) && compass_field_tolerance >= 0.0 &&
              compass_field_tolerance < 1.0,
          real_rule("compass_field_tolerance", "in [0, 1) (0 disables)", compass_field_tolerance));
  require(std::isfinite(compass_field_sample_m) && compass_field_sample_m > 0.0,
          real_rule("compass_field_sample_m", "> 0", compass_field_sample_m));
  require(compass_reacquire_readings >= 0,
          "OdometryParams.compass_reacquire_readings must be >= 0 (0 disables), got " +
              std::to_string(compass_reacquire_readings));
  require(compass_field_smoothing >= 1 && compass_field_smoothing <= 1000,
          "OdometryParams.compass_field_smoothing must be in 1..1000, got " +
              std::to_string(compass_field_smoothing));
  require(compass_field_window >= 1 && compass_field_window <= 100000,
          "OdometryParams.compass_field_window must be in 1..100000, got " +
              std::to_string(compass_field_window));
  require(std::isfinite(north_theta_rad), real_rule("north_theta_rad", "finite", north_theta_rad));
}

Odometry::Odometry(const OdometryParams& params, const Pose2D& initial_pose,
                   const Eigen::Matrix3d& initial_covariance)
    : params_(params) {
  params_.validate();
  metres_per_tick_ = kPi * params_.wheel_diameter_m / params_.ticks_per_rev;
  north_theta_rad_ = params_.north_theta_rad;
  reset_pose(initial_pose, initial_covariance);
}

void Odometry::reset_pose(const Pose2D& pose, const Eigen::Matrix3d& covariance) {
  require(std::isfinite(pose.x_m) && std::isfinite(pose.y_m) && std::isfinite(pose.theta_rad),
          "Odometry: the pose must be finite");
  require_covariance(covariance, "Odometry: the pose covariance");
  pose_ = {pose.x_m, pose.y_m, wrap_angle(pose.theta_rad)};
  covariance_ = covariance;
}

void Odometry::board_reset() {
  have_reference_ = true;
  left_ref_ = 0;
  right_ref_ = 0;
}

TickStatus Odometry::update_ticks(int64_t stamp_ns, int32_t left_ticks, int32_t right_ticks) {
  if (have_stamp_ && stamp_ns <= last_stamp_ns_) return TickStatus::StaleStamp;
  const double dt_s = have_stamp_ ? (stamp_ns - last_stamp_ns_) * 1e-9 : 0.0;
  have_stamp_ = true;
  last_stamp_ns_ = stamp_ns;
  if (!have_reference_) {
    have_reference_ = true;
    left_ref_ = left_ticks;
    right_ref_ = right_ticks;
    return TickStatus::Baseline;
  }
  // Modulo-2^32 difference: correct across wrap-around of the cumulative int32 counters.
  const auto delta = [](int32_t now, int32_t ref) {
    return static_cast<int32_t>(static_cast<uint32_t>(now) - static_cast<uint32_t>(ref));
  };
  const double left_m = delta(left_ticks, left_ref_) * metres_per_tick_;
  const double right_m = delta(right_ticks, right_ref_) * metres_per_tick_;
  left_ref_ = left_ticks;
  right_ref_ = right_ticks;
  const double limit_m = params_.max_wheel_speed_mps * dt_s + params_.jump_margin_m;
  if (std::abs(left_m) > limit_m || std::abs(right_m) > limit_m) {
    ++jumps_;
    return TickStatus::Jump;
  }
  predict(left_m, right_m);
  return TickStatus::Integrated;
}

void Odometry::predict(double left_m, double right_m) {
  // Exact arc: the robot moves on a circle of chord 2 R sin(dth/2) = ds * sinc(dth/2) at the
  // mean heading theta + dth/2 (a straight line when dth = 0).
  const double b = params_.track_width_m;
  const double ds = 0.5 * (left_m + right_m);
  const double dth = (right_m - left_m) / b;
  const double h = 0.5 * dth;
  double c, dc_ddth;  // sinc(h) and its derivative with respect to dth
  if (std::abs(h) < 1e-4) {
    c = 1.0 - h * h / 6.0;
    dc_ddth = -h / 6.0;
  } else {
    c = std::sin(h) / h;
    dc_ddth = (h * std::cos(h) - std::sin(h)) / (2.0 * h * h);
  }
  const double phi = pose_.theta_rad + h;
  const double cp = std::cos(phi), sp = std::sin(phi);
  const double chord = ds * c;

  Eigen::Matrix3d F = Eigen::Matrix3d::Identity();  // d(pose') / d(pose)
  F(0, 2) = -chord * sp;
  F(1, 2) = chord * cp;
  Eigen::Matrix<double, 3, 2> J;                      // d(pose') / d(ds, dth)
  J << c * cp, ds * dc_ddth * cp - 0.5 * chord * sp,  //
      c * sp, ds * dc_ddth * sp + 0.5 * chord * cp,   //
      0.0, 1.0;
  Eigen::Matrix2d M;  // d(ds, dth) / d(left, right)
  M << 0.5, 0.5, -1.0 / b, 1.0 / b;
  const Eigen::Matrix<double, 3, 2> G = J * M;
  const Eigen::Vector2d wheel_var(params_.wheel_variance_per_m * std::abs(left_m),
                                  params_.wheel_variance_per_m * std::abs(right_m));

  pose_.x_m += chord * cp;
  pose_.y_m += chord * sp;
  pose_.theta_rad = wrap_angle(pose_.theta_rad + dth);
  covariance_ = F * covariance_ * F.transpose() + G * wheel_var.asDiagonal() * G.transpose();
  covariance_ = 0.5 * (covariance_ + covariance_.transpose());
  distance_m_ += std::abs(ds);
}

void Odometry::sample_field(double field_strength) {
  if (!field_samples_.empty() &&
      distance_m_ - field_sample_at_m_ < params_.compass_field_sample_m) {
    return;
  }
  field_sample_at_m_ = distance_m_;
  ring_push(field_samples_, field_next_, static_cast<std::size_t>(params_.compass_field_window),
            field_strength);
  // The median changes only with the samples, so it is taken here, not at every reading.
  field_scratch_.assign(field_samples_.begin(), field_samples_.end());
  const auto mid = field_scratch_.begin() + static_cast<std::ptrdiff_t>(field_scratch_.size() / 2);
  std::nth_element(field_scratch_.begin(), mid, field_scratch_.end());
  usual_field_ = *mid;
}

CompassStatus Odometry::update_compass(double compass_heading_rad, double field_strength) {
  if (!params_.use_compass) return CompassStatus::Disabled;
  bool field_normal = false;  // the strength was checked and is the usual one
  if (params_.compass_field_tolerance > 0.0 && std::isfinite(field_strength) &&
      field_strength > 0.0) {
    sample_field(field_strength);
    ring_push(field_recent_, field_recent_next_,
              static_cast<std::size_t>(params_.compass_field_smoothing), field_strength);
    double mean = 0.0;
    for (const double f : field_recent_) mean += f;
    mean /= static_cast<double>(field_recent_.size());
    const double deviation = std::abs(mean / usual_field_ - 1.0);
    const double tolerance = params_.compass_field_tolerance;
    const bool was_disturbed = field_disturbed_;
    field_disturbed_ = was_disturbed ? deviation >= 0.5 * tolerance : deviation > tolerance;
    if (field_disturbed_) {
      ++compass_disturbed_;
      return CompassStatus::Disturbed;
    }
    field_normal = true;
    // Out of a disturbance the encoders may have turned the heading far (1-4 % wheel errors:
    // up to 9 degrees per metre), beyond the innovation gate: the first good reading takes
    // the heading back.
    if (was_disturbed) reacquire_ = true;
  }
  const double R = params_.compass_sigma_rad * params_.compass_sigma_rad;
  if (!compass_aligned_) {
    compass_aligned_ = true;
    if (params_.compass_alignment == CompassAlignment::AlignToStart) {
      // theta = north - heading at this instant defines north.
      north_theta_rad_ = wrap_angle(pose_.theta_rad + compass_heading_rad);
    } else {
      pose_.theta_rad = theta_from_compass(compass_heading_rad, north_theta_rad_);
      covariance_.row(2).setZero();
      covariance_.col(2).setZero();
      covariance_(2, 2) = R;
    }
    return CompassStatus::Aligned;
  }
  // Scalar EKF update with H = [0 0 1]; the innovation is wrapped so 359 deg vs 1 deg is 2 deg.
  const double innovation =
      wrap_angle(theta_from_compass(compass_heading_rad, north_theta_rad_) - pose_.theta_rad);
  const double gate = params_.compass_gate_sigmas;
  const int reacquire_after = params_.compass_reacquire_readings;
  if (field_normal && (reacquire_ || (reacquire_after > 0 && gate_run_ >= reacquire_after))) {
    // Re-acquisition: a reading whose field strength is the usual one outranks a heading the
    // encoders carried alone; the heading variance grows to the innovation (adding to the
    // diagonal keeps the covariance positive semi-definite), so the update takes most of it.
    covariance_(2, 2) += std::max(0.0, innovation * innovation - covariance_(2, 2));
    reacquire_ = false;
    gate_run_ = 0;
    ++compass_reacquisitions_;
  }
  const double S = covariance_(2, 2) + R;
  if (gate > 0.0 && innovation * innovation > gate * gate * S) {
    ++compass_rejections_;
    if (field_normal) ++gate_run_;
    return CompassStatus::Rejected;
  }
  gate_run_ = 0;
  const Eigen::Vector3d K = covariance_.col(2) / S;
  pose_.x_m += K(0) * innovation;
  pose_.y_m += K(1) * innovation;
  pose_.theta_rad = wrap_angle(pose_.theta_rad + K(2) * innovation);
  // Joseph form keeps the covariance symmetric positive semi-definite.
  Eigen::Matrix3d IKH = Eigen::Matrix3d::Identity();
  IKH.col(2) -= K;
  covariance_ = IKH * covariance_ * IKH.transpose() + R * K * K.transpose();
  covariance_ = 0.5 * (covariance_ + covariance_.transpose());
  return CompassStatus::Fused;
}

}  // namespace svnav
