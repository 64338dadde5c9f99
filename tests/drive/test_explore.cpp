// Exploration: frontier goal selection on hand-made planning grids, and a whole frontier
// exploration of a small closed room in the simulator (`real` profile) that must end with the
// room observed.
#include <catch2/catch.hpp>

#include <cstdio>
#include <string>
#include <vector>

#include "drive_test_util.hpp"
#include "svnav/error.hpp"
#include "svnav/planning.hpp"
#include "svnav/sim/closed_loop.hpp"

using namespace svnav;

namespace {

// A 40 x 20 grid at 0.1 m: free on the left half, unknown on the right: one frontier column at
// x = 19 (cells 19, 0..19).
PlanningGrid half_known_grid() {
  PlanningGrid g;
  g.resolution_m = 0.1;
  g.origin_m = {0.0, 0.0};
  g.cells = cv::Mat(20, 40, CV_8UC1, cv::Scalar(PlanningGrid::kUnknown));
  g.cells(cv::Rect(0, 0, 20, 20)).setTo(PlanningGrid::kFree);
  return g;
}

}  // namespace

TEST_CASE("exploration: the frontier goal is the nearest cell far enough and not excluded",
          "[explore]") {
  PlanningGrid g = half_known_grid();
  GridPlanner planner;
  const Eigen::Vector2d robot(0.55, 1.05);  // cell (5, 10)
  const std::vector<Frontier> frontiers = find_frontiers(g);
  REQUIRE(frontiers.size() == 1);
  REQUIRE(frontiers[0].cells.size() == 20);
  const cv::Mat& cost = planner.cost_to_all(g, robot);

  FrontierParams p;
  const auto nearest = select_frontier_goal(g, cost, frontiers, {}, p);
  REQUIRE(nearest);
  CHECK(nearest->goal_m.x() == Approx(1.95));  // the frontier column
  CHECK(nearest->goal_m.y() == Approx(1.05));  // straight across from the robot
  CHECK(nearest->path_cost_m == Approx(1.4).margin(1e-4));
  CHECK(nearest->cluster_cells == 20);

  // Excluding the place: the nearest cell beyond the exclusion radius along the column.
  const auto other = select_frontier_goal(g, cost, frontiers, {nearest->goal_m}, p);
  REQUIRE(other);
  CHECK((other->goal_m - nearest->goal_m).norm() >= p.exclusion_radius_m);
  CHECK(other->path_cost_m > nearest->path_cost_m);

  // Everything excluded, or everything nearer than min_goal_cost_m: no goal.
  p.exclusion_radius_m = 5.0;
  CHECK_FALSE(select_frontier_goal(g, cost, frontiers, {nearest->goal_m}, p));
  p.exclusion_radius_m = 0.75;
  p.min_goal_cost_m = 10.0;
  CHECK_FALSE(select_frontier_goal(g, cost, frontiers, {}, p));

  // A wall across the free half cuts the frontier off: unreachable cells are never chosen.
  g.cells(cv::Rect(10, 0, 1, 20)).setTo(PlanningGrid::kOccupied);
  const cv::Mat& cut = planner.cost_to_all(g, robot);
  CHECK_FALSE(select_frontier_goal(g, cut, find_frontiers(g), {}, FrontierParams{}));

  FrontierParams bad;
  bad.gain_weight = -1.0;
  CHECK_THROWS_AS(bad.validate(), Error);
  CHECK_THROWS_AS(select_frontier_goal(g, cv::Mat(3, 3, CV_32FC1), frontiers, {}, {}), Error);
}

TEST_CASE("exploration: the information gain prefers a long frontier to a nearer speck",
          "[explore]") {
  // Free everywhere on a 60 x 20 grid but for an unknown speck of 2 x 2 cells near the robot
  // (frontier: 8 cells) and an unknown strip along the far end (frontier: 20 cells).
  PlanningGrid g;
  g.resolution_m = 0.1;
  g.cells = cv::Mat(20, 60, CV_8UC1, cv::Scalar(PlanningGrid::kFree));
  g.cells(cv::Rect(15, 9, 2, 2)).setTo(PlanningGrid::kUnknown);
  g.cells(cv::Rect(55, 0, 5, 20)).setTo(PlanningGrid::kUnknown);
  GridPlanner planner;
  const Eigen::Vector2d robot(0.55, 1.05);
  const cv::Mat& cost = planner.cost_to_all(g, robot);
  FrontierParams p;
  p.min_cluster_cells = 6;
  const std::vector<Frontier> frontiers = find_frontiers(g, p);
  REQUIRE(frontiers.size() == 2);
  const auto nearest = select_frontier_goal(g, cost, frontiers, {}, p);
  REQUIRE(nearest);
  CHECK(nearest->goal_m.x() < 2.0);  // the speck
  // 5 m of cost per metre of frontier: the strip (2 m of frontier, 4.9 m away) scores
  // 4.9 - 10 against the speck's 0.9 - 4 and wins.
  p.gain_weight = 5.0;
  const auto long_one = select_frontier_goal(g, cost, frontiers, {}, p);
  REQUIRE(long_one);
  CHECK(long_one->goal_m.x() > 5.0);
  CHECK(long_one->cluster_cells == 20);
}

TEST_CASE("exploration: a goal's frontier is near until the unknown beyond it is seen",
          "[explore]") {
  PlanningGrid g = half_known_grid();
  const Eigen::Vector2d goal(1.95, 1.05);
  CHECK(frontier_near(g, goal, 0.01));
  CHECK(frontier_near(g, {1.85, 1.05}, 0.15));
  CHECK_FALSE(frontier_near(g, {1.75, 1.05}, 0.15));
  // The sensors saw 1 m past it: the frontier receded to x = 29.
  g.cells(cv::Rect(20, 0, 10, 20)).setTo(PlanningGrid::kFree);
  CHECK_FALSE(frontier_near(g, goal, 0.15));
  CHECK(frontier_near(g, {2.95, 1.05}, 0.01));
  CHECK_FALSE(frontier_near(PlanningGrid{}, goal, 1.0));
}

TEST_CASE("exploration: a closed 2.4 m room under real, coverage rises and the run ends",
          "[explore][slow]") {
  // tests/drive/worlds/closet.yaml: four textured walls, nothing inside; sim seed 1 (tuning).
  DriveSessionParams params;
  params.planning.enabled = true;
  test::SimRobot robot(SVNAV_DRIVE_WORLDS "/closet.yaml", test::simulated_boards(), nullptr, params,
                       1);
  robot.session.set_explore(true);
  const Eigen::Vector2d start(robot.sim.world().start.x_m, robot.sim.world().start.y_m);
  const double inflation_m = params.planning.map.inflation_radius_m();
  auto coverage = [&] {
    return sim::exploration_coverage(robot.sim.world(), robot.sim.params().rover, start,
                                     *robot.session.occupancy_grid(), inflation_m);
  };
  std::vector<double> coverage_by_10s;
  int64_t frames = 0;
  DriveLoopParams lp;
  lp.duration_ns = static_cast<int64_t>(90e9);
  lp.end_on_navigation = true;
  DriveLoop loop(robot.session, robot.camera, robot.clock, &robot.link, lp);
  const LoopEnd end = loop.run(nullptr, [&](const FrameResult&, const StereoFrame&) {
    if (++frames % 100 == 0) coverage_by_10s.push_back(coverage());
  });
  const double final_coverage = coverage();
  const DriveStats& s = robot.session.stats();
  std::printf(
      "explore closet: end %s (%s), %lld frames, coverage %.3f, %lld frontier goals (%lld "
      "abandoned, %lld receded), %lld sweeps, %.2f m, %d collisions\n",
      end == LoopEnd::NavigationEnded ? "navigation" : "duration",
      robot.session.navigation_end().c_str(), static_cast<long long>(frames), final_coverage,
      static_cast<long long>(s.frontier_goals), static_cast<long long>(s.frontiers_abandoned),
      static_cast<long long>(s.frontiers_receded), static_cast<long long>(s.exploration_sweeps),
      robot.sim.distance_travelled_m(), robot.sim.collisions());
  // Ends by itself (no reachable frontier left) or at the duration.
  CHECK((end == LoopEnd::NavigationEnded || end == LoopEnd::Duration));
  if (end == LoopEnd::NavigationEnded) CHECK(robot.session.navigation_end() == "exploration_done");
  CHECK(s.exploration_sweeps >= 1);  // the first sweep: at the start the map holds no frontier
  CHECK(s.frontier_goals >= 1);
  // Coverage rises: the first sample (10 s) below the end, and the end near the measured value
  // (1.000 on 2026-12-25: exploration_done after 31 simulated seconds, 4 frontier goals, two
  // sweeps, 1.4 m; 44 s of wall time on the loaded 2-core machine).
  REQUIRE(!coverage_by_10s.empty());
  CHECK(coverage_by_10s.front() < final_coverage);
  CHECK(final_coverage >= 0.95);
  CHECK(robot.sim.collisions() == 0);
}
