// svnav-bench worlds: writes generated world files (sim::generate_world), one per seed, each
// proven to leave the rover a way through; the command that made a file heads it as a comment.
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>

#include "app.hpp"
#include "bench.hpp"
#include "svnav/error.hpp"
#include "svnav/sim/world_generator.hpp"

namespace svnav::bench {

namespace {

struct WorldsOptions {
  std::string kind;
  uint64_t seed = 1;
  int count = 1;
  std::string out;
};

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
  return [o] { return run_worlds(*o); };
}

}  // namespace svnav::bench
