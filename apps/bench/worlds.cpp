// svnav-bench worlds: writes generated world files (sim::generate_world), one per seed, each
// proven to leave the rover a way through; the command that made a file heads it as a comment.
#include <nlohmann/json.hpp>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>

#include "app.hpp"
#include "bench.hpp"
#include "svnav/error.hpp"
#include "svnav/sim/ground_truth.hpp"
#include "svnav/sim/world_generator.hpp"

namespace svnav::bench {

namespace {

struct WorldsOptions {
  std::string kind;
  uint64_t seed = 1;
  int count = 1;
  std::string out;
  bool map = false;
};

/// Top view (north up, 1 cm per pixel): outside black, obstacles of the rover's height range
/// grey, drop-offs blue, floor white, where the rover can turn from the start green, start red.
void write_map(const sim::GeneratedWorld& g, const std::string& path) {
  const sim::Reachability& r = g.reachability;
  sim::OccupancyParams op;
  op.resolution_m = r.resolution_m;
  const sim::OccupancyGrid grid = sim::GroundTruth(g.world).occupancy(op);
  require(grid.cells.size() == r.reachable.size(), "map: grids differ");
  cv::Mat img(grid.cells.size(), CV_8UC3);
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      const uint8_t c = grid.cells.at<uint8_t>(y, x);
      cv::Vec3b v = c == sim::OccupancyGrid::kFree       ? cv::Vec3b(255, 255, 255)
                    : c == sim::OccupancyGrid::kDrop     ? cv::Vec3b(200, 120, 40)
                    : c == sim::OccupancyGrid::kOccupied ? cv::Vec3b(90, 90, 90)
                                                         : cv::Vec3b(0, 0, 0);
      if (r.reachable.at<uint8_t>(y, x)) v = cv::Vec3b(150, 230, 150);
      img.at<cv::Vec3b>(y, x) = v;
    }
  }
  const cv::Point s = grid.cell_of({g.world.start.x_m, g.world.start.y_m});
  cv::circle(img, s, 12, cv::Scalar(0, 0, 255), cv::FILLED);
  cv::line(img, s,
           s + cv::Point(static_cast<int>(30 * std::cos(g.world.start.theta_rad)),
                         static_cast<int>(30 * std::sin(g.world.start.theta_rad))),
           cv::Scalar(0, 0, 255), 3);
  cv::flip(img, img, 0);  // row 0 is the lowest y
  require(cv::imwrite(path, img), "cannot write '" + path + "'");
}

int run_worlds(const WorldsOptions& o) {
  const sim::WorldKind kind = sim::parse_world_kind(o.kind);
  std::error_code ec;
  std::filesystem::create_directories(o.out, ec);
  require(!ec && std::filesystem::is_directory(o.out),
          "--out: cannot create directory '" + o.out + "'" + (ec ? ": " + ec.message() : ""));
  nlohmann::json list = nlohmann::json::array();
  for (int i = 0; i < o.count; ++i) {
    sim::WorldGeneratorParams p;
    p.kind = kind;
    p.seed = o.seed + static_cast<uint64_t>(i);
    const sim::GeneratedWorld g = sim::generate_world(p);
    const std::string path = (std::filesystem::path(o.out) / (g.world.name + ".yaml")).string();
    const std::string text = "# Made by: svnav-bench worlds --kind " + o.kind + " --seed " +
                             std::to_string(p.seed) + " --out " + o.out + "\n" + g.yaml;
    {
      std::ofstream f(path, std::ios::binary | std::ios::trunc);
      require(f.good(), "cannot write '" + path + "'");
      f << text;
      f.close();
      require(f.good(), "cannot write '" + path + "'");
    }
    if (o.map) write_map(g, path.substr(0, path.size() - 5) + "_map.png");
    list.push_back({{"file", path},
                    {"name", g.world.name},
                    {"kind", o.kind},
                    {"seed", p.seed},
                    {"draws", g.attempts},
                    {"boxes", g.world.boxes.size()},
                    {"cylinders", g.world.cylinders.size()},
                    {"reachable_area_m2", g.reachability.reachable_area_m2},
                    {"reachable_share", g.reachability.reachable_share()},
                    {"floor_area_m2", g.reachability.floor_area_m2}});
    std::cerr << "svnav-bench worlds: wrote " << path << " (" << g.attempts << " draws, "
              << g.reachability.reachable_area_m2 << " m2 reachable)" << std::endl;
  }
  std::cout << nlohmann::json{{"worlds", list}}.dump() << std::endl;
  return 0;
}

}  // namespace

Runner add_worlds(CLI::App& root) {
  auto* cmd = root.add_subcommand(
      "worlds",
      "Write generated world YAMLs (each proven to leave the rover a way through); see "
      "docs/simulation.md, World generator");
  auto o = std::make_shared<WorldsOptions>();
  std::string kinds;
  for (sim::WorldKind k : sim::all_world_kinds())
    kinds += (kinds.empty() ? "" : ", ") + std::string(sim::world_kind_name(k));
  cmd->add_option("--kind", o->kind, "What the rooms are made of: " + kinds)->required();
  cmd->add_option("--seed", o->seed, "Seed of the first world")->capture_default_str();
  cmd->add_option("--count", o->count, "Worlds to write, seeds SEED, SEED+1, ...")
      ->check(CLI::Range(1, 10000))
      ->capture_default_str();
  cmd->add_option("--out", o->out, "Directory for the files gen_<kind>_<seed>.yaml (created)")
      ->required();
  cmd->add_flag("--map", o->map,
                "Also write a top view of each world and its proof as gen_<kind>_<seed>_map.png "
                "(1 cm per pixel; green: where the rover can turn, reached from the red start)");
  return [o] { return run_worlds(*o); };
}

}  // namespace svnav::bench
