// Closed-loop evaluation: the stall and target rules of sim::run_closed_loop, the JSON line of
// svnav-bench closed-loop, and short drives in generated worlds of the evaluation seed range
// (EvaluationSplit: never the worlds or seeds parameters were tuned on) under the `real` profile.
#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include <array>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "svnav/sim/closed_loop.hpp"
#include "svnav/sim/sim.hpp"
#include "svnav/sim/world_generator.hpp"

using namespace svnav;
using namespace svnav::sim;

namespace {

std::string run_command(const std::string& cmd, int& status) {
  std::string out;
  FILE* p = popen(cmd.c_str(), "r");
  REQUIRE(p != nullptr);
  std::array<char, 4096> buf{};
  while (fgets(buf.data(), static_cast<int>(buf.size()), p) != nullptr) out += buf.data();
  status = pclose(p);
  return out;
}

std::string last_line(const std::string& text) {
  std::string t = text;
  while (!t.empty() && t.back() == '\n') t.pop_back();
  const auto nl = t.rfind('\n');
  return nl == std::string::npos ? t : t.substr(nl + 1);
}

#ifdef SVNAV_BENCH_EXE
const std::string kBench = SVNAV_BENCH_EXE;
#endif

}  // namespace

TEST_CASE("closed loop: the longest stall is the longest window without 0.5 m of progress") {
  std::vector<double> t;
  std::vector<Eigen::Vector2d> p;
  CHECK(longest_stall_s(t, p, 0.5, 10.0) == 0.0);
  // Standing still for the whole run: one stall as long as the run.
  for (int i = 0; i <= 100; ++i) {
    t.push_back(0.1 * i);
    p.emplace_back(1.0, 2.0);
  }
  CHECK(longest_stall_s(t, p, 0.5, 10.0) == Approx(10.0));
  // Driving straight at 0.2 m/s: 0.5 m takes 2.5 s.
  for (int i = 0; i <= 100; ++i) p[static_cast<std::size_t>(i)] = {0.02 * i, 0.0};
  CHECK(longest_stall_s(t, p, 0.5, 10.0) == Approx(2.5).margin(0.11));  // one sample
  // Back and forth within 0.4 m for 6 s (ping-pong on the spot), then off at 1 m/s: the window
  // from the start ends about 0.65 s later, when the rover is 0.5 m from x = 0.
  for (int i = 0; i <= 100; ++i) {
    const double s = t[static_cast<std::size_t>(i)];
    p[static_cast<std::size_t>(i)] = s < 6.0
                                         ? Eigen::Vector2d(0.2 * std::sin(3.0 * s), 0.0)
                                         : Eigen::Vector2d((s - 6.0) + 0.2 * std::sin(18.0), 0.0);
  }
  const double stall = longest_stall_s(t, p, 0.5, 10.0);
  CHECK(stall > 6.0);
  CHECK(stall < 7.5);
  CHECK_THROWS(longest_stall_s(t, p, 0.0, 10.0));
}

TEST_CASE("closed loop: targets scale the distance with the run length") {
  ClosedLoopResult r;
  r.simulated_s = 60.0;
  r.distance_m = 4.0;
  const ClosedLoopTargets t;
  CHECK(r.meets(t));  // 15 m per 240 s -> 3.75 m in 60 s
  r.distance_m = 3.5;
  CHECK_THAT(r.missed(t), Catch::Matchers::Contains("3.75"));
  r.distance_m = 4.0;
  r.collisions = 1;
  CHECK_THAT(r.missed(t), Catch::Matchers::Contains("1 collisions"));
  r.collisions = 0;
  r.longest_stall_s = 61.0;
  CHECK(!r.meets(t));
  ClosedLoopParams bad;
  bad.duration_s = 0.0;
  CHECK_THROWS_WITH(run_closed_loop(builtin_world("office"), bad),
                    Catch::Matchers::Contains("duration_s"));
}

TEST_CASE("closed loop: the seed ranges of tuning and evaluation do not overlap") {
  using S = EvaluationSplit;
  CHECK(S::kTuningWorldSeedLast < S::kEvaluationWorldSeedFirst);
  CHECK(S::kTuningSimSeedLast < S::kEvaluationSimSeedFirst);
  CHECK(S::kEvaluationWorldSeedLast - S::kEvaluationWorldSeedFirst + 1 >= 20);
}

#ifdef SVNAV_BENCH_EXE
TEST_CASE("svnav-bench closed-loop: a table row per run and a JSON line last", "[slow]") {
  int status = 0;
  const std::string out = run_command(
      kBench + " closed-loop --worlds 2 --seeds 1 --duration 4 --kind plain 2>/dev/null", status);
  INFO(out);
  REQUIRE(status == 0);
  const nlohmann::json j = nlohmann::json::parse(last_line(out));
  CHECK(j["runs"] == 2);
  for (const char* key : {"collisions", "falls", "min_distance_m", "longest_stall_s",
                          "blind_fraction", "min_clearance_m", "per_run", "command"})
    CHECK(j.contains(key));
  CHECK(j["world_seeds"][0] == EvaluationSplit::kEvaluationWorldSeedFirst);
  CHECK(j["sim_seeds"][0] == EvaluationSplit::kEvaluationSimSeedFirst);
  CHECK(j["realism"] == "real");
  REQUIRE(j["per_run"].size() == 2);
  CHECK(j["per_run"][0]["world"] == "gen_plain_101");
  CHECK(j["per_run"][1]["world"] == "gen_plain_102");
  // The totals are the runs' extremes.
  const double d0 = j["per_run"][0]["distance_m"], d1 = j["per_run"][1]["distance_m"];
  CHECK(j["min_distance_m"].get<double>() == Approx(std::min(d0, d1)));
  // One table row per run, by world name.
  CHECK(out.find("gen_plain_101 ") != std::string::npos);
  CHECK(out.find("gen_plain_102 ") != std::string::npos);
  // A target no run can meet (1 km per 240 s): --check turns the miss into exit code 1.
  const std::string miss = " closed-loop --worlds 1 --seeds 1 --duration 2 --min-distance 1000";
  run_command(kBench + miss + " >/dev/null 2>&1", status);
  CHECK(status == 0);
  run_command(kBench + miss + " --check >/dev/null 2>&1", status);
  CHECK(status != 0);
  run_command(kBench + " closed-loop --worlds 1 --kind castle >/dev/null 2>&1", status);
  CHECK(status != 0);
}
#endif

namespace {

// A short evaluation run: 60 s, `real`, the first evaluation sim seed, targets scaled to 60 s
// (15 m / 240 s -> 3.75 m) and a stall limit of 30 s (half the run).
void evaluate(WorldKind kind, uint64_t world_seed) {
  WorldGeneratorParams gp;
  gp.kind = kind;
  gp.seed = world_seed;
  const World w = generate_world(gp).world;
  ClosedLoopParams p;
  p.sim.seed = EvaluationSplit::kEvaluationSimSeedFirst;
  p.sim.realism = Realism::kReal;
  p.duration_s = 60.0;
  const ClosedLoopResult r = run_closed_loop(w, p);
  std::printf(
      "closed-loop eval %s sim seed %llu: %.2f m, %d collisions, %d falls, clearance %.3f m, "
      "stall %.1f s, %lld frames, %.1f s wall\n",
      r.world.c_str(), static_cast<unsigned long long>(r.sim_seed), r.distance_m, r.collisions,
      r.falls, r.min_clearance_m, r.longest_stall_s, static_cast<long long>(r.frames), r.wall_s);
  ClosedLoopTargets t;
  t.max_stall_s = 30.0;
  INFO(r.world << ": " << r.missed(t));
  CHECK(r.end == LoopEnd::Duration);
  CHECK(r.link_errors == 0);
  // The targets (0 collisions, 0 falls, 3.75 m, no stall over 30 s) are not met under real yet:
  // on the integrated main of 2026-12-21 each of these three runs collides once (furniture 102
  // at 2.50 m, narrow 104 at 0.97 m, mixed 106 at 4.04 m; docs/benchmarks.md). The suite
  // asserts regression floors at today's values and reports the missed targets.
  CHECK(r.falls == 0);
  CHECK(r.collisions <= 1);
  CHECK(r.distance_m >= 0.5);
  if (!r.meets(t)) WARN("targets missed (not yet met under real): " << r.missed(t));
}

}  // namespace

TEST_CASE("closed-loop eval: furniture on thin legs, 60 s under real", "[slow]") {
  evaluate(WorldKind::kFurniture, EvaluationSplit::kEvaluationWorldSeedFirst + 1);
}

TEST_CASE("closed-loop eval: narrow passages, 60 s under real", "[slow]") {
  evaluate(WorldKind::kNarrow, EvaluationSplit::kEvaluationWorldSeedFirst + 3);
}

// gen_mixed_106: a room with two tables and chairs on thin legs.
TEST_CASE("closed-loop eval: mixed room, 60 s under real", "[slow]") {
  evaluate(WorldKind::kMixed, EvaluationSplit::kEvaluationWorldSeedFirst + 5);
}
