#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "sim_test_util.hpp"
#include "svnav/error.hpp"

using namespace svnav;
using namespace svnav::sim;

namespace {

const std::string kMinimal =
    "name: tiny\n"
    "room:\n"
    "  polygon_m: [[0, 0], [4, 0], [4, 3], [0, 3]]\n"
    "start: {x_m: 1, y_m: 1, yaw_deg: 90}\n";

/// The message of the svnav::Error parsing `yaml` throws (fails the test if none).
std::string parse_error(const std::string& yaml) {
  try {
    parse_world(yaml, "w.yaml");
  } catch (const Error& e) {
    return e.what();
  }
  FAIL("no error for:\n" << yaml);
  return "";
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

TEST_CASE("world file: a minimal world gets the documented defaults", "[world]") {
  const World w = parse_world(kMinimal, "w.yaml");
  CHECK(w.name == "tiny");
  CHECK(w.room.polygon_m.size() == 4);
  CHECK(w.room.height_m == Approx(2.5));
  CHECK(w.room.wall.name == "plaster");
  CHECK(w.room.floor.name == "carpet");
  CHECK(w.start.theta_rad == Approx(kPi / 2));
  CHECK(w.lighting == Approx(1.0));
  CHECK(w.magnetic_north_rad == Approx(kPi / 2));
  CHECK(w.boxes.empty());
  // The YAML directive is optional and accepted.
  CHECK(parse_world("%YAML:1.0\n---\n" + kMinimal).name == "tiny");
}

TEST_CASE("world file: surfaces by preset, by name and inline", "[world]") {
  const World w =
      parse_world(kMinimal +
                  "surfaces:\n"
                  "  red: {texture: plain, color: [200, 10, 10]}\n"
                  "  dark_brick: {base: brick, color: [40, 20, 20], scale: 2}\n"
                  "boxes:\n"
                  "  - {center_m: [2, 1.5], size_m: [0.5, 0.4, 0.3], surface: red}\n"
                  "  - {center_m: [3, 1.5], size_m: [0.5, 0.4, 0.3], surface: dark_brick}\n"
                  "  - {center_m: [1, 2], size_m: [0.5, 0.4, 0.3], yaw_deg: 30,\n"
                  "     surface: {texture: wood, color: [1, 2, 3], color2: [4, 5, 6]}}\n");
  REQUIRE(w.boxes.size() == 3);
  CHECK(w.boxes[0].surface.texture == TextureKind::kPlain);
  CHECK(w.boxes[0].surface.color_rgb == cv::Vec3b(200, 10, 10));
  CHECK(w.boxes[1].surface.texture == TextureKind::kBrick);
  CHECK(w.boxes[1].surface.scale == Approx(2.0));
  CHECK(w.boxes[1].surface.color_rgb == cv::Vec3b(40, 20, 20));
  CHECK(w.boxes[2].surface.texture == TextureKind::kWood);
  CHECK(w.boxes[2].surface.color2_rgb == cv::Vec3b(4, 5, 6));
  CHECK(w.boxes[2].yaw_rad == Approx(kPi / 6));
}

TEST_CASE("world file: missing and malformed fields are named in the error", "[world][badarg]") {
  using Catch::Matchers::Contains;
  CHECK_THAT(parse_error("room:\n  polygon_m: [[0,0],[1,0],[1,1]]\nstart: {x_m: 0.5, y_m: 0.2}\n"),
             Contains("w.yaml") && Contains("name") && Contains("missing"));
  CHECK_THAT(parse_error("name: x\nstart: {x_m: 1, y_m: 1}\n"),
             Contains("room") && Contains("missing"));
  CHECK_THAT(parse_error(kMinimal + "boxes:\n  - {center_m: [2, 1], size_m: [0.5, 0.5]}\n"),
             Contains("boxes[0].size_m") && Contains("3 numbers"));
  CHECK_THAT(parse_error(kMinimal +
                         "boxes:\n  - {center_m: [2, 1], size_m: [0.5, 0.5, 0.5], hieght: 1}\n"),
             Contains("boxes[0].hieght") && Contains("unknown key"));
  CHECK_THAT(parse_error(kMinimal + "cylinders:\n  - {center_m: [2, 1], height_m: 1}\n"),
             Contains("cylinders[0].radius_m") && Contains("missing"));
  CHECK_THAT(parse_error(kMinimal + "lighting: bright\n"),
             Contains("lighting") && Contains("number"));
  CHECK_THAT(parse_error(kMinimal + "lighting: 9\n"), Contains("lighting must be in"));
  CHECK_THAT(
      parse_error(kMinimal +
                  "boxes:\n  - {center_m: [2, 1], size_m: [0.5, 0.5, 0.5], surface: velvet}\n"),
      Contains("boxes[0].surface") && Contains("unknown surface 'velvet'"));
  CHECK_THAT(parse_error(kMinimal + "surfaces:\n  s: {texture: marble}\n"),
             Contains("surfaces.s.texture") && Contains("unknown texture"));
  CHECK_THAT(parse_error(kMinimal + "surfaces:\n  s: {texture: noise, color: [300, 0, 0]}\n"),
             Contains("surfaces.s.color") && Contains("0..255"));
  CHECK_THAT(parse_error(kMinimal + "boxes:\n  - {center_m: [2, 1], size_m: [0.5, 0, 0.5]}\n"),
             Contains("boxes[0]") && Contains("size_m must be > 0"));
  CHECK_THAT(
      parse_error(kMinimal + "boxes:\n  - {name: desk, center_m: [9, 1], size_m: [1, 1, 1]}\n"),
      Contains("boxes[0] 'desk'") && Contains("outside the room"));
  CHECK_THAT(
      parse_error(
          "name: x\nroom:\n  polygon_m: [[0,0],[2,2],[2,0],[0,2]]\nstart: {x_m: 1, y_m: 0.5}\n"),
      Contains("simple polygon"));
  CHECK_THAT(
      parse_error(
          "name: x\nroom:\n  polygon_m: [[0,0],[4,0],[4,4],[0,4]]\nstart: {x_m: 5, y_m: 1}\n"),
      Contains("start") && Contains("outside the room"));
  CHECK_THAT(
      parse_error(
          kMinimal +
          "ledges:\n  - {polygon_m: [[0.5,0.5],[1.5,0.5],[1.5,1.5],[0.5,1.5]], drop_m: 0.2}\n"),
      Contains("start") && Contains("over ledges[0]"));
  CHECK_THAT(parse_error(kMinimal + "ledges:\n  - {polygon_m: [[2,0],[3,0],[3,1]], drop_m: -1}\n"),
             Contains("ledges[0].drop_m"));
  CHECK_THAT(parse_error(kMinimal + "people:\n  - {path_m: [[1, 2], [3, 2]], speed_mps: 5}\n"),
             Contains("people[0].speed_mps"));
  CHECK_THAT(parse_error(kMinimal + "people:\n  - {path_m: [[1, 2]], loop: maybe}\n"),
             Contains("people[0].loop") && Contains("true or false"));
  CHECK_THAT(parse_error(kMinimal + "room:\n  polygon_m: [[0,0],[1,0],[1,1]]\n"),
             Contains("given twice"));
  CHECK_THAT(parse_error("format_version: 2\n" + kMinimal), Contains("format version 2"));
  CHECK_THAT(parse_error(kMinimal + "boxes: [1, 2\n"), Contains("not valid YAML"));
  CHECK_THAT(
      parse_error("name: x\nroom:\n  polygon_m: [[0,0],[4,0],[4,4],[0,4]]\n  walls: [brick]\n"
                  "start: {x_m: 1, y_m: 1}\n"),
      Contains("room.walls") && Contains("4 surfaces"));
}

TEST_CASE("world file: unreadable files and unknown names are reported", "[world][badarg]") {
  using Catch::Matchers::Contains;
  CHECK_THROWS_WITH(load_world("/nonexistent/world.yaml"), Contains("/nonexistent/world.yaml"));
  CHECK_THROWS_WITH(resolve_world("no_such_world"),
                    Contains("no_such_world") && Contains("office"));
  CHECK_THROWS_WITH(builtin_world("atlantis"), Contains("atlantis") && Contains("corridor"));
  CHECK_THROWS_WITH(surface_preset("velvet"), Contains("plaster"));
}

TEST_CASE("built-in worlds: every shipped world loads and the rover can start in it", "[world]") {
  const auto names = builtin_world_names();
  REQUIRE(names.size() >= 5);
  for (const char* expected : {"corridor", "office", "plain_wall", "ledge", "person"})
    CHECK(std::find(names.begin(), names.end(), expected) != names.end());
  CHECK(std::find(names.begin(), names.end(), default_world_name()) != names.end());
  for (const std::string& name : names) {
    INFO(name);
    const World w = builtin_world(name);
    CHECK(w.name == name);
    CHECK_NOTHROW(Simulator(w));
    // The embedded copy is the file in data/worlds (the build regenerates it when files change).
    CHECK(builtin_world_yaml(name) ==
          read_file(std::string(SVNAV_SOURCE_DIR) + "/data/worlds/" + name + ".yaml"));
  }
  CHECK(resolve_world("").name == default_world_name());
  const std::string path = std::string(SVNAV_SOURCE_DIR) + "/data/worlds/ledge.yaml";
  CHECK(resolve_world(path).name == "ledge");
  CHECK(load_world(path).ledges.size() == 2);
}

TEST_CASE("built-in worlds: features the worlds are meant to have", "[world]") {
  CHECK(builtin_world("ledge").ledges.size() >= 1);
  CHECK(builtin_world("person").people.size() >= 1);
  const World plain = builtin_world("plain_wall");
  bool has_plain = false;
  for (const Surface& s : plain.room.walls)
    has_plain = has_plain || s.texture == TextureKind::kPlain;
  CHECK(has_plain);
  const World office = builtin_world("office");
  CHECK(office.boxes.size() + office.cylinders.size() >= 10);
  CHECK(builtin_world("corridor").boxes.empty());
}

TEST_CASE("world objects: table order and obstacle flags", "[world]") {
  const World w =
      parse_world(kMinimal +
                  "boxes:\n  - {name: crate, center_m: [2, 1], size_m: [0.4, 0.4, 0.4]}\n"
                  "ledges:\n  - {polygon_m: [[3,2],[3.9,2],[3.9,2.9]], drop_m: 0.3}\n");
  const auto objects = world_objects(w);
  REQUIRE(objects.size() == 3 + 4 + 1 + 1);
  CHECK(objects[0].kind == ObjectKind::kNone);
  CHECK(objects[1].kind == ObjectKind::kFloor);
  CHECK(objects[2].kind == ObjectKind::kCeiling);
  CHECK(objects[3].kind == ObjectKind::kWall);
  CHECK(objects[3].obstacle);
  CHECK(objects[7].name == "crate");
  CHECK(objects[7].obstacle);
  CHECK(objects[8].kind == ObjectKind::kLedge);
  CHECK_FALSE(objects[8].obstacle);
  CHECK(objects[8].name == "ledge[0]");
}

TEST_CASE("parameters: validate() names the broken field", "[params][badarg]") {
  using Catch::Matchers::Contains;
  SimParams p;
  CHECK_NOTHROW(p.validate());
  p.camera.width_px = 10;
  CHECK_THROWS_WITH(p.validate(), Contains("SimCameraParams.width_px"));
  p = SimParams{};
  p.camera.right_rotation_deg.x() = 9;
  CHECK_THROWS_WITH(p.validate(), Contains("right_rotation_deg"));
  p = SimParams{};
  p.rover.motor_time_constant_s = 0;
  CHECK_THROWS_WITH(p.validate(), Contains("RoverParams.motor_time_constant_s"));
  p = SimParams{};
  p.sonar.cone_deg = 0;
  CHECK_THROWS_WITH(p.validate(), Contains("SonarParams.cone_deg"));
  p = SimParams{};
  p.sonar.max_range_m = 0.01;
  CHECK_THROWS_WITH(p.validate(), Contains("SonarParams.max_range_m"));
  p = SimParams{};
  p.encoders.pulses_per_rev = 0;
  CHECK_THROWS_WITH(p.validate(), Contains("EncoderParams.pulses_per_rev"));
  p = SimParams{};
  p.compass.noise_deg = -1;
  CHECK_THROWS_WITH(p.validate(), Contains("CompassParams.noise_deg"));
  p = SimParams{};
  p.cliff.threshold_m = 0;
  CHECK_THROWS_WITH(p.validate(), Contains("CliffParams.threshold_m"));
  p = SimParams{};
  p.physics_step_ns = 50;
  CHECK_THROWS_WITH(p.validate(), Contains("SimParams.physics_step_ns"));
  p = SimParams{};
  p.rover.width_m = 0.1;
  CHECK_THROWS_WITH(p.validate(), Contains("wheels must lie inside the footprint"));
  CHECK_THROWS_WITH(Simulator(builtin_world("office"), p), Contains("RoverParams"));
  OccupancyParams o;
  o.resolution_m = 0;
  CHECK_THROWS_WITH(o.validate(), Contains("OccupancyParams.resolution_m"));
  BandParams b;
  b.far_m = 0.1;
  CHECK_THROWS_WITH(b.validate(), Contains("BandParams.far_m"));
  SimStereoSourceParams s;
  s.frame_rate_hz = 0;
  CHECK_THROWS_WITH(s.validate(), Contains("SimStereoSourceParams.frame_rate_hz"));
  ChessboardParams c;
  c.inner_corners_x = 1;
  CHECK_THROWS_WITH(c.validate(), Contains("ChessboardParams.inner_corners_x"));
}

TEST_CASE("simulator: a start pose that collides is refused with the obstacle's name",
          "[world][badarg]") {
  using Catch::Matchers::Contains;
  const World w = parse_world(
      kMinimal + "boxes:\n  - {name: crate, center_m: [1.2, 1], size_m: [0.3, 0.3, 0.3]}\n");
  CHECK_THROWS_WITH(Simulator(w), Contains("start pose") && Contains("crate"));
  // People walk straight between waypoints: paths through furniture or over ledges are refused.
  CHECK_THROWS_WITH(
      Simulator(parse_world(kMinimal + "boxes:\n  - {name: crate, center_m: [2.5, 2], size_m: "
                                       "[0.4, 0.4, 0.4]}\n"
                                       "people:\n  - {name: bob, path_m: [[1.5, 2], [3.5, 2]]}\n")),
      Contains("people[0] 'bob' path") && Contains("crate"));
  CHECK_THROWS_WITH(Simulator(parse_world(
                        kMinimal + "ledges:\n  - {name: pit, polygon_m: [[2, 2], [3, 2], [3, 2.9], "
                                   "[2, 2.9]], drop_m: 0.3}\n"
                                   "people:\n  - {path_m: [[1.5, 2.5], [3.5, 2.5]]}\n")),
                    Contains("people[0] path") && Contains("crosses pit"));
  Simulator sim(test::square_room(4.0));
  CHECK_THROWS_WITH(sim.teleport({0.05, 1.0, 0.0}), Contains("outside the room"));
}

namespace {

// Every surface of a world, in a fixed order (room, boxes, cylinders, ledges, people).
std::vector<Surface> all_surfaces(const World& w) {
  std::vector<Surface> s = {w.room.wall, w.room.floor, w.room.ceiling};
  s.insert(s.end(), w.room.walls.begin(), w.room.walls.end());
  for (const Box& b : w.boxes) s.push_back(b.surface);
  for (const Cylinder& c : w.cylinders) s.push_back(c.surface);
  for (const Ledge& l : w.ledges) s.push_back(l.surface);
  for (const Person& p : w.people) {
    s.push_back(p.shirt);
    s.push_back(p.trousers);
  }
  return s;
}

}  // namespace

TEST_CASE("world file: world_to_yaml keeps every surface's material", "[world]") {
  // The material chooses a surface's look under the real cameras and whether it reflects
  // ultrasound specularly; a world written into a run log must keep it.
  std::vector<World> worlds;
  for (const std::string& name : builtin_world_names()) worlds.push_back(builtin_world(name));
  World custom = test::square_room(4.0);
  custom.room.wall = surface_preset("brick");
  custom.room.wall.color_rgb = cv::Vec3b(10, 20, 30);  // a brick recoloured: still brick
  custom.room.floor = surface_preset("plaster");
  custom.room.floor.material.clear();  // a surface from a texture family alone: no material
  worlds.push_back(custom);
  int with_material = 0;
  for (const World& a : worlds) {
    INFO(a.name);
    const std::vector<Surface> before = all_surfaces(a);
    const std::vector<Surface> after = all_surfaces(parse_world(world_to_yaml(a), "round trip"));
    REQUIRE(after.size() == before.size());
    for (std::size_t i = 0; i < before.size(); ++i) {
      INFO("surface " << i << " (" << before[i].name << ")");
      CHECK(after[i].material == before[i].material);
      CHECK(after[i].texture == before[i].texture);
      CHECK(after[i].color_rgb == before[i].color_rgb);
      CHECK(after[i].color2_rgb == before[i].color2_rgb);
      CHECK(after[i].scale == before[i].scale);
      CHECK(after[i].gloss == before[i].gloss);
      with_material += !before[i].material.empty();
    }
  }
  CHECK(with_material > 20);  // the shipped worlds use built-in surfaces throughout
  const World back = parse_world(world_to_yaml(custom));
  CHECK(back.room.wall.material == "brick");
  CHECK(back.room.wall.color_rgb == cv::Vec3b(10, 20, 30));
  CHECK(back.room.floor.material.empty());
}

TEST_CASE("world file: world_to_yaml writes a file that reads back to the same world", "[world]") {
  for (const std::string& name : builtin_world_names()) {
    INFO(name);
    const World a = builtin_world(name);
    const World b = parse_world(world_to_yaml(a), "round trip");
    CHECK(b.name == a.name);
    CHECK(b.description == a.description);
    REQUIRE(b.room.polygon_m.size() == a.room.polygon_m.size());
    for (std::size_t i = 0; i < a.room.polygon_m.size(); ++i)
      CHECK((b.room.polygon_m[i] - a.room.polygon_m[i]).norm() == 0.0);
    CHECK(b.room.walls.size() == a.room.walls.size());
    CHECK(b.room.floor.texture == a.room.floor.texture);
    CHECK(b.room.floor.color2_rgb == a.room.floor.color2_rgb);
    REQUIRE(b.boxes.size() == a.boxes.size());
    for (std::size_t i = 0; i < a.boxes.size(); ++i) {
      CHECK(b.boxes[i].name == a.boxes[i].name);
      CHECK(b.boxes[i].yaw_rad == Approx(a.boxes[i].yaw_rad).margin(1e-12));
      CHECK((b.boxes[i].size_m - a.boxes[i].size_m).norm() == 0.0);
      CHECK(b.boxes[i].z_min_m == a.boxes[i].z_min_m);
      CHECK(b.boxes[i].surface.scale == a.boxes[i].surface.scale);
      CHECK(b.boxes[i].surface.gloss == a.boxes[i].surface.gloss);
    }
    REQUIRE(b.cylinders.size() == a.cylinders.size());
    for (std::size_t i = 0; i < a.cylinders.size(); ++i)
      CHECK(b.cylinders[i].radius_m == a.cylinders[i].radius_m);
    REQUIRE(b.ledges.size() == a.ledges.size());
    for (std::size_t i = 0; i < a.ledges.size(); ++i)
      CHECK(b.ledges[i].drop_m == a.ledges[i].drop_m);
    REQUIRE(b.people.size() == a.people.size());
    for (std::size_t i = 0; i < a.people.size(); ++i) {
      CHECK(b.people[i].path_m.size() == a.people[i].path_m.size());
      CHECK(b.people[i].loop == a.people[i].loop);
      CHECK(b.people[i].shirt.color_rgb == a.people[i].shirt.color_rgb);
    }
    CHECK(b.magnetic_disturbances.size() == a.magnetic_disturbances.size());
    CHECK(b.magnetic_north_rad == Approx(a.magnetic_north_rad).margin(1e-12));
    CHECK(b.start.x_m == a.start.x_m);
    CHECK(b.start.theta_rad == Approx(a.start.theta_rad).margin(1e-12));
    CHECK_FALSE(b.lamp_m.has_value());
  }
  World lit = builtin_world("corridor");
  lit.lamp_m = Eigen::Vector3d(2.0, 1.0, 2.4);
  lit.name = "a \"quoted\" name";
  const World back = parse_world(world_to_yaml(lit));
  REQUIRE(back.lamp_m.has_value());
  CHECK(back.lamp_m->x() == 2.0);
  CHECK(back.name == lit.name);
}
