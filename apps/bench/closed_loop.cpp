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
#include <optional>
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
  bool goal = false;             // goal navigation instead of wandering
  double goal_distance_m = 5.0;  // optimal path length of the goals, at least
};

struct Job {
  sim::World world;
  std::string kind;  // generator kind or "shipped"
  uint64_t world_seed = 0;
  uint64_t sim_seed = 0;
  sim::ClosedLoopResult result;
  std::string error;
  std::optional<Eigen::Vector2d> goal_m;  // goal mode
  double duration_s = 0.0;
};

double ratio_time(const sim::ClosedLoopResult& r, double cruise_mps) {
  return r.time_to_goal_s && r.optimal_path_length_m > 0.0
             ? *r.time_to_goal_s / (r.optimal_path_length_m / cruise_mps)
             : std::nan("");
}

double ratio_path(const sim::ClosedLoopResult& r) {
  return r.goal_reached && r.optimal_path_length_m > 0.0 ? r.distance_m / r.optimal_path_length_m
                                                         : std::nan("");
}

std::string goal_row(const Job& j, double cruise_mps) {
  const sim::ClosedLoopResult& r = j.result;
  const std::string end = !j.error.empty()           ? std::string("error")
                          : r.navigation_end.empty() ? std::string(to_string(r.end))
                                                     : r.navigation_end;
  char line[512];
  std::snprintf(
      line, sizeof line,
      "%-22s %-9s %6s %5llu %6.2f %6.2f %3s %6.1f %6.2f %6.2f %4d %5d %6d %5d  %-17s %7.1f",
      j.world.name.c_str(), j.kind.c_str(),
      j.world_seed ? std::to_string(j.world_seed).c_str() : "-",
      static_cast<unsigned long long>(j.sim_seed), j.goal_m ? j.goal_m->x() : 0.0,
      j.goal_m ? j.goal_m->y() : 0.0, r.goal_reached ? "yes" : "no", r.optimal_path_length_m,
      ratio_time(r, cruise_mps), ratio_path(r), r.collisions, r.falls,
      static_cast<int>(r.stats.replans), r.stats.recoveries.total(), end.c_str(), r.wall_s);
  return line;
}

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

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

int report_goals(const ClosedLoopOptions& o, const std::vector<Job>& jobs, double wall_s,
                 uint64_t world_base, uint64_t sim_base, double cruise_mps,
                 int worlds_without_goal) {
  std::printf("%-22s %-9s %6s %5s %6s %6s %3s %6s %6s %6s %4s %5s %6s %5s  %-17s %7s\n", "world",
              "kind", "wseed", "seed", "goal_x", "goal_y", "ok", "opt_m", "t_rat", "p_rat", "coll",
              "falls", "replan", "recov", "end", "wall_s");
  int reached = 0, collisions = 0, falls = 0, errors = 0;
  std::vector<double> time_ratios, path_ratios;
  nlohmann::json per_run = nlohmann::json::array();
  const auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); };
  for (const Job& j : jobs) {
    std::printf("%s\n", goal_row(j, cruise_mps).c_str());
    const sim::ClosedLoopResult& r = j.result;
    if (!j.error.empty()) ++errors;
    reached += r.goal_reached;
    collisions += r.collisions;
    falls += r.falls;
    if (r.goal_reached) {
      time_ratios.push_back(ratio_time(r, cruise_mps));
      path_ratios.push_back(ratio_path(r));
    }
    per_run.push_back({{"world", j.world.name},
                       {"kind", j.kind},
                       {"world_seed", j.world_seed},
                       {"sim_seed", j.sim_seed},
                       {"goal", {j.goal_m->x(), j.goal_m->y()}},
                       {"reached", r.goal_reached},
                       {"end", r.navigation_end.empty() ? to_string(r.end) : r.navigation_end},
                       {"time_to_goal_s",
                        r.time_to_goal_s ? nlohmann::json(*r.time_to_goal_s) : nlohmann::json()},
                       {"path_length_m", r.distance_m},
                       {"optimal_path_length_m", r.optimal_path_length_m},
                       {"time_ratio", num(ratio_time(r, cruise_mps))},
                       {"path_ratio", num(ratio_path(r))},
                       {"collisions", r.collisions},
                       {"falls", r.falls},
                       {"replans", r.stats.replans},
                       {"recoveries", r.stats.recoveries.total()},
                       {"duration_s", j.duration_s},
                       {"wall_s", r.wall_s},
                       {"error", j.error.empty() ? nlohmann::json() : nlohmann::json(j.error)}});
  }
  char dur[64], dist[64];
  std::snprintf(dur, sizeof dur, "%g", o.duration_s);
  std::snprintf(dist, sizeof dist, "%g", o.goal_distance_m);
  const std::string command =
      "svnav-bench closed-loop --goal --goal-distance " + std::string(dist) + " --worlds " +
      std::to_string(o.worlds) + " --seeds " + std::to_string(o.seeds) + " --duration " + dur +
      " --realism " + o.realism + (o.kind.empty() ? "" : " --kind " + o.kind) +
      (o.shipped ? " --shipped" : "") + " --seed-base " + std::to_string(world_base) +
      " --sim-seed-base " + std::to_string(sim_base);
  const int runs = static_cast<int>(jobs.size());
  const nlohmann::json summary = {
      {"runs", runs},
      {"reached", reached},
      {"reached_fraction",
       runs > 0 ? nlohmann::json(static_cast<double>(reached) / runs) : nlohmann::json()},
      {"collisions", collisions},
      {"falls", falls},
      {"median_time_ratio", num(median(time_ratios))},
      {"median_path_ratio", num(median(path_ratios))},
      {"cruise_mps", cruise_mps},
      {"worlds_without_goal", worlds_without_goal},
      {"error_runs", errors},
      {"realism", o.realism},
      {"split", o.split},
      {"world_seeds", {world_base, world_base + static_cast<uint64_t>(std::max(0, o.worlds - 1))}},
      {"sim_seeds", {sim_base, sim_base + static_cast<uint64_t>(o.seeds - 1)}},
      {"targets",
       {{"min_reached_fraction", 0.95},
        {"max_collisions", 0},
        {"max_falls", 0},
        {"max_median_time_ratio", 3.0},
        {"max_median_path_ratio", 1.3}}},
      {"wall_s", wall_s},
      {"command", command},
      {"per_run", per_run}};
  std::cout << summary.dump() << std::endl;
  if (errors > 0) return 1;
  const bool miss = runs == 0 || reached < 0.95 * runs || collisions > 0 || falls > 0 ||
                    !(median(time_ratios) <= 3.0) || !(median(path_ratios) <= 1.3);
  return o.check && miss ? 1 : 0;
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
  const DrivePlanningParams planning;  // the drive's defaults (svnav-drive --goal)
  const sim::RoverParams rover;
  const double cruise_mps = sim::cruise_speed_mps(rover, DriveCommandParams{}.forward_pwm);
  int worlds_without_goal = 0;
  const auto add_runs = [&](const sim::World& w, const std::string& kind, uint64_t wseed) {
    std::optional<Eigen::Vector2d> goal;
    double duration = o.duration_s;
    if (o.goal) {
      const Eigen::Vector2d start(w.start.x_m, w.start.y_m);
      // The same goal for every sim seed of a world: the world file's, else one at
      // --goal-distance or more along the optimal path (seeded by the world).
      goal = w.goal_m ? w.goal_m
                      : sim::pick_goal(w, rover, start, planning, o.goal_distance_m,
                                       wseed ? wseed : std::hash<std::string>{}(w.name));
      if (!goal) {
        ++worlds_without_goal;
        std::cerr << "svnav-bench closed-loop: " << w.name << ": no goal " << o.goal_distance_m
                  << " m or more from the start; skipped" << std::endl;
        return;
      }
      // Time for 4x the optimal path at cruise speed plus 30 s, at most --duration: the target
      // is 3x, so a run cut here misses it anyway.
      const sim::OptimalPathLength opt = sim::optimal_path_length(w, rover, start, *goal, planning);
      if (opt.status == PlanStatus::Ok) {
        duration = std::min(o.duration_s, 30.0 + 4.0 * opt.length_m / cruise_mps);
      }
    }
    for (int s = 0; s < o.seeds; ++s) {
      Job j;
      j.world = w;
      j.kind = kind;
      j.world_seed = wseed;
      j.sim_seed = sim_base + static_cast<uint64_t>(s);
      j.goal_m = goal;
      j.duration_s = duration;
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
      p.duration_s = j.duration_s;
      p.goal_m = j.goal_m;
      try {
        j.result = sim::run_closed_loop(j.world, p);
      } catch (const std::exception& e) {
        j.error = e.what();
      }
      std::lock_guard<std::mutex> lock(out_mutex);
      std::cerr << "svnav-bench closed-loop: [" << k + 1 << "/" << jobs.size() << "] "
                << (o.goal ? goal_row(j, cruise_mps) : row(j, targets)) << std::endl;
    }
  };
  std::vector<std::thread> threads;
  const int n_threads = std::min<int>(o.jobs, static_cast<int>(jobs.size()));
  for (int t = 1; t < n_threads; ++t) threads.emplace_back(worker);
  worker();
  for (std::thread& t : threads) t.join();
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();

  if (o.goal)
    return report_goals(o, jobs, wall_s, world_base, sim_base, cruise_mps, worlds_without_goal);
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
  cmd->add_flag("--goal", o->goal,
                "Goal navigation (svnav-drive --goal) instead of wandering: each world's goal "
                "is its world file's, else a free cell --goal-distance or more along the "
                "optimal path (the drive's planner on the true floor plan, inflated the same "
                "way); a run lasts 30 s + 4x the optimal path at cruise speed, at most "
                "--duration. Table per run, last line JSON with runs, reached, collisions, "
                "falls, median_time_ratio, median_path_ratio; --check asserts issue 18's "
                "targets (>= 95 % reached, 0 collisions, 0 falls, medians <= 3 and <= 1.3)");
  cmd->add_option("--goal-distance", o->goal_distance_m,
                  "--goal: least optimal path length from the start to the goal, m")
      ->check(CLI::Range(0.5, 100.0))
      ->capture_default_str();
  return [o] { return run_closed_loop_bench(*o); };
}

}  // namespace svnav::bench
