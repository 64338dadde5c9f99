// svnav-bench map RUN_DIR OUT_DIR: scores svnav-reconstruct's output (OUT_DIR) against the
// simulated world the run recorded (manifest section "sim", key world_yaml), with the scorers of
// svnav/sim/map_score.hpp (definitions there and in docs/reconstruction.md, "Scoring"):
//  - 3D: distance from each cloud point (observed within --near metres of the camera: the PCD's
//    `range` field; and all points) to the nearest true surface (precision), and completeness:
//    the share of the true surfaces within 1 m of the camera's true path (sim.truth events) that
//    a cloud point lies within 2 cm of;
//  - 2D, for map.yaml (sonar) and map_fused.yaml (sonar + stereo): occupied-cell IoU, precision,
//    recall against the true occupancy at tolerance 0 and 1 cell, over the whole floor plan
//    (every map cell counts, phantom cells outside the room as false positives: the headline)
//    and over the mapped part (floor-plan cells within one cell of a known cell), and coverage.
#include <nlohmann/json.hpp>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <variant>
#include <vector>

#include "app.hpp"
#include "bench.hpp"
#include "svnav/error.hpp"
#include "svnav/map2d.hpp"
#include "svnav/runlog.hpp"
#include "svnav/sim/map_score.hpp"
#include "svnav/sim/sim.hpp"
#ifdef SVNAV_BENCH_HAS_RECONSTRUCTION
#include "svnav/reconstruction.hpp"
#endif

namespace svnav::bench {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct MapOptions {
  std::string run_dir, out_dir;
  double near_m = 1.0;
  int tolerance_cells = 1;
  double surface_tolerance_m = 0.02;
  std::string comparison_png;  // empty: none
};

// map_server YAML (flat "key: value" lines; origin is a [x, y, yaw] list).
struct MapYaml {
  std::string image;
  double resolution = 0.0, occupied_thresh = 0.65, free_thresh = 0.196;
  int negate = 0;
  std::vector<double> origin;
};

MapYaml read_map_yaml(const fs::path& path) {
  std::ifstream in(path);
  require(static_cast<bool>(in), path.string() + ": cannot open");
  MapYaml y;
  std::string line;
  while (std::getline(in, line)) {
    const std::size_t colon = line.find(':');
    if (line.empty() || line[0] == '#' || colon == std::string::npos) continue;
    const std::string key = line.substr(0, colon);
    std::string value = line.substr(colon + 1);
    value.erase(0, value.find_first_not_of(" \t"));
    if (key == "image") y.image = value;
    if (key == "resolution") y.resolution = std::stod(value);
    if (key == "occupied_thresh") y.occupied_thresh = std::stod(value);
    if (key == "free_thresh") y.free_thresh = std::stod(value);
    if (key == "negate") y.negate = std::stoi(value);
    if (key == "origin") {
      std::replace_if(
          value.begin(), value.end(), [](char c) { return c == '[' || c == ']' || c == ','; }, ' ');
      std::stringstream s(value);
      double v;
      while (s >> v) y.origin.push_back(v);
    }
  }
  require(y.resolution > 0.0 && y.origin.size() == 3 && !y.image.empty(),
          path.string() + ": not a map_server YAML (needs image, resolution, origin [x, y, yaw])");
  return y;
}

// A map_server map as rasters on the world lattice (row 0 = lowest y): occupied and known cells
// by map_server's rule p = (255 - v) / 255 (negate 0).
struct LoadedMap {
  OccupancyRaster occupied, known;
};

LoadedMap read_map(const fs::path& yaml_path) {
  const MapYaml y = read_map_yaml(yaml_path);
  const fs::path pgm = yaml_path.parent_path() / y.image;
  const cv::Mat image = cv::imread(pgm.string(), cv::IMREAD_GRAYSCALE);
  require(!image.empty(), pgm.string() + ": cannot read the map image");
  LoadedMap map;
  for (OccupancyRaster* r : {&map.occupied, &map.known}) {
    r->resolution_m = y.resolution;
    // map_server's origin is the lower-left pixel's corner; snap it onto the lattice.
    r->origin_m = {std::round(y.origin[0] / y.resolution) * y.resolution,
                   std::round(y.origin[1] / y.resolution) * y.resolution};
    r->cells = cv::Mat::zeros(image.size(), CV_8UC1);
  }
  for (int row = 0; row < image.rows; ++row) {
    const uint8_t* src = image.ptr<uint8_t>(image.rows - 1 - row);
    for (int col = 0; col < image.cols; ++col) {
      const double p = (y.negate ? src[col] : 255.0 - src[col]) / 255.0;
      if (p > y.occupied_thresh) map.occupied.cells.at<uint8_t>(row, col) = 255;
      if (p > y.occupied_thresh || p < y.free_thresh) map.known.cells.at<uint8_t>(row, col) = 255;
    }
  }
  return map;
}

// Comparison image on the truth lattice, top row = highest y, as the whole-plan score counts
// the cells at tolerance `t`: floor plan grey; true cells matched by the map magenta, true cells
// missed (false negatives) blue, map cells without a true cell near (false positives, inside or
// outside the room) red, map cells near a true cell but not on one pink. Map cells beyond the
// truth grid (0.25 m around the room) are counted by the score but not drawn.
void write_comparison(const std::string& path, const OccupancyRaster& predicted,
                      const sim::OccupancyGrid& grid, int t) {
  const cv::Mat T = grid.cells == sim::OccupancyGrid::kOccupied;
  const cv::Mat plan = grid.cells != sim::OccupancyGrid::kOutside;
  cv::Mat P = cv::Mat::zeros(grid.cells.size(), CV_8UC1);
  const Eigen::Vector2d offset = (grid.origin_m - predicted.origin_m) / grid.resolution_m;
  const int dc = static_cast<int>(std::lround(offset.x())),
            dr = static_cast<int>(std::lround(offset.y()));
  for (int r = 0; r < P.rows; ++r) {
    for (int c = 0; c < P.cols; ++c) {
      const int pr = r + dr, pc = c + dc;
      if (pr >= 0 && pc >= 0 && pr < predicted.cells.rows && pc < predicted.cells.cols &&
          predicted.cells.at<uint8_t>(pr, pc))
        P.at<uint8_t>(r, c) = 255;
    }
  }
  const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_RECT, {2 * t + 1, 2 * t + 1});
  cv::Mat P_near, T_near;
  cv::dilate(P, P_near, kernel, {-1, -1}, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::dilate(T, T_near, kernel, {-1, -1}, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::Mat image(grid.cells.size(), CV_8UC3, cv::Scalar(40, 40, 40));
  for (int r = 0; r < grid.cells.rows; ++r) {
    for (int c = 0; c < grid.cells.cols; ++c) {
      cv::Vec3b& px = image.at<cv::Vec3b>(grid.cells.rows - 1 - r, c);
      if (plan.at<uint8_t>(r, c)) px = {120, 120, 120};
      if (T.at<uint8_t>(r, c)) {
        px = P_near.at<uint8_t>(r, c) ? cv::Vec3b(255, 0, 255) : cv::Vec3b(255, 120, 0);
      } else if (P.at<uint8_t>(r, c)) {
        px = T_near.at<uint8_t>(r, c) ? cv::Vec3b(200, 150, 255) : cv::Vec3b(0, 0, 255);
      }
    }
  }
  cv::resize(image, image, {}, 4, 4, cv::INTER_NEAREST);
  require(cv::imwrite(path, image), path + ": cannot write");
}

json cell_json(const sim::CellScore& s, bool whole_plan) {
  auto r = [](double v) { return std::round(v * 1e4) / 1e4; };
  json j = {{"tolerance_cells", s.tolerance_cells},
            {"iou", r(s.iou)},
            {"precision", r(s.precision)},
            {"recall", r(s.recall)},
            {"true_positive", s.true_positive},
            {"false_positive", s.false_positive},
            {"false_negative", s.false_negative},
            {"predicted_cells", s.predicted_cells},
            {"true_cells", s.true_cells}};
  if (whole_plan) {
    j["predicted_outside_plan"] = s.predicted_outside_plan;
    j["false_positive_outside_plan"] = s.false_positive_outside_plan;
  }
  return j;
}

json distance_json(std::vector<double> d, double tolerance_m) {
  if (d.empty()) return {{"points", 0}};
  std::sort(d.begin(), d.end());
  auto at = [&](double q) { return d[static_cast<std::size_t>(q * (d.size() - 1) + 0.5)]; };
  double sum = 0.0;
  std::size_t within = 0;
  for (double v : d) {
    sum += v;
    within += v <= tolerance_m;
  }
  auto r = [](double v) { return std::round(v * 1e5) / 1e5; };
  return {{"points", d.size()},
          {"median_distance_m", r(at(0.5))},
          {"p90_distance_m", r(at(0.9))},
          {"mean_distance_m", r(sum / d.size())},
          {"within_tolerance", r(static_cast<double>(within) / d.size())}};
}

json score_map(const fs::path& yaml, const sim::GroundTruth& truth, const MapOptions& opt,
               const std::string& comparison_png) {
  const LoadedMap map = read_map(yaml);
  std::vector<int> tolerances = {0, 1};
  if (opt.tolerance_cells > 1) tolerances.push_back(opt.tolerance_cells);
  const sim::MapScore score = sim::score_occupancy_map(map.occupied, map.known, truth, tolerances);
  json whole, part;
  for (const sim::MapScoreAtTolerance& a : score.at_tolerance) {
    const std::string key = "tolerance_" + std::to_string(a.whole_plan.tolerance_cells);
    whole[key] = cell_json(a.whole_plan, true);
    part[key] = cell_json(a.mapped_part, false);
  }
  if (!comparison_png.empty()) {
    sim::OccupancyParams params;
    params.resolution_m = map.occupied.resolution_m;
    write_comparison(comparison_png, map.occupied, truth.occupancy(params), opt.tolerance_cells);
  }
  auto r = [](double v) { return std::round(v * 1e4) / 1e4; };
  return {{"map", yaml.string()},
          {"resolution_m", score.resolution_m},
          {"whole_plan", whole},
          {"mapped_part", part},
          {"known_fraction", r(score.known_fraction)},
          {"coverage", r(score.coverage)}};
}

// The camera's true path (rig centre): the sim.truth events' robot poses with the camera
// mount of the manifest's sim.camera (the simulator's defaults for missing keys).
std::vector<Eigen::Vector3d> true_camera_path(const std::string& run_dir, const json& sim_json) {
  sim::SimCameraParams cam;
  if (sim_json.contains("camera") && sim_json["camera"].is_object()) {
    const json& c = sim_json["camera"];
    cam.height_m = c.value("height_m", cam.height_m);
    cam.forward_m = c.value("forward_m", cam.forward_m);
    cam.lateral_m = c.value("lateral_m", cam.lateral_m);
  }
  RunLogReadOptions options;
  options.decode_images = false;
  RunLogReader reader(run_dir, options);
  RunLogRecord record;
  std::vector<Eigen::Vector3d> path;
  while (reader.next(record)) {
    const auto* e = std::get_if<EventRecord>(&record);
    if (!e || e->name != "sim.truth") continue;
    const json j = json::parse(e->text, nullptr, false);
    if (j.is_discarded() || !j.contains("T_world_robot")) continue;
    const json& p = j["T_world_robot"];
    if (!p.is_array() || p.size() != 3 || !p[0].is_number() || !p[1].is_number() ||
        !p[2].is_number())
      continue;
    const Pose2D T{p[0].get<double>(), p[1].get<double>(), p[2].get<double>()};
    path.push_back(T.to_isometry() * Eigen::Vector3d(cam.forward_m, cam.lateral_m, cam.height_m));
  }
  require(!path.empty(), run_dir + ": no sim.truth events: the run has no true path");
  return path;
}

int score(const MapOptions& opt) {
  require(opt.near_m > 0.0, "--near must be > 0");
  require(opt.tolerance_cells >= 0, "--tolerance-cells must be >= 0");
  const Manifest manifest = read_manifest(opt.run_dir);
  const auto sim_section = manifest.sections_json.find("sim");
  require(
      sim_section != manifest.sections_json.end(),
      opt.run_dir + ": not a simulated run (the manifest has no 'sim' section): no ground truth");
  const json sim_json = json::parse(sim_section->second);
  require(sim_json.contains("world_yaml") && sim_json["world_yaml"].is_string(),
          opt.run_dir + ": manifest section 'sim' has no world_yaml string");
  const sim::World world =
      sim::parse_world(sim_json["world_yaml"].get<std::string>(), "manifest sim.world_yaml");
  const sim::GroundTruth truth(world);
  const fs::path out(opt.out_dir);
  require(fs::is_directory(out), opt.out_dir + ": output directory does not exist");

  json result = {{"run_dir", opt.run_dir}, {"out_dir", opt.out_dir}, {"world", world.name}};

  // ---- 3D ----
  result["cloud"] = nullptr;
#ifdef SVNAV_BENCH_HAS_RECONSTRUCTION
  const fs::path pcd = out / "cloud.pcd";
  if (fs::exists(pcd)) {
    const ColouredCloud cloud = load_cloud(pcd.string());
    require(cloud.range_m.size() == cloud.size(),
            pcd.string() + ": no 'range' field (not written by svnav-reconstruct)");
    std::vector<double> near, all;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const double d = truth.distance_to_surface(cloud.xyz_m[i].cast<double>());
      all.push_back(d);
      if (cloud.range_m[i] <= opt.near_m) near.push_back(d);
    }
    sim::CompletenessParams cp;
    cp.point_radius_m = opt.surface_tolerance_m;
    const sim::CloudCompleteness c = sim::score_cloud_completeness(
        truth, cloud.xyz_m, true_camera_path(opt.run_dir, sim_json), cp);
    result["cloud"] = {{"near_m", opt.near_m},
                       {"tolerance_m", opt.surface_tolerance_m},
                       {"near", distance_json(near, opt.surface_tolerance_m)},
                       {"all", distance_json(all, opt.surface_tolerance_m)},
                       {"completeness",
                        {{"completeness", std::round(c.completeness * 1e4) / 1e4},
                         {"path_radius_m", cp.path_radius_m},
                         {"point_radius_m", cp.point_radius_m},
                         {"sample_spacing_m", cp.sample_spacing_m},
                         {"surface_samples", c.surface_samples},
                         {"covered_samples", c.covered_samples}}}};
  }
#endif

  // ---- 2D ----
  result["map2d"] = nullptr;
  result["map2d_fused"] = nullptr;
  if (fs::exists(out / "map.yaml")) {
    result["map2d"] = score_map(out / "map.yaml", truth, opt, opt.comparison_png);
  }
  if (fs::exists(out / "map_fused.yaml")) {
    std::string png = opt.comparison_png;
    if (!png.empty())
      png = (fs::path(png).parent_path() / ("fused_" + fs::path(png).filename().string())).string();
    result["map2d_fused"] = score_map(out / "map_fused.yaml", truth, opt, png);
  }
  std::cout << result.dump() << std::endl;
  return 0;
}

}  // namespace

Runner add_map(CLI::App& root) {
  auto opt = std::make_shared<MapOptions>();
  CLI::App* sub = root.add_subcommand(
      "map", "Score svnav-reconstruct output against the simulated world's ground truth");
  sub->add_option("RUN_DIR", opt->run_dir, "Simulated run directory (manifest section 'sim')")
      ->required();
  sub->add_option("OUT_DIR", opt->out_dir, "svnav-reconstruct output directory")->required();
  sub->add_option("--near", opt->near_m,
                  "3D: score points observed within this distance of the camera, m")
      ->capture_default_str();
  sub->add_option("--surface-tolerance", opt->surface_tolerance_m,
                  "3D: distance that counts as on the surface for 'within_tolerance' and for "
                  "completeness (a true surface sample with a point this close is covered), m")
      ->capture_default_str();
  sub->add_option("--tolerance-cells", opt->tolerance_cells,
                  "2D: tolerance (Chebyshev distance, cells) the comparison images draw, and a "
                  "third tolerance scored when above 1 (0 and 1 are always scored)")
      ->capture_default_str();
  sub->add_option("--comparison-png", opt->comparison_png,
                  "2D: also write comparison images of the whole-plan score (floor plan grey; "
                  "matched true cells magenta, missed blue, false map cells red, map cells next "
                  "to a true one pink) to this path and fused_<name> next to it (default: none)");
  return [opt] { return score(*opt); };
}

}  // namespace svnav::bench
