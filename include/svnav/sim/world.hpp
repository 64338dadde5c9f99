// The simulated indoor world: what is in a room, read from a YAML world file.
//
// A world is 2.5D: a floor at z = 0 (lowered inside ledges), vertical room walls along a polygon,
// boxes and cylinders standing on the floor or floating (table tops), and people walking a path.
// All lengths are metres, angles radians (the file uses degrees where it says *_deg), world frame
// as in geometry.hpp (z up). The file format is documented in docs/simulation.md.
#pragma once

#include <opencv2/core.hpp>

#include <Eigen/Core>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "svnav/geometry.hpp"

namespace svnav::sim {

/// Procedural texture families a surface can carry (all tile seamlessly every 2 m at scale 1).
enum class TextureKind {
  kPlain,    ///< no texture: one colour (the stereo failure case, e.g. a painted wall)
  kNoise,    ///< multi-scale value noise: plaster, concrete, cardboard
  kSpeckle,  ///< fine random fibres over a faint mottling: carpet
  kWood,     ///< wood grain along the surface's horizontal axis
  kBrick,    ///< running-bond bricks with mortar joints
  kTiles,    ///< square tiles with grout lines
  kFabric,   ///< woven cloth: clothes, upholstery
};

/// Name used in world files ("plain", "noise", ...).
const char* texture_kind_name(TextureKind kind);

/// Appearance of a surface. The texture value t (0..255) mixes the two colours linearly:
/// colour = color_rgb + (color2_rgb - color_rgb) * t / 255, then lighting and shading apply.
struct Surface {
  std::string name;                           ///< preset or user name (for messages); may be empty
  TextureKind texture = TextureKind::kNoise;  ///< texture family
  cv::Vec3b color_rgb{150, 150, 150};         ///< colour at texture value 0 (RGB, 0..255)
  cv::Vec3b color2_rgb{210, 210, 210};        ///< colour at texture value 255 (RGB, 0..255)
  double scale = 1.0;  ///< texture feature size factor: 1 = 2 mm texels; must be in 0.25..8
  double gloss = 0.0;  ///< view-dependent specular highlight strength, 0 (matte) .. 1
  /// Built-in surface this one derives from ("plaster", "wood", ...; kept through `base:`),
  /// empty for a surface defined from a texture family alone. Chooses its look under
  /// SimCameraParams::real_materials.
  std::string material;

  /// Throws Error naming `where` and the field when a value is out of range.
  void validate(const std::string& where) const;
};

/// Built-in surfaces a world file can name instead of defining one ("plaster", "brick", ...).
/// Throws Error listing the known names for an unknown name.
Surface surface_preset(const std::string& name);
/// Names of the built-in surfaces, sorted.
std::vector<std::string> surface_preset_names();

/// The room: a simple polygon of vertical walls (either orientation) with a flat ceiling.
struct Room {
  std::vector<Eigen::Vector2d> polygon_m;    ///< wall corners in the world x-y plane, >= 3
  double height_m = 2.5;                     ///< floor-to-ceiling height
  Surface wall = surface_preset("plaster");  ///< default surface of every wall
  std::vector<Surface> walls;  ///< optional per-wall surfaces: walls[i] covers the edge from
                               ///< polygon_m[i] to polygon_m[i+1]; empty = all `wall`
  Surface floor = surface_preset("carpet");     ///< floor surface
  Surface ceiling = surface_preset("ceiling");  ///< ceiling surface
};

/// A cuboid with vertical sides (cabinet, desk top, partition wall, cardboard box).
struct Box {
  std::string name;                       ///< optional label (ground truth, messages)
  Eigen::Vector2d center_m{0, 0};         ///< centre of the footprint in the world
  Eigen::Vector3d size_m{0.5, 0.5, 0.5};  ///< length (along yaw), width, height; each > 0
  double yaw_rad = 0.0;  ///< rotation of the length axis from the world x axis, CCW
  double z_min_m = 0.0;  ///< height of the bottom face (> 0: floating, e.g. a table top)
  Surface surface = surface_preset("cardboard");  ///< all faces
};

/// A vertical cylinder (table leg, bin, pillar, plant pot).
struct Cylinder {
  std::string name;                             ///< optional label
  Eigen::Vector2d center_m{0, 0};               ///< axis position in the world
  double radius_m = 0.1;                        ///< > 0
  double height_m = 0.5;                        ///< > 0
  double z_min_m = 0.0;                         ///< height of the bottom disc
  Surface surface = surface_preset("plastic");  ///< side and caps
};

/// A drop-off: inside the polygon the floor is `drop_m` lower (stairwell, loading dock, stage
/// edge). The rover falls when a wheel crosses into it; cliff sensors see the deeper floor.
struct Ledge {
  std::string name;                              ///< optional label
  std::vector<Eigen::Vector2d> polygon_m;        ///< simple polygon, >= 3 corners, inside the room
  double drop_m = 0.3;                           ///< depth of the lower floor below z = 0, > 0
  Surface surface = surface_preset("concrete");  ///< lower floor and the vertical step faces
};

/// A person walking along a path (moving obstacle). Rendered as two swinging legs, a torso and a
/// head. A person who yields waits while the rover is within `yield_distance_m` of its next
/// position; one who does not (`yield: false`) walks on until it touches the rover and waits
/// only while its next step would overlap the rover (it walks into the rover; see
/// Simulator::person_contacts for how such contacts are counted).
struct Person {
  std::string name;                         ///< optional label
  std::vector<Eigen::Vector2d> path_m;      ///< waypoints, >= 1 (one waypoint: standing still)
  double speed_mps = 0.6;                   ///< walking speed, 0..2
  double radius_m = 0.25;                   ///< footprint radius used for yielding, 0.1..0.5
  double height_m = 1.7;                    ///< 1.0..2.2
  double pause_s = 1.0;                     ///< wait at each waypoint, >= 0
  bool loop = true;                         ///< true: last waypoint -> first; false: walk back
  double yield_distance_m = 0.3;            ///< clearance kept to the rover footprint, >= 0
  bool yield = true;                        ///< false: does not give way (ignores the rover)
  Surface shirt = surface_preset("shirt");  ///< torso
  Surface trousers = surface_preset("trousers");  ///< legs
};

/// A local magnetic anomaly (steel cabinet, radiator) that bends the compass field near it.
struct MagneticDisturbance {
  Eigen::Vector2d center_m{0, 0};     ///< where it is strongest
  double radius_m = 0.5;              ///< Gaussian fall-off radius, > 0
  Eigen::Vector2d field_gauss{0, 0};  ///< horizontal field added at the centre (world x, y)
};

/// Everything in one simulated world.
struct World {
  std::string name;         ///< short name ("office")
  std::string description;  ///< one line for humans
  Room room;                ///< walls, floor, ceiling
  std::vector<Box> boxes;
  std::vector<Cylinder> cylinders;
  std::vector<Ledge> ledges;
  std::vector<Person> people;
  double lighting = 1.0;  ///< brightness factor of the whole scene, 0.05..3 (0.3 = dim room)
  double ambient = 0.55;  ///< share of light that is ambient (no direction), 0..1
  Eigen::Vector3d light_direction{0.3, 0.2, 1.0};  ///< towards the main light, world frame
  /// Ceiling lamp whose reflection glossy surfaces show (view-dependent highlights). Unset:
  /// above the centre of the room's bounding box, 0.1 m below the ceiling.
  std::optional<Eigen::Vector3d> lamp_m;
  double magnetic_north_rad = kPi / 2;   ///< direction of magnetic north, CCW from world x
  double field_horizontal_gauss = 0.20;  ///< horizontal Earth field, > 0
  double field_down_gauss = 0.43;        ///< vertical Earth field component pointing down
  std::vector<MagneticDisturbance> magnetic_disturbances;
  Pose2D start;  ///< where the robot starts (x, y, heading)
  /// Optional goal for goal navigation (svnav-drive --goal's default), world metres; it may
  /// lie anywhere (an unreachable goal is a valid test), but must be finite.
  std::optional<Eigen::Vector2d> goal_m;

  /// Checks geometry and values; throws Error naming the world, the element and the rule
  /// ("world 'office': boxes[2] (desk).size_m must be > 0, got 0"). The start pose must be
  /// inside the room and not over a ledge (collision with the rover is checked by Simulator).
  void validate() const;
};

/// Reads a world file (YAML; a leading "%YAML:1.0" line is optional). Throws Error naming the
/// file, the key path and the rule for missing, unknown, malformed or out-of-range fields.
World load_world(const std::string& path);
/// Parses world YAML from a string; `origin` names it in error messages.
World parse_world(const std::string& yaml, const std::string& origin = "world");

/// Names of the worlds built into the library (the files in data/worlds/, embedded at build
/// time), sorted.
std::vector<std::string> builtin_world_names();
/// The YAML text of a built-in world; throws Error listing the names for an unknown one.
std::string builtin_world_yaml(const std::string& name);
/// A built-in world, parsed.
World builtin_world(const std::string& name);
/// The world `svnav-drive --sim` uses when none is given.
std::string default_world_name();
/// `spec` is a path to a world file, or the name of a built-in world, or empty for the default.
/// Throws Error when it is neither an existing file nor a built-in name.
World resolve_world(const std::string& spec);
/// The world as world-file YAML (every field written, surfaces inline), so a run log can carry
/// the exact world: parse_world(world_to_yaml(w)) gives w back (angles through degrees, to
/// the precision of 17 significant digits).
std::string world_to_yaml(const World& world);

/// What a surface seen in a render belongs to (see ObjectInfo).
enum class ObjectKind { kNone, kFloor, kCeiling, kWall, kBox, kCylinder, kLedge, kPerson };

/// Name of an object kind ("floor", "wall", "box", ...).
const char* object_kind_name(ObjectKind kind);

/// One entry of the object table: the renderer's object_id image holds indices into it.
struct ObjectInfo {
  ObjectKind kind = ObjectKind::kNone;
  int index = -1;         ///< index within its list (room edge, boxes[i], cylinders[i], ...)
  std::string name;       ///< the element's name, or "<kind>[<index>]" when it has none
  bool obstacle = false;  ///< something the rover can hit (walls, boxes, cylinders, people)
};

/// The object table of a world: entry 0 is kNone, 1 the floor, 2 the ceiling, then one entry per
/// room wall edge, box, cylinder, ledge and person, in that order.
std::vector<ObjectInfo> world_objects(const World& world);

/// Where a person is at one instant (produced by Simulator; consumed by the renderer, sensors
/// and ground truth).
struct PersonPose {
  Eigen::Vector2d position_m{0, 0};  ///< centre between the feet, world frame
  double heading_rad = 0.0;          ///< walking direction, CCW from world x
  double gait_phase_rad = 0.0;       ///< leg swing phase (legs are apart at +-pi/2)
};

}  // namespace svnav::sim
