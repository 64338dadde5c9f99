// Procedural worlds: rooms of a chosen kind (cluttered, furniture on thin legs, plain-painted,
// narrow passages, dark, mixed) built from a seed, each proven to leave the rover a way through.
//
// The proof is geometric: the true occupancy of the rover's body height range (GroundTruth), with
// drop-offs and the outside counted as blocked, is shrunk by the radius of the circle that holds
// the rover's footprint (plus a margin). Every cell left is a place where the rover can stand and
// turn on the spot; the cells connected to the start must cover a large enough area and nearly all
// such cells of the room. A world that fails is drawn again (rejection sampling).
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "svnav/sim/rover.hpp"
#include "svnav/sim/world.hpp"

namespace svnav::sim {

/// What a generated room is made of (sizes and counts: docs/simulation.md, "World generator").
enum class WorldKind {
  kCluttered,  ///< boxes, cabinets, shelves, pillars, bins and plants with textured surfaces
  kFurniture,  ///< tables and chairs on thin legs (1-3 cm diameter) and a few boxes
  kPlain,      ///< plain-painted walls, floor and boxes (no texture)
  kNarrow,     ///< partition walls with passages 0.5-0.8 m wide, boxes narrowing the rest
  kDark,       ///< a dim room (lighting 0.12-0.3) with dark and textured obstacles
  kMixed,      ///< some of everything: plain walls, furniture, a partition, a ledge, a person
};

/// Name used on command lines and in world names ("cluttered", "furniture", ...).
const char* world_kind_name(WorldKind kind);
/// Parses a kind name; throws Error listing the known names.
WorldKind parse_world_kind(const std::string& name);
/// Every kind, in enum order.
std::vector<WorldKind> all_world_kinds();

/// How a world is generated and what "a way through" means.
struct WorldGeneratorParams {
  WorldKind kind = WorldKind::kMixed;   ///< what the room is made of
  uint64_t seed = 1;                    ///< the same kind and seed give the same world
  RoverParams rover;                    ///< footprint and body height range of the rover
  double turn_margin_m = 0.01;          ///< added to the footprint's circumscribed radius, >= 0
  double grid_resolution_m = 0.01;      ///< cell size of the reachability grid, 0.005..0.05
  double min_reachable_area_m2 = 5.0;   ///< area the start must reach (rover centre cells), > 0
  double min_reachable_share = 0.85;    ///< of all cells where the rover can turn, 0..1
  double min_start_clearance_m = 0.45;  ///< free radius around the start position, >= 0
  int max_attempts = 200;               ///< draws before giving up (Error), >= 1

  /// Throws Error naming the first field that breaks its rule.
  void validate() const;
};

/// Where the rover can go in a world (see the header comment).
struct Reachability {
  cv::Mat turnable;                ///< CV_8U 255: rover centre can be here and turn on the spot
  cv::Mat reachable;               ///< CV_8U 255: turnable and connected to the start
  double resolution_m = 0.01;      ///< cell size
  Eigen::Vector2d origin_m{0, 0};  ///< world position of the corner of cell (0, 0) (row = y)
  double turn_radius_m = 0.0;      ///< circumscribed footprint radius + margin used
  double turnable_area_m2 = 0.0;   ///< area of `turnable`
  double reachable_area_m2 = 0.0;  ///< area of `reachable`
  double floor_area_m2 = 0.0;      ///< room polygon area
  bool start_turnable = false;     ///< the start cell is turnable
  /// reachable / turnable area (0 when nothing is turnable).
  double reachable_share() const;
};

/// Reachability of `world` from world.start for `rover` (turn radius = circumscribed footprint
/// radius + `turn_margin_m`) on a grid of `resolution_m`. People are ignored (they move).
Reachability reachability(const World& world, const RoverParams& rover = {},
                          double turn_margin_m = 0.01, double resolution_m = 0.01);

/// A generated world and how it was proven.
struct GeneratedWorld {
  World world;       ///< parse_world(yaml) gives this world
  std::string yaml;  ///< world file text, built-in surfaces referenced by name
  WorldKind kind = WorldKind::kMixed;
  uint64_t seed = 0;
  int attempts = 0;           ///< draws until one passed the check
  Reachability reachability;  ///< of the accepted draw
};

/// Builds a world of `params.kind` from `params.seed` (deterministic; named
/// "gen_<kind>_<seed>"). Throws Error when no draw in max_attempts passes the check.
GeneratedWorld generate_world(const WorldGeneratorParams& params);

/// World-file YAML of `world` that names built-in surfaces where a surface equals its preset
/// (so the file follows later changes of the presets) and writes the others inline. `header` is
/// written first as '#' comment lines (may be empty, may hold several lines).
std::string world_to_yaml_named(const World& world, const std::string& header = "");

}  // namespace svnav::sim
