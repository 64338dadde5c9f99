#include "scene.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "svnav/geometry.hpp"

namespace svnav::sim::detail {

ObjectIds::ObjectIds(const World& w) {
  first_box = first_wall + static_cast<int>(w.room.polygon_m.size());
  first_cylinder = first_box + static_cast<int>(w.boxes.size());
  first_ledge = first_cylinder + static_cast<int>(w.cylinders.size());
  first_person = first_ledge + static_cast<int>(w.ledges.size());
  count = first_person + static_cast<int>(w.people.size());
}

Scene::Scene(const World& world) : world_(world), ids_(world) {
  world_.validate();
  for (const Ledge& l : world_.ledges) min_floor_z_ = std::min(min_floor_z_, -l.drop_m);

  const geom::Polygon& room = world_.room.polygon_m;
  for (std::size_t i = 0; i < room.size(); ++i) {
    Solid s;
    s.shape = Solid::Shape::kSegment;
    s.pts = {room[i], room[(i + 1) % room.size()]};
    s.z0 = min_floor_z_;
    s.z1 = world_.room.height_m;
    s.object_id = ids_.first_wall + static_cast<int>(i);
    s.part = static_cast<int>(i);
    s.finish();
    solids_.push_back(s);
  }
  for (std::size_t i = 0; i < world_.boxes.size(); ++i) {
    const Box& b = world_.boxes[i];
    Solid s;
    s.shape = Solid::Shape::kPolygon;
    s.pts = geom::oriented_rect(b.center_m, b.yaw_rad, 0.5 * b.size_m.x(), 0.5 * b.size_m.y());
    s.z0 = b.z_min_m;
    s.z1 = b.z_min_m + b.size_m.z();
    s.object_id = ids_.first_box + static_cast<int>(i);
    s.finish();
    solids_.push_back(s);
  }
  for (std::size_t i = 0; i < world_.cylinders.size(); ++i) {
    const Cylinder& c = world_.cylinders[i];
    Solid s;
    s.shape = Solid::Shape::kCircle;
    s.center = c.center_m;
    s.radius = c.radius_m;
    s.z0 = c.z_min_m;
    s.z1 = c.z_min_m + c.height_m;
    s.object_id = ids_.first_cylinder + static_cast<int>(i);
    s.finish();
    solids_.push_back(s);
  }
  for (std::size_t i = 0; i < world_.ledges.size(); ++i) {
    const Ledge& l = world_.ledges[i];
    LedgeRegion r;
    r.poly = l.polygon_m;
    r.floor_z = -l.drop_m;
    r.object_id = ids_.first_ledge + static_cast<int>(i);
    r.box = geom::bounds(r.poly);
    ledges_.push_back(r);
  }
}

int Scene::ledge_at(const geom::Vec2& p) const {
  for (std::size_t i = 0; i < ledges_.size(); ++i) {
    const LedgeRegion& r = ledges_[i];
    if (p.x() < r.box.x0 || p.x() > r.box.x1 || p.y() < r.box.y0 || p.y() > r.box.y1) continue;
    if (geom::point_in_polygon(p, r.poly)) return static_cast<int>(i);
  }
  return -1;
}

double Scene::floor_height(const geom::Vec2& p) const {
  const int i = ledge_at(p);
  return i < 0 ? 0.0 : ledges_[static_cast<std::size_t>(i)].floor_z;
}

void Scene::people_solids(const std::vector<PersonPose>& poses, std::vector<Solid>& out) const {
  const std::size_t n = std::min(poses.size(), world_.people.size());
  for (std::size_t i = 0; i < n; ++i) person_solids(i, poses[i], out);
}

void Scene::person_solids(std::size_t i, const PersonPose& pose, std::vector<Solid>& out) const {
  const Person& q = world_.people[i];
  const geom::Vec2 fwd(std::cos(pose.heading_rad), std::sin(pose.heading_rad));
  const geom::Vec2 side(-fwd.y(), fwd.x());
  const double h = q.height_m;
  const double swing = 0.16 * std::sin(pose.gait_phase_rad);
  const int id = ids_.first_person + static_cast<int>(i);
  auto part = [&](const geom::Vec2& c, double r, double z0, double z1, int k) {
    Solid s;
    s.shape = Solid::Shape::kCircle;
    s.center = c;
    s.radius = r;
    s.z0 = z0;
    s.z1 = z1;
    s.object_id = id;
    s.part = k;
    s.finish();
    out.push_back(s);
  };
  const double leg_r = 0.065, torso_r = std::min(0.18, q.radius_m);
  part(pose.position_m + 0.09 * side + swing * fwd, leg_r, 0.0, 0.48 * h, 0);
  part(pose.position_m - 0.09 * side - swing * fwd, leg_r, 0.0, 0.48 * h, 1);
  part(pose.position_m, torso_r, 0.48 * h, 0.83 * h, 2);
  part(pose.position_m, 0.095, 0.87 * h, h, 3);
}

namespace {

bool z_overlap(const Solid& s, double z_min, double z_max) {
  return s.z1 > z_min && s.z0 < z_max;
}

bool footprint_meets(const Solid& s, const geom::Polygon& footprint) {
  switch (s.shape) {
    case Solid::Shape::kSegment:
      return geom::polygon_segment_overlap(footprint, s.pts[0], s.pts[1]);
    case Solid::Shape::kPolygon:
      return geom::polygons_overlap(footprint, s.pts);
    case Solid::Shape::kCircle:
      return geom::polygon_circle_overlap(footprint, s.center, s.radius);
  }
  return false;
}

}  // namespace

bool Scene::parts_meet(const std::vector<Solid>& parts, const geom::Polygon& footprint,
                       double z_min, double z_max) {
  for (const Solid& s : parts)
    if (z_overlap(s, z_min, z_max) && footprint_meets(s, footprint)) return true;
  return false;
}

int Scene::footprint_hit(const geom::Polygon& footprint, double z_min, double z_max,
                         const std::vector<Solid>& extra) const {
  geom::Vec2 c = geom::Vec2::Zero();
  for (const auto& p : footprint) c += p;
  c /= static_cast<double>(footprint.size());
  double r = 0.0;
  for (const auto& p : footprint) r = std::max(r, (p - c).norm());
  for (const auto* set : {&solids_, &extra}) {
    for (const Solid& s : *set) {
      if (!z_overlap(s, z_min, z_max)) continue;
      const double reach = r + s.bound_radius;
      if ((s.bound_center - c).squaredNorm() > reach * reach) continue;
      if (footprint_meets(s, footprint)) return s.object_id;
    }
  }
  return 0;
}

namespace {

/// Nearest hit of the ray with one solid (ignoring height); false if none.
bool hit_solid(const Solid& s, const geom::Vec2& o, const geom::Vec2& d, double& t, geom::Vec2& n) {
  bool any = false;
  t = std::numeric_limits<double>::infinity();
  auto edge = [&](const geom::Vec2& a, const geom::Vec2& b) {
    if (auto h = geom::ray_segment(o, d, a, b); h && *h < t) {
      t = *h;
      const geom::Vec2 e = (b - a).normalized();
      n = geom::Vec2(-e.y(), e.x());
      any = true;
    }
  };
  switch (s.shape) {
    case Solid::Shape::kSegment:
      edge(s.pts[0], s.pts[1]);
      break;
    case Solid::Shape::kPolygon:
      for (std::size_t i = 0; i < s.pts.size(); ++i) edge(s.pts[i], s.pts[(i + 1) % s.pts.size()]);
      break;
    case Solid::Shape::kCircle:
      if (auto h = geom::ray_circle(o, d, s.center, s.radius)) {
        t = *h;
        n = (o + t * d - s.center).normalized();
        any = true;
      }
      break;
  }
  if (any && n.dot(d) > 0) n = -n;  // face the ray
  return any;
}

}  // namespace

bool cast_ray(const SolidSets& sets, const geom::Vec2& origin, const geom::Vec2& dir, double z,
              double tan_half, RayHit& hit) {
  bool any = false;
  hit.t = std::numeric_limits<double>::infinity();
  for (const auto* set : sets) {
    for (const Solid& s : *set) {
      double t;
      geom::Vec2 n;
      if (!hit_solid(s, origin, dir, t, n) || t >= hit.t) continue;
      const double spread = t * tan_half;
      if (s.z1 < z - spread || s.z0 > z + spread) continue;  // passes above or below
      hit.t = t;
      hit.normal = n;
      hit.object_id = s.object_id;
      any = true;
    }
  }
  return any;
}

bool sonar_echo(const SolidSets& sets, const geom::Vec2& origin, double yaw, double z,
                const SonarParams& params, double& range,
                const std::vector<double>* cos_glancing_by_object) {
  const double half = deg_to_rad(0.5 * params.cone_deg);
  const double tan_half = std::tan(half);
  const double cos_glancing = std::cos(deg_to_rad(params.glancing_deg));
  double best = std::numeric_limits<double>::infinity();
  RayHit hit;

  // Sampled rays across the cone: the nearest surface along each ray echoes if it is hit within
  // the glancing angle (an oblique surface reflects the sound away, and hides what is behind).
  const int rays = std::max(9, static_cast<int>(std::ceil(params.cone_deg * 4.0)) + 1);
  for (int i = 0; i < rays; ++i) {
    const double a = yaw - half + 2.0 * half * i / (rays - 1);
    const geom::Vec2 d(std::cos(a), std::sin(a));
    if (!cast_ray(sets, origin, d, z, tan_half, hit)) continue;
    const double limit = cos_glancing_by_object
                             ? (*cos_glancing_by_object)[static_cast<std::size_t>(hit.object_id)]
                             : cos_glancing;
    if (std::abs(hit.normal.dot(d)) >= limit) best = std::min(best, hit.t);
  }
  // Exact candidates: the foot of the perpendicular on a flat face and the nearest point of a
  // round one (normal incidence) when they lie inside the cone and are not hidden.
  auto candidate = [&](const geom::Vec2& p, double dist) {
    const geom::Vec2 v = p - origin;
    if (dist <= 0.0 || dist >= best) return;
    if (std::abs(wrap_angle(std::atan2(v.y(), v.x()) - yaw)) > half) return;
    const geom::Vec2 d = v.normalized();
    if (cast_ray(sets, origin, d, z, tan_half, hit) && std::abs(hit.t - dist) < 1e-6)
      best = std::min(best, hit.t);
  };
  for (const auto* set : sets) {
    for (const Solid& s : *set) {
      if (s.shape == Solid::Shape::kCircle) {
        const double dc = (s.center - origin).norm();
        candidate(origin + (s.center - origin) * ((dc - s.radius) / dc), dc - s.radius);
        continue;
      }
      const std::size_t edges = s.shape == Solid::Shape::kSegment ? 1 : s.pts.size();
      for (std::size_t k = 0; k < edges; ++k) {
        const geom::Vec2& a = s.pts[k];
        const geom::Vec2& b = s.pts[(k + 1) % s.pts.size()];
        const geom::Vec2 e = b - a;
        const double u = (origin - a).dot(e) / e.squaredNorm();
        if (u <= 0.0 || u >= 1.0) continue;
        const geom::Vec2 foot = a + u * e;
        candidate(foot, (foot - origin).norm());
      }
    }
  }
  if (!(best <= params.max_range_m)) return false;
  range = std::max(best, params.min_range_m);
  return true;
}

}  // namespace svnav::sim::detail
