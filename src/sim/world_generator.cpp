#include "svnav/sim/world_generator.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <random>
#include <sstream>

#include "free_space.hpp"
#include "geom2d.hpp"
#include "svnav/error.hpp"
#include "svnav/sim/ground_truth.hpp"
#include "util.hpp"

namespace svnav::sim {

namespace {

constexpr WorldKind kKinds[] = {WorldKind::kCluttered, WorldKind::kFurniture, WorldKind::kPlain,
                                WorldKind::kNarrow,    WorldKind::kDark,      WorldKind::kMixed};

/// Uniform draws from mt19937_64, whose output sequence the standard fixes (the standard
/// distributions are implementation-defined, so they would give other worlds on other
/// compilers).
class Rng {
 public:
  explicit Rng(uint64_t seed) : gen_(seed) {}
  double uniform(double a, double b) {
    return a + (b - a) * static_cast<double>(gen_() >> 11) * 0x1.0p-53;
  }
  int integer(int a, int b) {  // inclusive
    return a + static_cast<int>(gen_() % static_cast<uint64_t>(b - a + 1));
  }
  bool chance(double p) { return uniform(0.0, 1.0) < p; }
  template <typename T>
  const T& pick(const std::vector<T>& v) {
    return v[static_cast<std::size_t>(integer(0, static_cast<int>(v.size()) - 1))];
  }

 private:
  std::mt19937_64 gen_;
};

/// Millimetres: generated files carry short numbers, and parse_world(yaml) is exact.
double mm(double v) {
  return std::round(v * 1000.0) / 1000.0;
}
double deg_to_rad(double deg) {
  return deg * kPi / 180.0;
}

using geom::Polygon;
using geom::Vec2;

/// A world being drawn: the room, what stands in it, and the footprints already taken.
class Builder {
 public:
  Builder(World& w, Rng& rng) : w_(w), rng_(rng) {}

  World& world() { return w_; }
  Rng& rng() { return rng_; }

  void rect_room(double width_m, double depth_m) {
    w_.room.polygon_m = {{0, 0}, {width_m, 0}, {width_m, depth_m}, {0, depth_m}};
  }
  /// An L: the rectangle minus its north-east corner.
  void l_room(double width_m, double depth_m, double cut_x_m, double cut_y_m) {
    w_.room.polygon_m = {{0, 0},
                         {width_m, 0},
                         {width_m, depth_m - cut_y_m},
                         {width_m - cut_x_m, depth_m - cut_y_m},
                         {width_m - cut_x_m, depth_m},
                         {0, depth_m}};
  }
  geom::Bounds bounds() const { return geom::bounds(w_.room.polygon_m); }

  /// Whether the rectangle (inflated by `gap_m`) lies inside the room and meets no taken
  /// footprint; takes it when it does.
  bool take(const Vec2& c, double yaw, double hx, double hy, double gap_m) {
    const Polygon body = geom::oriented_rect(c, yaw, hx, hy);
    for (const Vec2& p : body) {
      if (!geom::point_in_polygon(p, w_.room.polygon_m)) return false;
    }
    for (const Vec2& v : w_.room.polygon_m) {  // a reflex corner of an L room inside the body
      if (geom::point_in_polygon(v, body) && geom::distance_to_boundary(v, body) > 1e-3) {
        return false;
      }
    }
    const Polygon grown = geom::oriented_rect(c, yaw, hx + gap_m, hy + gap_m);
    for (const Polygon& t : taken_) {
      if (geom::polygons_overlap(grown, t)) return false;
    }
    taken_.push_back(body);
    return true;
  }
  /// Marks a region as taken without checks (ledges, passages kept open).
  void reserve(const Polygon& region) { taken_.push_back(region); }

  /// A random centre inside the bounds, `margin_m` from the bounding box.
  Vec2 random_point(double margin_m) {
    const geom::Bounds b = bounds();
    return {mm(rng_.uniform(b.x0 + margin_m, b.x1 - margin_m)),
            mm(rng_.uniform(b.y0 + margin_m, b.y1 - margin_m))};
  }
  double random_yaw() { return deg_to_rad(rng_.integer(0, 179)); }

  void box(const std::string& name, const Vec2& c, const Eigen::Vector3d& size, double yaw,
           double z_min, const std::string& surface) {
    Box b;
    b.name = name;
    b.center_m = c;
    b.size_m = {mm(size.x()), mm(size.y()), mm(size.z())};
    b.yaw_rad = yaw;
    b.z_min_m = mm(z_min);
    b.surface = surface_preset(surface);
    w_.boxes.push_back(b);
  }
  void cylinder(const std::string& name, const Vec2& c, double radius, double height, double z_min,
                const std::string& surface) {
    Cylinder k;
    k.name = name;
    k.center_m = c;
    k.radius_m = mm(radius);
    k.height_m = mm(height);
    k.z_min_m = mm(z_min);
    k.surface = surface_preset(surface);
    w_.cylinders.push_back(k);
  }
  std::string next(const std::string& stem) { return stem + "_" + std::to_string(++count_); }

  /// Tries `tries` random placements of a free-standing rectangle; the chosen centre or nothing.
  std::optional<Vec2> place(double yaw, double hx, double hy, double gap_m, int tries = 40) {
    const double r = std::hypot(hx, hy);
    for (int i = 0; i < tries; ++i) {
      const Vec2 c = random_point(std::min(r, 0.5 * std::min(bounds().x1, bounds().y1)));
      if (take(c, yaw, hx, hy, gap_m)) return c;
    }
    return std::nullopt;
  }

  /// A rectangle standing against a random wall edge (length along the wall): centre and yaw.
  std::optional<std::pair<Vec2, double>> place_on_wall(double length, double depth, double gap_m,
                                                       int tries = 40) {
    const Polygon& poly = w_.room.polygon_m;
    for (int i = 0; i < tries; ++i) {
      const std::size_t e = static_cast<std::size_t>(rng_.integer(0, int(poly.size()) - 1));
      const Vec2 a = poly[e], b = poly[(e + 1) % poly.size()];
      const double len = (b - a).norm();
      if (len < length + 0.1) continue;
      const Vec2 dir = (b - a) / len;
      const Vec2 inward(-dir.y(), dir.x());  // polygons are counter-clockwise
      const double s = rng_.uniform(0.5 * length + 0.02, len - 0.5 * length - 0.02);
      const Vec2 c = a + dir * s + inward * (0.5 * depth + 0.01);
      const Vec2 cm(mm(c.x()), mm(c.y()));
      const double yaw = std::atan2(dir.y(), dir.x());
      if (take(cm, yaw, 0.5 * length, 0.5 * depth, gap_m)) return std::make_pair(cm, yaw);
    }
    return std::nullopt;
  }

 private:
  World& w_;
  Rng& rng_;
  std::vector<Polygon> taken_;
  int count_ = 0;
};

const std::vector<std::string> kTexturedWalls = {"plaster", "wallpaper", "brick", "concrete",
                                                 "tiles"};
const std::vector<std::string> kTexturedFloors = {"carpet", "wood", "tiles", "concrete",
                                                  "glossy_tiles"};
const std::vector<std::string> kPlainPaints = {"plain_white", "plain_grey", "plain_blue"};
const std::vector<std::string> kBoxSurfaces = {"cardboard", "wood", "fabric", "metal"};

void textured_room(Builder& b) {
  Room& r = b.world().room;
  r.walls.clear();
  for (std::size_t i = 0; i < r.polygon_m.size(); ++i)
    r.walls.push_back(surface_preset(b.rng().pick(kTexturedWalls)));
  r.wall = r.walls.front();
  r.floor = surface_preset(b.rng().pick(kTexturedFloors));
  r.ceiling = surface_preset("ceiling");
}

void plain_room(Builder& b) {
  Room& r = b.world().room;
  r.walls.clear();
  for (std::size_t i = 0; i < r.polygon_m.size(); ++i)
    r.walls.push_back(surface_preset(b.rng().pick(kPlainPaints)));
  r.wall = r.walls.front();
  r.floor = surface_preset(b.rng().chance(0.5) ? "plain_grey" : "plain_blue");
  r.ceiling = surface_preset("plain_white");
}

// ---- furniture and clutter (each returns whether it found a place) ----

bool add_carton(Builder& b, const std::string& surface) {
  Rng& g = b.rng();
  const Eigen::Vector3d s(g.uniform(0.3, 0.7), g.uniform(0.3, 0.6), g.uniform(0.25, 0.6));
  const double yaw = b.random_yaw();
  const auto c = b.place(yaw, 0.5 * s.x(), 0.5 * s.y(), 0.55);
  if (!c) return false;
  b.box(b.next("box"), *c, s, yaw, 0.0, surface);
  return true;
}

bool add_cabinet(Builder& b, const std::string& surface) {
  Rng& g = b.rng();
  const Eigen::Vector3d s(g.uniform(0.7, 1.6), g.uniform(0.35, 0.55), g.uniform(1.0, 2.0));
  const auto p = b.place_on_wall(s.x(), s.y(), 0.55);
  if (!p) return false;
  b.box(b.next(s.z() > 1.5 ? "shelf" : "cabinet"), p->first, s, p->second, 0.0, surface);
  if (surface == "metal") {  // steel bends the compass field near it
    MagneticDisturbance d;
    d.center_m = p->first;
    d.radius_m = 0.8;
    d.field_gauss = {mm(g.uniform(-0.08, 0.08)), mm(g.uniform(-0.08, 0.08))};
    b.world().magnetic_disturbances.push_back(d);
  }
  return true;
}

bool add_pillar(Builder& b, const std::string& surface) {
  const double side = b.rng().uniform(0.3, 0.5);
  const auto c = b.place(0.0, 0.5 * side, 0.5 * side, 0.6);
  if (!c) return false;
  b.box(b.next("pillar"), *c, {side, side, b.world().room.height_m}, 0.0, 0.0, surface);
  return true;
}

bool add_bin(Builder& b) {
  Rng& g = b.rng();
  const double r = g.uniform(0.12, 0.2);
  const auto c = b.place(0.0, r, r, 0.55);
  if (!c) return false;
  b.cylinder(b.next("bin"), *c, r, g.uniform(0.3, 0.5), 0.0, "plastic");
  return true;
}

bool add_plant(Builder& b) {
  Rng& g = b.rng();
  const double r = g.uniform(0.15, 0.22);
  const auto c = b.place(0.0, r + 0.1, r + 0.1, 0.5);
  if (!c) return false;
  const double h = g.uniform(0.35, 0.45);
  const std::string n = b.next("plant");
  b.cylinder(n + "_pot", *c, r, h, 0.0, "cardboard");
  b.cylinder(n + "_leaves", *c, r + 0.1, g.uniform(0.4, 0.7), h, "fabric");
  return true;
}

/// Leg radius of furniture: 1-3 cm diameter.
double leg_radius(Rng& g) {
  return g.uniform(0.005, 0.015);
}

void legs(Builder& b, const std::string& name, const Vec2& c, double yaw, double hx, double hy,
          double radius, double height) {
  const Polygon corners = geom::oriented_rect(c, yaw, hx, hy);
  for (std::size_t i = 0; i < corners.size(); ++i) {
    b.cylinder(name + "_leg_" + std::to_string(i + 1), {mm(corners[i].x()), mm(corners[i].y())},
               radius, height, 0.0, "metal");
  }
}

bool add_chair(Builder& b, const std::optional<Vec2>& at, double yaw) {
  Rng& g = b.rng();
  const double seat = g.uniform(0.4, 0.48), z = g.uniform(0.42, 0.47);
  std::optional<Vec2> c;
  if (at) {
    if (b.take(*at, yaw, 0.5 * seat, 0.5 * seat, 0.02)) c = *at;
  } else {
    c = b.place(yaw, 0.5 * seat, 0.5 * seat, 0.5);
  }
  if (!c) return false;
  const std::string n = b.next("chair");
  const std::string cloth = g.chance(0.5) ? "fabric" : "wood";
  b.box(n + "_seat", *c, {seat, seat, 0.04}, yaw, z, cloth);
  const Vec2 back = *c + Vec2(-std::sin(yaw), std::cos(yaw)) * (0.5 * seat - 0.02);
  b.box(n + "_back", {mm(back.x()), mm(back.y())}, {seat, 0.04, 0.4}, yaw, z + 0.04, cloth);
  legs(b, n, *c, yaw, 0.5 * seat - 0.02, 0.5 * seat - 0.02, leg_radius(g), z);
  return true;
}

bool add_table(Builder& b, int chairs) {
  Rng& g = b.rng();
  const double len = g.uniform(0.8, 1.6), wid = g.uniform(0.6, 0.9);
  const double yaw = deg_to_rad(g.integer(0, 3) * 45);
  const auto c = b.place(yaw, 0.5 * len, 0.5 * wid, 0.6);
  if (!c) return false;
  const std::string n = b.next("table");
  const double z = g.uniform(0.7, 0.76);
  b.box(n + "_top", *c, {len, wid, 0.03}, yaw, z, g.chance(0.5) ? "wood" : "plain_white");
  legs(b, n, *c, yaw, 0.5 * len - 0.05, 0.5 * wid - 0.05, leg_radius(g), z);
  // Chairs at the long sides, facing the table (their backs away from it).
  const Vec2 side(-std::sin(yaw), std::cos(yaw));
  for (int k = 0; k < chairs; ++k) {
    const double sgn = (k % 2 == 0) ? 1.0 : -1.0;
    const double along = (k < 2 ? -0.25 : 0.25) * len;
    const Vec2 p = *c + Vec2(std::cos(yaw), std::sin(yaw)) * along + side * sgn * (0.5 * wid + 0.3);
    add_chair(b, Vec2(mm(p.x()), mm(p.y())), sgn > 0 ? yaw : yaw + kPi);
  }
  return true;
}

/// A full-height partition across a rectangular room (at x = x_m, along y) with one passage of
/// `gap_m`, or (along x at y = x_m) when `along_x`.
void add_partition(Builder& b, bool along_x, double at_m, double gap_m, const std::string& surf) {
  const geom::Bounds r = b.bounds();
  const double len = along_x ? r.x1 - r.x0 : r.y1 - r.y0;
  const double t = 0.1;
  const double g0 = mm(b.rng().uniform(0.3, len - gap_m - 0.3));
  const double g1 = mm(g0 + gap_m);
  const std::string n = b.next("partition");
  const auto piece = [&](double s0, double s1, const std::string& name) {
    if (s1 - s0 < 0.05) return;
    const double mid = 0.5 * (s0 + s1);
    const Vec2 c = along_x ? Vec2(mm(mid), at_m) : Vec2(at_m, mm(mid));
    b.box(name, c, {s1 - s0, t, b.world().room.height_m}, along_x ? 0.0 : kPi / 2, 0.0, surf);
    b.reserve(geom::oriented_rect(c, along_x ? 0.0 : kPi / 2, 0.5 * (s1 - s0), 0.5 * t));
  };
  piece(0.0, g0, n + "_a");
  piece(g1, len, n + "_b");
  // Keep the passage and its approaches free of clutter.
  const Vec2 gc = along_x ? Vec2(0.5 * (g0 + g1), at_m) : Vec2(at_m, 0.5 * (g0 + g1));
  b.reserve(geom::oriented_rect(gc, along_x ? 0.0 : kPi / 2, 0.5 * gap_m, 0.6));
}

/// A drop-off along one wall of a rectangular room.
void add_ledge(Builder& b, bool x_ends_only) {
  Rng& g = b.rng();
  const geom::Bounds r = b.bounds();
  const double depth = mm(g.uniform(0.8, 1.4));
  Ledge l;
  l.name = "drop";
  l.drop_m = mm(g.uniform(0.15, 0.5));
  l.surface = surface_preset("concrete");
  switch (g.integer(0, x_ends_only ? 1 : 3)) {
    case 0:
      l.polygon_m = {{r.x1 - depth, r.y0}, {r.x1, r.y0}, {r.x1, r.y1}, {r.x1 - depth, r.y1}};
      break;
    case 1:
      l.polygon_m = {{r.x0, r.y0}, {r.x0 + depth, r.y0}, {r.x0 + depth, r.y1}, {r.x0, r.y1}};
      break;
    case 2:
      l.polygon_m = {{r.x0, r.y1 - depth}, {r.x1, r.y1 - depth}, {r.x1, r.y1}, {r.x0, r.y1}};
      break;
    default:
      l.polygon_m = {{r.x0, r.y0}, {r.x1, r.y0}, {r.x1, r.y0 + depth}, {r.x0, r.y0 + depth}};
      break;
  }
  // Nothing stands on or right next to the lower floor.
  Polygon grown;
  const geom::Bounds lb = geom::bounds(l.polygon_m);
  grown = geom::cell_polygon(lb.x0 - 0.4, lb.y0 - 0.4, lb.x1 + 0.4, lb.y1 + 0.4);
  b.reserve(grown);
  b.world().ledges.push_back(l);
}

void add_clutter(Builder& b, int count, bool dark) {
  Rng& g = b.rng();
  for (int i = 0; i < count; ++i) {
    const std::string surf = dark && g.chance(0.4) ? "dark" : g.pick(kBoxSurfaces);
    switch (g.integer(0, 5)) {
      case 0:
      case 1:
        add_carton(b, surf == "metal" ? "cardboard" : surf);
        break;
      case 2:
        add_cabinet(b, g.chance(0.5) ? "wood" : "metal");
        break;
      case 3:
        add_pillar(b, g.chance(0.5) ? "concrete" : "plaster");
        break;
      case 4:
        add_bin(b);
        break;
      default:
        add_plant(b);
        break;
    }
  }
}

/// Draws the static part of one world (no start yet).
void draw(WorldKind kind, Builder& b) {
  Rng& g = b.rng();
  World& w = b.world();
  w.room.height_m = mm(g.uniform(2.4, 3.0));
  switch (kind) {
    case WorldKind::kCluttered: {
      const double W = mm(g.uniform(5.5, 8.0)), H = mm(g.uniform(4.5, 6.5));
      if (g.chance(0.4)) {
        b.l_room(W, H, mm(g.uniform(0.3, 0.45) * W), mm(g.uniform(0.3, 0.45) * H));
      } else {
        b.rect_room(W, H);
      }
      textured_room(b);
      w.lighting = mm(g.uniform(0.8, 1.3));
      add_clutter(b, g.integer(8, 14), false);
      break;
    }
    case WorldKind::kFurniture: {
      b.rect_room(mm(g.uniform(5.0, 8.0)), mm(g.uniform(4.0, 6.0)));
      textured_room(b);
      w.lighting = mm(g.uniform(0.8, 1.2));
      const int tables = g.integer(2, 4);
      for (int i = 0; i < tables; ++i) add_table(b, g.integer(0, 3));
      for (int i = 0, n = g.integer(1, 3); i < n; ++i) add_chair(b, std::nullopt, b.random_yaw());
      for (int i = 0, n = g.integer(0, 3); i < n; ++i) add_carton(b, "cardboard");
      break;
    }
    case WorldKind::kPlain: {
      b.rect_room(mm(g.uniform(4.5, 7.0)), mm(g.uniform(4.0, 6.0)));
      plain_room(b);
      w.lighting = mm(g.uniform(0.8, 1.2));
      for (int i = 0, n = g.integer(3, 7); i < n; ++i) add_carton(b, g.pick(kPlainPaints));
      if (g.chance(0.5)) add_pillar(b, g.pick(kPlainPaints));
      if (g.chance(0.5)) add_cabinet(b, g.pick(kPlainPaints));
      break;
    }
    case WorldKind::kNarrow: {
      const double W = mm(g.uniform(6.0, 9.0)), H = mm(g.uniform(4.5, 6.5));
      b.rect_room(W, H);
      textured_room(b);
      w.lighting = mm(g.uniform(0.8, 1.2));
      // Two or three zones joined by passages; the first one is the narrowest (0.5-0.6 m).
      const int parts = g.integer(1, 2);
      for (int i = 0; i < parts; ++i) {
        const double gap = mm(i == 0 ? g.uniform(0.5, 0.6) : g.uniform(0.55, 0.8));
        const double at = mm(W * (i + 1) / (parts + 1) + g.uniform(-0.3, 0.3));
        add_partition(b, false, at, gap, g.pick(kTexturedWalls));
      }
      add_clutter(b, g.integer(3, 6), false);
      break;
    }
    case WorldKind::kDark: {
      const double W = mm(g.uniform(5.0, 7.5)), H = mm(g.uniform(4.0, 6.0));
      b.rect_room(W, H);
      textured_room(b);
      w.lighting = mm(g.uniform(0.12, 0.3));
      w.ambient = mm(g.uniform(0.3, 0.5));
      add_clutter(b, g.integer(5, 9), true);
      if (g.chance(0.5)) add_table(b, g.integer(0, 2));
      break;
    }
    case WorldKind::kMixed: {
      const double W = mm(g.uniform(6.0, 9.0)), H = mm(g.uniform(4.5, 7.0));
      b.rect_room(W, H);
      textured_room(b);
      Room& r = w.room;
      for (int i = 0, n = g.integer(1, 2); i < n; ++i)
        r.walls[static_cast<std::size_t>(g.integer(0, 3))] = surface_preset(g.pick(kPlainPaints));
      if (g.chance(0.3)) r.floor = surface_preset("plain_grey");
      w.lighting = mm(g.chance(0.3) ? g.uniform(0.2, 0.4) : g.uniform(0.8, 1.3));
      const bool partition = g.chance(0.4);
      if (g.chance(0.35)) add_ledge(b, partition);  // a partition runs along y: ledges at x ends
      if (partition) {
        add_partition(b, false, mm(W * g.uniform(0.4, 0.6)), mm(g.uniform(0.5, 0.8)),
                      g.pick(kTexturedWalls));
      }
      for (int i = 0, n = g.integer(1, 2); i < n; ++i) add_table(b, g.integer(0, 2));
      add_clutter(b, g.integer(3, 7), false);
      if (g.chance(0.4)) add_carton(b, g.pick(kPlainPaints));
      break;
    }
  }
}

double turn_radius(const RoverParams& r, double margin) {
  return std::hypot(std::max(r.front_m, r.rear_m), 0.5 * r.width_m) + margin;
}

/// Clearance of every cell centre, metres, lowered by the discretisation error: the true distance
/// from any point of the cell's neighbourhood (the segment to a neighbouring centre) to a blocked
/// cell's square is at least this.
cv::Mat clearance_m(const cv::Mat& free, double res) {
  cv::Mat dist;
  cv::distanceTransform(free, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  dist -= 1.42;  // half a cell diagonal for the blocked square + half one for the move
  dist *= res;
  return dist;
}

struct Components {
  cv::Mat labels;
  cv::Mat stats;
  int largest = 0;  ///< label of the largest component (0 = none)
};

Components components(const cv::Mat& turnable) {
  Components c;
  cv::Mat centroids;
  const int n = cv::connectedComponentsWithStats(turnable, c.labels, c.stats, centroids, 8, CV_32S);
  int best = 0;
  for (int i = 1; i < n; ++i) {
    if (c.stats.at<int>(i, cv::CC_STAT_AREA) > best) {
      best = c.stats.at<int>(i, cv::CC_STAT_AREA);
      c.largest = i;
    }
  }
  return c;
}

Reachability reach_from(const World& world, const OccupancyGrid& grid, const cv::Mat& turnable,
                        const Components& comp, double radius) {
  Reachability r;
  r.resolution_m = grid.resolution_m;
  r.origin_m = grid.origin_m;
  r.turn_radius_m = radius;
  r.turnable = turnable;
  const double cell_area = grid.resolution_m * grid.resolution_m;
  r.turnable_area_m2 = cv::countNonZero(turnable) * cell_area;
  r.floor_area_m2 = std::abs(geom::signed_area(world.room.polygon_m));
  const cv::Point s = grid.cell_of({world.start.x_m, world.start.y_m});
  r.reachable = cv::Mat::zeros(turnable.size(), CV_8U);
  if (s.x >= 0 && s.y >= 0 && s.x < turnable.cols && s.y < turnable.rows &&
      turnable.at<uchar>(s) != 0) {
    r.start_turnable = true;
    const int label = comp.labels.at<int>(s);
    cv::compare(comp.labels, label, r.reachable, cv::CMP_EQ);
    r.reachable_area_m2 = comp.stats.at<int>(label, cv::CC_STAT_AREA) * cell_area;
  }
  return r;
}

// ---- YAML with preset names ----

std::string num(double v) {
  if (std::abs(v - mm(v)) < 1e-12 && std::abs(v) < 1e6) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3f", mm(v));
    std::string s = buf;
    while (s.back() == '0') s.pop_back();
    if (s.back() == '.') s.pop_back();
    return s == "-0" ? "0" : s;
  }
  std::ostringstream o;
  o.precision(17);
  o << v;
  return o.str();
}
std::string deg(double rad) {
  const double d = rad * 180.0 / kPi;
  const double r = std::round(d * 1e6) / 1e6;  // whole degrees come back whole
  return num(std::abs(r - d) < 1e-9 ? r : d);
}
std::string vec2(const Eigen::Vector2d& v) {
  return "[" + num(v.x()) + ", " + num(v.y()) + "]";
}
std::string vec3(const Eigen::Vector3d& v) {
  return "[" + num(v.x()) + ", " + num(v.y()) + ", " + num(v.z()) + "]";
}
std::string points(const std::vector<Eigen::Vector2d>& pts) {
  std::string s = "[";
  for (std::size_t i = 0; i < pts.size(); ++i) s += (i ? ", " : "") + vec2(pts[i]);
  return s + "]";
}
std::string quoted(const std::string& s) {
  std::string q = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') q += '\\';
    q += c;
  }
  return q + "\"";
}
std::string rgb(const cv::Vec3b& c) {
  return "[" + std::to_string(c[0]) + ", " + std::to_string(c[1]) + ", " + std::to_string(c[2]) +
         "]";
}
bool is_preset(const Surface& s) {
  const auto names = surface_preset_names();
  if (std::find(names.begin(), names.end(), s.name) == names.end()) return false;
  const Surface p = surface_preset(s.name);
  return p.texture == s.texture && p.color_rgb == s.color_rgb && p.color2_rgb == s.color2_rgb &&
         p.scale == s.scale && p.gloss == s.gloss && p.material == s.material;
}
std::string surface(const Surface& s) {
  if (is_preset(s)) return s.name;
  return std::string("{texture: ") + texture_kind_name(s.texture) + ", color: " + rgb(s.color_rgb) +
         ", color2: " + rgb(s.color2_rgb) + ", scale: " + num(s.scale) +
         ", gloss: " + num(s.gloss) + "}";
}
std::string name_field(const std::string& n) {
  return n.empty() ? std::string() : "name: " + n + ", ";
}

}  // namespace

const char* world_kind_name(WorldKind kind) {
  switch (kind) {
    case WorldKind::kCluttered:
      return "cluttered";
    case WorldKind::kFurniture:
      return "furniture";
    case WorldKind::kPlain:
      return "plain";
    case WorldKind::kNarrow:
      return "narrow";
    case WorldKind::kDark:
      return "dark";
    case WorldKind::kMixed:
      return "mixed";
  }
  return "?";
}

WorldKind parse_world_kind(const std::string& name) {
  std::string known;
  for (WorldKind k : kKinds) {
    if (name == world_kind_name(k)) return k;
    known += (known.empty() ? "" : ", ") + std::string(world_kind_name(k));
  }
  throw Error("unknown world kind '" + name + "' (kinds: " + known + ")");
}

std::vector<WorldKind> all_world_kinds() {
  return {std::begin(kKinds), std::end(kKinds)};
}

void WorldGeneratorParams::validate() const {
  rover.validate();
  const std::string w = "WorldGeneratorParams.";
  require(std::isfinite(turn_margin_m) && turn_margin_m >= 0.0,
          w + "turn_margin_m must be >= 0, got " + detail::fmt(turn_margin_m));
  require(
      std::isfinite(grid_resolution_m) && grid_resolution_m >= 0.005 && grid_resolution_m <= 0.05,
      w + "grid_resolution_m must be in 0.005..0.05, got " + detail::fmt(grid_resolution_m));
  require(std::isfinite(min_reachable_area_m2) && min_reachable_area_m2 > 0.0,
          w + "min_reachable_area_m2 must be > 0, got " + detail::fmt(min_reachable_area_m2));
  require(min_reachable_share >= 0.0 && min_reachable_share <= 1.0,
          w + "min_reachable_share must be in 0..1, got " + detail::fmt(min_reachable_share));
  require(std::isfinite(min_start_clearance_m) && min_start_clearance_m >= 0.0,
          w + "min_start_clearance_m must be >= 0, got " + detail::fmt(min_start_clearance_m));
  require(max_attempts >= 1, w + "max_attempts must be >= 1, got " + std::to_string(max_attempts));
}

double Reachability::reachable_share() const {
  return turnable_area_m2 > 0.0 ? reachable_area_m2 / turnable_area_m2 : 0.0;
}

Reachability reachability(const World& world, const RoverParams& rover, double turn_margin_m,
                          double resolution_m) {
  rover.validate();
  require(resolution_m >= 0.005 && resolution_m <= 0.05,
          "reachability: resolution_m must be in 0.005..0.05, got " + detail::fmt(resolution_m));
  OccupancyGrid grid;
  const cv::Mat free = detail::body_free_cells(world, rover, resolution_m, grid);
  const double radius = turn_radius(rover, turn_margin_m);
  cv::Mat turnable;
  cv::compare(clearance_m(free, resolution_m), radius, turnable, cv::CMP_GE);
  return reach_from(world, grid, turnable, components(turnable), radius);
}

GeneratedWorld generate_world(const WorldGeneratorParams& params) {
  params.validate();
  const std::string kind = world_kind_name(params.kind);
  const double radius = turn_radius(params.rover, params.turn_margin_m);
  for (int attempt = 1; attempt <= params.max_attempts; ++attempt) {
    Rng rng(detail::stream_seed(params.seed, static_cast<uint64_t>(params.kind) * 1000003u +
                                                 static_cast<uint64_t>(attempt)));
    World w;
    w.name = "gen_" + kind + "_" + std::to_string(params.seed);
    w.description = "Generated " + kind + " room (seed " + std::to_string(params.seed) + ")";
    Builder b(w, rng);
    draw(params.kind, b);
    // World::validate wants a start inside the room and off the ledges even before it is chosen.
    for (int i = 0; i < 1000; ++i) {
      const Vec2 p = b.random_point(0.01);
      bool ok = geom::point_in_polygon(p, w.room.polygon_m);
      for (const Ledge& l : w.ledges) ok = ok && !geom::point_in_polygon(p, l.polygon_m);
      if (ok) {
        w.start = Pose2D{p.x(), p.y(), 0.0};
        break;
      }
    }

    OccupancyGrid grid;
    const cv::Mat free = detail::body_free_cells(w, params.rover, params.grid_resolution_m, grid);
    const cv::Mat clear = clearance_m(free, params.grid_resolution_m);
    cv::Mat turnable;
    cv::compare(clear, radius, turnable, cv::CMP_GE);
    const Components comp = components(turnable);
    if (comp.largest == 0) continue;
    // Start: a random cell of the largest component with room around it.
    cv::Mat ok;
    cv::compare(clear, params.min_start_clearance_m, ok, cv::CMP_GE);
    cv::Mat in_largest;
    cv::compare(comp.labels, comp.largest, in_largest, cv::CMP_EQ);
    ok &= in_largest;
    std::vector<cv::Point> starts;
    cv::findNonZero(ok, starts);
    if (starts.empty()) continue;
    const cv::Point s = starts[static_cast<std::size_t>(rng.integer(0, int(starts.size()) - 1))];
    const Eigen::Vector2d sp = grid.cell_center(s);
    w.start = Pose2D{mm(sp.x()), mm(sp.y()), deg_to_rad(rng.integer(0, 359))};
    if (grid.cell_of({w.start.x_m, w.start.y_m}) != s) continue;  // rounding left the cell

    if (params.kind == WorldKind::kMixed && rng.chance(0.35)) {
      // A person walking between two far-apart open places, away from the start.
      Person q;
      q.name = "walker";
      for (int tries = 0; tries < 200 && q.path_m.size() < 2; ++tries) {
        const cv::Point c =
            starts[static_cast<std::size_t>(rng.integer(0, int(starts.size()) - 1))];
        const Eigen::Vector2d p = grid.cell_center(c);
        const Eigen::Vector2d pm(mm(p.x()), mm(p.y()));
        if ((pm - sp).norm() < 1.5) continue;
        if (!q.path_m.empty() && (pm - q.path_m[0]).norm() < 2.0) continue;
        if (!q.path_m.empty() && geom::distance_point_segment(sp, q.path_m[0], pm) < 1.0) continue;
        q.path_m.push_back(pm);
      }
      if (q.path_m.size() == 2) {
        // The straight walk must not cross an obstacle: every cell on it keeps the person clear.
        bool clear_walk = true;
        const Eigen::Vector2d d = q.path_m[1] - q.path_m[0];
        for (double t = 0.0; t <= 1.0 && clear_walk; t += 0.01 / d.norm()) {
          const cv::Point c = grid.cell_of(q.path_m[0] + t * d);
          clear_walk = clear.at<float>(c) >= q.radius_m + 0.05;
        }
        if (clear_walk) {
          q.speed_mps = mm(rng.uniform(0.4, 0.8));
          q.loop = false;
          q.yield = rng.chance(0.5);  // half of them walk on into the rover
          w.people.push_back(q);
        }
      }
    }

    GeneratedWorld out;
    out.kind = params.kind;
    out.seed = params.seed;
    out.attempts = attempt;
    out.reachability = reach_from(w, grid, turnable, comp, radius);
    const Reachability& r = out.reachability;
    if (!r.start_turnable || r.reachable_area_m2 < params.min_reachable_area_m2 ||
        r.reachable_share() < params.min_reachable_share) {
      continue;
    }
    std::ostringstream header;
    header << "Generated by svnav::sim::generate_world: kind " << kind << ", seed " << params.seed
           << ", draw " << attempt << ".\n"
           << "Way through: the rover (turn radius " << num(mm(radius)) << " m) reaches "
           << num(std::round(r.reachable_area_m2 * 10) / 10) << " m2 from the start, "
           << num(std::round(r.reachable_share() * 1000) / 10) << " % of where it can turn.";
    out.yaml = world_to_yaml_named(w, header.str());
    out.world = parse_world(out.yaml, w.name);
    return out;
  }
  throw Error("generate_world: no " + kind + " world with a way through for seed " +
              std::to_string(params.seed) + " in " + std::to_string(params.max_attempts) +
              " draws (min_reachable_area_m2 " + detail::fmt(params.min_reachable_area_m2) +
              ", min_reachable_share " + detail::fmt(params.min_reachable_share) + ")");
}

std::string world_to_yaml_named(const World& w, const std::string& header) {
  std::ostringstream o;
  if (!header.empty()) {
    std::istringstream lines(header);
    for (std::string line; std::getline(lines, line);) o << "# " << line << "\n";
  }
  o << "format_version: 1\n";
  o << "name: " << quoted(w.name) << "\n";
  o << "description: " << quoted(w.description) << "\n";
  o << "room:\n";
  o << "  polygon_m: " << points(w.room.polygon_m) << "\n";
  o << "  height_m: " << num(w.room.height_m) << "\n";
  o << "  wall: " << surface(w.room.wall) << "\n";
  if (!w.room.walls.empty()) {
    o << "  walls: [";
    for (std::size_t i = 0; i < w.room.walls.size(); ++i)
      o << (i ? ", " : "") << surface(w.room.walls[i]);
    o << "]\n";
  }
  o << "  floor: " << surface(w.room.floor) << "\n";
  o << "  ceiling: " << surface(w.room.ceiling) << "\n";
  if (!w.boxes.empty()) o << "boxes:\n";
  for (const Box& b : w.boxes)
    o << "  - {" << name_field(b.name) << "center_m: " << vec2(b.center_m)
      << ", size_m: " << vec3(b.size_m) << ", yaw_deg: " << deg(b.yaw_rad)
      << ", z_min_m: " << num(b.z_min_m) << ", surface: " << surface(b.surface) << "}\n";
  if (!w.cylinders.empty()) o << "cylinders:\n";
  for (const Cylinder& c : w.cylinders)
    o << "  - {" << name_field(c.name) << "center_m: " << vec2(c.center_m)
      << ", radius_m: " << num(c.radius_m) << ", height_m: " << num(c.height_m)
      << ", z_min_m: " << num(c.z_min_m) << ", surface: " << surface(c.surface) << "}\n";
  if (!w.ledges.empty()) o << "ledges:\n";
  for (const Ledge& l : w.ledges)
    o << "  - {" << name_field(l.name) << "polygon_m: " << points(l.polygon_m)
      << ", drop_m: " << num(l.drop_m) << ", surface: " << surface(l.surface) << "}\n";
  if (!w.people.empty()) o << "people:\n";
  for (const Person& q : w.people)
    o << "  - {" << name_field(q.name) << "path_m: " << points(q.path_m)
      << ", speed_mps: " << num(q.speed_mps) << ", radius_m: " << num(q.radius_m)
      << ", height_m: " << num(q.height_m) << ", pause_s: " << num(q.pause_s)
      << ", loop: " << (q.loop ? "true" : "false")
      << ", yield_distance_m: " << num(q.yield_distance_m)
      << ", yield: " << (q.yield ? "true" : "false") << ", shirt: " << surface(q.shirt)
      << ", trousers: " << surface(q.trousers) << "}\n";
  o << "lighting: " << num(w.lighting) << "\n";
  o << "ambient: " << num(w.ambient) << "\n";
  o << "light_direction: " << vec3(w.light_direction) << "\n";
  if (w.lamp_m) o << "lamp_m: " << vec3(*w.lamp_m) << "\n";
  o << "magnetic_north_deg: " << deg(w.magnetic_north_rad) << "\n";
  o << "field_horizontal_gauss: " << num(w.field_horizontal_gauss) << "\n";
  o << "field_down_gauss: " << num(w.field_down_gauss) << "\n";
  if (!w.magnetic_disturbances.empty()) o << "magnetic_disturbances:\n";
  for (const MagneticDisturbance& d : w.magnetic_disturbances)
    o << "  - {center_m: " << vec2(d.center_m) << ", radius_m: " << num(d.radius_m)
      << ", field_gauss: " << vec2(d.field_gauss) << "}\n";
  o << "start: {x_m: " << num(w.start.x_m) << ", y_m: " << num(w.start.y_m)
    << ", yaw_deg: " << deg(w.start.theta_rad) << "}\n";
  return o.str();
}

}  // namespace svnav::sim
