#include "svnav/sim/camera_model.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>

#include "sensor.hpp"
#include "svnav/error.hpp"
#include "util.hpp"

namespace svnav::sim {

using detail::fmt;

void SimSensorParams::validate(const std::string& where) const {
  const std::string p = where + ".";
  require(std::isfinite(gain) && gain >= 0.5 && gain <= 2.0,
          p + "gain must be in 0.5..2, got " + fmt(gain));
  require(std::isfinite(vignetting) && vignetting >= 0.0 && vignetting <= 0.8,
          p + "vignetting must be in 0..0.8, got " + fmt(vignetting));
  require(std::isfinite(defocus_sigma_px) && defocus_sigma_px >= 0.0 && defocus_sigma_px <= 3.0,
          p + "defocus_sigma_px must be in 0..3, got " + fmt(defocus_sigma_px));
  require(std::isfinite(read_noise) && read_noise >= 0.0 && read_noise <= 20.0,
          p + "read_noise must be in 0..20, got " + fmt(read_noise));
  require(std::isfinite(shot_noise) && shot_noise >= 0.0 && shot_noise <= 2.0,
          p + "shot_noise must be in 0..2, got " + fmt(shot_noise));
}

bool SimSensorParams::ideal() const {
  return gain == 1.0 && vignetting == 0.0 && defocus_sigma_px == 0.0 && read_noise == 0.0 &&
         shot_noise == 0.0;
}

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
  sensor_left.validate(p + "sensor_left");
  sensor_right.validate(p + "sensor_right");
  require(jpeg_quality >= 0 && jpeg_quality <= 100,
          p + "jpeg_quality must be in 0..100 (0 = no compression), got " +
              std::to_string(jpeg_quality));
}

bool SimCameraParams::ideal() const {
  for (int i = 0; i < 5; ++i) {
    if (distortion_left[i] != 0.0 || distortion_right[i] != 0.0) return false;
  }
  return right_rotation_deg.isZero(0.0) && right_offset_m.isZero(0.0);
}

SimCameraParams real_camera(SimCameraParams base, uint64_t rig_seed) {
  base.validate();
  // The ranges and their sources are in docs/simulation.md ("Real camera").
  cv::RNG rng(detail::stream_seed(rig_seed, 0x5EA1CA3ull));
  auto uniform = [&rng](double lo, double hi) { return rng.uniform(lo, hi); };
  SimCameraParams c = base;
  c.noise_sigma = 0.0;  // replaced by the shot + read noise of each sensor
  c.right_gain = 1.0;   // replaced by the per-camera gains
  for (SimSensorParams* s : {&c.sensor_left, &c.sensor_right}) {
    s->gain = 1.0 + uniform(-0.05, 0.05);  // left/right ratio within +-10 %
    s->vignetting = uniform(0.15, 0.35);
    s->defocus_sigma_px = uniform(0.5, 0.9);
    s->read_noise = uniform(2.5, 3.5);
    s->shot_noise = uniform(0.06, 0.12);
  }
  for (std::array<double, 5>* d : {&c.distortion_left, &c.distortion_right}) {
    (*d)[0] = uniform(-0.3, -0.1);     // k1
    (*d)[1] = uniform(0.0, 0.1);       // k2
    (*d)[2] = uniform(-0.002, 0.002);  // p1
    (*d)[3] = uniform(-0.002, 0.002);  // p2
    (*d)[4] = 0.0;                     // k3
  }
  for (int i = 0; i < 3; ++i) c.right_rotation_deg[i] = uniform(-0.5, 0.5);
  for (int i = 0; i < 3; ++i) c.right_offset_m[i] = uniform(-0.001, 0.001);
  c.jpeg_quality = rng.uniform(60, 91);  // 60..90
  c.real_materials = true;
  c.auto_exposure = true;
  c.validate();
  return c;
}

void apply_sensor(const SimSensorParams& sensor, int jpeg_quality, uint64_t noise_seed,
                  cv::Mat& image) {
  sensor.validate("apply_sensor: sensor");
  require(jpeg_quality >= 0 && jpeg_quality <= 100,
          "apply_sensor: jpeg_quality must be in 0..100, got " + std::to_string(jpeg_quality));
  require(!image.empty() && (image.type() == CV_8UC1 || image.type() == CV_8UC3),
          "apply_sensor: the image must be CV_8UC1 or CV_8UC3");
  if (sensor.defocus_sigma_px > 0.0)
    cv::GaussianBlur(image, image, cv::Size(), sensor.defocus_sigma_px, sensor.defocus_sigma_px,
                     cv::BORDER_REPLICATE);
  const int w = image.cols, h = image.rows, ch = image.channels();
  const bool noise = sensor.read_noise > 0.0 || sensor.shot_noise > 0.0;
  if (noise || sensor.gain != 1.0 || sensor.vignetting > 0.0) {
    const double cx = (w - 1) * 0.5, cy = (h - 1) * 0.5, r2_corner = cx * cx + cy * cy;
    std::vector<float> gain(static_cast<std::size_t>(w * ch));
    cv::Mat unit;
    if (noise) {
      unit.create(h, w * ch, CV_32F);
      cv::RNG(detail::stream_seed(noise_seed, 9)).fill(unit, cv::RNG::NORMAL, 0.0, 1.0);
    }
    const float r2 = static_cast<float>(sensor.read_noise * sensor.read_noise);
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const double rho2 = ((x - cx) * (x - cx) + (y - cy) * (y - cy)) / r2_corner;
        const float g = static_cast<float>(sensor.gain * (1.0 - sensor.vignetting * rho2));
        for (int c = 0; c < ch; ++c) gain[static_cast<std::size_t>(x * ch + c)] = g;
      }
      uchar* row = image.ptr<uchar>(y);
      detail::sensor_row(row, gain.data(), noise ? unit.ptr<float>(y) : nullptr, r2,
                         static_cast<float>(sensor.shot_noise), w * ch, row);
    }
  }
  if (jpeg_quality > 0) {
    std::vector<uchar> buf;
    cv::imencode(".jpg", image, buf, {cv::IMWRITE_JPEG_QUALITY, jpeg_quality});
    image = cv::imdecode(buf, ch == 1 ? cv::IMREAD_GRAYSCALE : cv::IMREAD_COLOR);
  }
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
