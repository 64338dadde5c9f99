// svnav-bench map RUN_DIR OUT_DIR: scores svnav-reconstruct's output (OUT_DIR) against the
// simulated world the run recorded (manifest section "sim", key world_yaml):
//  - 3D: distance from each cloud point observed within --near metres of the camera (the PCD's
//    `range` field) to the nearest true surface (sim::GroundTruth::distance_to_surface);
//  - 2D: occupied-cell IoU of map.pgm/map.yaml (sonar) and map_fused.pgm/map_fused.yaml (sonar
//    and stereo obstacles) against the true occupancy (walls and obstacles in the rover's height
//    range) with a one-cell tolerance, inside the floor plan: once over the part of the floor
//    plan the map knows (within the tolerance of a known cell: what the run mapped), once over
//    the whole floor plan (which also measures how much of the world the run covered).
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
#include <vector>

#include "app.hpp"
#include "bench.hpp"
#include "svnav/error.hpp"
#include "svnav/map2d.hpp"
#include "svnav/runlog.hpp"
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

// Whether the cell of `raster` containing `p` is set (false outside).
bool set_at(const OccupancyRaster& raster, const Eigen::Vector2d& p) {
  const int c = static_cast<int>(std::floor((p.x() - raster.origin_m.x()) / raster.resolution_m));
  const int r = static_cast<int>(std::floor((p.y() - raster.origin_m.y()) / raster.resolution_m));
  return c >= 0 && r >= 0 && c < raster.cells.cols && r < raster.cells.rows &&
         raster.cells.at<uint8_t>(r, c) != 0;
}

// Scoring region on the truth lattice: floor-plan cells (walls included) within `dilate` cells
// of a known cell, or every floor-plan cell when `known` is null.
OccupancyRaster region_of(const sim::OccupancyGrid& truth, const OccupancyRaster* known,
                          int dilate) {
  OccupancyRaster region;
  region.resolution_m = truth.resolution_m;
  region.origin_m = truth.origin_m;
  region.cells = cv::Mat::zeros(truth.cells.size(), CV_8UC1);
  OccupancyRaster near_known;
  if (known) {
    near_known = *known;
    cv::dilate(known->cells, near_known.cells,
               cv::getStructuringElement(cv::MORPH_RECT, {2 * dilate + 1, 2 * dilate + 1}));
  }
  for (int r = 0; r < truth.cells.rows; ++r) {
    for (int c = 0; c < truth.cells.cols; ++c) {
      if (truth.cells.at<uint8_t>(r, c) == sim::OccupancyGrid::kOutside) continue;
      if (known && !set_at(near_known, truth.cell_center({c, r}))) continue;
      region.cells.at<uint8_t>(r, c) = 255;
    }
  }
  return region;
}

// Comparison image on the truth lattice, top row = highest y, as the score counts the cells
// (tolerance `t`): scored region grey; inside it true cells matched by the map magenta, true
// cells missed (false negatives) blue, map cells without a true cell near (false positives) red,
// map cells near a true cell but not on one pink; outside it true cells dark blue, map cells
// dark red.
void write_comparison(const std::string& path, const OccupancyRaster& predicted,
                      const OccupancyRaster& truth, const OccupancyRaster& region, int t) {
  cv::Mat P = cv::Mat::zeros(truth.cells.size(), CV_8UC1);
  for (int r = 0; r < truth.cells.rows; ++r) {
    for (int c = 0; c < truth.cells.cols; ++c) {
      const Eigen::Vector2d centre =
          truth.origin_m + truth.resolution_m * Eigen::Vector2d(c + 0.5, r + 0.5);
      if (set_at(predicted, centre)) P.at<uint8_t>(r, c) = 255;
    }
  }
  const cv::Mat T = truth.cells != 0, R = region.cells != 0;
  const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_RECT, {2 * t + 1, 2 * t + 1});
  cv::Mat P_near, T_near;
  cv::dilate(P & R, P_near, kernel, {-1, -1}, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::dilate(T & R, T_near, kernel, {-1, -1}, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::Mat image(truth.cells.size(), CV_8UC3, cv::Scalar(40, 40, 40));
  for (int r = 0; r < truth.cells.rows; ++r) {
    for (int c = 0; c < truth.cells.cols; ++c) {
      cv::Vec3b& px = image.at<cv::Vec3b>(truth.cells.rows - 1 - r, c);
      const bool in = R.at<uint8_t>(r, c), pred = P.at<uint8_t>(r, c), tru = T.at<uint8_t>(r, c);
      if (in) px = {120, 120, 120};
      if (in && tru) {
        px = P_near.at<uint8_t>(r, c) ? cv::Vec3b(255, 0, 255) : cv::Vec3b(255, 120, 0);
      } else if (in && pred) {
        px = T_near.at<uint8_t>(r, c) ? cv::Vec3b(200, 150, 255) : cv::Vec3b(0, 0, 255);
      } else if (tru) {
        px = {120, 60, 0};
      } else if (pred) {
        px = {0, 0, 120};
      }
    }
  }
  cv::resize(image, image, {}, 4, 4, cv::INTER_NEAREST);
  require(cv::imwrite(path, image), path + ": cannot write");
}

json iou_json(const IoUScore& s) {
  return {{"iou", std::round(s.iou * 1e4) / 1e4}, {"true_positive", s.true_positive},
          {"false_positive", s.false_positive},   {"false_negative", s.false_negative},
          {"predicted_cells", s.predicted_cells}, {"true_cells", s.true_cells}};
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
  sim::OccupancyParams params;
  params.resolution_m = map.occupied.resolution_m;
  const sim::OccupancyGrid grid = truth.occupancy(params);
  OccupancyRaster true_occupied;
  true_occupied.resolution_m = grid.resolution_m;
  true_occupied.origin_m = grid.origin_m;
  cv::compare(grid.cells, sim::OccupancyGrid::kOccupied, true_occupied.cells, cv::CMP_EQ);
  const OccupancyRaster mapped = region_of(grid, &map.known, opt.tolerance_cells);
  const OccupancyRaster floor_plan = region_of(grid, nullptr, 0);
  const IoUScore in_mapped =
      occupied_iou(map.occupied, true_occupied, opt.tolerance_cells, &mapped);
  const IoUScore in_plan =
      occupied_iou(map.occupied, true_occupied, opt.tolerance_cells, &floor_plan);
  if (!comparison_png.empty())
    write_comparison(comparison_png, map.occupied, true_occupied, mapped, opt.tolerance_cells);
  return {{"map", yaml.string()},
          {"resolution_m", map.occupied.resolution_m},
          {"tolerance_cells", opt.tolerance_cells},
          {"mapped", iou_json(in_mapped)},
          {"floor_plan", iou_json(in_plan)},
          {"coverage", in_plan.true_cells > 0 ? static_cast<double>(in_mapped.true_cells) /
                                                    static_cast<double>(in_plan.true_cells)
                                              : 0.0}};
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
    result["cloud"] = {{"near_m", opt.near_m},
                       {"tolerance_m", opt.surface_tolerance_m},
                       {"near", distance_json(near, opt.surface_tolerance_m)},
                       {"all", distance_json(all, opt.surface_tolerance_m)}};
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
                  "3D: distance that counts as on the surface for 'within_tolerance', m")
      ->capture_default_str();
  sub->add_option("--tolerance-cells", opt->tolerance_cells,
                  "2D: IoU match tolerance (Chebyshev distance), cells")
      ->capture_default_str();
  sub->add_option("--comparison-png", opt->comparison_png,
                  "2D: also write comparison images (scored region grey; in it matched true "
                  "cells magenta, missed blue, false map cells red, map cells next to a true one "
                  "pink) to this path and fused_<name> next to it (default: none)");
  return [opt] { return score(*opt); };
}

}  // namespace svnav::bench
