// World generator: deterministic worlds of every kind, each with a proven way through for the
// rover, checked against the simulator's own collision model.
#include <catch2/catch.hpp>

#include <opencv2/core.hpp>

#include <set>
#include <string>

#include "svnav/error.hpp"
#include "svnav/sim/sim.hpp"
#include "svnav/sim/world_generator.hpp"

using namespace svnav;
using namespace svnav::sim;
using Catch::Matchers::Contains;

namespace {

/// Reachable cells, spread over the set, where the simulator lets the rover stand at every
/// one of 8 headings (the generator's proof is that it can turn there).
void check_reachable_cells_are_free(const GeneratedWorld& g, int samples) {
  Simulator sim(g.world);
  std::vector<cv::Point> cells;
  cv::findNonZero(g.reachability.reachable, cells);
  REQUIRE(!cells.empty());
  const std::size_t step =
      std::max<std::size_t>(1, cells.size() / static_cast<std::size_t>(samples));
  int checked = 0;
  for (std::size_t i = 0; i < cells.size(); i += step) {
    const cv::Point c = cells[i];
    const double x = g.reachability.origin_m.x() + (c.x + 0.5) * g.reachability.resolution_m;
    const double y = g.reachability.origin_m.y() + (c.y + 0.5) * g.reachability.resolution_m;
    for (int k = 0; k < 8; ++k) {
      const Pose2D p{x, y, k * kPi / 4};
      INFO(g.world.name << " cell " << x << ", " << y << " heading " << k * 45);
      REQUIRE(sim.pose_is_free(p));
    }
    ++checked;
  }
  CHECK(checked >= samples / 2);
}

}  // namespace

TEST_CASE("world generator: kinds have names, unknown names are refused") {
  std::set<std::string> names;
  for (WorldKind k : all_world_kinds()) {
    names.insert(world_kind_name(k));
    CHECK(parse_world_kind(world_kind_name(k)) == k);
  }
  CHECK(names.size() == 6);
  CHECK_THROWS_WITH(parse_world_kind("castle"), Contains("castle") && Contains("furniture"));
  WorldGeneratorParams p;
  p.grid_resolution_m = 0.5;
  CHECK_THROWS_WITH(generate_world(p), Contains("grid_resolution_m"));
}

TEST_CASE("world generator: same kind and seed give the same world, other seeds other worlds") {
  WorldGeneratorParams p;
  p.kind = WorldKind::kMixed;
  p.seed = 7;
  const GeneratedWorld a = generate_world(p);
  const GeneratedWorld b = generate_world(p);
  CHECK(a.yaml == b.yaml);
  CHECK(a.world.name == "gen_mixed_7");
  p.seed = 8;
  CHECK(generate_world(p).yaml != a.yaml);
  // The YAML is the world: parsing it again gives the same world.
  CHECK(world_to_yaml(parse_world(a.yaml)) == world_to_yaml(a.world));
}

TEST_CASE("world generator: 20 seeds of every kind leave the rover a way through", "[slow]") {
  for (WorldKind k : all_world_kinds()) {
    for (uint64_t seed = 1; seed <= 20; ++seed) {
      WorldGeneratorParams p;
      p.kind = k;
      p.seed = seed;
      const GeneratedWorld g = generate_world(p);
      INFO(g.world.name << ": " << g.attempts << " draws, reachable "
                        << g.reachability.reachable_area_m2 << " m2, share "
                        << g.reachability.reachable_share());
      CHECK(g.reachability.start_turnable);
      CHECK(g.reachability.reachable_area_m2 >= p.min_reachable_area_m2);
      CHECK(g.reachability.reachable_share() >= p.min_reachable_share);
      // An independent re-check of the parsed world (not the generator's own grid).
      const Reachability again = reachability(g.world);
      CHECK(again.reachable_area_m2 == Approx(g.reachability.reachable_area_m2).epsilon(1e-9));
      // The simulator accepts the world and its start, and agrees the rover fits where the
      // proof says it can turn.
      check_reachable_cells_are_free(g, 40);
    }
  }
}

TEST_CASE("world generator: kinds hold what they promise") {
  const auto gen = [](WorldKind k, uint64_t seed) {
    WorldGeneratorParams p;
    p.kind = k;
    p.seed = seed;
    return generate_world(p).world;
  };
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    // Furniture: legs 1-3 cm in diameter carrying tops above the rover.
    const World f = gen(WorldKind::kFurniture, seed);
    int legs = 0;
    for (const Cylinder& c : f.cylinders) {
      if (c.name.find("_leg_") == std::string::npos) continue;
      ++legs;
      CHECK(c.radius_m >= 0.005);
      CHECK(c.radius_m <= 0.015);
    }
    CHECK(legs >= 8);  // at least two tables
    // Plain: no texture on walls, floor or boxes.
    const World pl = gen(WorldKind::kPlain, seed);
    CHECK(pl.room.floor.texture == TextureKind::kPlain);
    for (const Surface& s : pl.room.walls) CHECK(s.texture == TextureKind::kPlain);
    for (const Box& b : pl.boxes) CHECK(b.surface.texture == TextureKind::kPlain);
    CHECK(pl.boxes.size() >= 3);
    // Dark: dim.
    CHECK(gen(WorldKind::kDark, seed).lighting <= 0.3);
    // Narrow: a partition whose passage the rover has to take, 0.5-0.6 m wide.
    const WorldGeneratorParams np = [&] {
      WorldGeneratorParams p;
      p.kind = WorldKind::kNarrow;
      p.seed = seed;
      return p;
    }();
    const GeneratedWorld n = generate_world(np);
    int pieces = 0;
    for (const Box& b : n.world.boxes) pieces += b.name.find("partition_") == 0 ? 1 : 0;
    CHECK(pieces >= 1);
    // Blocking the passages cuts the room: the reachable share drops below the threshold.
    World blocked = n.world;
    for (const Box& b : n.world.boxes) {
      if (b.name.find("partition_") != 0) continue;
      Box wall = b;
      wall.size_m.x() = 20.0;  // longer than any room: closes the passage
      wall.name += "_closed";
      blocked.boxes.push_back(wall);
    }
    blocked.room.polygon_m = n.world.room.polygon_m;
    const Reachability rb = reachability(blocked);
    CHECK(rb.reachable_share() < 0.8);
  }
}

TEST_CASE("world generator: a world with no way through is refused") {
  // A start boxed in: reachability finds too little area.
  World w = builtin_world("corridor");
  const Reachability open = reachability(w);
  CHECK(open.start_turnable);
  CHECK(open.reachable_area_m2 > 1.0);
  Box cage;
  cage.center_m = {w.start.x_m + 0.45, w.start.y_m};
  cage.size_m = {0.05, 2.0, 1.0};
  w.boxes.push_back(cage);
  cage.center_m = {w.start.x_m - 0.45, w.start.y_m};
  w.boxes.push_back(cage);
  cage.center_m = {w.start.x_m, w.start.y_m + 0.45};
  cage.size_m = {2.0, 0.05, 1.0};
  w.boxes.push_back(cage);
  cage.center_m = {w.start.x_m, w.start.y_m - 0.45};
  w.boxes.push_back(cage);
  const Reachability caged = reachability(w);
  CHECK(caged.reachable_area_m2 < 0.5);
  // And the generator gives up with a clear message when its rule cannot be met.
  WorldGeneratorParams p;
  p.kind = WorldKind::kPlain;
  p.min_reachable_area_m2 = 1000.0;
  p.max_attempts = 2;
  CHECK_THROWS_WITH(generate_world(p), Contains("no plain world") && Contains("2 draws"));
}

TEST_CASE("world generator: the shipped generated worlds are what their command makes") {
  int shipped = 0;
  for (const std::string& name : builtin_world_names()) {
    if (name.rfind("gen_", 0) != 0) continue;
    INFO(name);
    ++shipped;
    const std::string yaml = builtin_world_yaml(name);
    // "# Made by: svnav-bench worlds --kind KIND --seed N --out DIR" heads the file.
    const std::string first = yaml.substr(0, yaml.find('\n'));
    const auto kind_at = first.find("--kind "), seed_at = first.find("--seed ");
    REQUIRE(first.rfind("# Made by: svnav-bench worlds", 0) == 0);
    REQUIRE(kind_at != std::string::npos);
    REQUIRE(seed_at != std::string::npos);
    WorldGeneratorParams p;
    p.kind =
        parse_world_kind(first.substr(kind_at + 7, first.find(' ', kind_at + 7) - kind_at - 7));
    p.seed = std::stoull(first.substr(seed_at + 7));
    const GeneratedWorld g = generate_world(p);
    CHECK(yaml.substr(first.size() + 1) == g.yaml);
    CHECK(g.world.name == name);
  }
  CHECK(shipped >= 5);
}
