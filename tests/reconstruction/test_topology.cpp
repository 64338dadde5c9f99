// The topological map: build_topology on hand-built free masks (paths, names, rings, JSON),
// and map_topology on the reconstruction of a simulated wander through the office.
#include <catch2/catch.hpp>

#include <opencv2/imgproc.hpp>

#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <numeric>
#include <set>
#include <string>
#include <vector>

#include <unistd.h>

#include "sim_run.hpp"
#include "svnav/error.hpp"
#include "svnav/planning.hpp"
#include "svnav/reconstruction.hpp"

namespace fs = std::filesystem;
using namespace svnav;

namespace {

constexpr double kRes = 0.05;

// Distance (metres) from the cell holding p to the nearest non-free cell of `mask` (outside
// the mask counts as non-free); -1 outside the mask.
struct Clearance {
  cv::Mat dist_px;
  Eigen::Vector2d origin_m;
  double res;
  Clearance(const cv::Mat& mask, const Eigen::Vector2d& origin, double resolution)
      : origin_m(origin), res(resolution) {
    cv::Mat padded;
    cv::copyMakeBorder(mask != 0, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
    cv::distanceTransform(padded, dist_px, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  }
  double at(const Eigen::Vector2d& p_m) const {
    const int col = static_cast<int>(std::floor((p_m.x() - origin_m.x()) / res));
    const int row = static_cast<int>(std::floor((p_m.y() - origin_m.y()) / res));
    if (col < 0 || row < 0 || col + 2 >= dist_px.cols || row + 2 >= dist_px.rows) return -1.0;
    return dist_px.at<float>(row + 1, col + 1) * res;
  }
};

// The smallest clearance along every link's path, sampled every centimetre.
double min_clearance_along_links(const TopologicalMap& map, const Clearance& c) {
  double worst = 1e9;
  for (const Link& l : map.links) {
    REQUIRE(l.path_m.size() >= 2);
    for (std::size_t i = 0; i + 1 < l.path_m.size(); ++i) {
      const Eigen::Vector2d a = l.path_m[i], b = l.path_m[i + 1];
      const int n = std::max(1, static_cast<int>((b - a).norm() / 0.01));
      for (int k = 0; k <= n; ++k) worst = std::min(worst, c.at(a + (b - a) * (double(k) / n)));
    }
  }
  return worst;
}

// Connected components of the graph: component index per place id.
std::vector<int> graph_components(const TopologicalMap& map, int* count) {
  std::vector<int> parent(map.places.size());
  std::iota(parent.begin(), parent.end(), 0);
  std::function<int(int)> root = [&](int i) {
    return parent[i] == i ? i : parent[i] = root(parent[i]);
  };
  for (const Link& l : map.links) parent[root(l.from)] = root(l.to);
  std::vector<int> comp(map.places.size());
  std::set<int> roots;
  for (std::size_t i = 0; i < parent.size(); ++i) roots.insert(comp[i] = root(int(i)));
  *count = static_cast<int>(roots.size());
  return comp;
}

void check_paths_join_their_places(const TopologicalMap& map) {
  for (const Link& l : map.links) {
    REQUIRE(map.find(l.from));
    REQUIRE(map.find(l.to));
    CHECK(l.from < l.to);
    CHECK((l.path_m.front() - map.find(l.from)->position_m).norm() < 1e-9);
    CHECK((l.path_m.back() - map.find(l.to)->position_m).norm() < 1e-9);
    double along = 0.0;
    for (std::size_t i = 0; i + 1 < l.path_m.size(); ++i)
      along += (l.path_m[i + 1] - l.path_m[i]).norm();
    // The simplified path is a little shorter than the skeleton, never longer by much.
    CHECK(along <= l.length_m + 2 * kRes);
    CHECK(along >= 0.85 * l.length_m - 2 * kRes);
  }
}

}  // namespace

TEST_CASE("topology: places are named by kind and found by name or id", "[topology]") {
  // The T junction of tests/planning: a 1 m corridor x in [0, 10] at y in [0, 1], a branch up
  // to a 4 x 3 m room.
  cv::Mat free_mask(140, 200, CV_8UC1, cv::Scalar(0));
  free_mask(cv::Rect(0, 0, 200, 20)).setTo(1);
  free_mask(cv::Rect(90, 0, 20, 80)).setTo(1);
  free_mask(cv::Rect(70, 80, 80, 60)).setTo(1);
  const TopologicalMap map = build_topology(free_mask, kRes, {1.0, -2.0});
  REQUIRE(map.places.size() == 4);
  std::set<std::string> names;
  for (const Place& p : map.places) names.insert(p.name);
  CHECK(names == std::set<std::string>{"end_1", "end_2", "junction_1", "room_1"});
  const Place* room = map.find("room_1");
  REQUIRE(room);
  CHECK(room->kind == PlaceKind::Room);
  CHECK(room->position_m.x() == Approx(1.0 + 5.5).margin(0.2));  // the origin shifts it
  CHECK(map.find(std::to_string(room->id)) == room);
  CHECK(map.find("room_2") == nullptr);
  CHECK(map.find("12345678901") == nullptr);
  CHECK(map.find("") == nullptr);
  CHECK(map.degree(map.find("junction_1")->id) == 3);
  check_paths_join_their_places(map);
  // Every path keeps the rover's radius from the walls (the skeleton of the eroded space,
  // simplified to within a cell).
  const Clearance clearance(free_mask, {1.0, -2.0}, kRes);
  CHECK(min_clearance_along_links(map, clearance) >= map.robot_radius_m - kRes);
}

TEST_CASE("topology: a path round a box follows the free space, not the straight line",
          "[topology]") {
  // A U: two 1 m corridors x in [0, 1] and [3, 4] joined at the top, y in [0, 5]; a wall
  // x in [1, 3], y in [0, 4] between them. The straight line between the two ends crosses it.
  cv::Mat free_mask(100, 80, CV_8UC1, cv::Scalar(0));
  free_mask(cv::Rect(0, 0, 20, 100)).setTo(1);
  free_mask(cv::Rect(60, 0, 20, 100)).setTo(1);
  free_mask(cv::Rect(0, 80, 80, 20)).setTo(1);
  const TopologicalMap map = build_topology(free_mask, kRes, {0.0, 0.0});
  const Clearance clearance(free_mask, {0.0, 0.0}, kRes);
  check_paths_join_their_places(map);
  CHECK(min_clearance_along_links(map, clearance) >= map.robot_radius_m - kRes);
  int ends = 0;
  for (const Place& p : map.places) ends += p.kind == PlaceKind::End;
  CHECK(ends == 2);
  double total = 0.0;
  for (const Link& l : map.links) total += l.length_m;
  CHECK(total == Approx(4.5 + 3.0 + 4.5 - 2 * 0.5).margin(0.6));  // ends half a width in
}

TEST_CASE("topology: free space round an obstacle is a loop of places", "[topology]") {
  // A free annulus between radii 1.0 and 1.6 m: the places sit on its centre line, linked in
  // one cycle.
  cv::Mat free_mask(80, 80, CV_8UC1, cv::Scalar(0));
  cv::circle(free_mask, {40, 40}, 32, cv::Scalar(1), cv::FILLED);
  cv::circle(free_mask, {40, 40}, 20, cv::Scalar(0), cv::FILLED);
  const TopologicalMap map = build_topology(free_mask, kRes, {0.0, 0.0});
  REQUIRE(map.places.size() >= 3);
  CHECK(map.links.size() == map.places.size());
  for (const Place& p : map.places) {
    CHECK(map.degree(p.id) == 2);
    CHECK(p.kind == PlaceKind::Corner);
    CHECK((p.position_m - Eigen::Vector2d(2.0, 2.0)).norm() == Approx(1.3).margin(0.1));
    CHECK(p.free_radius_m == Approx(0.3).margin(0.06));
  }
  int components = 0;
  graph_components(map, &components);
  CHECK(components == 1);
  check_paths_join_their_places(map);
  CHECK(min_clearance_along_links(map, Clearance(free_mask, {0, 0}, kRes)) >=
        map.robot_radius_m - kRes);
  // A narrow square ring: one place; the loop back to itself is no link.
  cv::Mat thin(60, 60, CV_8UC1, cv::Scalar(0));
  cv::rectangle(thin, cv::Rect(5, 5, 50, 50), cv::Scalar(1), 7);
  TopologyParams keep;
  keep.min_isolated_radius_m = 0.0;
  const TopologicalMap ring = build_topology(thin, kRes, {0.0, 0.0}, keep);
  CHECK(ring.places.size() == 1);
  CHECK(ring.links.empty());
}

TEST_CASE("topology: JSON keeps names and paths, and files without them still read", "[topology]") {
  cv::Mat free_mask(120, 120, CV_8UC1, cv::Scalar(0));  // an L corridor
  free_mask(cv::Rect(0, 0, 120, 20)).setTo(1);
  free_mask(cv::Rect(100, 0, 20, 120)).setTo(1);
  const TopologicalMap map = build_topology(free_mask, kRes, {0.0, 0.0});
  REQUIRE(map.links.size() == 2);
  const std::string text = topology_to_json(map);
  CHECK(text.find("\"format\": \"svnav.topology\"") != std::string::npos);
  const TopologicalMap back = topology_from_json(text);
  REQUIRE(back.places.size() == map.places.size());
  for (std::size_t i = 0; i < map.places.size(); ++i) {
    CHECK(back.places[i].name == map.places[i].name);
    CHECK(back.places[i].position_m == map.places[i].position_m);
  }
  REQUIRE(back.links.size() == 2);
  CHECK(back.links[1].path_m == map.links[1].path_m);
  CHECK(back.robot_radius_m == map.robot_radius_m);
  // The format of before: no names, no paths.
  const TopologicalMap old = topology_from_json(
      R"({"resolution_m": 0.05, "places": [{"id": 0, "kind": "end", "x_m": 0, "y_m": 0,
      "free_radius_m": 0.5}, {"id": 1, "kind": "end", "x_m": 3, "y_m": 4, "free_radius_m": 0.5}],
      "links": [{"from": 0, "to": 1, "length_m": 5, "min_free_radius_m": 0.5}]})");
  CHECK(old.places[1].name == "end_2");
  REQUIRE(old.links[0].path_m.size() == 2);
  CHECK(old.links[0].path_m[1] == Eigen::Vector2d(3, 4));
  CHECK_THROWS_WITH(topology_from_json(R"({"resolution_m": 0.05, "places": [], "links": [
      {"from": 0, "to": 1, "length_m": 5, "min_free_radius_m": 0.5}]})"),
                    Catch::Contains("does not exist"));
}

TEST_CASE("topology of the reconstruction of a wander through the office", "[topology][sim]") {
  // The golden fixture's run (tests/apps/reconstruct_golden.json): 30 s of sonar-driven
  // wandering, frames at 2 Hz, the real profile.
  const fs::path dir = fs::temp_directory_path() / ("svnav-topology-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  test::SimRunOptions o;
  o.duration_s = 30.0;
  o.frame_rate_hz = 2.0;
  o.path = test::SimPath::kWander;
  test::write_sim_run((dir / "run").string(), o);
  RunReconstructionParams params;
  const ReconstructionResult r = reconstruct_run(dir / "run", params);
  const TopologicalMap& map = r.topology;
  const cv::Mat mask = map_topology_free_mask(r.grid, true, r.poses, params.topology);
  CHECK(map_topology(r.grid, true, r.poses, params.topology).places.size() == map.places.size());
  INFO(topology_to_json(map));
  // A sane count for a 6 x 5 m room seen for 30 s: a few places, not one per skeleton pixel.
  CHECK(map.places.size() >= 3);
  CHECK(map.places.size() <= 30);
  CHECK(map.links.size() >= 2);
  check_paths_join_their_places(map);
  // Every link inside the free space, keeping the rover's radius (to within a cell).
  const Clearance clearance(mask, r.grid.origin_m(), r.grid.resolution_m());
  CHECK(min_clearance_along_links(map, clearance) >= map.robot_radius_m - kRes);
  for (const Place& p : map.places) CHECK(clearance.at(p.position_m) > map.robot_radius_m);
  // Connected where the free space is: the places of one component of the space the rover
  // fits in form one connected graph, and no graph component spans two free components.
  cv::Mat fits;
  {
    cv::Mat dist;
    cv::Mat padded;
    cv::copyMakeBorder(mask != 0, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
    cv::distanceTransform(padded, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
    fits = dist(cv::Rect(1, 1, mask.cols, mask.rows)) > map.robot_radius_m / kRes;
  }
  cv::Mat labels;
  cv::connectedComponents(fits, labels, 8, CV_32S);
  int n_graph = 0;
  const std::vector<int> comp = graph_components(map, &n_graph);
  std::map<int, std::set<int>> graph_of_free, free_of_graph;
  for (const Place& p : map.places) {
    const auto cell = r.grid.cell_at(p.position_m);
    REQUIRE(cell);
    const int label = labels.at<int32_t>(*cell);
    CHECK(label > 0);
    graph_of_free[label].insert(comp[p.id]);
    free_of_graph[comp[p.id]].insert(label);
  }
  for (const auto& [label, graphs] : graph_of_free) CHECK(graphs.size() == 1);
  for (const auto& [graph, labels_of] : free_of_graph) CHECK(labels_of.size() == 1);
  // The route the rover drove is free space: the largest graph component holds most places.
  std::map<int, int> sizes;
  for (int c : comp) ++sizes[c];
  int largest = 0;
  for (const auto& [c, n] : sizes) largest = std::max(largest, n);
  CHECK(largest * 2 >= static_cast<int>(map.places.size()));

  // save_reconstruction writes topology.json and the report counts it.
  const ReconstructionFiles files = save_reconstruction(r, dir / "out");
  REQUIRE(files.paths.count("topology") == 1);
  std::ifstream in(files.paths.at("topology"));
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  CHECK(topology_from_json(text).places.size() == map.places.size());
  // Without: no file.
  params.build_topology = false;
  ReconstructionResult none = r;
  none.params.build_topology = false;
  none.topology = {};
  const ReconstructionFiles without = save_reconstruction(none, dir / "out2");
  CHECK(without.paths.count("topology") == 0);
  CHECK(without.paths.count("map_png") == 1);
  fs::remove_all(dir);
}

TEST_CASE("topology: map_topology params reject bad values with the field's name", "[topology]") {
  MapTopologyParams p;
  p.fill_gaps_m = -1.0;
  CHECK_THROWS_WITH(p.validate(), Catch::Contains("fill_gaps_m"));
  p = {};
  p.graph.robot_radius_m = -0.1;
  CHECK_THROWS_WITH(p.validate(), Catch::Contains("robot_radius_m"));
  RunReconstructionParams rp;
  rp.topology.footprint_radius_m = 5.0;
  CHECK_THROWS_WITH(rp.validate(), Catch::Contains("footprint_radius_m"));
  cv::Mat image(10, 10, CV_8UC1);
  CHECK_THROWS_AS(draw_topology(image, {}, {}), Error);
}
