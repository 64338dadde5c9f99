// Planner and planning-map micro benchmark (not a test).
//   bench_planner [PLANS] [SEED]
// Planner: PLANS full plans (default 21) between random far-apart free cells of a cluttered
// 20 x 20 m grid at 5 cm (400 x 400 cells; 150 random boxes of 0.1-1 m, a walled border, the
// top half unknown, inflated by 0.22 m), timed with A* (weight 1), Dijkstra (weight 0) and
// weighted A* (1.5) on the same pairs, and A* with a clearance cost (clearance_m 0.3,
// clearance_cost 2); the Dijkstra cost-to-all frontier ranking uses.
// Map: PlanningMap::update_sonar along the map2d benchmark's exploring trajectory (three
// readings per update) against the bare OccupancyGrid::integrate in the same run, and
// update_points with a frame of 3000 stereo points.
// Prints one JSON line; times are medians unless named p95/max; *_cpu_* are this thread's CPU
// time (one core), the others wall time.
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <random>
#include <string>
#include <vector>

#include "../map2d/room_sim.hpp"
#include "svnav/planning.hpp"

namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// This thread's CPU time, ms: what one core spends on the work, less disturbed than wall time
// by other processes on a shared machine.
double cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * (v.size() - 1))];
}

}  // namespace

int main(int argc, char** argv) {
  const int plans = argc > 1 ? std::stoi(argv[1]) : 21;
  const unsigned seed = argc > 2 ? static_cast<unsigned>(std::stoul(argv[2])) : 1u;
  constexpr int kN = 400;
  constexpr double kRes = 0.05;
  std::mt19937 rng(seed);
  cv::Mat occ(kN, kN, CV_8UC1, cv::Scalar(0)), known(kN, kN, CV_8UC1, cv::Scalar(1));
  cv::rectangle(occ, cv::Point(0, 0), cv::Point(kN - 1, kN - 1), cv::Scalar(1), 1);
  std::uniform_int_distribution<int> pos(0, kN - 1), size(2, 20);
  for (int k = 0; k < 150; ++k) {
    const cv::Point p(pos(rng), pos(rng));
    cv::rectangle(occ, p, p + cv::Point(size(rng), size(rng)), cv::Scalar(1), cv::FILLED);
  }
  known(cv::Rect(0, kN / 2, kN, kN / 2)).setTo(0);
  double c0 = cpu_ms();
  const svnav::PlanningGrid grid =
      svnav::PlanningGrid::from_masks(occ, known, kRes, {0.0, 0.0}, 0.22);
  const double full_inflate_ms = cpu_ms() - c0;

  // Far-apart traversable pairs (>= 14 m apart).
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> pairs;
  while (static_cast<int>(pairs.size()) < plans) {
    const cv::Point a(pos(rng), pos(rng)), b(pos(rng), pos(rng));
    if (!grid.traversable(a) || !grid.traversable(b)) continue;
    if (cv::norm(a - b) * kRes < 14.0) continue;
    pairs.push_back({grid.cell_center(a), grid.cell_center(b)});
  }
  struct Run {
    std::vector<double> ms;
    std::vector<double> cpu;
    std::vector<double> expanded;
    int ok = 0;
    double cost_sum = 0.0;
  };
  auto run = [&](double weight, bool clearance = false) {
    svnav::PlannerParams p;
    p.heuristic_weight = weight;
    if (clearance) {  // the clearance measured in the drive (docs/benchmarks.md)
      p.clearance_m = 0.3;
      p.clearance_cost = 2.0;
    }
    svnav::GridPlanner planner(p);
    planner.plan(grid, pairs[0].first, pairs[0].second);  // warm-up (buffers)
    Run r;
    for (const auto& [s, g] : pairs) {
      const auto t = Clock::now();
      const double c0 = cpu_ms();
      const svnav::PlanResult res = planner.plan(grid, s, g);
      r.cpu.push_back(cpu_ms() - c0);
      r.ms.push_back(ms_since(t));
      r.expanded.push_back(res.expanded);
      if (res.status == svnav::PlanStatus::Ok) {
        ++r.ok;
        r.cost_sum += res.path.cost;
      }
    }
    return r;
  };
  const Run astar = run(1.0), dijkstra = run(0.0), weighted = run(1.5);
  const Run with_clearance = run(1.0, true);
  svnav::GridPlanner planner;
  std::vector<double> all_ms;
  for (int k = 0; k < 5; ++k) {
    const double c = cpu_ms();
    planner.cost_to_all(grid, pairs[k % pairs.size()].first);
    all_ms.push_back(cpu_ms() - c);
  }

  // GoalNavigator::step when no replan happens (the per-decision cost the drive adds): one
  // plan, then steps at poses along it on the unchanged grid.
  svnav::GoalNavigator nav;
  nav.set_goal(pairs[1].second);
  svnav::Decision clear;
  clear.action = svnav::Action::Forward;
  const Eigen::Vector2d s1 = pairs[1].first;
  nav.step(grid, {s1.x(), s1.y(), 0.0}, clear, 0);
  const svnav::Path nav_path = nav.path();
  std::vector<double> step_us;
  for (int k = 0; k < 200 && !nav_path.empty(); ++k) {
    const Eigen::Vector2d p =
        grid.cell_center(nav_path.cells[std::min<std::size_t>(k, nav_path.cells.size() - 1)]);
    const double c = cpu_ms();
    nav.step(grid, {p.x(), p.y(), 0.0}, clear, (k + 1) * 50000000ll);
    step_us.push_back((cpu_ms() - c) * 1e3);
  }
  const int nav_replans = nav.replans();
  if (step_us.empty()) step_us.push_back(0.0);

  // Map updates.
  const auto walls = svnav::test::room_walls();
  const auto trajectory = svnav::test::exploring_trajectory();
  std::vector<std::array<double, 3>> readings;
  std::mt19937 srng(1);
  for (const auto& pose : trajectory)
    readings.push_back(svnav::test::sonar_readings(walls, pose, srng));
  svnav::PlanningMap map;
  svnav::OccupancyGrid bare;
  std::vector<double> map_us, bare_us;
  for (int lap = 0; lap < 3; ++lap) {
    for (std::size_t i = 0; i < trajectory.size(); ++i) {
      // Thread CPU time: on a loaded machine wall time adds whole scheduler slices (4 ms).
      double c = cpu_ms();
      map.update_sonar(trajectory[i], readings[i]);
      map_us.push_back((cpu_ms() - c) * 1e3);
      c = cpu_ms();
      bare.integrate(trajectory[i], readings[i]);
      bare_us.push_back((cpu_ms() - c) * 1e3);
    }
  }
  // The first update allocates the grids and runs OpenCV's first dilate (its one-time set-up):
  // reported on its own, the statistics are over the others.
  const double first_update_us = map_us.front();
  map_us.erase(map_us.begin());
  std::vector<Eigen::Vector3f> cloud;
  std::uniform_real_distribution<float> ux(0.5f, 2.5f), uy(0.5f, 3.5f), uz(-0.01f, 0.3f);
  for (int k = 0; k < 3000; ++k) cloud.emplace_back(ux(srng), uy(srng), uz(srng));
  std::vector<double> points_us;
  for (int k = 0; k < 50; ++k) {
    const double c = cpu_ms();
    map.update_points(cloud);
    points_us.push_back((cpu_ms() - c) * 1e3);
  }
  // Topology of the explored room's planning grid.
  c0 = cpu_ms();
  const svnav::TopologicalMap topo = svnav::build_topology(map.grid());
  const double topo_ms = cpu_ms() - c0;

  std::printf(
      "{\"grid\": [%d, %d], \"resolution_m\": %.2f, \"plans\": %d, \"astar_ok\": %d, "
      "\"astar_ms_median\": %.2f, \"astar_ms_p95\": %.2f, \"astar_cpu_ms_median\": %.2f, "
      "\"astar_cpu_ms_p95\": %.2f, \"astar_expanded_median\": %.0f, "
      "\"dijkstra_cpu_ms_median\": %.2f, \"dijkstra_expanded_median\": %.0f, "
      "\"weighted1.5_cpu_ms_median\": %.2f, \"weighted1.5_cost_ratio\": %.4f, "
      "\"clearance_cpu_ms_median\": %.2f, \"clearance_cpu_ms_p95\": %.2f, "
      "\"cost_to_all_cpu_ms_median\": %.2f, \"full_inflate_cpu_ms\": %.2f, "
      "\"sonar_update_cpu_us_median\": %.1f, \"sonar_update_cpu_us_p95\": %.1f, "
      "\"sonar_update_cpu_us_max\": %.1f, \"first_update_cpu_us\": %.1f, "
      "\"bare_grid_update_cpu_us_median\": "
      "%.1f, "
      "\"points_update_cpu_us_median\": %.1f, \"points_per_frame\": %zu, \"topology_cpu_ms\": "
      "%.2f, "
      "\"topology_places\": %zu, \"step_no_replan_cpu_us_median\": %.1f, "
      "\"step_no_replan_cpu_us_max\": %.1f, \"step_path_cells\": %zu, \"step_replans\": %d}\n",
      kN, kN, kRes, plans, astar.ok, quantile(astar.ms, 0.5), quantile(astar.ms, 0.95),
      quantile(astar.cpu, 0.5), quantile(astar.cpu, 0.95), quantile(astar.expanded, 0.5),
      quantile(dijkstra.cpu, 0.5), quantile(dijkstra.expanded, 0.5), quantile(weighted.cpu, 0.5),
      weighted.cost_sum / std::max(1e-9, astar.cost_sum), quantile(with_clearance.cpu, 0.5),
      quantile(with_clearance.cpu, 0.95), quantile(all_ms, 0.5), full_inflate_ms,
      quantile(map_us, 0.5), quantile(map_us, 0.95), quantile(map_us, 1.0), first_update_us,
      quantile(bare_us, 0.5), quantile(points_us, 0.5), cloud.size(), topo_ms, topo.places.size(),
      quantile(step_us, 0.5), quantile(step_us, 1.0), nav_path.cells.size(), nav_replans);
  return 0;
}
