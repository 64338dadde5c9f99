// World files: YAML read with cv::FileStorage (already a dependency; a YAML library would add one
// for no gain), strict keys, messages that name the file, the key path and the rule.
#include "svnav/sim/world.hpp"

#include <opencv2/core.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "builtin_worlds.hpp"
#include "geom2d.hpp"
#include "svnav/error.hpp"
#include "util.hpp"

namespace svnav::sim {
namespace {

using detail::fmt;

// ---------------------------------------------------------------------------------------------
// Reading nodes with paths for messages.

class Reader {
 public:
  explicit Reader(std::string origin) : origin_(std::move(origin)) {}

  [[noreturn]] void fail(const std::string& path, const std::string& what) const {
    throw Error(origin_ + ": " + (path.empty() ? "" : path + ": ") + what);
  }

  static std::string child_path(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
  }

  /// Checks that `node` is a map whose keys are all in `allowed` and not repeated.
  void check_map(const cv::FileNode& node, const std::string& path,
                 const std::vector<std::string>& allowed) const {
    if (!node.isMap()) fail(path, "expected a map of keys");
    std::set<std::string> seen;
    for (auto it = node.begin(); it != node.end(); ++it) {
      const std::string key = (*it).name();
      if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
        std::string known;
        for (const std::string& k : allowed) known += (known.empty() ? "" : ", ") + k;
        fail(child_path(path, key), "unknown key (known keys here: " + known + ")");
      }
      if (!seen.insert(key).second) fail(child_path(path, key), "key given twice");
    }
  }

  void require_key(const cv::FileNode& map, const std::string& path, const std::string& key) const {
    if (map[key].empty()) fail(child_path(path, key), "missing required key");
  }

  double number(const cv::FileNode& n, const std::string& path) const {
    if (!n.isReal() && !n.isInt()) fail(path, "expected a number");
    const double v = static_cast<double>(n);
    if (!std::isfinite(v)) fail(path, "expected a finite number");
    return v;
  }

  double number(const cv::FileNode& map, const std::string& path, const std::string& key,
                double fallback) const {
    const cv::FileNode n = map[key];
    return n.empty() ? fallback : number(n, child_path(path, key));
  }

  double required_number(const cv::FileNode& map, const std::string& path,
                         const std::string& key) const {
    require_key(map, path, key);
    return number(map[key], child_path(path, key));
  }

  std::string string(const cv::FileNode& map, const std::string& path, const std::string& key,
                     const std::string& fallback) const {
    const cv::FileNode n = map[key];
    if (n.empty()) return fallback;
    if (!n.isString()) fail(child_path(path, key), "expected a string");
    return static_cast<std::string>(n);
  }

  bool boolean(const cv::FileNode& map, const std::string& path, const std::string& key,
               bool fallback) const {
    const cv::FileNode n = map[key];
    if (n.empty()) return fallback;
    if (n.isInt() && (static_cast<int>(n) == 0 || static_cast<int>(n) == 1))
      return static_cast<int>(n) == 1;
    if (n.isString()) {
      const std::string s = static_cast<std::string>(n);
      if (s == "true") return true;
      if (s == "false") return false;
    }
    fail(child_path(path, key), "expected true or false");
  }

  std::vector<double> numbers(const cv::FileNode& n, const std::string& path, std::size_t count,
                              const std::string& what) const {
    if (!n.isSeq() || n.size() != count)
      fail(path, "expected " + what + " (a list of " + std::to_string(count) + " numbers)");
    std::vector<double> out;
    for (std::size_t i = 0; i < count; ++i)
      out.push_back(number(n[static_cast<int>(i)], path + "[" + std::to_string(i) + "]"));
    return out;
  }

  Eigen::Vector2d vec2(const cv::FileNode& n, const std::string& path) const {
    const auto v = numbers(n, path, 2, "[x, y] in metres");
    return {v[0], v[1]};
  }

  std::vector<Eigen::Vector2d> points(const cv::FileNode& n, const std::string& path,
                                      std::size_t min_count) const {
    if (!n.isSeq() || n.size() < min_count)
      fail(path, "expected a list of at least " + std::to_string(min_count) +
                     " points [[x, y], ...] in metres");
    std::vector<Eigen::Vector2d> out;
    for (std::size_t i = 0; i < n.size(); ++i)
      out.push_back(vec2(n[static_cast<int>(i)], path + "[" + std::to_string(i) + "]"));
    return out;
  }

  cv::Vec3b color(const cv::FileNode& n, const std::string& path) const {
    const auto v = numbers(n, path, 3, "an RGB colour [r, g, b]");
    cv::Vec3b c;
    for (int i = 0; i < 3; ++i) {
      if (v[i] < 0 || v[i] > 255 || v[i] != std::floor(v[i]))
        fail(path, "colour components must be whole numbers in 0..255, got " + fmt(v[i]));
      c[i] = static_cast<uchar>(v[i]);
    }
    return c;
  }

  /// Iterates a list (or an absent key: nothing).
  template <typename F>
  void each(const cv::FileNode& map, const std::string& path, const std::string& key, F&& f) const {
    const cv::FileNode n = map[key];
    if (n.empty()) return;
    const std::string p = child_path(path, key);
    if (!n.isSeq()) fail(p, "expected a list");
    for (std::size_t i = 0; i < n.size(); ++i)
      f(n[static_cast<int>(i)], p + "[" + std::to_string(i) + "]");
  }

 private:
  std::string origin_;
};

TextureKind texture_kind(const Reader& r, const std::string& name, const std::string& path) {
  for (TextureKind k :
       {TextureKind::kPlain, TextureKind::kNoise, TextureKind::kSpeckle, TextureKind::kWood,
        TextureKind::kBrick, TextureKind::kTiles, TextureKind::kFabric}) {
    if (name == texture_kind_name(k)) return k;
  }
  r.fail(path, "unknown texture '" + name +
                   "' (known: plain, noise, speckle, wood, brick, tiles, fabric)");
}

using SurfaceTable = std::map<std::string, Surface>;

Surface named_surface(const Reader& r, const SurfaceTable& table, const std::string& name,
                      const std::string& path) {
  auto it = table.find(name);
  if (it != table.end()) return it->second;
  try {
    return surface_preset(name);
  } catch (const Error& e) {
    r.fail(path, std::string(e.what()) + "; define it under 'surfaces' or use a built-in");
  }
}

/// A surface definition map: {base, texture, color, color2, scale, gloss}.
Surface surface_definition(const Reader& r, const SurfaceTable& table, const cv::FileNode& n,
                           const std::string& path, const std::string& name) {
  r.check_map(n, path, {"base", "texture", "color", "color2", "scale", "gloss"});
  Surface s;
  const std::string base = r.string(n, path, "base", "");
  if (!base.empty()) {
    s = named_surface(r, table, base, Reader::child_path(path, "base"));
  } else if (n["texture"].empty()) {
    r.fail(Reader::child_path(path, "texture"), "missing required key (or give 'base')");
  }
  s.name = name;
  if (!n["texture"].empty())
    s.texture =
        texture_kind(r, r.string(n, path, "texture", ""), Reader::child_path(path, "texture"));
  if (!n["color"].empty()) {
    s.color_rgb = r.color(n["color"], Reader::child_path(path, "color"));
    if (n["color2"].empty()) s.color2_rgb = s.color_rgb;
  }
  if (!n["color2"].empty()) s.color2_rgb = r.color(n["color2"], Reader::child_path(path, "color2"));
  s.scale = r.number(n, path, "scale", s.scale);
  s.gloss = r.number(n, path, "gloss", s.gloss);
  try {
    s.validate(path);
  } catch (const Error& e) {
    r.fail("", e.what());
  }
  return s;
}

/// A surface reference: a name (user-defined or built-in) or an inline definition.
Surface surface_ref(const Reader& r, const SurfaceTable& table, const cv::FileNode& map,
                    const std::string& path, const std::string& key, const Surface& fallback) {
  const cv::FileNode n = map[key];
  const std::string p = Reader::child_path(path, key);
  if (n.empty()) return fallback;
  if (n.isString()) return named_surface(r, table, static_cast<std::string>(n), p);
  if (n.isMap()) return surface_definition(r, table, n, p, path);
  r.fail(p, "expected a surface name or a surface definition {texture: ..., color: ...}");
}

double radians(double deg) {
  return deg * kPi / 180.0;
}

World parse_root(const Reader& r, const cv::FileNode& root) {
  r.check_map(
      root, "",
      {"format_version", "name", "description", "surfaces", "room", "boxes", "cylinders", "ledges",
       "people", "lighting", "ambient", "light_direction", "lamp_m", "magnetic_north_deg",
       "field_horizontal_gauss", "field_down_gauss", "magnetic_disturbances", "start", "goal"});
  const double version = r.number(root, "", "format_version", 1);
  if (version != 1)
    r.fail("format_version",
           "unsupported world format version " + fmt(version) + " (this library reads version 1)");
  World w;
  r.require_key(root, "", "name");
  w.name = r.string(root, "", "name", "");
  w.description = r.string(root, "", "description", "");

  SurfaceTable table;
  if (!root["surfaces"].empty()) {
    const cv::FileNode s = root["surfaces"];
    if (!s.isMap()) r.fail("surfaces", "expected a map of name: {texture: ..., ...}");
    for (auto it = s.begin(); it != s.end(); ++it) {
      const std::string name = (*it).name();
      if (table.count(name)) r.fail("surfaces." + name, "surface defined twice");
      table[name] = surface_definition(r, table, *it, "surfaces." + name, name);
    }
  }

  r.require_key(root, "", "room");
  const cv::FileNode room = root["room"];
  r.check_map(room, "room", {"polygon_m", "height_m", "wall", "walls", "floor", "ceiling"});
  r.require_key(room, "room", "polygon_m");
  w.room.polygon_m = r.points(room["polygon_m"], "room.polygon_m", 3);
  w.room.height_m = r.number(room, "room", "height_m", w.room.height_m);
  w.room.wall = surface_ref(r, table, room, "room", "wall", w.room.wall);
  w.room.floor = surface_ref(r, table, room, "room", "floor", w.room.floor);
  w.room.ceiling = surface_ref(r, table, room, "room", "ceiling", w.room.ceiling);
  if (!room["walls"].empty()) {
    const cv::FileNode walls = room["walls"];
    if (!walls.isSeq() || walls.size() != w.room.polygon_m.size())
      r.fail("room.walls", "expected a list of " + std::to_string(w.room.polygon_m.size()) +
                               " surfaces, one per polygon edge");
    for (std::size_t i = 0; i < walls.size(); ++i) {
      const std::string p = "room.walls[" + std::to_string(i) + "]";
      const cv::FileNode e = walls[static_cast<int>(i)];
      if (e.isString())
        w.room.walls.push_back(named_surface(r, table, static_cast<std::string>(e), p));
      else if (e.isMap())
        w.room.walls.push_back(surface_definition(r, table, e, p, p));
      else
        r.fail(p, "expected a surface name or definition");
    }
  }

  r.each(root, "", "boxes", [&](const cv::FileNode& n, const std::string& p) {
    r.check_map(n, p, {"name", "center_m", "size_m", "yaw_deg", "z_min_m", "surface"});
    Box b;
    b.name = r.string(n, p, "name", "");
    r.require_key(n, p, "center_m");
    b.center_m = r.vec2(n["center_m"], p + ".center_m");
    r.require_key(n, p, "size_m");
    const auto s = r.numbers(n["size_m"], p + ".size_m", 3, "[length, width, height] in metres");
    b.size_m = {s[0], s[1], s[2]};
    b.yaw_rad = radians(r.number(n, p, "yaw_deg", 0.0));
    b.z_min_m = r.number(n, p, "z_min_m", 0.0);
    b.surface = surface_ref(r, table, n, p, "surface", b.surface);
    w.boxes.push_back(b);
  });
  r.each(root, "", "cylinders", [&](const cv::FileNode& n, const std::string& p) {
    r.check_map(n, p, {"name", "center_m", "radius_m", "height_m", "z_min_m", "surface"});
    Cylinder c;
    c.name = r.string(n, p, "name", "");
    r.require_key(n, p, "center_m");
    c.center_m = r.vec2(n["center_m"], p + ".center_m");
    c.radius_m = r.required_number(n, p, "radius_m");
    c.height_m = r.required_number(n, p, "height_m");
    c.z_min_m = r.number(n, p, "z_min_m", 0.0);
    c.surface = surface_ref(r, table, n, p, "surface", c.surface);
    w.cylinders.push_back(c);
  });
  r.each(root, "", "ledges", [&](const cv::FileNode& n, const std::string& p) {
    r.check_map(n, p, {"name", "polygon_m", "drop_m", "surface"});
    Ledge l;
    l.name = r.string(n, p, "name", "");
    r.require_key(n, p, "polygon_m");
    l.polygon_m = r.points(n["polygon_m"], p + ".polygon_m", 3);
    l.drop_m = r.required_number(n, p, "drop_m");
    l.surface = surface_ref(r, table, n, p, "surface", l.surface);
    w.ledges.push_back(l);
  });
  r.each(root, "", "people", [&](const cv::FileNode& n, const std::string& p) {
    r.check_map(n, p,
                {"name", "path_m", "speed_mps", "radius_m", "height_m", "pause_s", "loop",
                 "yield_distance_m", "yield", "shirt", "trousers"});
    Person q;
    q.name = r.string(n, p, "name", "");
    r.require_key(n, p, "path_m");
    q.path_m = r.points(n["path_m"], p + ".path_m", 1);
    q.speed_mps = r.number(n, p, "speed_mps", q.speed_mps);
    q.radius_m = r.number(n, p, "radius_m", q.radius_m);
    q.height_m = r.number(n, p, "height_m", q.height_m);
    q.pause_s = r.number(n, p, "pause_s", q.pause_s);
    q.loop = r.boolean(n, p, "loop", q.loop);
    q.yield_distance_m = r.number(n, p, "yield_distance_m", q.yield_distance_m);
    q.yield = r.boolean(n, p, "yield", q.yield);
    q.shirt = surface_ref(r, table, n, p, "shirt", q.shirt);
    q.trousers = surface_ref(r, table, n, p, "trousers", q.trousers);
    w.people.push_back(q);
  });

  w.lighting = r.number(root, "", "lighting", w.lighting);
  w.ambient = r.number(root, "", "ambient", w.ambient);
  if (!root["light_direction"].empty()) {
    const auto d = r.numbers(root["light_direction"], "light_direction", 3,
                             "a direction [x, y, z] towards the light");
    w.light_direction = {d[0], d[1], d[2]};
  }
  if (!root["lamp_m"].empty()) {
    const auto d = r.numbers(root["lamp_m"], "lamp_m", 3, "a position [x, y, z] in metres");
    w.lamp_m = Eigen::Vector3d(d[0], d[1], d[2]);
  }
  w.magnetic_north_rad = radians(r.number(root, "", "magnetic_north_deg", 90.0));
  w.field_horizontal_gauss = r.number(root, "", "field_horizontal_gauss", w.field_horizontal_gauss);
  w.field_down_gauss = r.number(root, "", "field_down_gauss", w.field_down_gauss);
  r.each(root, "", "magnetic_disturbances", [&](const cv::FileNode& n, const std::string& p) {
    r.check_map(n, p, {"center_m", "radius_m", "field_gauss"});
    MagneticDisturbance d;
    r.require_key(n, p, "center_m");
    d.center_m = r.vec2(n["center_m"], p + ".center_m");
    d.radius_m = r.required_number(n, p, "radius_m");
    r.require_key(n, p, "field_gauss");
    const auto f = r.numbers(n["field_gauss"], p + ".field_gauss", 2, "[bx, by] in gauss");
    d.field_gauss = {f[0], f[1]};
    w.magnetic_disturbances.push_back(d);
  });

  r.require_key(root, "", "start");
  const cv::FileNode start = root["start"];
  r.check_map(start, "start", {"x_m", "y_m", "yaw_deg"});
  w.start.x_m = r.required_number(start, "start", "x_m");
  w.start.y_m = r.required_number(start, "start", "y_m");
  w.start.theta_rad = wrap_angle(radians(r.number(start, "start", "yaw_deg", 0.0)));
  if (!root["goal"].empty()) {
    const cv::FileNode goal = root["goal"];
    r.check_map(goal, "goal", {"x_m", "y_m"});
    w.goal_m = Eigen::Vector2d(r.required_number(goal, "goal", "x_m"),
                               r.required_number(goal, "goal", "y_m"));
  }

  try {
    w.validate();
  } catch (const Error& e) {
    r.fail("", e.what());
  }
  return w;
}

std::string label(const std::string& list, std::size_t i, const std::string& name) {
  std::string s = list + "[" + std::to_string(i) + "]";
  if (!name.empty()) s += " '" + name + "'";
  return s;
}

}  // namespace

// ---------------------------------------------------------------------------------------------

void World::validate() const {
  const std::string w = "world '" + name + "': ";
  require(!name.empty(), "world: name must not be empty");
  const geom::Polygon& room_poly = room.polygon_m;
  require(room_poly.size() >= 3, w + "room.polygon_m needs at least 3 corners");
  require(geom::polygon_is_simple(room_poly),
          w + "room.polygon_m must be a simple polygon (no crossing edges, no repeated corners)");
  require(std::abs(geom::signed_area(room_poly)) >= 0.25,
          w + "room.polygon_m must enclose at least 0.25 m^2");
  require(room.height_m > 0.3 && room.height_m <= 20.0,
          w + "room.height_m must be in 0.3..20, got " + fmt(room.height_m));
  require(room.walls.empty() || room.walls.size() == room_poly.size(),
          w + "room.walls must be empty or have one surface per polygon edge (" +
              std::to_string(room_poly.size()) + "), got " + std::to_string(room.walls.size()));
  room.wall.validate(w + "room.wall");
  room.floor.validate(w + "room.floor");
  room.ceiling.validate(w + "room.ceiling");
  for (std::size_t i = 0; i < room.walls.size(); ++i)
    room.walls[i].validate(w + "room.walls[" + std::to_string(i) + "]");

  auto inside_room = [&](const Eigen::Vector2d& p) {
    return geom::point_in_polygon(p, room_poly) || geom::distance_to_boundary(p, room_poly) < 1e-3;
  };
  double max_drop = 0.0;
  for (std::size_t i = 0; i < ledges.size(); ++i) {
    const Ledge& l = ledges[i];
    const std::string p = w + label("ledges", i, l.name);
    require(l.polygon_m.size() >= 3 && geom::polygon_is_simple(l.polygon_m),
            p + ".polygon_m must be a simple polygon with at least 3 corners");
    require(std::abs(geom::signed_area(l.polygon_m)) >= 1e-3,
            p + ".polygon_m must enclose at least 0.001 m^2");
    for (const auto& v : l.polygon_m)
      require(inside_room(v),
              p + ".polygon_m corner " + fmt(Eigen::Vector2d(v)) + " is outside the room");
    require(l.drop_m > 0.0 && l.drop_m <= 5.0,
            p + ".drop_m must be in (0, 5], got " + fmt(l.drop_m));
    l.surface.validate(p + ".surface");
    for (std::size_t j = 0; j < i; ++j)
      require(!geom::polygons_overlap(l.polygon_m, ledges[j].polygon_m),
              p + " overlaps ledges[" + std::to_string(j) + "]; ledges must not overlap");
    max_drop = std::max(max_drop, l.drop_m);
  }
  // Rules shared by boxes and cylinders.
  auto check_placement = [&](const std::string& p, const Eigen::Vector2d& center, double z_min,
                             const Surface& surface) {
    require(inside_room(center), p + ".center_m " + fmt(center) + " is outside the room");
    require(z_min >= -max_drop - 1e-9 && z_min < room.height_m,
            p + ".z_min_m must be between the lowest floor (" + fmt(-max_drop) +
                ") and the ceiling, got " + fmt(z_min));
    surface.validate(p + ".surface");
  };
  for (std::size_t i = 0; i < boxes.size(); ++i) {
    const Box& b = boxes[i];
    const std::string p = w + label("boxes", i, b.name);
    require(b.size_m.minCoeff() > 0.0 && b.size_m.allFinite(),
            p + ".size_m must be > 0 in every component, got " + fmt(Eigen::Vector3d(b.size_m)));
    check_placement(p, b.center_m, b.z_min_m, b.surface);
  }
  for (std::size_t i = 0; i < cylinders.size(); ++i) {
    const Cylinder& c = cylinders[i];
    const std::string p = w + label("cylinders", i, c.name);
    require(c.radius_m > 0.0, p + ".radius_m must be > 0, got " + fmt(c.radius_m));
    require(c.height_m > 0.0, p + ".height_m must be > 0, got " + fmt(c.height_m));
    check_placement(p, c.center_m, c.z_min_m, c.surface);
  }
  for (std::size_t i = 0; i < people.size(); ++i) {
    const Person& q = people[i];
    const std::string p = w + label("people", i, q.name);
    require(!q.path_m.empty(), p + ".path_m needs at least one waypoint");
    for (const auto& v : q.path_m)
      require(inside_room(v),
              p + ".path_m waypoint " + fmt(Eigen::Vector2d(v)) + " is outside the room");
    require(q.speed_mps >= 0.0 && q.speed_mps <= 2.0,
            p + ".speed_mps must be in 0..2, got " + fmt(q.speed_mps));
    require(q.radius_m >= 0.1 && q.radius_m <= 0.5,
            p + ".radius_m must be in 0.1..0.5, got " + fmt(q.radius_m));
    require(q.height_m >= 1.0 && q.height_m <= 2.2,
            p + ".height_m must be in 1..2.2, got " + fmt(q.height_m));
    require(q.pause_s >= 0.0, p + ".pause_s must be >= 0, got " + fmt(q.pause_s));
    require(q.yield_distance_m >= 0.0,
            p + ".yield_distance_m must be >= 0, got " + fmt(q.yield_distance_m));
    q.shirt.validate(p + ".shirt");
    q.trousers.validate(p + ".trousers");
  }
  require(lighting >= 0.05 && lighting <= 3.0,
          w + "lighting must be in 0.05..3, got " + fmt(lighting));
  require(ambient >= 0.0 && ambient <= 1.0, w + "ambient must be in 0..1, got " + fmt(ambient));
  require(light_direction.allFinite() && light_direction.z() > 0.0,
          w + "light_direction must point upwards (z > 0), got " +
              fmt(Eigen::Vector3d(light_direction)));
  require(!lamp_m || (lamp_m->allFinite() && lamp_m->z() > 0.0),
          w + "lamp_m must be a finite position above the floor");
  require(field_horizontal_gauss > 0.0 && field_horizontal_gauss < 2.0,
          w + "field_horizontal_gauss must be in (0, 2), got " + fmt(field_horizontal_gauss));
  require(std::abs(field_down_gauss) < 2.0,
          w + "field_down_gauss must be within +-2, got " + fmt(field_down_gauss));
  for (std::size_t i = 0; i < magnetic_disturbances.size(); ++i) {
    const auto& d = magnetic_disturbances[i];
    const std::string p = w + "magnetic_disturbances[" + std::to_string(i) + "]";
    require(d.radius_m > 0.0, p + ".radius_m must be > 0, got " + fmt(d.radius_m));
    require(d.field_gauss.norm() < 2.0, p + ".field_gauss must be below 2 gauss");
  }
  const Eigen::Vector2d s(start.x_m, start.y_m);
  require(std::isfinite(start.x_m) && std::isfinite(start.y_m) && std::isfinite(start.theta_rad),
          w + "start must be finite");
  require(!goal_m || goal_m->allFinite(), w + "goal must be finite");
  require(geom::point_in_polygon(s, room_poly), w + "start " + fmt(s) + " is outside the room");
  for (std::size_t i = 0; i < ledges.size(); ++i)
    require(!geom::point_in_polygon(s, ledges[i].polygon_m),
            w + "start " + fmt(s) + " is over " + label("ledges", i, ledges[i].name));
}

World parse_world(const std::string& yaml, const std::string& origin) {
  const Reader r(origin);
  // cv::FileStorage needs the YAML directive; world files may leave it out.
  std::string text = yaml;
  const bool has_directive = text.rfind("%YAML", 0) == 0;
  if (!has_directive) text = "%YAML:1.0\n" + text;
  cv::FileStorage fs;
  try {
    fs.open(text, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  } catch (const cv::Exception& e) {
    std::string msg = e.err;
    if (!has_directive) msg += " (line numbers count one extra line)";
    r.fail("", "not valid YAML: " + msg);
  }
  if (!fs.isOpened()) r.fail("", "not valid YAML");
  return parse_root(r, fs.root());
}

World load_world(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  require(in.good(), "cannot open world file '" + path + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  require(!in.bad(), "cannot read world file '" + path + "'");
  return parse_world(ss.str(), path);
}

std::vector<std::string> builtin_world_names() {
  std::vector<std::string> names;
  for (const auto& w : detail::builtin_worlds()) names.emplace_back(w.name);
  std::sort(names.begin(), names.end());
  return names;
}

std::string builtin_world_yaml(const std::string& name) {
  for (const auto& w : detail::builtin_worlds()) {
    if (name == w.name) return w.yaml;
  }
  std::string known;
  for (const std::string& n : builtin_world_names()) known += (known.empty() ? "" : ", ") + n;
  throw Error("unknown built-in world '" + name + "' (built-in worlds: " + known + ")");
}

World builtin_world(const std::string& name) {
  return parse_world(builtin_world_yaml(name), "built-in world '" + name + "'");
}

std::string default_world_name() {
  return "office";
}

World resolve_world(const std::string& spec) {
  if (spec.empty()) return builtin_world(default_world_name());
  if (std::ifstream(spec).good()) return load_world(spec);
  const auto names = builtin_world_names();
  if (std::find(names.begin(), names.end(), spec) != names.end()) return builtin_world(spec);
  std::string known;
  for (const std::string& n : names) known += (known.empty() ? "" : ", ") + n;
  throw Error("world '" + spec + "' is neither a readable file nor a built-in world (" + known +
              ")");
}

namespace {

/// Writes world YAML (flow style for small maps and lists).
class YamlWriter {
 public:
  std::string str() const { return out_.str(); }
  std::ostringstream& out() { return out_; }

  static std::string num(double v) {
    std::ostringstream s;
    s.precision(17);
    s << v;
    return s.str();
  }
  static std::string quoted(const std::string& s) {
    std::string q = "\"";
    for (char c : s) {
      if (c == '"' || c == '\\') q += '\\';
      q += c;
    }
    return q + "\"";
  }
  static std::string vec2(const Eigen::Vector2d& v) {
    return "[" + num(v.x()) + ", " + num(v.y()) + "]";
  }
  static std::string vec3(const Eigen::Vector3d& v) {
    return "[" + num(v.x()) + ", " + num(v.y()) + ", " + num(v.z()) + "]";
  }
  static std::string points(const std::vector<Eigen::Vector2d>& pts) {
    std::string s = "[";
    for (std::size_t i = 0; i < pts.size(); ++i) s += (i ? ", " : "") + vec2(pts[i]);
    return s + "]";
  }
  static std::string rgb(const cv::Vec3b& c) {
    return "[" + std::to_string(c[0]) + ", " + std::to_string(c[1]) + ", " + std::to_string(c[2]) +
           "]";
  }
  // `base:` carries the material (the built-in surface the look derives from, which chooses
  // its real-materials look and its acoustics); the fields after it override the base's.
  static std::string surface(const Surface& s) {
    const std::string base = s.material.empty() ? std::string() : "base: " + s.material + ", ";
    return "{" + base + "texture: " + texture_kind_name(s.texture) +
           ", color: " + rgb(s.color_rgb) + ", color2: " + rgb(s.color2_rgb) +
           ", scale: " + num(s.scale) + ", gloss: " + num(s.gloss) + "}";
  }
  static double deg(double rad) { return rad * 180.0 / kPi; }

 private:
  std::ostringstream out_;
};

}  // namespace

std::string world_to_yaml(const World& w) {
  using Y = YamlWriter;
  YamlWriter y;
  std::ostringstream& o = y.out();
  o << "%YAML:1.0\n---\n";
  o << "format_version: 1\n";
  o << "name: " << Y::quoted(w.name) << "\n";
  o << "description: " << Y::quoted(w.description) << "\n";
  o << "room:\n";
  o << "  polygon_m: " << Y::points(w.room.polygon_m) << "\n";
  o << "  height_m: " << Y::num(w.room.height_m) << "\n";
  o << "  wall: " << Y::surface(w.room.wall) << "\n";
  if (!w.room.walls.empty()) {
    o << "  walls:\n";
    for (const Surface& s : w.room.walls) o << "    - " << Y::surface(s) << "\n";
  }
  o << "  floor: " << Y::surface(w.room.floor) << "\n";
  o << "  ceiling: " << Y::surface(w.room.ceiling) << "\n";
  auto name = [](const std::string& n) {
    return n.empty() ? std::string() : "name: " + Y::quoted(n) + ", ";
  };
  if (!w.boxes.empty()) o << "boxes:\n";
  for (const Box& b : w.boxes)
    o << "  - {" << name(b.name) << "center_m: " << Y::vec2(b.center_m)
      << ", size_m: " << Y::vec3(b.size_m) << ", yaw_deg: " << Y::num(Y::deg(b.yaw_rad))
      << ", z_min_m: " << Y::num(b.z_min_m) << ", surface: " << Y::surface(b.surface) << "}\n";
  if (!w.cylinders.empty()) o << "cylinders:\n";
  for (const Cylinder& c : w.cylinders)
    o << "  - {" << name(c.name) << "center_m: " << Y::vec2(c.center_m)
      << ", radius_m: " << Y::num(c.radius_m) << ", height_m: " << Y::num(c.height_m)
      << ", z_min_m: " << Y::num(c.z_min_m) << ", surface: " << Y::surface(c.surface) << "}\n";
  if (!w.ledges.empty()) o << "ledges:\n";
  for (const Ledge& l : w.ledges)
    o << "  - {" << name(l.name) << "polygon_m: " << Y::points(l.polygon_m)
      << ", drop_m: " << Y::num(l.drop_m) << ", surface: " << Y::surface(l.surface) << "}\n";
  if (!w.people.empty()) o << "people:\n";
  for (const Person& q : w.people)
    o << "  - {" << name(q.name) << "path_m: " << Y::points(q.path_m)
      << ", speed_mps: " << Y::num(q.speed_mps) << ", radius_m: " << Y::num(q.radius_m)
      << ", height_m: " << Y::num(q.height_m) << ", pause_s: " << Y::num(q.pause_s)
      << ", loop: " << (q.loop ? "true" : "false")
      << ", yield_distance_m: " << Y::num(q.yield_distance_m)
      << ", yield: " << (q.yield ? "true" : "false") << ", shirt: " << Y::surface(q.shirt)
      << ", trousers: " << Y::surface(q.trousers) << "}\n";
  o << "lighting: " << Y::num(w.lighting) << "\n";
  o << "ambient: " << Y::num(w.ambient) << "\n";
  o << "light_direction: " << Y::vec3(w.light_direction) << "\n";
  if (w.lamp_m) o << "lamp_m: " << Y::vec3(*w.lamp_m) << "\n";
  o << "magnetic_north_deg: " << Y::num(Y::deg(w.magnetic_north_rad)) << "\n";
  o << "field_horizontal_gauss: " << Y::num(w.field_horizontal_gauss) << "\n";
  o << "field_down_gauss: " << Y::num(w.field_down_gauss) << "\n";
  if (!w.magnetic_disturbances.empty()) o << "magnetic_disturbances:\n";
  for (const MagneticDisturbance& d : w.magnetic_disturbances)
    o << "  - {center_m: " << Y::vec2(d.center_m) << ", radius_m: " << Y::num(d.radius_m)
      << ", field_gauss: " << Y::vec2(d.field_gauss) << "}\n";
  o << "start: {x_m: " << Y::num(w.start.x_m) << ", y_m: " << Y::num(w.start.y_m)
    << ", yaw_deg: " << Y::num(Y::deg(w.start.theta_rad)) << "}\n";
  if (w.goal_m) {
    o << "goal: {x_m: " << Y::num(w.goal_m->x()) << ", y_m: " << Y::num(w.goal_m->y()) << "}\n";
  }
  return y.str();
}

const char* object_kind_name(ObjectKind kind) {
  switch (kind) {
    case ObjectKind::kNone:
      return "none";
    case ObjectKind::kFloor:
      return "floor";
    case ObjectKind::kCeiling:
      return "ceiling";
    case ObjectKind::kWall:
      return "wall";
    case ObjectKind::kBox:
      return "box";
    case ObjectKind::kCylinder:
      return "cylinder";
    case ObjectKind::kLedge:
      return "ledge";
    case ObjectKind::kPerson:
      return "person";
  }
  return "?";
}

std::vector<ObjectInfo> world_objects(const World& world) {
  std::vector<ObjectInfo> objects;
  auto add = [&](ObjectKind kind, int index, const std::string& name, bool obstacle) {
    ObjectInfo o;
    o.kind = kind;
    o.index = index;
    o.obstacle = obstacle;
    o.name = !name.empty() ? name
                           : std::string(object_kind_name(kind)) +
                                 (index >= 0 ? "[" + std::to_string(index) + "]" : "");
    objects.push_back(o);
  };
  add(ObjectKind::kNone, -1, "", false);
  add(ObjectKind::kFloor, -1, "", false);
  add(ObjectKind::kCeiling, -1, "", false);
  for (std::size_t i = 0; i < world.room.polygon_m.size(); ++i)
    add(ObjectKind::kWall, static_cast<int>(i), "", true);
  for (std::size_t i = 0; i < world.boxes.size(); ++i)
    add(ObjectKind::kBox, static_cast<int>(i), world.boxes[i].name, true);
  for (std::size_t i = 0; i < world.cylinders.size(); ++i)
    add(ObjectKind::kCylinder, static_cast<int>(i), world.cylinders[i].name, true);
  for (std::size_t i = 0; i < world.ledges.size(); ++i)
    add(ObjectKind::kLedge, static_cast<int>(i), world.ledges[i].name, false);
  for (std::size_t i = 0; i < world.people.size(); ++i)
    add(ObjectKind::kPerson, static_cast<int>(i), world.people[i].name, true);
  return objects;
}

}  // namespace svnav::sim
