// The calibration a simulated robot drives with (calibrated_rig.hpp).
#include "svnav/sim/calibrated_rig.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include <unistd.h>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <system_error>
#include <vector>

#include "svnav/calibration.hpp"
#include "svnav/error.hpp"
#include "svnav/sim/chessboard.hpp"
#include "util.hpp"

namespace svnav::sim {

namespace {

/// Bumped whenever the session (board, detector, solver options) changes, so old cache files
/// are not reused.
constexpr int kSessionVersion = 2;

/// 64-bit FNV-1a of a string (the cache key; collisions between rigs are not a concern).
uint64_t fnv1a(const std::string& s) {
  uint64_t h = 1469598103934665603ull;
  for (const unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

/// Every camera and session parameter that changes the calibration, as text.
std::string key_text(const SimCameraParams& c, const SimCalibrationParams& s) {
  std::ostringstream o;
  o.precision(17);
  o << "v" << kSessionVersion << " " << c.width_px << " " << c.height_px << " " << c.focal_px << " "
    << c.baseline_m << " " << c.noise_sigma << " " << c.right_gain;
  for (double d : c.distortion_left) o << " " << d;
  for (double d : c.distortion_right) o << " " << d;
  for (int i = 0; i < 3; ++i) o << " " << c.right_rotation_deg[i] << " " << c.right_offset_m[i];
  for (const SimSensorParams& t : {c.sensor_left, c.sensor_right})
    o << " " << t.gain << " " << t.vignetting << " " << t.defocus_sigma_px << " " << t.read_noise
      << " " << t.shot_noise;
  o << " jpeg " << c.jpeg_quality;
  o << " pairs " << s.pairs << " seed " << s.seed;
  return o.str();
}

std::string hex(uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

/// T_robot_cam of a calibrated rig: the mechanical mount of the raw left camera (measured on
/// the robot) times the rectifying rotation the calibration found.
Eigen::Isometry3d rectified_mount(const SimCameraParams& cam, const StereoRig& rig) {
  Eigen::Matrix3d R1;
  cv::cv2eigen(rig.R1, R1);
  Eigen::Isometry3d T_raw_rect = Eigen::Isometry3d::Identity();
  T_raw_rect.linear() = R1.transpose();
  return left_camera_mount(cam) * T_raw_rect;
}

/// Corners of `board` rendered through the camera, detected with svnav's detector.
std::vector<StereoView> render_views(const SimCameraParams& cam, const SimCalibrationParams& s,
                                     const sim::ChessboardParams& board,
                                     const svnav::ChessboardParams& detect) {
  const ChessboardRenderer renderer(cam, board);
  const std::vector<Eigen::Isometry3d> poses = chessboard_poses(cam, board, s.pairs, s.seed);
  ChessboardDetector detector(detect);
  std::vector<StereoView> views;
  cv::Mat left, right;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    renderer.render(poses[i], detail::stream_seed(s.seed, 100 + i), left, right);
    // The webcams' own sensors (defocus, gain, vignetting, noise, MJPG) as in the drive images.
    apply_sensor(cam.sensor_left, cam.jpeg_quality, detail::stream_seed(s.seed, 300 + i), left);
    apply_sensor(cam.sensor_right, cam.jpeg_quality, detail::stream_seed(s.seed, 500 + i), right);
    StereoView v;
    v.name = "pair " + std::to_string(i + 1);
    detect_stereo_view(detector, left, right, v);
    views.push_back(std::move(v));
  }
  return views;
}

void write_atomically(const StereoRig& rig, const std::filesystem::path& file) {
  std::error_code ec;
  std::filesystem::create_directories(file.parent_path(), ec);
  require(!ec, "calibrated_rig: cannot create the cache directory " + file.parent_path().string() +
                   ": " + ec.message());
  const std::filesystem::path tmp =
      file.string() + ".tmp" + std::to_string(static_cast<long long>(::getpid()));
  save_stereo_rig(rig, tmp.string());
  std::filesystem::rename(tmp, file, ec);
  if (ec) {
    std::filesystem::remove(tmp);
    throw Error("calibrated_rig: cannot write " + file.string() + ": " + ec.message());
  }
}

double rms(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x * x;
  return v.empty() ? 0.0 : std::sqrt(s / static_cast<double>(v.size()));
}

}  // namespace

void SimCalibrationParams::validate() const {
  require(pairs >= 6 && pairs <= 60,
          "SimCalibrationParams.pairs must be in 6..60, got " + std::to_string(pairs));
}

RigCalibrationError calibration_error(const StereoRig& calib, const StereoRig& truth) {
  calib.validate();
  truth.validate();
  require(calib.image_size == truth.image_size, "calibration_error: the rigs differ in image size");
  RigCalibrationError e;
  const double f_true = truth.P1.at<double>(0, 0), f = calib.P1.at<double>(0, 0);
  e.focal_rel = std::abs(f / f_true - 1.0);
  e.baseline_rel = std::abs(calib.baseline_m / truth.baseline_m - 1.0);
  // Points on a grid over the true rectified left view at a depth, in the raw left frame.
  const cv::Mat R1t = truth.R1.t();
  const double cx = truth.P1.at<double>(0, 2), cy = truth.P1.at<double>(1, 2);
  const cv::Mat rvec_r = [&] {
    cv::Mat r;
    cv::Rodrigues(truth.R, r);
    return r;
  }();
  std::vector<double> dy, dz03, dz1, dp03;
  for (const double depth : {0.3, 1.0}) {
    std::vector<cv::Point3d> pts;
    for (int gy = 1; gy < 8; ++gy)
      for (int gx = 1; gx < 10; ++gx) {
        const double u = truth.image_size.width * gx / 10.0, v = truth.image_size.height * gy / 8.0;
        const cv::Mat p_rect =
            (cv::Mat_<double>(3, 1) << (u - cx) / f_true * depth, (v - cy) / f_true * depth, depth);
        const cv::Mat p_raw = R1t * p_rect;
        pts.emplace_back(p_raw.at<double>(0), p_raw.at<double>(1), p_raw.at<double>(2));
      }
    std::vector<cv::Point2d> raw_l, raw_r;
    cv::projectPoints(pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), truth.K1, truth.D1, raw_l);
    cv::projectPoints(pts, rvec_r, truth.T, truth.K2, truth.D2, raw_r);
    std::vector<cv::Point2d> rl, rr;
    cv::undistortPoints(raw_l, rl, calib.K1, calib.D1, calib.R1, calib.P1);
    cv::undistortPoints(raw_r, rr, calib.K2, calib.D2, calib.R2, calib.P2);
    const double fc = calib.P1.at<double>(0, 0), ccx = calib.P1.at<double>(0, 2),
                 ccy = calib.P1.at<double>(1, 2);
    const double fb = -calib.P2.at<double>(0, 3);  // f * baseline
    const cv::Mat R1ct = calib.R1.t();
    for (std::size_t i = 0; i < pts.size(); ++i) {
      dy.push_back(rl[i].y - rr[i].y);
      const double d = rl[i].x - rr[i].x;
      if (!(d > 0.0)) continue;
      const double z = fb / d;
      const cv::Mat q_rect =
          (cv::Mat_<double>(3, 1) << (rl[i].x - ccx) / fc * z, (rl[i].y - ccy) / fc * z, z);
      const cv::Mat q_raw = R1ct * q_rect;
      const cv::Point3d q(q_raw.at<double>(0), q_raw.at<double>(1), q_raw.at<double>(2));
      const double true_range = cv::norm(pts[i]);
      const double rel = (cv::norm(q) - true_range) / true_range;
      (depth < 0.5 ? dz03 : dz1).push_back(rel);
      if (depth < 0.5) dp03.push_back(cv::norm(q - pts[i]));
    }
  }
  e.epipolar_rms_px = rms(dy);
  e.depth_rms_rel_0_3m = rms(dz03);
  e.depth_rms_rel_1m = rms(dz1);
  e.position_rms_m_0_3m = rms(dp03);
  return e;
}

std::filesystem::path default_cache_dir() {
  if (const char* d = std::getenv("SVNAV_CACHE_DIR"); d && *d) return d;
  if (const char* d = std::getenv("XDG_CACHE_HOME"); d && *d)
    return std::filesystem::path(d) / "svnav";
  if (const char* d = std::getenv("HOME"); d && *d)
    return std::filesystem::path(d) / ".cache" / "svnav";
  return {};
}

SimCalibration calibrate_sim_rig(const SimParams& params, const std::filesystem::path& cache_dir,
                                 const SimCalibrationParams& session) {
  params.validate();
  session.validate();
  const SimCameraParams cam = effective_camera(params);
  SimCalibration out;
  out.truth = true_rig(cam);
  if (params.realism == Realism::kIdeal) {
    out.rig = out.truth;
    out.error = calibration_error(out.rig, out.truth);
    return out;
  }
  out.calibrated = true;
  out.key = hex(fnv1a(key_text(cam, session)));
  if (!cache_dir.empty()) {
    out.file = cache_dir / ("sim_rig_" + out.key + ".yaml");
    std::error_code ec;
    if (std::filesystem::exists(out.file, ec)) {
      out.rig = load_stereo_rig(out.file.string());
      out.rig.T_robot_cam = rectified_mount(cam, out.rig);
      out.from_cache = true;
      out.error = calibration_error(out.rig, out.truth);
      return out;
    }
  }
  const sim::ChessboardParams board;  // 9x6 inner corners, 25 mm squares
  svnav::ChessboardParams detect;
  detect.inner_corners = cv::Size(board.inner_corners_x, board.inner_corners_y);
  detect.square_m = board.square_m;
  const std::vector<StereoView> views = render_views(cam, session, board, detect);
  CalibrationParams cp;
  cp.rectify = RectifyPolicy::kAlways;
  const StereoCalibration calib = calibrate_stereo(views, out.truth.image_size, detect, cp);
  out.rig = calib.rig;
  out.rig.T_robot_cam = rectified_mount(cam, out.rig);
  out.rms_px = calib.report.rms_px;
  out.pairs_used = calib.report.pairs_used;
  out.error = calibration_error(out.rig, out.truth);
  if (!out.file.empty()) write_atomically(out.rig, out.file);
  return out;
}

StereoRig calibrated_rig(const SimParams& params, const std::filesystem::path& cache_dir) {
  return calibrate_sim_rig(params, cache_dir).rig;
}

}  // namespace svnav::sim
