// Mono + stereo calibration, outlier rejection, rectification and its decision, rig checks.
#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "calibration_internal.hpp"
#include "svnav/calibration.hpp"
#include "svnav/error.hpp"
#include "svnav/rectify.hpp"

namespace svnav {
namespace {

int distortion_flags(const CalibrationParams& p) {
  int flags = 0;
  switch (p.radial_coefficients) {
    case 1:
      flags |= cv::CALIB_FIX_K2 | cv::CALIB_FIX_K3;
      break;
    case 2:
      flags |= cv::CALIB_FIX_K3;
      break;
    case 3:
      break;
    default:
      flags |= cv::CALIB_RATIONAL_MODEL;
      break;  // 6, checked by validate()
  }
  if (!p.tangential) flags |= cv::CALIB_ZERO_TANGENT_DIST;
  return flags;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double rms_of(const std::vector<double>& per_view_rms) {
  double s = 0.0;
  for (double e : per_view_rms) s += e * e;
  return per_view_rms.empty() ? 0.0 : std::sqrt(s / static_cast<double>(per_view_rms.size()));
}

// Result of one mono + stereo solve over a set of views.
struct Solve {
  cv::Mat K[2], D[2], R, T, E, F;
  double mono_rms[2] = {0.0, 0.0};
  double rms = 0.0;
  cv::Mat per_view;  // N x 2, RMS per view and camera
};

Solve solve(const std::vector<const StereoView*>& views, cv::Size image_size,
            const ChessboardParams& board, const CalibrationParams& params) {
  const std::vector<std::vector<cv::Point3f>> objects(views.size(), board.object_points());
  std::vector<std::vector<cv::Point2f>> points[2];
  for (const StereoView* v : views) {
    points[0].push_back(v->left_px);
    points[1].push_back(v->right_px);
  }
  const int flags = distortion_flags(params);
  Solve s;
  std::string errors[2];
  // The two mono calibrations are independent: one per worker thread.
  cv::parallel_for_(
      cv::Range(0, 2),
      [&](const cv::Range& range) {
        for (int cam = range.start; cam < range.end; ++cam) {
          try {
            std::vector<cv::Mat> rvecs, tvecs;
            s.mono_rms[cam] = cv::calibrateCamera(objects, points[cam], image_size, s.K[cam],
                                                  s.D[cam], rvecs, tvecs, flags);
          } catch (const cv::Exception& e) {
            errors[cam] = e.err;
          }
        }
      },
      2);
  for (int cam = 0; cam < 2; ++cam) {
    if (!errors[cam].empty())
      throw Error(std::string("mono calibration of the ") + (cam ? "right" : "left") +
                  " camera failed: " + errors[cam]);
  }
  try {
    s.rms = cv::stereoCalibrate(
        objects, points[0], points[1], s.K[0], s.D[0], s.K[1], s.D[1], image_size, s.R, s.T, s.E,
        s.F, s.per_view, flags | cv::CALIB_USE_INTRINSIC_GUESS,
        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-6));
  } catch (const cv::Exception& e) {
    throw Error("stereo calibration failed: " + e.err);
  }
  if (!std::isfinite(s.rms)) throw Error("stereo calibration failed: the solver diverged");
  s.per_view.convertTo(s.per_view, CV_64F);
  for (cv::Mat& d : s.D) d = d.reshape(1, 1);
  return s;
}

std::string pair_list(const std::vector<RejectedPair>& pairs) {
  std::string s;
  for (const RejectedPair& p : pairs) s += "\n  " + p.name + ": " + p.reason;
  return s;
}

}  // namespace

void CalibrationParams::validate() const {
  require(radial_coefficients == 1 || radial_coefficients == 2 || radial_coefficients == 3 ||
              radial_coefficients == 6,
          "CalibrationParams.radial_coefficients must be 1, 2, 3 or 6, got " +
              std::to_string(radial_coefficients));
  require(alpha == -1.0 || (alpha >= 0.0 && alpha <= 1.0),
          "CalibrationParams.alpha must be -1 or in 0..1, got " + std::to_string(alpha));
  require(skip_rectify_below_px >= 0.0 && std::isfinite(skip_rectify_below_px),
          "CalibrationParams.skip_rectify_below_px must be >= 0, got " +
              std::to_string(skip_rectify_below_px));
  require(min_pairs >= 3,
          "CalibrationParams.min_pairs must be >= 3, got " + std::to_string(min_pairs));
  require(outlier_factor == 0.0 || outlier_factor >= 1.0,
          "CalibrationParams.outlier_factor must be 0 (off) or >= 1, got " +
              std::to_string(outlier_factor));
  require(outlier_min_px >= 0.0,
          "CalibrationParams.outlier_min_px must be >= 0, got " + std::to_string(outlier_min_px));
  coverage_ranges.validate();
}

void set_pass_through_rectification(StereoRig& rig) {
  const double f = (rig.K1.at<double>(0, 0) + rig.K1.at<double>(1, 1) + rig.K2.at<double>(0, 0) +
                    rig.K2.at<double>(1, 1)) /
                   4.0;
  const double cx1 = rig.K1.at<double>(0, 2), cy1 = rig.K1.at<double>(1, 2);
  const double cx2 = rig.K2.at<double>(0, 2), cy2 = rig.K2.at<double>(1, 2);
  const double b = rig.baseline_m;
  rig.R1 = cv::Mat::eye(3, 3, CV_64F);
  rig.R2 = cv::Mat::eye(3, 3, CV_64F);
  rig.P1 = (cv::Mat_<double>(3, 4) << f, 0, cx1, 0, 0, f, cy1, 0, 0, 0, 1, 0);
  rig.P2 = (cv::Mat_<double>(3, 4) << f, 0, cx2, -f * b, 0, f, cy2, 0, 0, 0, 1, 0);
  // cv::stereoRectify's Q with Tx = -b: [X Y Z W] = Q [x y d 1], d = x_left - x_right.
  rig.Q = (cv::Mat_<double>(4, 4) << 1, 0, 0, -cx1, 0, 1, 0, -cy1, 0, 0, 0, f, 0, 0, 1.0 / b,
           -(cx1 - cx2) / b);
  rig.rectify = false;
}

StereoCalibration calibrate_stereo(const std::vector<StereoView>& views, cv::Size image_size,
                                   const ChessboardParams& board, const CalibrationParams& params) {
  board.validate();
  params.validate();
  require(image_size.width > 0 && image_size.height > 0,
          "calibrate_stereo: image size must be positive");
  const size_t n_corners = static_cast<size_t>(board.inner_corners.area());

  StereoCalibration out;
  CalibrationReport& rep = out.report;
  rep.image_size = image_size;
  rep.inner_corners = board.inner_corners;
  rep.pairs_total = static_cast<int>(views.size());
  rep.alpha = params.alpha;
  rep.skip_rectify_below_px = params.skip_rectify_below_px;

  std::vector<const StereoView*> used;
  for (const StereoView& v : views) {
    const bool l = v.left_px.size() == n_corners, r = v.right_px.size() == n_corners;
    if (l && r) {
      used.push_back(&v);
    } else {
      rep.rejected_pairs.push_back({v.name, !l && !r ? "board not found in either image"
                                                     : (l ? "board not found in the right image"
                                                          : "board not found in the left image")});
    }
  }
  rep.pairs_detected = static_cast<int>(used.size());
  if (rep.pairs_detected < params.min_pairs) {
    throw Error("the " + std::to_string(board.inner_corners.width) + "x" +
                std::to_string(board.inner_corners.height) +
                " board (inner corners) was found in both images of only " +
                std::to_string(rep.pairs_detected) + " of " + std::to_string(views.size()) +
                " pairs; at least " + std::to_string(params.min_pairs) +
                " are needed. Pairs that failed:" + pair_list(rep.rejected_pairs));
  }

  Solve s = solve(used, image_size, board, params);

  // Outliers: pairs far above the median error (a mis-detected corner, a moving board).
  if (params.outlier_factor > 0.0) {
    std::vector<double> err(used.size());
    for (size_t i = 0; i < used.size(); ++i) {
      const double el = s.per_view.at<double>(static_cast<int>(i), 0);
      const double er = s.per_view.at<double>(static_cast<int>(i), 1);
      err[i] = std::sqrt(0.5 * (el * el + er * er));
    }
    const double limit = std::max(params.outlier_min_px, params.outlier_factor * median(err));
    std::vector<const StereoView*> kept;
    std::vector<RejectedPair> outliers;
    for (size_t i = 0; i < used.size(); ++i) {
      if (err[i] > limit) {
        char reason[96];
        std::snprintf(reason, sizeof reason, "outlier: RMS %.2f px > %.2f px", err[i], limit);
        outliers.push_back({used[i]->name, reason});
      } else {
        kept.push_back(used[i]);
      }
    }
    if (!outliers.empty() && static_cast<int>(kept.size()) >= params.min_pairs) {
      used = kept;
      rep.rejected_pairs.insert(rep.rejected_pairs.end(), outliers.begin(), outliers.end());
      s = solve(used, image_size, board, params);
    }
  }

  StereoRig& rig = out.rig;
  rig.image_size = image_size;
  rig.K1 = s.K[0];
  rig.D1 = s.D[0];
  rig.K2 = s.K[1];
  rig.D2 = s.D[1];
  rig.R = s.R;
  rig.T = s.T;
  rig.E = s.E;
  rig.F = s.F;
  rig.baseline_m = cv::norm(s.T);
  try {
    cv::stereoRectify(rig.K1, rig.D1, rig.K2, rig.D2, image_size, rig.R, rig.T, rig.R1, rig.R2,
                      rig.P1, rig.P2, rig.Q, cv::CALIB_ZERO_DISPARITY, params.alpha);
  } catch (const cv::Exception& e) {
    throw Error("stereo rectification failed: " + e.err);
  }
  rig.rectify = true;

  // Quality over the used pairs.
  rep.pairs_used = static_cast<int>(used.size());
  rep.rms_px = s.rms;
  rep.baseline_m = rig.baseline_m;
  VerticalMisalignmentAccumulator epipolar, raw;
  std::vector<ViewParams> params_of[2];
  std::vector<cv::Point2f> rl, rr;
  CameraQuality* cams[2] = {&rep.left, &rep.right};
  for (size_t i = 0; i < used.size(); ++i) {
    const StereoView& v = *used[i];
    rep.used_pairs.push_back(v.name);
    const double el = s.per_view.at<double>(static_cast<int>(i), 0);
    const double er = s.per_view.at<double>(static_cast<int>(i), 1);
    rep.left.per_view_rms_px.push_back(el);
    rep.right.per_view_rms_px.push_back(er);
    rep.per_view_rms_px.push_back(std::sqrt(0.5 * (el * el + er * er)));
    rectify_points(rig, false, v.left_px, rl);
    rectify_points(rig, true, v.right_px, rr);
    epipolar.add(rl, rr);
    raw.add(v.left_px, v.right_px);
    params_of[0].push_back(view_params(v.left_px, board.inner_corners, image_size));
    params_of[1].push_back(view_params(v.right_px, board.inner_corners, image_size));
  }
  for (int cam = 0; cam < 2; ++cam) {
    const cv::Mat& K = s.K[cam];
    cams[cam]->fx = K.at<double>(0, 0);
    cams[cam]->fy = K.at<double>(1, 1);
    cams[cam]->cx = K.at<double>(0, 2);
    cams[cam]->cy = K.at<double>(1, 2);
    cams[cam]->rms_px = rms_of(cams[cam]->per_view_rms_px);
    cams[cam]->mono_rms_px = s.mono_rms[cam];
    cams[cam]->coverage = coverage(params_of[cam], params.coverage_ranges);
  }
  rep.coverage = rep.left.coverage;
  rep.epipolar_rms_px = epipolar.result().rms_px;
  rep.vertical_misalignment = raw.result();
  rep.rectify_recommended = rep.vertical_misalignment.rms_px >= params.skip_rectify_below_px;
  rep.rectify = params.rectify == RectifyPolicy::kAlways ||
                (params.rectify == RectifyPolicy::kAuto && rep.rectify_recommended);
  if (!rep.rectify) set_pass_through_rectification(rig);
  rig.validate();
  return out;
}

RigCheck check_stereo_rig(const StereoRig& rig, const std::vector<StereoView>& views,
                          cv::Size image_size, double skip_rectify_below_px) {
  rig.validate();
  require(skip_rectify_below_px >= 0.0, "check_stereo_rig: skip_rectify_below_px must be >= 0");
  require(image_size == rig.image_size,
          "the images are " + std::to_string(image_size.width) + "x" +
              std::to_string(image_size.height) + " but the rig was calibrated for " +
              std::to_string(rig.image_size.width) + "x" + std::to_string(rig.image_size.height));
  RigCheck c;
  c.pairs_total = static_cast<int>(views.size());
  c.rig_rectifies = rig.rectify;
  c.skip_rectify_below_px = skip_rectify_below_px;
  VerticalMisalignmentAccumulator output, rectified, raw;
  std::vector<cv::Point2f> l, r;
  for (const StereoView& v : views) {
    if (!v.found() || v.left_px.size() != v.right_px.size()) {
      c.failed_pairs.push_back(v.name);
      continue;
    }
    ++c.pairs_detected;
    to_rectifier_output(rig, false, v.left_px, l);
    to_rectifier_output(rig, true, v.right_px, r);
    VerticalMisalignmentAccumulator pair;
    pair.add(l, r);
    output.add(l, r);
    c.per_pair_epipolar_rms_px.push_back(pair.result().rms_px);
    rectify_points(rig, false, v.left_px, l);
    rectify_points(rig, true, v.right_px, r);
    rectified.add(l, r);
    raw.add(v.left_px, v.right_px);
  }
  require(c.pairs_detected > 0,
          "check_stereo_rig: the board was found in both images of none of "
          "the " +
              std::to_string(views.size()) + " pairs");
  c.epipolar_rms_px = output.result().rms_px;
  c.rectified_epipolar_rms_px = rectified.result().rms_px;
  c.vertical_misalignment = raw.result();
  c.rectify_recommended = c.vertical_misalignment.rms_px >= skip_rectify_below_px;
  return c;
}

}  // namespace svnav
