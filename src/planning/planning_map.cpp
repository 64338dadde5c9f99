// PlanningGrid and PlanningMap: the online occupancy grid classified and inflated for planning.
//
// Inflation is a binary dilation (cv::dilate) of the obstacle mask with a disk, redone only in
// the window an update can have touched: the window is grown by the disk radius to read the
// obstacles that can inflate into it, dilated, and written back. This is exact (the same result
// as a full dilation) and costs O(window * disk) instead of O(grid * disk).
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "svnav/error.hpp"
#include "svnav/planning.hpp"

namespace svnav {
namespace {

std::string num(double v) {
  return std::to_string(v);
}

// Lattice index of a coordinate (floor(v / res)).
int64_t lattice(double v, double res) {
  return static_cast<int64_t>(std::floor(v / res + 1e-9));
}

}  // namespace

std::optional<cv::Point> PlanningGrid::cell_at(const Eigen::Vector2d& p_m) const {
  if (!std::isfinite(p_m.x()) || !std::isfinite(p_m.y())) return std::nullopt;
  const double cx = std::floor((p_m.x() - origin_m.x()) / resolution_m);
  const double cy = std::floor((p_m.y() - origin_m.y()) / resolution_m);
  if (cx < 0 || cy < 0 || cx >= cells.cols || cy >= cells.rows) return std::nullopt;
  return cv::Point(static_cast<int>(cx), static_cast<int>(cy));
}

Eigen::Vector2d PlanningGrid::cell_center(const cv::Point& cell) const {
  return origin_m + resolution_m * Eigen::Vector2d(cell.x + 0.5, cell.y + 0.5);
}

cv::Mat inflation_kernel(double radius_m, double resolution_m) {
  require(resolution_m > 0.0 && radius_m >= 0.0 && std::isfinite(radius_m),
          "inflation_kernel: radius must be >= 0 and resolution > 0");
  const int k = static_cast<int>(std::floor(radius_m / resolution_m + 1e-9));
  cv::Mat kernel(2 * k + 1, 2 * k + 1, CV_8UC1, cv::Scalar(0));
  for (int dy = -k; dy <= k; ++dy)
    for (int dx = -k; dx <= k; ++dx)
      if (dx * dx + dy * dy <= k * k) kernel.at<uint8_t>(dy + k, dx + k) = 1;
  return kernel;
}

PlanningGrid PlanningGrid::from_masks(const cv::Mat& occupied, const cv::Mat& known,
                                      double resolution_m, const Eigen::Vector2d& origin_m,
                                      double inflation_radius_m) {
  require(occupied.type() == CV_8UC1 && known.type() == CV_8UC1 && !occupied.empty() &&
              occupied.size() == known.size(),
          "PlanningGrid::from_masks: occupied and known must be non-empty CV_8UC1 of one size");
  require(resolution_m > 0.0 && std::isfinite(origin_m.x()) && std::isfinite(origin_m.y()),
          "PlanningGrid::from_masks: resolution must be > 0 and origin finite");
  PlanningGrid grid;
  grid.resolution_m = resolution_m;
  grid.origin_m = origin_m;
  cv::Mat dilated;
  cv::dilate(occupied, dilated, inflation_kernel(inflation_radius_m, resolution_m), {-1, -1}, 1,
             cv::BORDER_CONSTANT, cv::Scalar(0));
  grid.cells.create(occupied.size(), CV_8UC1);
  for (int r = 0; r < occupied.rows; ++r) {
    const uint8_t* o = occupied.ptr<uint8_t>(r);
    const uint8_t* d = dilated.ptr<uint8_t>(r);
    const uint8_t* k = known.ptr<uint8_t>(r);
    uint8_t* out = grid.cells.ptr<uint8_t>(r);
    for (int c = 0; c < occupied.cols; ++c) {
      out[c] = o[c] ? kOccupied : d[c] ? kInflated : k[c] ? kFree : kUnknown;
    }
  }
  return grid;
}

void PlanningMapParams::validate() const {
  grid.validate();
  require(robot_radius_m > 0.0 && robot_radius_m < 10.0,
          "PlanningMapParams.robot_radius_m must be in (0, 10), got " + num(robot_radius_m));
  require(
      inflation_margin_m >= 0.0 && inflation_margin_m < 10.0,
      "PlanningMapParams.inflation_margin_m must be in [0, 10), got " + num(inflation_margin_m));
  require(std::isfinite(occupied_log_odds) && occupied_log_odds > 0.0,
          "PlanningMapParams.occupied_log_odds must be > 0, got " + num(occupied_log_odds));
  require(
      std::isfinite(free_log_odds) && free_log_odds <= occupied_log_odds,
      "PlanningMapParams.free_log_odds must be <= occupied_log_odds, got " + num(free_log_odds));
  require(confirm_viewpoints >= 1 && confirm_viewpoints <= 255,
          "PlanningMapParams.confirm_viewpoints must be in [1, 255], got " +
              std::to_string(confirm_viewpoints));
  require(std::isfinite(viewpoint_spacing_m) && viewpoint_spacing_m > 0.0,
          "PlanningMapParams.viewpoint_spacing_m must be > 0, got " + num(viewpoint_spacing_m));
  require(std::isfinite(viewpoint_turn_deg) && viewpoint_turn_deg > 0.0,
          "PlanningMapParams.viewpoint_turn_deg must be > 0, got " + num(viewpoint_turn_deg));
  require(std::isfinite(confirm_max_sonar_range_m) && confirm_max_sonar_range_m > 0.0,
          "PlanningMapParams.confirm_max_sonar_range_m must be > 0, got " +
              num(confirm_max_sonar_range_m));
  require(std::isfinite(reserve_margin_m) && reserve_margin_m >= 0.0 && reserve_margin_m <= 100.0,
          "PlanningMapParams.reserve_margin_m must be in [0, 100], got " + num(reserve_margin_m));
}

PlanningMap::PlanningMap(const PlanningMapParams& params)
    : params_(params), occupancy_((params.validate(), params.grid)) {
  planning_.resolution_m = params_.grid.resolution_m;
  kernel_ = inflation_kernel(params_.inflation_radius_m(), params_.grid.resolution_m);
}

void PlanningMap::require_region(const Eigen::Vector2d& min_m, const Eigen::Vector2d& max_m) {
  require(min_m.allFinite() && max_m.allFinite() && (max_m.array() >= min_m.array()).all(),
          "PlanningMap::require_region: the box must be finite with max >= min");
  require((max_m - min_m).maxCoeff() <= params_.grid.max_extent_m,
          "PlanningMap::require_region: the box is larger than grid.max_extent_m");
  if (has_region_) {
    region_min_m_ = region_min_m_.cwiseMin(min_m);
    region_max_m_ = region_max_m_.cwiseMax(max_m);
  } else {
    region_min_m_ = min_m;
    region_max_m_ = max_m;
    has_region_ = true;
  }
  occ_rows_ = -1;  // forces a rebuild
  sync_extent();
}

void PlanningMap::sync_extent() {
  const bool occ_same = occupancy_.rows() == occ_rows_ && occupancy_.cols() == occ_cols_ &&
                        occupancy_.origin_m() == occ_origin_m_;
  if (occ_same && !planning_.cells.empty()) return;
  const double res = params_.grid.resolution_m;
  int64_t c0 = std::numeric_limits<int64_t>::max(), r0 = c0;
  int64_t c1 = std::numeric_limits<int64_t>::min(), r1 = c1;
  const int64_t oc = lattice(occupancy_.origin_m().x(), res);
  const int64_t orow = lattice(occupancy_.origin_m().y(), res);
  if (!occupancy_.empty()) {
    c0 = oc;
    r0 = orow;
    c1 = oc + occupancy_.cols();
    r1 = orow + occupancy_.rows();
  }
  if (has_region_) {
    c0 = std::min(c0, lattice(region_min_m_.x(), res));
    r0 = std::min(r0, lattice(region_min_m_.y(), res));
    c1 = std::max(c1, lattice(region_max_m_.x(), res) + 1);
    r1 = std::max(r1, lattice(region_max_m_.y(), res) + 1);
  }
  occ_rows_ = occupancy_.rows();
  occ_cols_ = occupancy_.cols();
  occ_origin_m_ = occupancy_.origin_m();
  if (c0 > c1) {  // nothing yet
    planning_.cells.release();
    return;
  }
  const int cols = static_cast<int>(c1 - c0), rows = static_cast<int>(r1 - r0);
  require(
      cols * res <= params_.grid.max_extent_m * 2 && rows * res <= params_.grid.max_extent_m * 2,
      "PlanningMap: the planning grid would exceed twice grid.max_extent_m");
  const cv::Point offset(static_cast<int>(oc - c0), static_cast<int>(orow - r0));
  const Eigen::Vector2d origin(c0 * res, r0 * res);
  if (!planning_.cells.empty() && origin == planning_.origin_m && cols == planning_.cols() &&
      rows == planning_.rows()) {
    // The occupancy grid grew inside the planning grid: its new cells hold no reading (the
    // update that grew it re-classifies the window it touched), so every class stands.
    offset_cells_ = offset;
    return;
  }
  // The planning layers are views into stores allocated reserve_margin_m beyond the extent on
  // every side, on the same lattice. A growth within the stores moves the views and copies
  // nothing: the store cells outside the old view were never written (unknown, no evidence),
  // and the occupancy grid's new cells hold no reading except in the window of the update that
  // grew it, which that update re-classifies. So the result is the full rebuild's at no cost
  // (the growth was the update's maximum time, docs/planning.md). A growth beyond the stores
  // allocates larger ones and copies the layers over by the lattice shift.
  const cv::Rect need(static_cast<int>(c0 - store_c0_), static_cast<int>(r0 - store_r0_), cols,
                      rows);
  const bool fits = !store_cells_.empty() &&
                    (need & cv::Rect(0, 0, store_cells_.cols, store_cells_.rows)) == need;
  const bool had_cells = !planning_.cells.empty();
  if (!fits) {
    const int64_t m = static_cast<int64_t>(std::ceil(params_.reserve_margin_m / res));
    const int64_t s_c0 = c0 - m, s_r0 = r0 - m;
    const int s_cols = cols + static_cast<int>(2 * m), s_rows = rows + static_cast<int>(2 * m);
    cv::Mat cells(s_rows, s_cols, CV_8UC1, cv::Scalar(PlanningGrid::kUnknown));
    cv::Mat evidence(s_rows, s_cols, CV_8UC1, cv::Scalar(0));
    cv::Mat vp(s_rows, s_cols, CV_32SC1, cv::Scalar(-1));
    if (!store_cells_.empty()) {
      const cv::Point shift(static_cast<int>(store_c0_ - s_c0), static_cast<int>(store_r0_ - s_r0));
      const cv::Rect dst = cv::Rect(shift, store_cells_.size()) & cv::Rect(0, 0, s_cols, s_rows);
      if (!dst.empty()) {
        const cv::Rect src(dst.tl() - shift, dst.size());
        store_cells_(src).copyTo(cells(dst));
        store_evidence_(src).copyTo(evidence(dst));
        store_vp_(src).copyTo(vp(dst));
      }
    }
    store_cells_ = cells;
    store_evidence_ = evidence;
    store_vp_ = vp;
    store_c0_ = s_c0;
    store_r0_ = s_r0;
    store_occupied_ = cv::Mat::zeros(s_rows, s_cols, CV_8UC1);
    store_dilated_ = cv::Mat::zeros(s_rows, s_cols, CV_8UC1);
    store_class_ = cv::Mat::zeros(s_rows, s_cols, CV_8UC1);
  }
  const cv::Rect view(static_cast<int>(c0 - store_c0_), static_cast<int>(r0 - store_r0_), cols,
                      rows);
  planning_.cells = store_cells_(view);
  evidence_ = store_evidence_(view);
  evidence_vp_ = store_vp_(view);
  occupied_scratch_ = store_occupied_(view);
  dilated_scratch_ = store_dilated_(view);
  class_scratch_ = store_class_(view);
  planning_.origin_m = origin;
  planning_.resolution_m = res;
  offset_cells_ = offset;
  ++version_;
  // Without a previous grid (the first reading, or a region set before any) nothing is known
  // yet but the occupancy grid's own cells: classify them all.
  if (!had_cells) refresh(cv::Rect(0, 0, cols, rows));
}

cv::Rect PlanningMap::window_around(double min_x, double min_y, double max_x, double max_y) const {
  const double res = planning_.resolution_m;
  const int x0 = static_cast<int>(std::floor((min_x - planning_.origin_m.x()) / res));
  const int y0 = static_cast<int>(std::floor((min_y - planning_.origin_m.y()) / res));
  const int x1 = static_cast<int>(std::floor((max_x - planning_.origin_m.x()) / res)) + 1;
  const int y1 = static_cast<int>(std::floor((max_y - planning_.origin_m.y()) / res)) + 1;
  return cv::Rect(x0, y0, x1 - x0, y1 - y0) & cv::Rect(0, 0, planning_.cols(), planning_.rows());
}

void PlanningMap::refresh(const cv::Rect& touched) {
  changed_ = cv::Rect();
  if (touched.empty()) return;
  const int k = kernel_.rows / 2;
  const cv::Rect all(0, 0, planning_.cols(), planning_.rows());
  // Cells whose class can change: the touched cells and everything within the inflation radius
  // of them; to dilate those, the obstacles within the radius of that window are read.
  const cv::Rect window =
      cv::Rect(touched.x - k, touched.y - k, touched.width + 2 * k, touched.height + 2 * k) & all;
  const cv::Rect read =
      cv::Rect(window.x - k, window.y - k, window.width + 2 * k, window.height + 2 * k) & all;
  const int occ_thr = static_cast<int>(params_.occupied_log_odds * OccupancyGrid::kLogOddsScale);
  const int free_thr = static_cast<int>(params_.free_log_odds * OccupancyGrid::kLogOddsScale);
  const cv::Rect occ_rect =
      cv::Rect(offset_cells_.x, offset_cells_.y, occupancy_.cols(), occupancy_.rows());
  const cv::Mat& sonar = occupancy_.log_odds();
  const cv::Mat& points = occupancy_.point_log_odds();
  const cv::Mat& sonar_seen = occupancy_.observed();
  const cv::Mat& points_seen = occupancy_.point_observed();
  // Obstacle mask over the read window; class_scratch_ holds "known free" for the same cells.
  class_scratch_.create(planning_.rows(), planning_.cols(), CV_8UC1);
  for (int r = read.y; r < read.y + read.height; ++r) {
    uint8_t* occ = occupied_scratch_.ptr<uint8_t>(r);
    uint8_t* known_free = class_scratch_.ptr<uint8_t>(r);
    const int orow = r - offset_cells_.y;
    const bool row_in = occupancy_.rows() > 0 && orow >= 0 && orow < occupancy_.rows();
    for (int c = read.x; c < read.x + read.width; ++c) {
      occ[c] = 0;
      known_free[c] = 0;
      if (!row_in || !occ_rect.contains({c, r})) continue;
      const int oc = c - offset_cells_.x;
      const int fused = sonar.at<int16_t>(orow, oc) + points.at<int16_t>(orow, oc);
      if (fused > occ_thr) {
        occ[c] = 1;
      } else if (fused < free_thr &&
                 (sonar_seen.at<uint8_t>(orow, oc) || points_seen.at<uint8_t>(orow, oc))) {
        known_free[c] = 1;
      }
    }
  }
  cv::Mat dst = dilated_scratch_(read);
  // BORDER_ISOLATED: the scratch is a view into a larger store, and without it OpenCV reads the
  // store's cells beyond the view's edge (never written) instead of the constant border.
  cv::dilate(occupied_scratch_(read), dst, kernel_, {-1, -1}, 1,
             cv::BORDER_CONSTANT | cv::BORDER_ISOLATED, cv::Scalar(0));
  int cx0 = INT32_MAX, cy0 = INT32_MAX, cx1 = -1, cy1 = -1;
  for (int r = window.y; r < window.y + window.height; ++r) {
    const uint8_t* occ = occupied_scratch_.ptr<uint8_t>(r);
    const uint8_t* dil = dilated_scratch_.ptr<uint8_t>(r);
    const uint8_t* known_free = class_scratch_.ptr<uint8_t>(r);
    uint8_t* out = planning_.cells.ptr<uint8_t>(r);
    for (int c = window.x; c < window.x + window.width; ++c) {
      const uint8_t v = occ[c]          ? PlanningGrid::kOccupied
                        : dil[c]        ? PlanningGrid::kInflated
                        : known_free[c] ? PlanningGrid::kFree
                                        : PlanningGrid::kUnknown;
      if (v != out[c]) {
        out[c] = v;
        cx0 = std::min(cx0, c);
        cy0 = std::min(cy0, r);
        cx1 = std::max(cx1, c);
        cy1 = std::max(cy1, r);
      }
    }
  }
  if (cx1 >= 0) {
    changed_ = cv::Rect(cx0, cy0, cx1 - cx0 + 1, cy1 - cy0 + 1);
    ++version_;
  }
}

void PlanningMap::next_viewpoint(const Pose2D& pose) {
  if (has_viewpoint_ &&
      std::hypot(pose.x_m - viewpoint_pose_.x_m, pose.y_m - viewpoint_pose_.y_m) <
          params_.viewpoint_spacing_m &&
      std::abs(wrap_angle(pose.theta_rad - viewpoint_pose_.theta_rad)) <
          deg_to_rad(params_.viewpoint_turn_deg)) {
    return;
  }
  has_viewpoint_ = true;
  viewpoint_pose_ = pose;
  ++viewpoint_;
}

void PlanningMap::count_hit(const Eigen::Vector2d& p_m) {
  const std::optional<cv::Point> cell = planning_.cell_at(p_m);
  if (!cell || evidence_.empty()) return;
  const std::optional<cv::Point> occ = occupancy_.cell_at(p_m);
  if (!occ) return;
  const int fused =
      occupancy_.log_odds().at<int16_t>(*occ) + occupancy_.point_log_odds().at<int16_t>(*occ);
  if (fused <= static_cast<int>(params_.occupied_log_odds * OccupancyGrid::kLogOddsScale)) return;
  // The hit counts for the cell and its 8 neighbours: odometry drift and depth noise put one
  // wall a cell this way or that from different viewpoints.
  for (int dy = -1; dy <= 1; ++dy) {
    for (int dx = -1; dx <= 1; ++dx) {
      const cv::Point q(cell->x + dx, cell->y + dy);
      if (!planning_.contains(q)) continue;
      int32_t& vp = evidence_vp_.at<int32_t>(q);
      if (vp == viewpoint_) continue;
      vp = viewpoint_;
      uint8_t& n = evidence_.at<uint8_t>(q);
      if (n < 255) ++n;
    }
  }
}

// The cells of an echo's arc (within hit_thickness_m / 2 of the range, within the beam; half a
// cell of slack for the cell centres) that the update left above the occupied threshold.
void PlanningMap::count_sonar_arc(const Pose2D& sensor, double range_m) {
  const SonarModelParams& s = params_.grid.sonar;
  const double res = params_.grid.resolution_m;
  const double r = std::max(range_m, s.min_range_m);
  const double r0 = r - 0.5 * (s.hit_thickness_m + res), r1 = r + 0.5 * (s.hit_thickness_m + res);
  const double half = 0.5 * s.beam_width_rad;
  const int64_t x0 = lattice(sensor.x_m - r1, res), x1 = lattice(sensor.x_m + r1, res);
  const int64_t y0 = lattice(sensor.y_m - r1, res), y1 = lattice(sensor.y_m + r1, res);
  for (int64_t y = y0; y <= y1; ++y) {
    for (int64_t x = x0; x <= x1; ++x) {
      const Eigen::Vector2d c((x + 0.5) * res, (y + 0.5) * res);
      const double dx = c.x() - sensor.x_m, dy = c.y() - sensor.y_m;
      const double d = std::hypot(dx, dy);
      if (d < r0 || d > r1) continue;
      if (std::abs(wrap_angle(std::atan2(dy, dx) - sensor.theta_rad)) > half) continue;
      count_hit(c);
    }
  }
}

// The cells the point layer counted as obstacle hits in this frame (OccupancyGrid::
// last_point_hits: its own binning and rule) that are above the occupied threshold.
void PlanningMap::count_point_hits() {
  for (const cv::Point& c : occupancy_.last_point_hits())
    count_hit(occupancy_.cell_center(c.y, c.x));
}

void PlanningMap::clear_footprint(const Pose2D& pose) {
  if (evidence_.empty()) return;
  const double res = params_.grid.resolution_m;
  const double radius = params_.robot_radius_m - res;
  if (radius <= 0.0) return;
  const int64_t x0 = lattice(pose.x_m - radius, res), x1 = lattice(pose.x_m + radius, res);
  const int64_t y0 = lattice(pose.y_m - radius, res), y1 = lattice(pose.y_m + radius, res);
  for (int64_t y = y0; y <= y1; ++y) {
    for (int64_t x = x0; x <= x1; ++x) {
      const Eigen::Vector2d c((x + 0.5) * res, (y + 0.5) * res);
      if ((c - Eigen::Vector2d(pose.x_m, pose.y_m)).norm() > radius) continue;
      const std::optional<cv::Point> cell = planning_.cell_at(c);
      if (cell) evidence_.at<uint8_t>(*cell) = 0;
    }
  }
}

void PlanningMap::update_sonar(const Pose2D& T_world_robot, const std::array<double, 3>& ranges_m) {
  occupancy_.integrate(T_world_robot, ranges_m);
  sync_extent();
  next_viewpoint(T_world_robot);
  clear_footprint(T_world_robot);
  const SonarModelParams& s = params_.grid.sonar;
  double min_x = 1e300, min_y = 1e300, max_x = -1e300, max_y = -1e300;
  for (std::size_t i = 0; i < ranges_m.size() && i < params_.grid.mounts.size(); ++i) {
    const SonarMount& m = params_.grid.mounts[i];
    const Pose2D sensor = T_world_robot * Pose2D{m.x_m, m.y_m, m.yaw_rad};
    const double r = ranges_m[i];
    const bool echo = std::isfinite(r) && r > 0.0 && r < s.max_range_m;
    if (echo && r <= params_.confirm_max_sonar_range_m) count_sonar_arc(sensor, r);
    const double reach = (echo ? std::max(r, s.min_range_m) : s.no_echo_clear_range_m) +
                         s.hit_thickness_m + params_.grid.resolution_m;
    min_x = std::min(min_x, sensor.x_m - reach);
    min_y = std::min(min_y, sensor.y_m - reach);
    max_x = std::max(max_x, sensor.x_m + reach);
    max_y = std::max(max_y, sensor.y_m + reach);
  }
  refresh(window_around(min_x, min_y, max_x, max_y));
}

void PlanningMap::update_points(const std::vector<Eigen::Vector3f>& points_world_m) {
  occupancy_.integrate_points(points_world_m);
  sync_extent();
  count_point_hits();
  double min_x = 1e300, min_y = 1e300, max_x = -1e300, max_y = -1e300;
  for (const Eigen::Vector3f& p : points_world_m) {
    if (!p.allFinite()) continue;
    min_x = std::min(min_x, static_cast<double>(p.x()));
    min_y = std::min(min_y, static_cast<double>(p.y()));
    max_x = std::max(max_x, static_cast<double>(p.x()));
    max_y = std::max(max_y, static_cast<double>(p.y()));
  }
  if (max_x < min_x) {
    changed_ = cv::Rect();
    return;
  }
  const double pad = params_.grid.resolution_m;
  refresh(window_around(min_x - pad, min_y - pad, max_x + pad, max_y + pad));
}

}  // namespace svnav
