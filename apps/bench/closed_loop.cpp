// svnav-bench closed-loop: simulated four-minute drives in generated worlds (and optionally the
// shipped ones), in-process, scored by the simulator's truth. Prints a table, one row per run,
// and as its last line one JSON object with the totals.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "app.hpp"
#include "bench.hpp"
#include "svnav/error.hpp"
#include "svnav/sim/closed_loop.hpp"
#include "svnav/sim/world_generator.hpp"

namespace svnav::bench {

namespace {

using sim::EvaluationSplit;

struct ClosedLoopOptions {
  int worlds = 20;
  int seeds = 3;
  double duration_s = 240.0;
  std::string realism = "real";
  std::string kind;  // empty: every kind in turn
  bool shipped = false;
  std::string split = "evaluation";
  uint64_t seed_base = 0;      // 0: the split's first world seed
  uint64_t sim_seed_base = 0;  // 0: the split's first sim seed
  int jobs = 1;
  bool check = false;
  sim::ClosedLoopTargets targets;
};

struct Job {
  sim::World world;
  std::string kind;  // generator kind or "shipped"
  uint64_t world_seed = 0;
  uint64_t sim_seed = 0;
  sim::ClosedLoopResult result;
  std::string error;
};

std::string row(const Job& j, const sim::ClosedLoopTargets& t) {
  const sim::ClosedLoopResult& r = j.result;
  char line[512];
  const std::string missed = j.error.empty() ? r.missed(t) : "error: " + j.error;
  std::snprintf(line, sizeof line, "%-22s %-9s %6s %5llu %8.2f %5d %5d %8.3f %7.1f %6.3f %7.1f  %s",
                j.world.name.c_str(), j.kind.c_str(),
                j.world_seed ? std::to_string(j.world_seed).c_str() : "-",
                static_cast<unsigned long long>(j.sim_seed), r.distance_m, r.collisions, r.falls,
                r.min_clearance_m, r.longest_stall_s, r.blind_fraction, r.wall_s,
                missed.empty() ? "ok" : ("MISS " + missed).c_str());
  return line;
}

int run_closed_loop_bench(const ClosedLoopOptions& o) {
  require(o.worlds >= 0, "--worlds must be >= 0");
  require(o.worlds > 0 || o.shipped, "nothing to run: --worlds 0 without --shipped");
  require(o.seeds >= 1, "--seeds must be >= 1");
  require(o.duration_s > 0.0, "--duration must be > 0 s");
  require(o.jobs >= 1, "--jobs must be >= 1");
  require(o.split == "evaluation" || o.split == "tuning",
          "--split must be 'evaluation' or 'tuning', got '" + o.split + "'");
  const bool eval = o.split == "evaluation";
  const uint64_t world_base = o.seed_base ? o.seed_base
                                          : (eval ? EvaluationSplit::kEvaluationWorldSeedFirst
                                                  : EvaluationSplit::kTuningWorldSeedFirst);
  const uint64_t sim_base = o.sim_seed_base ? o.sim_seed_base
                                            : (eval ? EvaluationSplit::kEvaluationSimSeedFirst
                                                    : EvaluationSplit::kTuningSimSeedFirst);
  const sim::Realism realism = sim::parse_realism(o.realism);
  const std::vector<sim::WorldKind> kinds =
      o.kind.empty() ? sim::all_world_kinds()
                     : std::vector<sim::WorldKind>{sim::parse_world_kind(o.kind)};

  // The worlds: generated ones (kind i mod kinds, seed base + i), then the shipped ones.
  std::vector<Job> jobs;
  const auto add_runs = [&](const sim::World& w, const std::string& kind, uint64_t wseed) {
    for (int s = 0; s < o.seeds; ++s) {
      Job j;
      j.world = w;
      j.kind = kind;
      j.world_seed = wseed;
      j.sim_seed = sim_base + static_cast<uint64_t>(s);
      jobs.push_back(std::move(j));
    }
  };
  for (int i = 0; i < o.worlds; ++i) {
    sim::WorldGeneratorParams p;
    p.kind = kinds[static_cast<std::size_t>(i) % kinds.size()];
    p.seed = world_base + static_cast<uint64_t>(i);
    add_runs(sim::generate_world(p).world, sim::world_kind_name(p.kind), p.seed);
  }
  if (o.shipped) {
    for (const std::string& name : sim::builtin_world_names())
      add_runs(sim::builtin_world(name), "shipped", 0);
  }

  const sim::ClosedLoopTargets& targets = o.targets;
  std::atomic<std::size_t> next{0};
  std::mutex out_mutex;
  const auto wall0 = std::chrono::steady_clock::now();
  const auto worker = [&] {
    for (std::size_t k = next++; k < jobs.size(); k = next++) {
      Job& j = jobs[k];
      sim::ClosedLoopParams p;
      p.sim.seed = j.sim_seed;
      p.sim.realism = realism;
      p.duration_s = o.duration_s;
      try {
        j.result = sim::run_closed_loop(j.world, p);
      } catch (const std::exception& e) {
        j.error = e.what();
      }
      std::lock_guard<std::mutex> lock(out_mutex);
      std::cerr << "svnav-bench closed-loop: [" << k + 1 << "/" << jobs.size() << "] "
                << row(j, targets) << std::endl;
    }
  };
  std::vector<std::thread> threads;
  const int n_threads = std::min<int>(o.jobs, static_cast<int>(jobs.size()));
  for (int t = 1; t < n_threads; ++t) threads.emplace_back(worker);
  worker();
  for (std::thread& t : threads) t.join();
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();

  // Table and totals.
  std::printf("%-22s %-9s %6s %5s %8s %5s %5s %8s %7s %6s %7s  %s\n", "world", "kind", "wseed",
              "seed", "dist_m", "coll", "falls", "clear_m", "stall_s", "blind", "wall_s", "result");
  int collisions = 0, falls = 0, missed = 0, errors = 0;
  double min_distance = 1e300, longest_stall = 0.0, min_clearance = 1e300;
  int64_t blind_frames = 0;
  double blind_weighted = 0.0;
  nlohmann::json per_run = nlohmann::json::array();
  for (const Job& j : jobs) {
    std::printf("%s\n", row(j, targets).c_str());
    const sim::ClosedLoopResult& r = j.result;
    if (!j.error.empty()) ++errors;
    if (!j.error.empty() || !r.meets(targets)) ++missed;
    collisions += r.collisions;
    falls += r.falls;
    min_distance = std::min(min_distance, r.distance_m);
    longest_stall = std::max(longest_stall, r.longest_stall_s);
    min_clearance = std::min(min_clearance, r.min_clearance_m);
    if (std::isfinite(r.blind_fraction)) {
      blind_weighted += r.blind_fraction * static_cast<double>(r.frames);
      blind_frames += r.frames;
    }
    per_run.push_back(
        {{"world", j.world.name},
         {"kind", j.kind},
         {"world_seed", j.world_seed},
         {"sim_seed", j.sim_seed},
         {"distance_m", r.distance_m},
         {"collisions", r.collisions},
         {"falls", r.falls},
         {"min_clearance_m", r.min_clearance_m},
         {"longest_stall_s", r.longest_stall_s},
         {"blind_fraction", r.blind_fraction},
         {"wall_s", r.wall_s},
         {"error", j.error.empty() ? nlohmann::json(nullptr) : nlohmann::json(j.error)}});
  }
  // The run as one canonical command line (every default spelled out): it reproduces the table.
  char num[64];
  std::snprintf(num, sizeof num, "%g", o.duration_s);
  const std::string command =
      "svnav-bench closed-loop --worlds " + std::to_string(o.worlds) + " --seeds " +
      std::to_string(o.seeds) + " --duration " + num + " --realism " + o.realism +
      (o.kind.empty() ? "" : " --kind " + o.kind) + (o.shipped ? " --shipped" : "") +
      " --seed-base " + std::to_string(world_base) + " --sim-seed-base " + std::to_string(sim_base);
  const nlohmann::json summary = {
      {"runs", jobs.size()},
      {"collisions", collisions},
      {"falls", falls},
      {"min_distance_m", min_distance},
      {"longest_stall_s", longest_stall},
      {"blind_fraction",
       blind_frames > 0 ? nlohmann::json(blind_weighted / blind_frames) : nlohmann::json(nullptr)},
      {"min_clearance_m", min_clearance},
      {"missed_runs", missed},
      {"error_runs", errors},
      {"realism", sim::to_string(realism)},
      {"duration_s", o.duration_s},
      {"split", o.split},
      {"world_seeds", {world_base, world_base + static_cast<uint64_t>(std::max(0, o.worlds - 1))}},
      {"sim_seeds", {sim_base, sim_base + static_cast<uint64_t>(o.seeds - 1)}},
      {"kinds", o.kind.empty() ? "all" : o.kind},
      {"shipped", o.shipped},
      {"targets",
       {{"max_collisions", targets.max_collisions},
        {"max_falls", targets.max_falls},
        {"min_distance_m_per_240s", targets.min_distance_m},
        {"max_stall_s", targets.max_stall_s}}},
      {"wall_s", wall_s},
      {"command", command},
      {"per_run", per_run}};
  std::cout << summary.dump() << std::endl;
  if (errors > 0) return 1;
  return o.check && missed > 0 ? 1 : 0;
}

}  // namespace

Runner add_closed_loop(CLI::App& root) {
  auto* cmd = root.add_subcommand(
      "closed-loop",
      "Simulated drives (svnav-drive --sim in-process) in generated worlds and optionally the "
      "shipped ones: a table of runs, then one JSON line with the totals");
  auto o = std::make_shared<ClosedLoopOptions>();
  cmd->add_option("--worlds", o->worlds,
                  "Generated worlds; world i has kind i mod 6 (or --kind) and seed BASE + i")
      ->check(CLI::Range(0, 100000))
      ->capture_default_str();
  cmd->add_option("--seeds", o->seeds, "Simulation seeds per world (SIM_BASE, SIM_BASE + 1, ...)")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  cmd->add_option("--duration", o->duration_s, "Simulated seconds per run")->capture_default_str();
  cmd->add_option("--realism", o->realism, "Simulator profile: real or ideal")
      ->capture_default_str();
  cmd->add_option("--kind", o->kind, "Only this kind of generated world (default: all in turn)");
  cmd->add_flag("--shipped", o->shipped,
                "Also run every built-in world of data/worlds (off by default)");
  cmd->add_option("--split", o->split,
                  "Seed ranges: evaluation (worlds 101-120, sim seeds 101-103) or tuning (worlds "
                  "1-20, sim seeds 1-3); docs/simulation.md")
      ->capture_default_str();
  cmd->add_option("--seed-base", o->seed_base, "First generated-world seed (default: the split's)");
  cmd->add_option("--sim-seed-base", o->sim_seed_base,
                  "First simulation seed (default: the split's)");
  cmd->add_option("--jobs", o->jobs, "Runs in parallel threads (each run is deterministic)")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  cmd->add_flag("--check", o->check,
                "Exit with 1 when a run misses a target: a collision, a fall, less than "
                "--min-distance per 240 s, a stall over --max-stall (off by default)");
  cmd->add_option("--min-distance", o->targets.min_distance_m,
                  "Target path length per 240 s, m (shorter runs: the same share)")
      ->capture_default_str();
  cmd->add_option("--max-stall", o->targets.max_stall_s, "Target: longest stall allowed, s")
      ->capture_default_str();
  return [o] { return run_closed_loop_bench(*o); };
}

}  // namespace svnav::bench
