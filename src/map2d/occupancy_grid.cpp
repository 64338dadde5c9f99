// OccupancyGrid: integer log-odds updated with an exact cone (circular sector) per reading.
//
// Each reading visits only the cells whose centres lie inside its sector: per grid row the
// sector's x-interval is solved in closed form (the circle and the two edge half-planes), so
// the cost is proportional to the sector's area and the sensor's sub-cell position and exact
// heading are honoured (a table of precomputed masks would quantise both). Log-odds are int16
// fixed point, updated with saturating integer adds. A reading is applied in two passes over
// its sector: the first finds the point-layer surfaces inside the free range (per bearing bin,
// the nearest), the second updates the cells not in their shadow.
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "lattice.hpp"
#include "svnav/error.hpp"
#include "svnav/map2d.hpp"

namespace svnav {

bool SonarUpdateRule::is_new(const Pose2D& pose, double range_mm, const Pose2D& last_pose,
                             double last_range_mm) const {
  return std::hypot(pose.x_m - last_pose.x_m, pose.y_m - last_pose.y_m) >= distance_m ||
         std::abs(wrap_angle(pose.theta_rad - last_pose.theta_rad)) >= angle_rad ||
         std::abs(range_mm - last_range_mm) > range_step_mm;
}
namespace {

std::string num(double v) {
  return std::to_string(v);
}

bool finite(double v) {
  return std::isfinite(v);
}

// Bounding box of a circular sector (apex s, radius reach, angles a1..a2 with a2 - a1 < pi).
void sector_bounds(double sx, double sy, double a1, double a2, double reach, double& min_x,
                   double& min_y, double& max_x, double& max_y) {
  min_x = max_x = sx;
  min_y = max_y = sy;
  auto add = [&](double a) {
    const double x = sx + reach * std::cos(a), y = sy + reach * std::sin(a);
    min_x = std::min(min_x, x);
    max_x = std::max(max_x, x);
    min_y = std::min(min_y, y);
    max_y = std::max(max_y, y);
  };
  add(a1);
  add(a2);
  // Axis directions inside the sector extend the box to the full radius.
  for (int k = static_cast<int>(std::floor(a1 / (kPi / 2))) + 1; k * (kPi / 2) < a2; ++k) {
    add(k * (kPi / 2));
  }
}

int16_t scaled(double log_odds) {
  return static_cast<int16_t>(std::lround(log_odds * OccupancyGrid::kLogOddsScale));
}

}  // namespace

void SonarModelParams::validate() const {
  require(beam_width_rad > 0.0 && beam_width_rad < kPi / 2,
          "SonarModelParams.beam_width_rad must be in (0, pi/2), got " + num(beam_width_rad));
  require(min_range_m > 0.0 && finite(min_range_m),
          "SonarModelParams.min_range_m must be > 0, got " + num(min_range_m));
  require(max_range_m > min_range_m && finite(max_range_m),
          "SonarModelParams.max_range_m must be > min_range_m and finite, got " + num(max_range_m));
  require(no_echo_clear_range_m > 0.0 && no_echo_clear_range_m <= max_range_m,
          "SonarModelParams.no_echo_clear_range_m must be in (0, max_range_m], got " +
              num(no_echo_clear_range_m));
  require(hit_thickness_m > 0.0 && finite(hit_thickness_m),
          "SonarModelParams.hit_thickness_m must be > 0, got " + num(hit_thickness_m));
  require(hit_edge_weight >= 0.0 && hit_edge_weight <= 1.0,
          "SonarModelParams.hit_edge_weight must be in [0, 1], got " + num(hit_edge_weight));
  require(hit_concentration_max >= 1.0 && hit_concentration_max <= 100.0,
          "SonarModelParams.hit_concentration_max must be in [1, 100], got " +
              num(hit_concentration_max));
  require(hit_full_range_m > 0.0 && finite(hit_full_range_m),
          "SonarModelParams.hit_full_range_m must be > 0, got " + num(hit_full_range_m));
  require(log_odds_hit > 0.0 && log_odds_hit <= 30.0,
          "SonarModelParams.log_odds_hit must be in (0, 30], got " + num(log_odds_hit));
  require(log_odds_miss < 0.0 && log_odds_miss >= -30.0,
          "SonarModelParams.log_odds_miss must be in [-30, 0), got " + num(log_odds_miss));
  require(occluder_log_odds >= 0.0 && occluder_log_odds <= 30.0,
          "SonarModelParams.occluder_log_odds must be in [0, 30], got " + num(occluder_log_odds));
  require(log_odds_min < 0.0 && log_odds_min >= -30.0,
          "SonarModelParams.log_odds_min must be in [-30, 0), got " + num(log_odds_min));
  require(log_odds_max > 0.0 && log_odds_max <= 30.0,
          "SonarModelParams.log_odds_max must be in (0, 30], got " + num(log_odds_max));
}

void PointLayerParams::validate() const {
  require(finite(obstacle_min_height_m) && finite(obstacle_max_height_m) &&
              obstacle_max_height_m > obstacle_min_height_m,
          "PointLayerParams.obstacle_max_height_m must be above obstacle_min_height_m, got " +
              num(obstacle_min_height_m) + " and " + num(obstacle_max_height_m));
  require(floor_max_height_m > 0.0 && floor_max_height_m <= obstacle_min_height_m,
          "PointLayerParams.floor_max_height_m must be in (0, obstacle_min_height_m], got " +
              num(floor_max_height_m));
  require(min_points >= 1,
          "PointLayerParams.min_points must be >= 1, got " + std::to_string(min_points));
  require(log_odds_hit > 0.0 && log_odds_hit <= 30.0,
          "PointLayerParams.log_odds_hit must be in (0, 30], got " + num(log_odds_hit));
  require(log_odds_miss < 0.0 && log_odds_miss >= -30.0,
          "PointLayerParams.log_odds_miss must be in [-30, 0), got " + num(log_odds_miss));
  require(log_odds_min < 0.0 && log_odds_min >= -30.0,
          "PointLayerParams.log_odds_min must be in [-30, 0), got " + num(log_odds_min));
  require(log_odds_max > 0.0 && log_odds_max <= 30.0,
          "PointLayerParams.log_odds_max must be in (0, 30], got " + num(log_odds_max));
}

void OccupancyGridParams::validate() const {
  require(resolution_m >= 0.005 && resolution_m <= 1.0,
          "OccupancyGridParams.resolution_m must be in [0.005, 1], got " + num(resolution_m));
  sonar.validate();
  points.validate();
  require(
      !mounts.empty() && mounts.size() <= 16,
      "OccupancyGridParams.mounts must hold 1..16 sensors, got " + std::to_string(mounts.size()));
  for (std::size_t i = 0; i < mounts.size(); ++i) {
    require(finite(mounts[i].x_m) && finite(mounts[i].y_m) && finite(mounts[i].yaw_rad),
            "OccupancyGridParams.mounts[" + std::to_string(i) + "] must be finite");
  }
  require(growth_margin_m >= 0.0 && growth_margin_m <= 1000.0,
          "OccupancyGridParams.growth_margin_m must be in [0, 1000], got " + num(growth_margin_m));
  require(max_extent_m > 0.0 && max_extent_m <= 10000.0,
          "OccupancyGridParams.max_extent_m must be in (0, 10000], got " + num(max_extent_m));
  require(max_extent_m / resolution_m <= 40000.0,
          "OccupancyGridParams.max_extent_m / resolution_m must be <= 40000 cells, got " +
              num(max_extent_m / resolution_m));
}

OccupancyGrid::OccupancyGrid(const OccupancyGridParams& params) : params_(params) {
  params_.validate();
  hit_ = scaled(params_.sonar.log_odds_hit);
  miss_ = scaled(params_.sonar.log_odds_miss);
  min_ = scaled(params_.sonar.log_odds_min);
  max_ = scaled(params_.sonar.log_odds_max);
}

void OccupancyGrid::ensure_contains(double min_x, double min_y, double max_x, double max_y) {
  const double res = params_.resolution_m;
  const map2d::CellIndex lo = map2d::cell_index(min_x, min_y, res);
  const map2d::CellIndex hi = map2d::cell_index(max_x, max_y, res);
  const map2d::CellIndex origin = map2d::lattice_index(origin_m_, res);
  if (!empty() && lo.col >= origin.col && lo.row >= origin.row && hi.col < origin.col + cols() &&
      hi.row < origin.row + rows()) {
    return;
  }
  const int64_t margin = static_cast<int64_t>(std::ceil(params_.growth_margin_m / res));
  int64_t c0 = lo.col - margin, r0 = lo.row - margin, c1 = hi.col + margin, r1 = hi.row + margin;
  if (!empty()) {
    // Grow only the sides that need it; keep the rest.
    c0 = lo.col < origin.col ? c0 : origin.col;
    r0 = lo.row < origin.row ? r0 : origin.row;
    c1 = hi.col >= origin.col + cols() ? c1 : origin.col + cols() - 1;
    r1 = hi.row >= origin.row + rows() ? r1 : origin.row + rows() - 1;
  }
  const double width_m = static_cast<double>(c1 - c0 + 1) * res;
  const double height_m = static_cast<double>(r1 - r0 + 1) * res;
  if (width_m > params_.max_extent_m || height_m > params_.max_extent_m) {
    throw Error("OccupancyGrid: covering x " + num(min_x) + ".." + num(max_x) + ", y " +
                num(min_y) + ".." + num(max_y) + " m would grow the map to " + num(width_m) +
                " x " + num(height_m) +
                " m, beyond OccupancyGridParams.max_extent_m = " + num(params_.max_extent_m));
  }
  const int new_cols = static_cast<int>(c1 - c0 + 1), new_rows = static_cast<int>(r1 - r0 + 1);
  const cv::Point old_at(static_cast<int>(origin.col - c0), static_cast<int>(origin.row - r0));
  map2d::grow_layers({{&log_odds_, CV_16SC1, cv::Scalar(0)},
                      {&observed_, CV_8UC1, cv::Scalar(0)},
                      {&overlay_, CV_16UC1, cv::Scalar(0)},
                      {&point_log_odds_, CV_16SC1, cv::Scalar(0)},
                      {&point_observed_, CV_8UC1, cv::Scalar(0)}},
                     {new_cols, new_rows}, old_at);
  point_counts_.create(new_rows, new_cols, CV_16UC2);  // scratch, all zero between frames
  point_counts_.setTo(cv::Scalar::all(0));
  origin_m_ = Eigen::Vector2d(static_cast<double>(c0) * res, static_cast<double>(r0) * res);
}

void OccupancyGrid::integrate(const Pose2D& T_world_robot, std::size_t sonar_index,
                              double range_m) {
  require(sonar_index < params_.mounts.size(),
          "OccupancyGrid::integrate: sonar_index " + std::to_string(sonar_index) +
              " out of range (" + std::to_string(params_.mounts.size()) + " mounts)");
  require(finite(T_world_robot.x_m) && finite(T_world_robot.y_m) && finite(T_world_robot.theta_rad),
          "OccupancyGrid::integrate: pose is not finite");
  const SonarModelParams& model = params_.sonar;
  const SonarMount& mount = params_.mounts[sonar_index];
  const double res = params_.resolution_m;

  // Sensor pose in the world.
  const double c = std::cos(T_world_robot.theta_rad), s = std::sin(T_world_robot.theta_rad);
  const double sx = T_world_robot.x_m + c * mount.x_m - s * mount.y_m;
  const double sy = T_world_robot.y_m + s * mount.x_m + c * mount.y_m;
  const double yaw = T_world_robot.theta_rad + mount.yaw_rad;

  const bool echo = std::isfinite(range_m) && range_m > 0.0 && range_m < model.max_range_m;
  const double half_thickness = 0.5 * std::max(model.hit_thickness_m, res);
  const double r = echo ? std::max(range_m, model.min_range_m) : 0.0;
  const double reach = echo ? r + half_thickness : model.no_echo_clear_range_m;
  const double free_r = echo ? std::max(r - half_thickness, 0.0) : reach;
  const double free2 = free_r * free_r, reach2 = reach * reach;

  const double half = 0.5 * model.beam_width_rad;
  const double a1 = yaw - half, a2 = yaw + half;
  double min_x, min_y, max_x, max_y;
  sector_bounds(sx, sy, a1, a2, reach, min_x, min_y, max_x, max_y);
  ensure_contains(min_x, min_y, max_x, max_y);
  ++readings_;

  const double ox = origin_m_.x(), oy = origin_m_.y();
  const double u1x = std::cos(a1), u1y = std::sin(a1), u2x = std::cos(a2), u2y = std::sin(a2);
  constexpr double kEps = 1e-12;
  const int row0 = std::max(0, static_cast<int>(std::floor((min_y - oy) / res)));
  const int row1 = std::min(rows() - 1, static_cast<int>(std::floor((max_y - oy) / res)));
  const int32_t lo_clamp = min_, hi_clamp = max_;
  const double ax = std::cos(yaw), ay = std::sin(yaw), tan_half = std::tan(half);
  const double edge_falloff = 1.0 - model.hit_edge_weight;
  // A longer arc spreads the same single echo over more cells: beyond hit_full_range_m the hit
  // shrinks in proportion to the range.
  const double hit_range = hit_ * std::min(1.0, model.hit_full_range_m / std::max(r, 1e-9));
  // Pass 1: the sector's cells, and the point-layer (stereo) cells inside the free range that
  // block the cone: per bearing bin, the nearest blocking distance. Distances and bearings are
  // only computed where needed: for blocking cells here, and in pass 2 for arc cells and, when
  // this reading has a shadow at all, for free cells.
  const bool occlusion = model.occluder_log_odds > 0.0;
  const int32_t occluder_limit = scaled(model.occluder_log_odds);
  const double bin_scale = kShadowBins / (2.0 * half);
  // Distance (float, as the shadow holds it) and bearing off the axis of a cell; bearing 0 for
  // a cell centre at the apex itself.
  auto polar_of = [](const ConeCell& cell, float& d_m, double& bearing) {
    const double d = std::sqrt(cell.d2);
    d_m = static_cast<float>(d);
    bearing = d > 1e-9
                  ? static_cast<double>(static_cast<float>(std::atan2(cell.across, cell.along)))
                  : 0.0;
  };
  bool shadowed = false;
  cone_.clear();
  for (int row = row0; row <= row1; ++row) {
    const double dy = oy + (row + 0.5) * res - sy;
    const double rem = reach2 - dy * dy;
    if (rem < 0.0) continue;
    // x-interval (relative to the sensor) of the sector on this row: inside the circle,
    // counter-clockwise of edge u1 (u1 x d >= 0) and clockwise of edge u2 (d x u2 >= 0).
    double lo = -std::sqrt(rem), hi = -lo;
    if (u1y > kEps) {
      hi = std::min(hi, u1x * dy / u1y);
    } else if (u1y < -kEps) {
      lo = std::max(lo, u1x * dy / u1y);
    } else if (u1x * dy < 0.0) {
      continue;
    }
    if (u2y > kEps) {
      lo = std::max(lo, u2x * dy / u2y);
    } else if (u2y < -kEps) {
      hi = std::min(hi, u2x * dy / u2y);
    } else if (u2x * dy > 0.0) {
      continue;
    }
    if (lo > hi) continue;
    const int col0 = std::max(0, static_cast<int>(std::ceil((sx + lo - ox) / res - 0.5)));
    const int col1 = std::min(cols() - 1, static_cast<int>(std::floor((sx + hi - ox) / res - 0.5)));
    const int16_t* P = point_log_odds_.ptr<int16_t>(row);
    for (int col = col0; col <= col1; ++col) {
      const double dx = ox + (col + 0.5) * res - sx;
      const double d2 = dx * dx + dy * dy;
      const bool free_cell = d2 < free2;
      if (!free_cell && !echo) continue;
      cone_.push_back({row, col, dx * ax + dy * ay, dy * ax - dx * ay, d2, free_cell});
      if (occlusion && free_cell && P[col] >= occluder_limit && d2 > 1e-18) {
        if (!shadowed) shadow_.assign(kShadowBins, std::numeric_limits<float>::infinity());
        shadowed = true;
        float d_m;
        double bearing;
        polar_of(cone_.back(), d_m, bearing);
        // The cell's angular extent (half its diagonal, so a staircase wall has no gaps).
        const double w = std::atan(0.7072 * res / std::sqrt(d2));
        const int b0 = std::max(0, static_cast<int>(std::floor((bearing - w + half) * bin_scale)));
        const int b1 = std::min(kShadowBins - 1,
                                static_cast<int>(std::floor((bearing + w + half) * bin_scale)));
        for (int b = b0; b <= b1; ++b) shadow_[b] = std::min(shadow_[b], d_m);
      }
    }
  }
  // Pass 2: free space up to the echo, the arc at it, neither in a blocking cell's shadow
  // (sound does not pass through a surface the camera saw: an echo from beyond it means the
  // surface reflected its part of the beam away, a glancing face).
  arc_.clear();
  for (const ConeCell& cell : cone_) {
    float d_m = 0.0f;
    double bearing = 0.0;
    if (shadowed || !cell.free) polar_of(cell, d_m, bearing);
    if (shadowed) {
      const int b = std::clamp(static_cast<int>(std::floor((bearing + half) * bin_scale)), 0,
                               kShadowBins - 1);
      if (d_m >= shadow_[b]) continue;
    }
    int16_t* L = log_odds_.ptr<int16_t>(cell.row) + cell.col;
    observed_.at<uint8_t>(cell.row, cell.col) = 1;
    if (cell.free) {
      *L = static_cast<int16_t>(std::clamp<int32_t>(*L + miss_, lo_clamp, hi_clamp));
      continue;
    }
    // The echo more likely came from near the axis: the hit falls off quadratically with the
    // bearing off the axis, to hit_edge_weight at the beam's edge.
    const double t = std::clamp(std::tan(bearing) / tan_half, -1.0, 1.0);
    arc_.emplace_back(L,
                      static_cast<int32_t>(std::lround(hit_range * (1.0 - edge_falloff * t * t))));
  }
  // The echo came from one point of the arc, and not from a cell the map already holds as
  // confidently free (Elfes): the arc's evidence is concentrated on its other cells, by up to
  // hit_concentration_max. Free cells of the arc keep a share (1 / that), so a surface erased
  // by glancing readings can still return.
  if (!arc_.empty()) {
    const int32_t free_limit = min_ / 2;
    std::size_t open = 0;
    for (const auto& a : arc_) open += *a.first > free_limit;
    const double boost =
        open == 0 ? 1.0
                  : std::min(model.hit_concentration_max,
                             static_cast<double>(arc_.size()) / static_cast<double>(open));
    for (const auto& [cell, delta] : arc_) {
      const double gain = *cell > free_limit ? boost : 1.0 / model.hit_concentration_max;
      *cell = static_cast<int16_t>(std::clamp<int32_t>(
          *cell + static_cast<int32_t>(std::lround(delta * gain)), lo_clamp, hi_clamp));
    }
  }
}

void OccupancyGrid::integrate(const Pose2D& T_world_robot, const std::array<double, 3>& ranges_m) {
  require(params_.mounts.size() == 3, "OccupancyGrid::integrate: three ranges given for " +
                                          std::to_string(params_.mounts.size()) + " mounts");
  for (std::size_t i = 0; i < 3; ++i) integrate(T_world_robot, i, ranges_m[i]);
}

void OccupancyGrid::add_overlay_point(const Eigen::Vector2d& p_world_m, int count) {
  if (!p_world_m.allFinite() || count <= 0) return;
  ensure_contains(p_world_m.x(), p_world_m.y(), p_world_m.x(), p_world_m.y());
  const std::optional<cv::Point> cell = cell_at(p_world_m);
  if (!cell) return;  // on the far boundary by rounding; cannot happen after ensure_contains
  uint16_t& n = overlay_.at<uint16_t>(cell->y, cell->x);
  n = static_cast<uint16_t>(std::min<int32_t>(n + count, std::numeric_limits<uint16_t>::max()));
}

void OccupancyGrid::add_overlay_points(const std::vector<Eigen::Vector2d>& points_world_m) {
  for (const Eigen::Vector2d& p : points_world_m) add_overlay_point(p);
}

void OccupancyGrid::integrate_points(const std::vector<Eigen::Vector3f>& points_world_m) {
  const PointLayerParams& model = params_.points;
  double min_x = std::numeric_limits<double>::infinity(), min_y = min_x;
  double max_x = -min_x, max_y = -min_x;
  for (const Eigen::Vector3f& p : points_world_m) {
    if (!p.allFinite()) continue;
    min_x = std::min(min_x, static_cast<double>(p.x()));
    min_y = std::min(min_y, static_cast<double>(p.y()));
    max_x = std::max(max_x, static_cast<double>(p.x()));
    max_y = std::max(max_y, static_cast<double>(p.y()));
  }
  if (!(min_x <= max_x)) return;  // no finite point
  ensure_contains(min_x, min_y, max_x, max_y);
  // Count obstacle and floor points per cell (saturating), remembering the touched cells.
  point_touched_.clear();
  point_hits_.clear();
  const double inv_res = 1.0 / params_.resolution_m;
  const double ox = origin_m_.x(), oy = origin_m_.y();
  const float z_floor = static_cast<float>(model.floor_max_height_m);
  const float z_lo = static_cast<float>(model.obstacle_min_height_m);
  const float z_hi = static_cast<float>(model.obstacle_max_height_m);
  for (const Eigen::Vector3f& p : points_world_m) {
    const float z = p.z();
    const bool obstacle = z >= z_lo && z <= z_hi;  // false for NaN
    if (!obstacle && !(std::abs(z) <= z_floor)) continue;
    if (!std::isfinite(p.x()) || !std::isfinite(p.y())) continue;
    const int col = static_cast<int>(std::floor((p.x() - ox) * inv_res));
    const int row = static_cast<int>(std::floor((p.y() - oy) * inv_res));
    if (col < 0 || row < 0 || col >= cols() || row >= rows()) continue;  // rounding at the edge
    cv::Vec<uint16_t, 2>& n = point_counts_.at<cv::Vec<uint16_t, 2>>(row, col);
    if (n[0] == 0 && n[1] == 0) point_touched_.emplace_back(col, row);
    const int k = obstacle ? 0 : 1;
    if (n[k] < std::numeric_limits<uint16_t>::max()) ++n[k];
  }
  const int32_t hit = scaled(model.log_odds_hit), miss = scaled(model.log_odds_miss);
  const int32_t lo = scaled(model.log_odds_min), hi = scaled(model.log_odds_max);
  for (const cv::Point& cell : point_touched_) {
    cv::Vec<uint16_t, 2>& n = point_counts_.at<cv::Vec<uint16_t, 2>>(cell.y, cell.x);
    int32_t delta = 0;
    if (n[0] >= model.min_points) {
      delta = hit;
      point_hits_.push_back(cell);
    } else if (n[0] == 0 && n[1] >= model.min_points) {  // floor only: free
      delta = miss;
    }
    n = cv::Vec<uint16_t, 2>(0, 0);
    if (delta == 0) continue;
    int16_t& l = point_log_odds_.at<int16_t>(cell.y, cell.x);
    l = static_cast<int16_t>(std::clamp<int32_t>(l + delta, lo, hi));
    point_observed_.at<uint8_t>(cell.y, cell.x) = 1;
  }
}

void OccupancyGrid::fused_log_odds(cv::Mat& out) const {
  if (empty()) {
    out.create(0, 0, CV_32SC1);
    return;
  }
  cv::add(log_odds_, point_log_odds_, out, cv::noArray(), CV_32S);
}

double OccupancyGrid::probability(int row, int col) const {
  // Caller input, checked in every build type (an assert would vanish in Release).
  require(row >= 0 && row < rows() && col >= 0 && col < cols(),
          "OccupancyGrid::probability: cell (row " + std::to_string(row) + ", col " +
              std::to_string(col) + ") is outside the " + std::to_string(rows()) + " x " +
              std::to_string(cols()) + " grid");
  const double l = log_odds_.at<int16_t>(row, col) / static_cast<double>(kLogOddsScale);
  return 1.0 - 1.0 / (1.0 + std::exp(l));
}

std::optional<cv::Point> OccupancyGrid::cell_at(const Eigen::Vector2d& p_world_m) const {
  if (empty() || !p_world_m.allFinite()) return std::nullopt;
  const map2d::CellIndex cell = map2d::cell_index(p_world_m.x(), p_world_m.y(), resolution_m());
  const map2d::CellIndex origin = map2d::lattice_index(origin_m_, resolution_m());
  const int64_t col = cell.col - origin.col, row = cell.row - origin.row;
  if (col < 0 || row < 0 || col >= cols() || row >= rows()) return std::nullopt;
  return cv::Point(static_cast<int>(col), static_cast<int>(row));
}

Eigen::Vector2d OccupancyGrid::cell_center(int row, int col) const {
  return origin_m_ + resolution_m() * Eigen::Vector2d(col + 0.5, row + 0.5);
}

cv::Rect OccupancyGrid::observed_bounds() const {
  if (empty()) return {};
  cv::Mat any = observed_ | (overlay_ > 0) | point_observed_;
  std::vector<cv::Point> cells;
  cv::findNonZero(any, cells);
  return cells.empty() ? cv::Rect() : cv::boundingRect(cells);
}

OccupancyRaster OccupancyGrid::raster_of(const cv::Mat& mask) const {
  OccupancyRaster r;
  r.cells = mask;
  r.resolution_m = resolution_m();
  r.origin_m = origin_m_;
  return r;
}

OccupancyRaster OccupancyGrid::occupied_raster(double occupied_thresh) const {
  require(occupied_thresh > 0.0 && occupied_thresh < 1.0,
          "OccupancyGrid::occupied_raster: occupied_thresh must be in (0, 1), got " +
              num(occupied_thresh));
  const double limit = std::log(occupied_thresh / (1.0 - occupied_thresh)) * kLogOddsScale;
  cv::Mat mask;
  if (empty()) return raster_of(cv::Mat(0, 0, CV_8UC1));
  cv::compare(log_odds_, limit, mask, cv::CMP_GT);
  return raster_of(mask);
}

OccupancyRaster OccupancyGrid::overlay_raster(int min_points) const {
  require(min_points >= 1, "OccupancyGrid::overlay_raster: min_points must be >= 1");
  if (empty()) return raster_of(cv::Mat(0, 0, CV_8UC1));
  cv::Mat mask;
  cv::compare(overlay_, min_points, mask, cv::CMP_GE);
  return raster_of(mask);
}

OccupancyRaster OccupancyGrid::observed_raster() const {
  return raster_of(empty() ? cv::Mat(0, 0, CV_8UC1) : observed_.clone());
}

}  // namespace svnav
