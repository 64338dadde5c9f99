// PoseCorrector: 2D correlative scan-to-map matching of each frame's stereo obstacle points.
//
// The reference map counts, per cell, the frames whose obstacle points fell into it (at their
// corrected poses). For a new frame, the likelihood field of the map's surface cells near the
// frame, exp(-d^2 / (2 sigma^2)) with d from OpenCV's exact Euclidean distance transform, is
// searched exhaustively over a small window of poses around the odometry prediction (Olson,
// "Real-time correlative scan matching", 2009; the brute-force variant: the window is small).
// PCL's ICP/NDT would register the 3D frame cloud instead, but a frame sees one or two walls
// over a 60 degree field of view: point-to-point ICP slides along them and needs a good
// overlap test anyway, while the exhaustive search is bounded, deterministic and has its
// acceptance test (overlap) built in.
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include "../map2d/lattice.hpp"  // map2d::grow_layers (internal, header-only)
#include "svnav/error.hpp"
#include "svnav/reconstruction.hpp"

namespace svnav {
namespace {

template <typename T>
void check(bool ok, const char* field, const char* rule, T value) {
  if (!ok) {
    std::ostringstream msg;
    msg << "PoseCorrectionParams." << field << " must be " << rule << ", got " << value;
    throw Error(msg.str());
  }
}

}  // namespace

void PoseCorrectionParams::validate() const {
  check(resolution_m >= 0.005 && resolution_m <= 0.2, "resolution_m", "in [0.005, 0.2] m",
        resolution_m);
  check(std::isfinite(obstacle_min_height_m) && std::isfinite(obstacle_max_height_m) &&
            obstacle_max_height_m > obstacle_min_height_m,
        "obstacle_max_height_m", "above obstacle_min_height_m", obstacle_max_height_m);
  check(max_range_m > 0.0 && max_range_m <= 20.0, "max_range_m", "in (0, 20] m", max_range_m);
  check(min_points_per_cell >= 1, "min_points_per_cell", ">= 1", min_points_per_cell);
  check(search_xy_m >= 0.0 && search_xy_m <= 1.0, "search_xy_m", "in [0, 1] m", search_xy_m);
  check(step_xy_m > 0.0 && step_xy_m <= 0.2, "step_xy_m", "in (0, 0.2] m", step_xy_m);
  check(search_theta_rad >= 0.0 && search_theta_rad <= deg_to_rad(45.0), "search_theta_rad",
        "in [0, 45 deg]", search_theta_rad);
  check(step_theta_rad > 0.0 && step_theta_rad <= deg_to_rad(10.0), "step_theta_rad",
        "in (0, 10 deg]", step_theta_rad);
  check(sigma_m > 0.0 && sigma_m <= 1.0, "sigma_m", "in (0, 1] m", sigma_m);
  check(prior_weight >= 0.0 && prior_weight <= 10.0, "prior_weight", "in [0, 10]", prior_weight);
  check(min_cells >= 1, "min_cells", ">= 1", min_cells);
  check(max_search_xy_m >= search_xy_m && max_search_xy_m <= 2.0, "max_search_xy_m",
        "in [search_xy_m, 2] m", max_search_xy_m);
  check(max_search_theta_rad >= search_theta_rad && max_search_theta_rad <= deg_to_rad(45.0),
        "max_search_theta_rad", "in [search_theta_rad, 45 deg]", max_search_theta_rad);
  check(search_growth >= 0.0 && search_growth <= 10.0, "search_growth", "in [0, 10]",
        search_growth);
  check(max_unchecked_m > 0.0, "max_unchecked_m", "> 0", max_unchecked_m);
  check(max_unchecked_rad > 0.0, "max_unchecked_rad", "> 0", max_unchecked_rad);
  check(min_peak >= 0.0 && min_peak <= 1.0, "min_peak", "in [0, 1]", min_peak);
  check(min_gain >= 0.0 && min_gain <= 1.0, "min_gain", "in [0, 1]", min_gain);
  check(min_overlap > 0.0 && min_overlap <= 1.0, "min_overlap", "in (0, 1]", min_overlap);
  check(map_min_frames >= 1 && map_min_frames < 65535, "map_min_frames", "in 1..65534",
        map_min_frames);
}

struct PoseCorrector::Impl {
  PoseCorrectionParams params;
  // Reference map: frames per cell (CV_16UC1, saturating) on the lattice of resolution_m, cell
  // (row, col) at lattice index (row0 + row, col0 + col); grows by whole cells.
  cv::Mat frames_per_cell;
  cv::Mat last_frame_of_cell;  // CV_32SC1: index of the last frame that counted the cell
  int64_t col0 = 0, row0 = 0;
  int32_t frame_index = 0;
  // Robot-frame binning scratch: a square of side 2 * max_range_m around the robot.
  cv::Mat robot_counts;  // CV_16UC1
  int robot_half = 0;    // cells from the robot to the square's edge
  std::vector<cv::Point> touched;
  std::vector<Eigen::Vector2d> cells;  // the frame's cell centres, robot frame
  // Likelihood field of the ROI around the frame.
  cv::Mat surface_free, distance, likelihood;
  std::vector<Eigen::Vector2f> rotated;
  bool have_last = false;
  Pose2D last_odometry, last_corrected;
  double unchecked_m = 0.0, unchecked_rad = 0.0;  // odometry since the last registered frame

  explicit Impl(const PoseCorrectionParams& p) : params(p) {
    params.validate();
    robot_half = static_cast<int>(std::ceil(params.max_range_m / params.resolution_m)) + 1;
    robot_counts = cv::Mat::zeros(2 * robot_half, 2 * robot_half, CV_16UC1);
  }

  int64_t lattice(double v) const {
    return static_cast<int64_t>(std::floor(v / params.resolution_m));
  }

  void ensure(int64_t c_lo, int64_t r_lo, int64_t c_hi, int64_t r_hi) {
    const bool none = frames_per_cell.empty();
    if (!none && c_lo >= col0 && r_lo >= row0 && c_hi < col0 + frames_per_cell.cols &&
        r_hi < row0 + frames_per_cell.rows) {
      return;
    }
    const int64_t margin = static_cast<int64_t>(std::ceil(2.0 / params.resolution_m));
    int64_t nc0 = c_lo - margin, nr0 = r_lo - margin, nc1 = c_hi + margin, nr1 = r_hi + margin;
    if (!none) {
      nc0 = std::min(nc0, col0);
      nr0 = std::min(nr0, row0);
      nc1 = std::max(nc1, col0 + frames_per_cell.cols - 1);
      nr1 = std::max(nr1, row0 + frames_per_cell.rows - 1);
    }
    require(nc1 - nc0 < 40000 && nr1 - nr0 < 40000,
            "PoseCorrector: the map would grow beyond 40000 cells (broken poses)");
    map2d::grow_layers({{&frames_per_cell, CV_16UC1, cv::Scalar(0)},
                        {&last_frame_of_cell, CV_32SC1, cv::Scalar(-1)}},
                       {static_cast<int>(nc1 - nc0 + 1), static_cast<int>(nr1 - nr0 + 1)},
                       {static_cast<int>(col0 - nc0), static_cast<int>(row0 - nr0)});
    col0 = nc0;
    row0 = nr0;
  }

  // The frame's obstacle cells (robot frame, cell centres) into `cells`.
  void bin(const std::vector<Eigen::Vector3f>& points) {
    cells.clear();
    touched.clear();
    const float z_lo = static_cast<float>(params.obstacle_min_height_m);
    const float z_hi = static_cast<float>(params.obstacle_max_height_m);
    const double inv = 1.0 / params.resolution_m, r2 = params.max_range_m * params.max_range_m;
    for (const Eigen::Vector3f& p : points) {
      if (!(p.z() >= z_lo && p.z() <= z_hi)) continue;  // also drops NaN
      const double x = p.x(), y = p.y();
      if (!(x * x + y * y <= r2)) continue;
      const int c = static_cast<int>(std::floor(x * inv)) + robot_half;
      const int r = static_cast<int>(std::floor(y * inv)) + robot_half;
      if (c < 0 || r < 0 || c >= robot_counts.cols || r >= robot_counts.rows) continue;
      uint16_t& n = robot_counts.at<uint16_t>(r, c);
      if (n == 0) touched.emplace_back(c, r);
      if (n < std::numeric_limits<uint16_t>::max()) ++n;
    }
    for (const cv::Point& t : touched) {
      uint16_t& n = robot_counts.at<uint16_t>(t.y, t.x);
      if (n >= params.min_points_per_cell) {
        cells.emplace_back((t.x - robot_half + 0.5) * params.resolution_m,
                           (t.y - robot_half + 0.5) * params.resolution_m);
      }
      n = 0;
    }
  }

  // Adds the frame's cells at `pose` to the map (each map cell once per frame).
  void add_to_map(const Pose2D& pose) {
    ++frame_index;
    if (cells.empty()) return;
    const double c = std::cos(pose.theta_rad), s = std::sin(pose.theta_rad);
    int64_t c_lo = std::numeric_limits<int64_t>::max(), r_lo = c_lo, c_hi = -c_lo, r_hi = -c_lo;
    for (const Eigen::Vector2d& q : cells) {
      const int64_t col = lattice(pose.x_m + c * q.x() - s * q.y());
      const int64_t row = lattice(pose.y_m + s * q.x() + c * q.y());
      c_lo = std::min(c_lo, col);
      c_hi = std::max(c_hi, col);
      r_lo = std::min(r_lo, row);
      r_hi = std::max(r_hi, row);
    }
    ensure(c_lo, r_lo, c_hi, r_hi);
    for (const Eigen::Vector2d& q : cells) {
      const int col = static_cast<int>(lattice(pose.x_m + c * q.x() - s * q.y()) - col0);
      const int row = static_cast<int>(lattice(pose.y_m + s * q.x() + c * q.y()) - row0);
      int32_t& last = last_frame_of_cell.at<int32_t>(row, col);
      if (last == frame_index) continue;
      last = frame_index;
      uint16_t& n = frames_per_cell.at<uint16_t>(row, col);
      if (n < std::numeric_limits<uint16_t>::max()) ++n;
    }
  }

  // The likelihood field at ROI cell coordinates (u, v) (cell centres at + 0.5), bilinear;
  // 0 outside the ROI.
  float field_at(float u, float v) const {
    const float x = u - 0.5f, y = v - 0.5f;
    const int c = static_cast<int>(std::floor(x)), r = static_cast<int>(std::floor(y));
    if (c < 0 || r < 0 || c + 1 >= likelihood.cols || r + 1 >= likelihood.rows) return 0.0f;
    const float fx = x - static_cast<float>(c), fy = y - static_cast<float>(r);
    const float* a = likelihood.ptr<float>(r) + c;
    const float* b = likelihood.ptr<float>(r + 1) + c;
    return (1.0f - fy) * ((1.0f - fx) * a[0] + fx * a[1]) + fy * ((1.0f - fx) * b[0] + fx * b[1]);
  }

  // Mean field value of the frame's cells at `pose`; `rc0`, `rr0`: the ROI's lattice corner.
  double mean_at(const Pose2D& pose, int64_t rc0, int64_t rr0, int* within = nullptr) const {
    const double res = params.resolution_m;
    const double ct = std::cos(pose.theta_rad), st = std::sin(pose.theta_rad);
    const double bx = (pose.x_m - static_cast<double>(rc0) * res) / res;
    const double by = (pose.y_m - static_cast<double>(rr0) * res) / res;
    const double near = std::exp(-2.0);  // within 2 sigma
    double sum = 0.0;
    int n = 0;
    for (const Eigen::Vector2d& q : cells) {
      const double l = field_at(static_cast<float>(bx + (ct * q.x() - st * q.y()) / res),
                                static_cast<float>(by + (st * q.x() + ct * q.y()) / res));
      sum += l;
      n += l >= near;
    }
    if (within) *within = n;
    return sum / static_cast<double>(cells.size());
  }

  // Exhaustive search of the poses centre + (ix step_xy, iy step_xy, it step_th), |i| <= n,
  // for the best mean likelihood minus the prior cost (quadratic in the offset from
  // `predicted`, prior_weight at the window's edge wxy / wth).
  double search(const Pose2D& centre, int n_xy, double step_xy, int n_th, double step_th,
                const Pose2D& predicted, double wxy, double wth, int64_t rc0, int64_t rr0,
                Pose2D& best_pose) {
    const double res = params.resolution_m;
    const double inv_n = 1.0 / static_cast<double>(cells.size());
    const double xy_scale = wxy > 0.0 ? 1.0 / (wxy * wxy) : 0.0;
    const double th_scale = wth > 0.0 ? 1.0 / (wth * wth) : 0.0;
    double best = -std::numeric_limits<double>::infinity();
    rotated.resize(cells.size());
    for (int it = -n_th; it <= n_th; ++it) {
      const double th = centre.theta_rad + it * step_th;
      const double dth = wrap_angle(th - predicted.theta_rad);
      const double ct = std::cos(th), st = std::sin(th);
      const double bx = (centre.x_m - static_cast<double>(rc0) * res) / res;
      const double by = (centre.y_m - static_cast<double>(rr0) * res) / res;
      for (std::size_t i = 0; i < cells.size(); ++i) {
        const Eigen::Vector2d& q = cells[i];
        rotated[i] = Eigen::Vector2f(static_cast<float>(bx + (ct * q.x() - st * q.y()) / res),
                                     static_cast<float>(by + (st * q.x() + ct * q.y()) / res));
      }
      for (int iy = -n_xy; iy <= n_xy; ++iy) {
        const float oy = static_cast<float>(iy * step_xy / res);
        for (int ix = -n_xy; ix <= n_xy; ++ix) {
          const float ox = static_cast<float>(ix * step_xy / res);
          double sum = 0.0;
          for (const Eigen::Vector2f& u : rotated) sum += field_at(u.x() + ox, u.y() + oy);
          const double x = centre.x_m + ix * step_xy, y = centre.y_m + iy * step_xy;
          const double dx = x - predicted.x_m, dy = y - predicted.y_m;
          const double value = sum * inv_n - params.prior_weight * ((dx * dx + dy * dy) * xy_scale +
                                                                    dth * dth * th_scale);
          if (value > best) {
            best = value;
            best_pose = {x, y, wrap_angle(th)};
          }
        }
      }
    }
    return best;
  }

  // Registers `cells` around `predicted` within +- wxy, +- wth; fills `out` (pose, overlap,
  // score, accepted). Returns false when the map has no surface near the frame.
  bool match(const Pose2D& predicted, double wxy, double wth, PoseCorrection& out) {
    const PoseCorrectionParams& P = params;
    const double res = P.resolution_m;
    // ROI on the map lattice: the frame at the prediction plus the search reach and 3 sigma.
    const double reach = wxy + P.max_range_m * std::sin(wth) + 3.0 * P.sigma_m + res;
    double min_x = std::numeric_limits<double>::infinity(), min_y = min_x, max_x = -min_x,
           max_y = -min_x;
    const double c = std::cos(predicted.theta_rad), s = std::sin(predicted.theta_rad);
    for (const Eigen::Vector2d& q : cells) {
      const double x = predicted.x_m + c * q.x() - s * q.y();
      const double y = predicted.y_m + s * q.x() + c * q.y();
      min_x = std::min(min_x, x);
      max_x = std::max(max_x, x);
      min_y = std::min(min_y, y);
      max_y = std::max(max_y, y);
    }
    const int64_t rc0 = lattice(min_x - reach), rr0 = lattice(min_y - reach);
    const int64_t rc1 = lattice(max_x + reach), rr1 = lattice(max_y + reach);
    const int roi_cols = static_cast<int>(rc1 - rc0 + 1),
              roi_rows = static_cast<int>(rr1 - rr0 + 1);
    // Surface cells of the map inside the ROI (0), everything else 255.
    surface_free.create(roi_rows, roi_cols, CV_8UC1);
    surface_free.setTo(255);
    const cv::Rect map_rect(0, 0, frames_per_cell.cols, frames_per_cell.rows);
    const cv::Rect roi_in_map(static_cast<int>(rc0 - col0), static_cast<int>(rr0 - row0), roi_cols,
                              roi_rows);
    const cv::Rect common = map_rect & roi_in_map;
    if (common.area() == 0) return false;
    cv::Mat below;
    cv::compare(frames_per_cell(common), P.map_min_frames, below, cv::CMP_LT);
    below.copyTo(surface_free(common - roi_in_map.tl()));
    if (cv::countNonZero(surface_free) == roi_rows * roi_cols) return false;  // no surface near
    cv::distanceTransform(surface_free, distance, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
    // likelihood = exp(-(d res)^2 / (2 sigma^2))
    const double k = -(res * res) / (2.0 * P.sigma_m * P.sigma_m);
    cv::multiply(distance, distance, likelihood, k);
    cv::exp(likelihood, likelihood);

    // Coarse to fine: at most kSteps steps per side over the window, then the base steps
    // around the coarse optimum.
    constexpr int kSteps = 8;
    const double sxy = std::max(P.step_xy_m, wxy / kSteps);
    const double sth = std::max(P.step_theta_rad, wth / kSteps);
    Pose2D best_pose = predicted;
    double best = search(predicted, static_cast<int>(std::floor(wxy / sxy + 1e-9)), sxy,
                         static_cast<int>(std::floor(wth / sth + 1e-9)), sth, predicted, wxy, wth,
                         rc0, rr0, best_pose);
    if (sxy > P.step_xy_m || sth > P.step_theta_rad) {
      const Pose2D coarse = best_pose;
      best = search(coarse, static_cast<int>(std::ceil(sxy / P.step_xy_m)), P.step_xy_m,
                    static_cast<int>(std::ceil(sth / P.step_theta_rad)), P.step_theta_rad,
                    predicted, wxy, wth, rc0, rr0, best_pose);
    }
    // A better pose must be clearly better: on a flat likelihood (one wall, sparse points) the
    // maximum is noise, and accepting it would random-walk the trajectory.
    if (best - mean_at(predicted, rc0, rr0) < P.min_gain) best_pose = predicted;
    // The optimum must be a peak: shifted by 2 sigma in any direction the score must fall by
    // min_peak. Along a single wall (or a row of collinear cells) it does not, and the
    // position along it is the odometry's, not the matcher's.
    const double top = mean_at(best_pose, rc0, rr0);
    for (int k = 0; k < 8; ++k) {
      const double a = k * kPi / 8.0, d = 2.0 * P.sigma_m;
      for (double sign : {-1.0, 1.0}) {
        const Pose2D shifted{best_pose.x_m + sign * d * std::cos(a),
                             best_pose.y_m + sign * d * std::sin(a), best_pose.theta_rad};
        if (top - mean_at(shifted, rc0, rr0) < P.min_peak) {
          best_pose = predicted;
          break;
        }
      }
    }

    int within = 0;
    out.score = mean_at(best_pose, rc0, rr0, &within);
    out.overlap = within / static_cast<double>(cells.size());
    if (out.overlap >= P.min_overlap) {
      out.accepted = true;
      out.T_world_robot = best_pose;
    }
    return true;
  }
};

PoseCorrector::PoseCorrector(const PoseCorrectionParams& params)
    : impl_(std::make_unique<Impl>(params)) {}
PoseCorrector::~PoseCorrector() = default;
PoseCorrector::PoseCorrector(PoseCorrector&&) noexcept = default;
PoseCorrector& PoseCorrector::operator=(PoseCorrector&&) noexcept = default;

const PoseCorrectionParams& PoseCorrector::params() const {
  return impl_->params;
}

int64_t PoseCorrector::map_cells() const {
  if (impl_->frames_per_cell.empty()) return 0;
  cv::Mat enough;
  cv::compare(impl_->frames_per_cell, impl_->params.map_min_frames, enough, cv::CMP_GE);
  return cv::countNonZero(enough);
}

PoseCorrection PoseCorrector::correct(const Pose2D& odometry,
                                      const std::vector<Eigen::Vector3f>& points_robot_m) {
  const auto t0 = std::chrono::steady_clock::now();
  require(std::isfinite(odometry.x_m) && std::isfinite(odometry.y_m) &&
              std::isfinite(odometry.theta_rad),
          "PoseCorrector::correct: odometry pose is not finite");
  Impl& m = *impl_;
  PoseCorrection out;
  out.predicted =
      m.have_last ? m.last_corrected * (m.last_odometry.inverse() * odometry) : odometry;
  out.T_world_robot = out.predicted;
  m.bin(points_robot_m);
  out.cells = static_cast<int>(m.cells.size());
  const PoseCorrectionParams& P = m.params;
  // The odometry since the last registered frame is unchecked: the window grows with it.
  if (m.have_last) {
    const Pose2D step = m.last_odometry.inverse() * odometry;
    m.unchecked_m += std::hypot(step.x_m, step.y_m);
    m.unchecked_rad += std::abs(step.theta_rad);
  }
  const double wxy = std::min(P.max_search_xy_m, P.search_xy_m + P.search_growth * m.unchecked_m +
                                                     P.search_growth * m.unchecked_rad);
  const double wth =
      std::min(P.max_search_theta_rad, P.search_theta_rad + P.search_growth * m.unchecked_rad);
  out.search_xy_m = wxy;
  out.search_theta_rad = wth;
  bool near_map = false;
  if (out.cells >= P.min_cells && !m.frames_per_cell.empty()) {
    near_map = m.match(out.predicted, wxy, wth, out);
  }
  if (out.accepted) m.unchecked_m = m.unchecked_rad = 0.0;
  // A frame joins the reference map when it was registered, when it sees only unmapped space
  // (nothing to contradict), or when little odometry went unchecked since the last registered
  // frame. A frame that overlaps the map but does not register after a long unchecked stretch
  // stays out: a drift the matcher could not see (a turn in a corner where the camera sees
  // nothing) would otherwise be built into the map next to the old surfaces and locked in.
  if (out.accepted || !near_map ||
      (m.unchecked_m <= P.max_unchecked_m && m.unchecked_rad <= P.max_unchecked_rad)) {
    m.add_to_map(out.T_world_robot);
  } else {
    ++m.frame_index;
  }
  m.have_last = true;
  m.last_odometry = odometry;
  m.last_corrected = out.T_world_robot;
  out.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace svnav
