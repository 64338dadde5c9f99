// Small 2D geometry kernel of the simulator (private). Hand-written because the few predicates
// needed (segment/rectangle/circle intersection, ray casts, exact distances) are a handful of
// lines each and must be exact; OpenCV's pointPolygonTest and Boost.Geometry would be the
// alternatives, the former works on float contours, the latter is a heavy dependency.
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <optional>
#include <vector>

namespace svnav::sim::geom {

using Vec2 = Eigen::Vector2d;
using Polygon = std::vector<Vec2>;

inline double cross(const Vec2& a, const Vec2& b) {
  return a.x() * b.y() - a.y() * b.x();
}

/// Signed area (positive for counter-clockwise order).
inline double signed_area(const Polygon& poly) {
  double a = 0.0;
  for (std::size_t i = 0, n = poly.size(); i < n; ++i) a += cross(poly[i], poly[(i + 1) % n]);
  return 0.5 * a;
}

/// Axis-aligned bounds of a point set.
struct Bounds {
  double x0 = std::numeric_limits<double>::infinity(), y0 = x0;
  double x1 = -std::numeric_limits<double>::infinity(), y1 = x1;
};
inline Bounds bounds(const Polygon& poly) {
  Bounds b;
  for (const Vec2& p : poly) {
    b.x0 = std::min(b.x0, p.x());
    b.y0 = std::min(b.y0, p.y());
    b.x1 = std::max(b.x1, p.x());
    b.y1 = std::max(b.y1, p.y());
  }
  return b;
}

/// Point in a simple polygon (even-odd rule); points on the boundary may go either way.
inline bool point_in_polygon(const Vec2& p, const Polygon& poly) {
  bool inside = false;
  for (std::size_t i = 0, n = poly.size(), j = n - 1; i < n; j = i++) {
    const Vec2& a = poly[i];
    const Vec2& b = poly[j];
    if ((a.y() > p.y()) != (b.y() > p.y())) {
      const double x = a.x() + (p.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y());
      if (p.x() < x) inside = !inside;
    }
  }
  return inside;
}

/// Distance from p to segment ab.
inline double distance_point_segment(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double len2 = ab.squaredNorm();
  double t = len2 > 0.0 ? (p - a).dot(ab) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return (a + t * ab - p).norm();
}

/// Proper or touching intersection of segments ab and cd.
inline bool segments_intersect(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
  const double d1 = cross(b - a, c - a), d2 = cross(b - a, d - a);
  const double d3 = cross(d - c, a - c), d4 = cross(d - c, b - c);
  if (((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0)))
    return true;
  auto on_segment = [](const Vec2& p, const Vec2& q, const Vec2& r) {  // r on pq, collinear
    return std::min(p.x(), q.x()) <= r.x() && r.x() <= std::max(p.x(), q.x()) &&
           std::min(p.y(), q.y()) <= r.y() && r.y() <= std::max(p.y(), q.y());
  };
  if (d1 == 0 && on_segment(a, b, c)) return true;
  if (d2 == 0 && on_segment(a, b, d)) return true;
  if (d3 == 0 && on_segment(c, d, a)) return true;
  if (d4 == 0 && on_segment(c, d, b)) return true;
  return false;
}

/// Distance between segments ab and cd (0 when they intersect).
inline double distance_segment_segment(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
  if (segments_intersect(a, b, c, d)) return 0.0;
  return std::min({distance_point_segment(a, c, d), distance_point_segment(b, c, d),
                   distance_point_segment(c, a, b), distance_point_segment(d, a, b)});
}

/// Distance from p to a polygon's boundary.
inline double distance_to_boundary(const Vec2& p, const Polygon& poly) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0, n = poly.size(); i < n; ++i)
    best = std::min(best, distance_point_segment(p, poly[i], poly[(i + 1) % n]));
  return best;
}

/// Distance from p to a filled polygon (0 inside).
inline double distance_to_region(const Vec2& p, const Polygon& poly) {
  return point_in_polygon(p, poly) ? 0.0 : distance_to_boundary(p, poly);
}

/// Whether two polygons' regions (filled, simple) overlap or touch.
inline bool polygons_overlap(const Polygon& a, const Polygon& b) {
  for (std::size_t i = 0; i < a.size(); ++i)
    for (std::size_t j = 0; j < b.size(); ++j)
      if (segments_intersect(a[i], a[(i + 1) % a.size()], b[j], b[(j + 1) % b.size()])) return true;
  return point_in_polygon(a[0], b) || point_in_polygon(b[0], a);
}

/// Whether a filled polygon and a circle overlap.
inline bool polygon_circle_overlap(const Polygon& poly, const Vec2& c, double r) {
  return distance_to_region(c, poly) <= r;
}

/// Whether a filled polygon and a segment overlap.
inline bool polygon_segment_overlap(const Polygon& poly, const Vec2& a, const Vec2& b) {
  if (point_in_polygon(a, poly) || point_in_polygon(b, poly)) return true;
  for (std::size_t i = 0; i < poly.size(); ++i)
    if (segments_intersect(a, b, poly[i], poly[(i + 1) % poly.size()])) return true;
  return false;
}

/// Whether a polygon is simple (no two non-adjacent edges touch, no repeated vertex).
inline bool polygon_is_simple(const Polygon& poly) {
  const std::size_t n = poly.size();
  if (n < 3) return false;
  for (std::size_t i = 0; i < n; ++i) {
    if ((poly[i] - poly[(i + 1) % n]).norm() <= 0.0) return false;
    for (std::size_t j = i + 1; j < n; ++j) {
      if (j == i + 1 || (i == 0 && j == n - 1)) continue;  // adjacent edges share a vertex
      if (segments_intersect(poly[i], poly[(i + 1) % n], poly[j], poly[(j + 1) % n])) return false;
    }
  }
  return true;
}

/// Convex hull (counter-clockwise, no collinear points) of a small point set (Andrew's monotone
/// chain).
inline Polygon convex_hull(Polygon pts) {
  std::sort(pts.begin(), pts.end(), [](const Vec2& a, const Vec2& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  if (pts.size() < 3) return pts;
  Polygon hull(2 * pts.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {  // lower hull
    while (k >= 2 && cross(hull[k - 1] - hull[k - 2], pts[i] - hull[k - 2]) <= 0) --k;
    hull[k++] = pts[i];
  }
  for (std::size_t i = pts.size() - 1, t = k + 1; i-- > 0;) {  // upper hull
    while (k >= t && cross(hull[k - 1] - hull[k - 2], pts[i] - hull[k - 2]) <= 0) --k;
    hull[k++] = pts[i];
  }
  hull.resize(k - 1);
  return hull;
}

/// Whether p is inside (or on the boundary of) a convex CCW polygon.
inline bool inside_convex(const Vec2& p, const Polygon& hull) {
  if (hull.size() < 3) return false;
  for (std::size_t i = 0; i < hull.size(); ++i)
    if (cross(hull[(i + 1) % hull.size()] - hull[i], p - hull[i]) < 0) return false;
  return true;
}

/// Ray p + t * dir (|dir| = 1, t >= 0) against segment ab: distance t, if hit.
inline std::optional<double> ray_segment(const Vec2& p, const Vec2& dir, const Vec2& a,
                                         const Vec2& b) {
  const Vec2 e = b - a;
  const double denom = cross(dir, e);
  if (std::abs(denom) < 1e-15) return std::nullopt;
  const Vec2 ap = a - p;
  const double t = cross(ap, e) / denom;
  const double s = cross(ap, dir) / denom;
  if (t < 0.0 || s < 0.0 || s > 1.0) return std::nullopt;
  return t;
}

/// Ray p + t * dir (|dir| = 1) against a circle from outside: nearest t >= 0, if hit.
inline std::optional<double> ray_circle(const Vec2& p, const Vec2& dir, const Vec2& c, double r) {
  const Vec2 m = p - c;
  const double b = m.dot(dir);
  const double cc = m.squaredNorm() - r * r;
  if (cc <= 0.0) return 0.0;  // inside
  const double disc = b * b - cc;
  if (disc < 0.0 || b > 0.0) return std::nullopt;
  return -b - std::sqrt(disc);
}

/// The four corners (CCW) of a rectangle centred at c with half extents (hx along angle yaw,
/// hy across).
inline Polygon oriented_rect(const Vec2& c, double yaw, double hx, double hy) {
  const Vec2 ax(std::cos(yaw), std::sin(yaw)), ay(-std::sin(yaw), std::cos(yaw));
  return {c - hx * ax - hy * ay, c + hx * ax - hy * ay, c + hx * ax + hy * ay,
          c - hx * ax + hy * ay};
}

/// Whether an axis-aligned cell [x0,x1]x[y0,y1] overlaps a filled polygon / segment / circle.
inline Polygon cell_polygon(double x0, double y0, double x1, double y1) {
  return {Vec2(x0, y0), Vec2(x1, y0), Vec2(x1, y1), Vec2(x0, y1)};
}

}  // namespace svnav::sim::geom
