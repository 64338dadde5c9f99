#include "svnav/sim/ground_truth.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "scene.hpp"
#include "svnav/error.hpp"
#include "svnav/triangulation.hpp"

namespace svnav::sim {

namespace {

/// Distance from value z to the interval [a, b] (0 inside).
double interval_distance(double z, double a, double b) {
  return z < a ? a - z : (z > b ? z - b : 0.0);
}

/// Distance to the surface of a vertical prism/cylinder given the 2D distance to its region
/// (d2 = 0 inside) and, for points inside the footprint, the distance to its side.
double extrusion_distance(double d2, double side_inside, double z, double z0, double z1) {
  const bool inside_z = z >= z0 && z <= z1;
  if (d2 == 0.0 && inside_z) return std::min({side_inside, z - z0, z1 - z});
  const double dz = interval_distance(z, z0, z1);
  return std::sqrt(d2 * d2 + dz * dz);
}

}  // namespace

struct GroundTruth::Impl {
  detail::Scene scene;
  explicit Impl(const World& w) : scene(w) {}
};

GroundTruth::GroundTruth(const World& world) : impl_(std::make_unique<Impl>(world)) {}
GroundTruth::~GroundTruth() = default;
GroundTruth::GroundTruth(GroundTruth&&) noexcept = default;
GroundTruth& GroundTruth::operator=(GroundTruth&&) noexcept = default;

double GroundTruth::floor_height(const Eigen::Vector2d& p) const {
  return impl_->scene.floor_height(p);
}

cv::Point OccupancyGrid::cell_of(const Eigen::Vector2d& p) const {
  return {static_cast<int>(std::floor((p.x() - origin_m.x()) / resolution_m)),
          static_cast<int>(std::floor((p.y() - origin_m.y()) / resolution_m))};
}

Eigen::Vector2d OccupancyGrid::cell_center(const cv::Point& c) const {
  return {origin_m.x() + (c.x + 0.5) * resolution_m, origin_m.y() + (c.y + 0.5) * resolution_m};
}

OccupancyGrid GroundTruth::occupancy(const OccupancyParams& params) const {
  params.validate();
  const detail::Scene& s = impl_->scene;
  const geom::Polygon& room = s.world().room.polygon_m;
  const auto [x0, y0, x1, y1] = geom::bounds(room);
  const double res = params.resolution_m;
  OccupancyGrid g;
  g.resolution_m = res;
  g.origin_m = {std::floor((x0 - params.margin_m) / res) * res,
                std::floor((y0 - params.margin_m) / res) * res};
  const int cols = static_cast<int>(std::ceil((x1 + params.margin_m - g.origin_m.x()) / res));
  const int rows = static_cast<int>(std::ceil((y1 + params.margin_m - g.origin_m.y()) / res));
  g.cells.create(rows, cols, CV_8U);
  for (int r = 0; r < rows; ++r) {
    uchar* row = g.cells.ptr<uchar>(r);
    for (int c = 0; c < cols; ++c) {
      const Eigen::Vector2d m = g.cell_center({c, r});
      row[c] = !geom::point_in_polygon(m, room) ? OccupancyGrid::kOutside
               : s.ledge_at(m) >= 0             ? OccupancyGrid::kDrop
                                                : OccupancyGrid::kFree;
    }
  }
  // Obstacles: every cell whose square meets the footprint (tested only near each solid).
  for (const detail::Solid& so : s.solids()) {
    if (so.z1 <= params.z_min_m || so.z0 >= params.z_max_m) continue;
    geom::Bounds b;
    if (so.shape == detail::Solid::Shape::kCircle) {
      b = {so.center.x() - so.radius, so.center.y() - so.radius, so.center.x() + so.radius,
           so.center.y() + so.radius};
    } else {
      b = geom::bounds(so.pts);
    }
    const cv::Point lo = g.cell_of({b.x0, b.y0}), hi = g.cell_of({b.x1, b.y1});
    for (int r = std::max(0, lo.y); r <= std::min(rows - 1, hi.y); ++r) {
      for (int c = std::max(0, lo.x); c <= std::min(cols - 1, hi.x); ++c) {
        const double cx0 = g.origin_m.x() + c * res, cy0 = g.origin_m.y() + r * res;
        const geom::Polygon cell = geom::cell_polygon(cx0, cy0, cx0 + res, cy0 + res);
        bool hit = false;
        switch (so.shape) {
          case detail::Solid::Shape::kSegment:
            hit = geom::polygon_segment_overlap(cell, so.pts[0], so.pts[1]);
            break;
          case detail::Solid::Shape::kPolygon:
            hit = geom::polygons_overlap(cell, so.pts);
            break;
          case detail::Solid::Shape::kCircle:
            hit = geom::polygon_circle_overlap(cell, so.center, so.radius);
            break;
        }
        if (hit) g.cells.at<uchar>(r, c) = OccupancyGrid::kOccupied;
      }
    }
  }
  return g;
}

double GroundTruth::distance_to_surface(const Eigen::Vector3d& p) const {
  const detail::Scene& s = impl_->scene;
  const World& w = s.world();
  const geom::Vec2 q = p.head<2>();
  const double z = p.z();
  const geom::Polygon& room = w.room.polygon_m;
  const bool in_room = geom::point_in_polygon(q, room);
  double best = std::numeric_limits<double>::infinity();

  // Floor at z = 0: the room minus the ledges.
  {
    double d2 = in_room ? 0.0 : geom::distance_to_boundary(q, room);
    const int k = s.ledge_at(q);
    if (k >= 0) d2 = geom::distance_to_boundary(q, s.ledges()[static_cast<std::size_t>(k)].poly);
    best = std::min(best, std::hypot(d2, z));
  }
  // Ceiling.
  best = std::min(
      best, std::hypot(in_room ? 0.0 : geom::distance_to_boundary(q, room), z - w.room.height_m));
  // Ledges: lower floor and step faces.
  for (const detail::LedgeRegion& l : s.ledges()) {
    best = std::min(best, std::hypot(geom::distance_to_region(q, l.poly), z - l.floor_z));
    for (std::size_t i = 0; i < l.poly.size(); ++i) {
      const double d2 = geom::distance_point_segment(q, l.poly[i], l.poly[(i + 1) % l.poly.size()]);
      best = std::min(best, std::hypot(d2, interval_distance(z, l.floor_z, 0.0)));
    }
  }
  for (const detail::Solid& so : s.solids()) {
    switch (so.shape) {
      case detail::Solid::Shape::kSegment: {
        const double d2 = geom::distance_point_segment(q, so.pts[0], so.pts[1]);
        best = std::min(best, std::hypot(d2, interval_distance(z, so.z0, so.z1)));
        break;
      }
      case detail::Solid::Shape::kPolygon: {
        const bool inside = geom::point_in_polygon(q, so.pts);
        const double edge = geom::distance_to_boundary(q, so.pts);
        best = std::min(best, extrusion_distance(inside ? 0.0 : edge, edge, z, so.z0, so.z1));
        break;
      }
      case detail::Solid::Shape::kCircle: {
        const double r = (q - so.center).norm();
        best = std::min(best, extrusion_distance(std::max(0.0, r - so.radius),
                                                 std::abs(so.radius - r), z, so.z0, so.z1));
        break;
      }
    }
  }
  return best;
}

std::vector<Eigen::Vector3f> GroundTruth::surface_samples(double spacing) const {
  require(std::isfinite(spacing) && spacing >= 0.002 && spacing <= 1.0,
          "GroundTruth::surface_samples: spacing_m must be in 0.002..1");
  const detail::Scene& s = impl_->scene;
  const World& w = s.world();
  std::vector<Eigen::Vector3f> out;
  auto add = [&](double x, double y, double z) {
    out.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z));
  };
  // Horizontal regions on a grid: floor (room minus ledges), ceiling, ledge floors.
  const auto [x0, y0, x1, y1] = geom::bounds(w.room.polygon_m);
  for (double y = y0 + 0.5 * spacing; y < y1; y += spacing) {
    for (double x = x0 + 0.5 * spacing; x < x1; x += spacing) {
      const geom::Vec2 q(x, y);
      if (!geom::point_in_polygon(q, w.room.polygon_m)) continue;
      add(x, y, s.floor_height(q));
      add(x, y, w.room.height_m);
    }
  }
  // Vertical faces along 2D edges.
  auto vertical = [&](const geom::Vec2& a, const geom::Vec2& b, double z0, double z1) {
    const double len = (b - a).norm();
    const int n = std::max(1, static_cast<int>(std::round(len / spacing)));
    const int m = std::max(1, static_cast<int>(std::round((z1 - z0) / spacing)));
    for (int i = 0; i < n; ++i) {
      const geom::Vec2 p = a + (b - a) * ((i + 0.5) / n);
      for (int j = 0; j < m; ++j) add(p.x(), p.y(), z0 + (z1 - z0) * (j + 0.5) / m);
    }
  };
  for (const detail::LedgeRegion& l : s.ledges())
    for (std::size_t i = 0; i < l.poly.size(); ++i)
      vertical(l.poly[i], l.poly[(i + 1) % l.poly.size()], l.floor_z, 0.0);
  for (const detail::Solid& so : s.solids()) {
    if (so.shape == detail::Solid::Shape::kCircle) {
      const int n = std::max(8, static_cast<int>(std::round(2 * kPi * so.radius / spacing)));
      const int m = std::max(1, static_cast<int>(std::round((so.z1 - so.z0) / spacing)));
      for (int i = 0; i < n; ++i) {
        const double a = 2 * kPi * (i + 0.5) / n;
        for (int j = 0; j < m; ++j)
          add(so.center.x() + so.radius * std::cos(a), so.center.y() + so.radius * std::sin(a),
              so.z0 + (so.z1 - so.z0) * (j + 0.5) / m);
      }
      // Top disc (and bottom disc when floating), on a polar grid.
      for (double r = 0.5 * spacing; r < so.radius; r += spacing) {
        const int k = std::max(1, static_cast<int>(std::round(2 * kPi * r / spacing)));
        for (int i = 0; i < k; ++i) {
          const double a = 2 * kPi * (i + 0.5) / k;
          const double x = so.center.x() + r * std::cos(a), y = so.center.y() + r * std::sin(a);
          add(x, y, so.z1);
          if (so.z0 > s.floor_height(so.center) + 1e-6) add(x, y, so.z0);
        }
      }
      continue;
    }
    const std::size_t edges = so.shape == detail::Solid::Shape::kSegment ? 1 : so.pts.size();
    for (std::size_t i = 0; i < edges; ++i)
      vertical(so.pts[i], so.pts[(i + 1) % so.pts.size()], so.z0, so.z1);
    if (so.shape == detail::Solid::Shape::kPolygon) {
      // Box top (and bottom when floating): a grid over the rectangle's own axes.
      const geom::Vec2 o = so.pts[0], ex = so.pts[1] - so.pts[0], ey = so.pts[3] - so.pts[0];
      const int n = std::max(1, static_cast<int>(std::round(ex.norm() / spacing)));
      const int m = std::max(1, static_cast<int>(std::round(ey.norm() / spacing)));
      const bool floating = so.z0 > s.floor_height(o + 0.5 * (ex + ey)) + 1e-6;
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < m; ++j) {
          const geom::Vec2 p = o + ex * ((i + 0.5) / n) + ey * ((j + 0.5) / m);
          add(p.x(), p.y(), so.z1);
          if (floating) add(p.x(), p.y(), so.z0);
        }
      }
    }
  }
  return out;
}

std::vector<ObstacleInBand> obstacles_in_band(const StereoRender& render,
                                              const std::vector<ObjectInfo>& objects,
                                              const BandParams& band) {
  band.validate();
  require(render.depth_m.type() == CV_32F && render.object_id.type() == CV_16U &&
              render.depth_m.size() == render.object_id.size() && !render.depth_m.empty(),
          "obstacles_in_band: the render has no ground truth (depth_m, object_id)");
  struct Acc {
    int pixels = 0, x0 = 1 << 30, y0 = 1 << 30, x1 = -1, y1 = -1;
    double min_depth = std::numeric_limits<double>::infinity();
  };
  std::map<int, Acc> acc;
  const float near_m = static_cast<float>(band.near_m), far_m = static_cast<float>(band.far_m);
  for (int y = 0; y < render.depth_m.rows; ++y) {
    const float* d = render.depth_m.ptr<float>(y);
    const uint16_t* id = render.object_id.ptr<uint16_t>(y);
    for (int x = 0; x < render.depth_m.cols; ++x) {
      if (d[x] < near_m || d[x] > far_m) continue;
      const int o = id[x];
      if (o <= 0 || o >= static_cast<int>(objects.size()) ||
          !objects[static_cast<std::size_t>(o)].obstacle)
        continue;
      Acc& a = acc[o];
      ++a.pixels;
      a.x0 = std::min(a.x0, x);
      a.x1 = std::max(a.x1, x);
      a.y0 = std::min(a.y0, y);
      a.y1 = std::max(a.y1, y);
      a.min_depth = std::min(a.min_depth, static_cast<double>(d[x]));
    }
  }
  std::vector<ObstacleInBand> out;
  const double half_x = render.depth_m.cols * 0.5;
  for (const auto& [id, a] : acc) {
    if (a.pixels < band.min_pixels) continue;
    ObstacleInBand o;
    o.object_id = id;
    o.kind = objects[static_cast<std::size_t>(id)].kind;
    o.name = objects[static_cast<std::size_t>(id)].name;
    o.pixels = a.pixels;
    o.bbox = cv::Rect(a.x0, a.y0, a.x1 - a.x0 + 1, a.y1 - a.y0 + 1);
    o.center_px = {0.5 * (a.x0 + a.x1), 0.5 * (a.y0 + a.y1)};
    o.half = o.center_px.x < half_x ? ImageHalf::kLeft : ImageHalf::kRight;
    o.min_depth_m = a.min_depth;
    out.push_back(o);
  }
  return out;
}

DisparityScore score_disparity(const cv::Mat& est, const cv::Mat& gt, const cv::Mat& mask) {
  require(est.type() == CV_16S && gt.type() == CV_16S,
          "score_disparity: both disparity maps must be CV_16S (1/16 px)");
  require(est.size() == gt.size(), "score_disparity: the disparity maps differ in size");
  require(mask.empty() || (mask.type() == CV_8U && mask.size() == gt.size()),
          "score_disparity: the mask must be CV_8U of the maps' size");
  DisparityScore s;
  int64_t bad1 = 0, bad2 = 0;
  double abs_sum = 0.0;
  for (int y = 0; y < gt.rows; ++y) {
    const int16_t* e = est.ptr<int16_t>(y);
    const int16_t* g = gt.ptr<int16_t>(y);
    const uchar* m = mask.empty() ? nullptr : mask.ptr<uchar>(y);
    for (int x = 0; x < gt.cols; ++x) {
      if (g[x] == kInvalidDisparity16 || (m && !m[x])) continue;
      ++s.evaluated_pixels;
      if (e[x] == kInvalidDisparity16) continue;
      ++s.matched_pixels;
      const double err = std::abs(e[x] - g[x]) / static_cast<double>(kDisparityScale);
      abs_sum += err;
      bad1 += err > 1.0;
      bad2 += err > 2.0;
    }
  }
  if (s.evaluated_pixels > 0)
    s.density = static_cast<double>(s.matched_pixels) / static_cast<double>(s.evaluated_pixels);
  if (s.matched_pixels > 0) {
    const double n = static_cast<double>(s.matched_pixels);
    s.bad1 = static_cast<double>(bad1) / n;
    s.bad2 = static_cast<double>(bad2) / n;
    s.mean_abs_error_px = abs_sum / n;
  }
  return s;
}

void visible_in_right_mask(const cv::Mat& gt, cv::Mat& mask) {
  require(gt.type() == CV_16S && !gt.empty(), "visible_in_right_mask: expected a CV_16S map");
  mask.create(gt.size(), CV_8U);
  std::vector<float> front(static_cast<std::size_t>(gt.cols));
  for (int y = 0; y < gt.rows; ++y) {
    const int16_t* g = gt.ptr<int16_t>(y);
    std::fill(front.begin(), front.end(), -1e9f);
    // Splat each surface run into the right image, filling between neighbouring pixels of the
    // same surface so stretched surfaces leave no gaps; keep the nearest (largest disparity).
    for (int x = 0; x < gt.cols; ++x) {
      if (g[x] == kInvalidDisparity16) continue;
      const float d0 = g[x] / 16.0f;
      float xa = x - d0, xb = xa;
      float dmax = d0;
      if (x + 1 < gt.cols && g[x + 1] != kInvalidDisparity16) {
        const float d1 = g[x + 1] / 16.0f;
        if (std::abs(d1 - d0) < 1.0f) {
          xb = x + 1 - d1;
          dmax = std::max(d0, d1);
        }
      }
      const int c0 = std::max(0, static_cast<int>(std::ceil(std::min(xa, xb) - 0.5f)));
      const int c1 = std::min(gt.cols - 1, static_cast<int>(std::floor(std::max(xa, xb) + 0.5f)));
      for (int c = c0; c <= c1; ++c)
        front[static_cast<std::size_t>(c)] = std::max(front[static_cast<std::size_t>(c)], dmax);
    }
    uchar* m = mask.ptr<uchar>(y);
    for (int x = 0; x < gt.cols; ++x) {
      m[x] = 0;
      if (g[x] == kInvalidDisparity16) continue;
      const float d = g[x] / 16.0f;
      const float xr = x - d;
      if (xr < 0.0f) continue;  // beyond the right image's left border
      const int c = std::min(gt.cols - 1, static_cast<int>(std::lround(xr)));
      if (d >= front[static_cast<std::size_t>(c)] - 1.0f) m[x] = 255;
    }
  }
}

}  // namespace svnav::sim
