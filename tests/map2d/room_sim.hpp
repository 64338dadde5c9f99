// A synthetic room for the map2d tests and benchmark: walls as segments, sonar readings by ray
// casting across the cone (nearest echo wins; glancing surfaces return no echo, as HC-SR04s do),
// a true occupancy raster, and a trajectory that explores the room.
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "svnav/geometry.hpp"
#include "svnav/map2d.hpp"

namespace svnav::test {

struct Segment {
  Eigen::Vector2d a, b;
};

/// A 5 x 4 m room with a 0.6 m box in it. Walls sit mid-cell on the 5 cm lattice so the true
/// raster does not depend on rounding at cell boundaries.
inline std::vector<Segment> room_walls() {
  const double x0 = 0.025, y0 = 0.025, x1 = 5.025, y1 = 4.025;
  const double bx0 = 2.025, by0 = 2.525, bx1 = 2.625, by1 = 3.125;
  auto box = [](double ax, double ay, double bx, double by) {
    return std::vector<Segment>{
        {{ax, ay}, {bx, ay}}, {{bx, ay}, {bx, by}}, {{bx, by}, {ax, by}}, {{ax, by}, {ax, ay}}};
  };
  std::vector<Segment> walls = box(x0, y0, x1, y1);
  for (const Segment& s : box(bx0, by0, bx1, by1)) walls.push_back(s);
  return walls;
}

inline OccupancyRaster true_raster(const std::vector<Segment>& walls, double resolution_m) {
  OccupancyRaster truth = OccupancyRaster::covering({-0.5, -0.5}, {5.5, 4.5}, resolution_m);
  for (const Segment& s : walls) truth.mark_segment(s.a, s.b);
  return truth;
}

/// Distance along the ray to the nearest wall, or +inf; `glancing` tells whether that wall is
/// hit at more than max_incidence_rad from its normal.
inline double cast_ray(const std::vector<Segment>& walls, const Eigen::Vector2d& o, double angle,
                       double max_incidence_rad, bool& glancing) {
  const Eigen::Vector2d d(std::cos(angle), std::sin(angle));
  double best = std::numeric_limits<double>::infinity();
  glancing = false;
  for (const Segment& s : walls) {
    const Eigen::Vector2d e = s.b - s.a;
    const double den = d.x() * e.y() - d.y() * e.x();
    if (std::abs(den) < 1e-12) continue;
    const Eigen::Vector2d w = s.a - o;
    const double t = (w.x() * e.y() - w.y() * e.x()) / den;  // along the ray
    const double u = (w.x() * d.y() - w.y() * d.x()) / den;  // along the segment
    if (t > 1e-9 && u >= 0.0 && u <= 1.0 && t < best) {
      best = t;
      const double cos_incidence = std::abs(den) / e.norm();  // |d x e| / |e| = cos to normal
      glancing = std::acos(std::min(1.0, cos_incidence)) > max_incidence_rad;
    }
  }
  return best;
}

/// One sonar reading (metres, 0 = no echo) for a sensor at `p` looking along `yaw`: the nearest
/// non-glancing echo among rays spread over the beam, plus Gaussian noise.
inline double sonar_reading(const std::vector<Segment>& walls, const Eigen::Vector2d& p, double yaw,
                            std::mt19937& rng, double noise_m = 0.01,
                            double beam_rad = deg_to_rad(15.0), double max_range_m = 4.0) {
  double nearest = std::numeric_limits<double>::infinity();
  for (int k = 0; k <= 10; ++k) {
    bool glancing;
    const double a = yaw - beam_rad / 2 + beam_rad * k / 10.0;
    const double t = cast_ray(walls, p, a, deg_to_rad(60.0), glancing);
    if (!glancing) nearest = std::min(nearest, t);
  }
  if (!(nearest < max_range_m)) return 0.0;
  std::normal_distribution<double> noise(0.0, noise_m);
  return std::max(0.03, nearest + noise(rng));
}

/// The three sonar readings of default_sonar_mounts() for a robot pose.
inline std::array<double, 3> sonar_readings(const std::vector<Segment>& walls, const Pose2D& pose,
                                            std::mt19937& rng) {
  std::array<double, 3> ranges{};
  const std::vector<SonarMount> mounts = default_sonar_mounts();
  for (std::size_t i = 0; i < 3; ++i) {
    const Pose2D sensor = pose * Pose2D{mounts[i].x_m, mounts[i].y_m, mounts[i].yaw_rad};
    ranges[i] = sonar_reading(walls, {sensor.x_m, sensor.y_m}, sensor.theta_rad, rng);
  }
  return ranges;
}

/// An exploring trajectory: a lawnmower path through twelve stops 0.6-1.8 m from the walls,
/// turning once on the spot at each (5 degree steps) and driving between them (2 cm steps,
/// heading along the path).
inline std::vector<Pose2D> exploring_trajectory() {
  const std::vector<Eigen::Vector2d> stops = {{0.6, 0.6}, {1.8, 0.6}, {3.0, 0.6}, {4.4, 0.6},
                                              {4.4, 1.8}, {3.0, 1.8}, {1.2, 1.8}, {0.6, 1.8},
                                              {0.6, 3.4}, {1.5, 3.4}, {3.3, 3.4}, {4.4, 3.4}};
  std::vector<Pose2D> poses;
  double heading = 0.0;
  for (std::size_t i = 0; i < stops.size(); ++i) {
    for (int k = 0; k < 72; ++k) {
      heading += deg_to_rad(5.0);
      poses.push_back({stops[i].x(), stops[i].y(), wrap_angle(heading)});
    }
    if (i + 1 == stops.size()) break;
    const Eigen::Vector2d delta = stops[i + 1] - stops[i];
    heading = std::atan2(delta.y(), delta.x());
    const int steps = static_cast<int>(delta.norm() / 0.02);
    for (int k = 0; k <= steps; ++k) {
      const Eigen::Vector2d p = stops[i] + delta * (static_cast<double>(k) / steps);
      poses.push_back({p.x(), p.y(), heading});
    }
  }
  return poses;
}

}  // namespace svnav::test
