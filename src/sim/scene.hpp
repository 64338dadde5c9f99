// The world compiled into vertical extrusions ("solids") that the sensors, the physics and the
// ground truth query, plus the ledges and the people's body parts (private).
#pragma once

#include <algorithm>
#include <array>
#include <vector>

#include "geom2d.hpp"
#include "svnav/sim/sensors.hpp"
#include "svnav/sim/world.hpp"

namespace svnav::sim::detail {

/// A vertical extrusion of a 2D shape between heights z0 and z1.
struct Solid {
  enum class Shape { kSegment, kPolygon, kCircle };
  Shape shape = Shape::kPolygon;
  geom::Polygon pts;              ///< segment: its two ends; polygon: convex corners, CCW
  geom::Vec2 center{0, 0};        ///< circle centre
  double radius = 0.0;            ///< circle radius
  double z0 = 0.0;                ///< bottom height
  double z1 = 0.0;                ///< top height
  int object_id = 0;              ///< index into world_objects()
  int part = 0;                   ///< people: 0, 1 legs, 2 torso, 3 head; room walls: edge index
  geom::Vec2 bound_center{0, 0};  ///< bounding circle of the footprint (quick rejection)
  double bound_radius = 0.0;

  /// Computes the bounding circle (call after filling the shape).
  void finish() {
    if (shape == Shape::kCircle) {
      bound_center = center;
      bound_radius = radius;
      return;
    }
    bound_center = geom::Vec2::Zero();
    for (const auto& p : pts) bound_center += p;
    bound_center /= static_cast<double>(pts.size());
    bound_radius = 0.0;
    for (const auto& p : pts) bound_radius = std::max(bound_radius, (p - bound_center).norm());
  }
};

/// A ledge: the floor inside `poly` is at floor_z (< 0).
struct LedgeRegion {
  geom::Polygon poly;
  double floor_z = 0.0;
  geom::Bounds box;  ///< bounding box
  int object_id = 0;
};

/// Ids of the first object of each kind in world_objects() order.
struct ObjectIds {
  int floor = 1, ceiling = 2, first_wall = 3, first_box = 0, first_cylinder = 0, first_ledge = 0,
      first_person = 0, count = 0;
  explicit ObjectIds(const World& w);
};

/// Number of cylinders a person is drawn with (two legs, torso, head).
inline constexpr int kPersonParts = 4;

/// The world as solids and ledges.
class Scene {
 public:
  /// Validates the world (throws Error).
  explicit Scene(const World& world);

  const World& world() const { return world_; }
  const ObjectIds& ids() const { return ids_; }
  /// Walls, boxes and cylinders.
  const std::vector<Solid>& solids() const { return solids_; }
  const std::vector<LedgeRegion>& ledges() const { return ledges_; }
  /// Lowest floor (0 or -max drop).
  double min_floor_z() const { return min_floor_z_; }

  /// Floor height at p: 0 or the floor_z of the ledge containing p.
  double floor_height(const geom::Vec2& p) const;
  /// Index of the ledge containing p, or -1.
  int ledge_at(const geom::Vec2& p) const;

  /// The body parts of every person at `poses` (kPersonParts circles each), appended to `out`.
  void people_solids(const std::vector<PersonPose>& poses, std::vector<Solid>& out) const;
  /// The body parts of person `i` (World::people index) at `pose`, appended to `out`.
  void person_solids(std::size_t i, const PersonPose& pose, std::vector<Solid>& out) const;
  /// Whether any of `parts` reaching into [z_min, z_max] meets the filled polygon `footprint`.
  static bool parts_meet(const std::vector<Solid>& parts, const geom::Polygon& footprint,
                         double z_min, double z_max);

  /// Whether the filled polygon `footprint` meets any solid (of `solids` and `extra`) reaching
  /// into [z_min, z_max]; the object id of the first one hit, or 0.
  int footprint_hit(const geom::Polygon& footprint, double z_min, double z_max,
                    const std::vector<Solid>& extra) const;

 private:
  World world_;
  ObjectIds ids_;
  std::vector<Solid> solids_;
  std::vector<LedgeRegion> ledges_;
  double min_floor_z_ = 0.0;
};

/// The solid lists a query looks at (static scene and people), without allocating.
using SolidSets = std::array<const std::vector<Solid>*, 2>;

/// Exact nearest hit of a horizontal ray from `origin` (height z) along unit `dir` with any of
/// the solids whose height range contains the ray's vertical spread at the hit
/// [z - t * tan_half, z + t * tan_half]. Returns distance and the 2D unit surface normal.
struct RayHit {
  double t = 0.0;
  geom::Vec2 normal{0, 0};
  int object_id = 0;
};
bool cast_ray(const SolidSets& sets, const geom::Vec2& origin, const geom::Vec2& dir, double z,
              double tan_half, RayHit& hit);

/// The ultrasound echo range (noise-free) of a sensor at `origin` (height z) looking along
/// `yaw`: the nearest unoccluded surface point in the cone whose incidence is within
/// params.glancing_deg. Returns false when there is no such point within max_range_m.
/// `cos_glancing_by_object` (optional, indexed by object id) replaces params.glancing_deg by a
/// per-object limit (the cosine of the largest incidence angle that still echoes).
bool sonar_echo(const SolidSets& sets, const geom::Vec2& origin, double yaw, double z,
                const SonarParams& params, double& range,
                const std::vector<double>* cos_glancing_by_object = nullptr);

}  // namespace svnav::sim::detail
