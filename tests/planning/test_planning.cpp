#include <catch2/catch.hpp>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <queue>
#include <random>

#include "../map2d/room_sim.hpp"
#include "svnav/error.hpp"
#include "svnav/planning.hpp"

using namespace svnav;
namespace fs = std::filesystem;

namespace {

constexpr double kRes = 0.05;

// A fully known grid: `occupied` cells are obstacles, all others free.
PlanningGrid known_grid(const cv::Mat& occupied, double inflation_m = 0.0) {
  const cv::Mat known(occupied.size(), CV_8UC1, cv::Scalar(1));
  return PlanningGrid::from_masks(occupied, known, kRes, {0.0, 0.0}, inflation_m);
}

cv::Mat empty_mask(int rows, int cols) {
  return cv::Mat(rows, cols, CV_8UC1, cv::Scalar(0));
}

// Independent reference: Dijkstra on the 8-connected grid with the planner's move rules
// (diagonals need both orthogonal neighbours passable; entering a cell costs step * its cost).
double dijkstra_cost(const PlanningGrid& g, cv::Point s, cv::Point t, double unknown_cost) {
  const int rows = g.rows(), cols = g.cols();
  std::vector<double> dist(static_cast<std::size_t>(rows) * cols,
                           std::numeric_limits<double>::infinity());
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> q;
  dist[s.y * cols + s.x] = 0.0;
  q.push({0.0, s.y * cols + s.x});
  while (!q.empty()) {
    auto [d, i] = q.top();
    q.pop();
    if (d > dist[i]) continue;
    const int x = i % cols, y = i / cols;
    if (x == t.x && y == t.y) return d;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        if (!dx && !dy) continue;
        const cv::Point n(x + dx, y + dy);
        if (!g.traversable(n)) continue;
        if (dx && dy && (!g.traversable({x + dx, y}) || !g.traversable({x, y + dy}))) continue;
        const double c = g.cells.at<uint8_t>(n) == PlanningGrid::kFree ? 1.0 : unknown_cost;
        const double nd = d + (dx && dy ? std::sqrt(2.0) : 1.0) * kRes * c;
        if (nd < dist[n.y * cols + n.x]) {
          dist[n.y * cols + n.x] = nd;
          q.push({nd, n.y * cols + n.x});
        }
      }
  }
  return std::numeric_limits<double>::infinity();
}

double polyline_length(const std::vector<Eigen::Vector2d>& p) {
  double len = 0.0;
  for (std::size_t i = 1; i < p.size(); ++i) len += (p[i] - p[i - 1]).norm();
  return len;
}

Eigen::Vector2d center(const PlanningGrid& g, int col, int row) {
  return g.cell_center({col, row});
}

Decision clear_ahead(int64_t stamp_ns = 0) {
  Decision d;
  d.stamp_ns = stamp_ns;
  d.action = Action::Forward;
  d.reason = Reason::PathClear;
  return d;
}

}  // namespace

TEST_CASE("inflation marks the cells within the radius of an obstacle", "[planning]") {
  cv::Mat occ = empty_mask(21, 21);
  occ.at<uint8_t>(10, 10) = 1;
  const PlanningGrid g = known_grid(occ, 0.2);  // 4 cells
  CHECK(g.cells.at<uint8_t>(10, 10) == PlanningGrid::kOccupied);
  CHECK(g.cells.at<uint8_t>(10, 14) == PlanningGrid::kInflated);  // 4 cells east
  CHECK(g.cells.at<uint8_t>(10, 15) == PlanningGrid::kFree);      // 5 cells east
  CHECK(g.cells.at<uint8_t>(13, 12) == PlanningGrid::kInflated);  // sqrt(13) < 4
  CHECK(g.cells.at<uint8_t>(13, 13) == PlanningGrid::kFree);      // sqrt(18) > 4
  CHECK(cv::countNonZero(g.cells == PlanningGrid::kInflated) + 1 ==
        cv::countNonZero(inflation_kernel(0.2, kRes)));
  CHECK_THROWS_AS(PlanningGrid::from_masks(occ, empty_mask(3, 3), kRes, {0, 0}, 0.2), Error);
}

TEST_CASE("A* plans around a wall through its gap, as short as Dijkstra", "[planning]") {
  // 4 x 3 m, a wall at x = 2 m from y = 0 to 2.4 m; the gap is above.
  cv::Mat occ = empty_mask(60, 80);
  cv::rectangle(occ, cv::Point(40, 0), cv::Point(41, 47), cv::Scalar(1), cv::FILLED);
  const PlanningGrid g = known_grid(occ, 0.2);
  GridPlanner planner;
  const Eigen::Vector2d start = center(g, 10, 10), goal = center(g, 70, 10);
  const PlanResult r = planner.plan(g, start, goal);
  REQUIRE(r.status == PlanStatus::Ok);
  for (const cv::Point& c : r.path.cells) REQUIRE(g.traversable(c));
  int max_row = 0;
  for (const cv::Point& c : r.path.cells) max_row = std::max(max_row, c.y);
  CHECK(max_row >= 48 + 4);  // above the wall's top plus the inflation
  CHECK(r.path.cells.front() == cv::Point(10, 10));
  CHECK(r.path.cells.back() == cv::Point(70, 10));
  // Optimal on the 8-connected grid.
  const double ref = dijkstra_cost(g, {10, 10}, {70, 10}, 2.0);
  CHECK(r.path.cost == Approx(ref).epsilon(1e-4));
  CHECK(r.path.length_m >= polyline_length(r.path.waypoints_m));
  // Without inflation the waypoints (line-of-sight shortcuts) are within 3 % of the Euclidean
  // shortest path between the two cell centres, which bends at the wall's top corners
  // (40, 48) and (42, 48) in cell units (cell centres at i + 0.5).
  const PlanningGrid bare = known_grid(occ, 0.0);
  const PlanResult rb = planner.plan(bare, start, goal);
  REQUIRE(rb.status == PlanStatus::Ok);
  const double euclid = kRes * (std::hypot(29.5, 37.5) + 2.0 + std::hypot(28.5, 37.5));
  const double wp = polyline_length(rb.path.waypoints_m);
  CHECK(wp >= euclid);
  CHECK(wp <= euclid * 1.03);
  CHECK(rb.path.cost == Approx(dijkstra_cost(bare, {10, 10}, {70, 10}, 2.0)).epsilon(1e-4));
}

TEST_CASE("A* matches Dijkstra on cluttered grids with unknown space", "[planning]") {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 5; ++trial) {
    cv::Mat occ = empty_mask(80, 80), known = empty_mask(80, 80);
    std::uniform_int_distribution<int> pos(0, 79), size(1, 8);
    for (int k = 0; k < 30; ++k) {
      const cv::Point p(pos(rng), pos(rng));
      cv::rectangle(occ, p, p + cv::Point(size(rng), size(rng)), cv::Scalar(1), cv::FILLED);
    }
    cv::rectangle(known, cv::Point(0, 0), cv::Point(79, 40), cv::Scalar(1), cv::FILLED);
    occ(cv::Rect(0, 0, 6, 6)).setTo(0);
    occ(cv::Rect(74, 74, 6, 6)).setTo(0);
    const PlanningGrid g = PlanningGrid::from_masks(occ, known, kRes, {0, 0}, 0.05);
    GridPlanner planner;
    const PlanResult r = planner.plan(g, center(g, 2, 2), center(g, 77, 77));
    const double ref = dijkstra_cost(g, {2, 2}, {77, 77}, 2.0);
    if (std::isinf(ref)) {
      CHECK(r.status == PlanStatus::NoPath);
    } else {
      REQUIRE(r.status == PlanStatus::Ok);
      CHECK(r.path.cost == Approx(ref).epsilon(1e-4));
    }
  }
}

TEST_CASE("unknown space is traversable but costs more", "[planning]") {
  // Straight line through unknown (20 cells) or a detour of 28 cells through known free.
  cv::Mat occ = empty_mask(30, 30), known = empty_mask(30, 30);
  known.setTo(1);
  known(cv::Rect(5, 10, 20, 3)).setTo(0);  // an unknown band across x = 5..24 at rows 10..12
  PlannerParams p;
  p.unknown_cost = 1.5;
  GridPlanner planner(p);
  const PlanningGrid g = PlanningGrid::from_masks(occ, known, kRes, {0, 0}, 0.0);
  const PlanResult r = planner.plan(g, center(g, 15, 2), center(g, 15, 20));
  REQUIRE(r.status == PlanStatus::Ok);
  int unknown_cells = 0;
  for (const cv::Point& c : r.path.cells) unknown_cells += g.cells.at<uint8_t>(c) == 1;
  CHECK(unknown_cells == 3);  // crossing the band is cheaper than going round it
  CHECK(r.path.cost == Approx(kRes * (18 - 3 + 3 * 1.5)).epsilon(1e-4));
}

TEST_CASE("unreachable goals end with a status, not a hang", "[planning]") {
  cv::Mat occ = empty_mask(60, 60);
  cv::rectangle(occ, cv::Point(30, 30), cv::Point(50, 50), cv::Scalar(1), 1);  // closed box
  cv::rectangle(occ, cv::Point(5, 40), cv::Point(10, 45), cv::Scalar(1), cv::FILLED);
  const PlanningGrid g = known_grid(occ, 0.1);
  GridPlanner planner;
  const Eigen::Vector2d start = center(g, 5, 5);
  CHECK(planner.plan(g, start, center(g, 40, 40)).status == PlanStatus::NoPath);  // enclosed
  const PlanResult inside = planner.plan(g, start, center(g, 7, 42));
  CHECK(inside.status == PlanStatus::GoalBlocked);  // inside an obstacle
  CHECK(planner.plan(g, start, {10.0, 1.0}).status == PlanStatus::GoalOutside);
  CHECK(planner.plan(g, {-1.0, 1.0}, center(g, 20, 5)).status == PlanStatus::StartOutside);
  // Inflated but not occupied: reachable within a tolerance, blocked without one.
  CHECK(planner.plan(g, start, center(g, 5, 38)).status == PlanStatus::GoalBlocked);
  CHECK(planner.plan(g, start, center(g, 5, 38), 0.15).status == PlanStatus::Ok);
  // A start in the inflated band escapes to the nearest free cell.
  const PlanResult escaped = planner.plan(g, center(g, 5, 38), center(g, 20, 5));
  REQUIRE(escaped.status == PlanStatus::Ok);
  CHECK(g.cells.at<uint8_t>(escaped.path.cells.front()) == PlanningGrid::kFree);
  CHECK(to_string(PlanStatus::NoPath) == std::string("no_path"));
}

TEST_CASE("the online map's windowed re-inflation equals a full rebuild", "[planning]") {
  PlanningMapParams params;
  PlanningMap map(params);
  const auto walls = svnav::test::room_walls();
  const auto trajectory = svnav::test::exploring_trajectory();
  std::mt19937 rng(3);
  const int thr = static_cast<int>(params.occupied_log_odds * OccupancyGrid::kLogOddsScale);
  const int free_thr = static_cast<int>(params.free_log_odds * OccupancyGrid::kLogOddsScale);
  int checks = 0;
  for (std::size_t i = 0; i < trajectory.size(); i += 3) {
    map.update_sonar(trajectory[i], svnav::test::sonar_readings(walls, trajectory[i], rng));
    if (i % 240 != 0 && i + 3 < trajectory.size()) continue;
    const OccupancyGrid& og = map.occupancy();
    cv::Mat fused;
    og.fused_log_odds(fused);
    const cv::Mat occ = fused > thr;
    const cv::Mat known = (fused < free_thr) & (og.observed() | og.point_observed());
    const PlanningGrid ref =
        PlanningGrid::from_masks(occ, known, kRes, og.origin_m(), params.inflation_radius_m());
    REQUIRE(map.grid().cells.size() == ref.cells.size());
    REQUIRE(map.grid().origin_m.isApprox(ref.origin_m));
    CHECK(cv::countNonZero(map.grid().cells != ref.cells) == 0);
    ++checks;
  }
  CHECK(checks > 5);
  // The room's far wall and the box are obstacles; the middle of the room is free.
  const PlanningGrid& g = map.grid();
  CHECK(g.cells.at<uint8_t>(*g.cell_at({2.3, 2.53})) >= PlanningGrid::kInflated);
  CHECK(g.cells.at<uint8_t>(*g.cell_at({2.5, 0.02})) >= PlanningGrid::kInflated);
  CHECK(g.cells.at<uint8_t>(*g.cell_at({3.0, 1.2})) == PlanningGrid::kFree);
  // A required region beyond the map is unknown, and plannable.
  map.require_region({-1.0, -1.0}, {8.0, 5.0});
  CHECK(map.grid().cells.at<uint8_t>(*map.grid().cell_at({7.5, 4.5})) == PlanningGrid::kUnknown);
  // Stereo points: a post at (4.0, 1.0) appears in the planning grid.
  // The sonar saw that cell free, so it takes a few frames to outvote it.
  std::vector<Eigen::Vector3f> post;
  for (int k = 0; k < 10; ++k) post.emplace_back(4.01f, 1.01f, 0.1f);
  const cv::Point post_cell = *map.grid().cell_at({4.01, 1.01});
  bool change_reported = false;
  for (int frame = 0; frame < 5; ++frame) {
    map.update_points(post);
    change_reported = change_reported || map.last_changed().contains(post_cell);
  }
  CHECK(map.grid().cells.at<uint8_t>(post_cell) == PlanningGrid::kOccupied);
  CHECK(map.grid().cells.at<uint8_t>(post_cell + cv::Point(3, 0)) == PlanningGrid::kInflated);
  CHECK(change_reported);
}

TEST_CASE("the online map grows inside its reserve without copying, as a full rebuild",
          "[planning]") {
  // Two maps fed the same readings: one reallocating at every growth (reserve 0), one growing
  // inside its 6 m reserve. After every growth both equal the full rebuild and hold the same
  // wall evidence; the reserved map's layers stay in the memory of its first allocation.
  PlanningMapParams p0, p4;
  p0.reserve_margin_m = 0.0;
  p4.reserve_margin_m = 6.0;
  PlanningMap m0(p0), m4(p4);
  const auto walls = svnav::test::room_walls();
  const auto trajectory = svnav::test::exploring_trajectory();
  std::mt19937 rng(5);
  const int thr = static_cast<int>(p4.occupied_log_odds * OccupancyGrid::kLogOddsScale);
  const int free_thr = static_cast<int>(p4.free_log_odds * OccupancyGrid::kLogOddsScale);
  int growths = 0, moved0 = 0, moved4 = 0;
  const uint8_t* first4 = nullptr;
  for (std::size_t i = 0; i < trajectory.size(); i += 2) {
    const cv::Size before = m4.grid().cells.size();
    const uint8_t* data0 = m0.grid().cells.datastart;
    const auto readings = svnav::test::sonar_readings(walls, trajectory[i], rng);
    m0.update_sonar(trajectory[i], readings);
    m4.update_sonar(trajectory[i], readings);
    if (!first4) first4 = m4.grid().cells.datastart;
    if (before.area() == 0 || m4.grid().cells.size() == before) continue;
    ++growths;
    moved0 += m0.grid().cells.datastart != data0;
    moved4 += m4.grid().cells.datastart != first4;
    const OccupancyGrid& og = m4.occupancy();
    cv::Mat fused;
    og.fused_log_odds(fused);
    const PlanningGrid ref = PlanningGrid::from_masks(
        fused > thr, (fused < free_thr) & (og.observed() | og.point_observed()), kRes,
        og.origin_m(), p4.inflation_radius_m());
    REQUIRE(m4.grid().cells.size() == ref.cells.size());
    REQUIRE(m0.grid().cells.size() == ref.cells.size());
    CHECK(m4.grid().origin_m.isApprox(ref.origin_m));
    CHECK(cv::countNonZero(m4.grid().cells != ref.cells) == 0);
    CHECK(cv::countNonZero(m0.grid().cells != ref.cells) == 0);
    CHECK(cv::countNonZero(m0.wall_evidence() != m4.wall_evidence()) == 0);
  }
  CHECK(growths >= 2);
  CHECK(moved0 == growths);  // without a reserve every growth reallocates
  CHECK(moved4 == 0);        // the room (5 x 4 m) stays inside the first reserve
  // The planner takes the map's grid (a view into the reserve) as it is.
  GridPlanner planner;
  const PlanResult r = planner.plan(m4.grid(), {1.0, 1.0}, {4.0, 3.0});
  CHECK(r.status == PlanStatus::Ok);
}

TEST_CASE("the navigator replans when an obstacle appears on its path", "[planning]") {
  cv::Mat occ = empty_mask(60, 100);
  PlanningGrid g = known_grid(occ, 0.2);
  GoalNavigator nav;
  nav.set_goal(center(g, 90, 30));
  const Pose2D pose{center(g, 10, 30).x(), center(g, 10, 30).y(), 0.0};
  NavCommand c = nav.step(g, pose, clear_ahead(0), 0);
  CHECK(c.source == CommandSource::Path);
  CHECK(c.decision.action == Action::Forward);
  // The plan ends at the first cell within half the goal tolerance (0.15 m = 3 cells).
  REQUIRE(nav.path().cells.size() == 78);
  CHECK(nav.replans() == 0);
  // Nothing changed: no replan.
  nav.step(g, pose, clear_ahead(100000000), 100000000);
  CHECK(nav.replans() == 0);
  // A wall across the straight path, with a way round it at the top.
  cv::rectangle(occ, cv::Point(50, 0), cv::Point(51, 45), cv::Scalar(1), cv::FILLED);
  g = known_grid(occ, 0.2);
  REQUIRE(GridPlanner::blocked(g, nav.path()));
  c = nav.step(g, pose, clear_ahead(200000000), 200000000);
  CHECK(nav.replans() == 1);
  CHECK(nav.status() == NavStatus::Following);
  CHECK_FALSE(GridPlanner::blocked(g, nav.path()));
  int max_row = 0;
  for (const cv::Point& p : nav.path().cells) max_row = std::max(max_row, p.y);
  CHECK(max_row > 45);
  // The grid grows (10 cells added on the west, origin moves): the path's cell indices are
  // stale, so it is replanned on the new grid.
  cv::Mat grown = empty_mask(60, 110);
  occ.copyTo(grown(cv::Rect(10, 0, 100, 60)));
  const PlanningGrid g_grown = PlanningGrid::from_masks(
      grown, cv::Mat(grown.size(), CV_8UC1, cv::Scalar(1)), kRes, {-10 * kRes, 0.0}, 0.2);
  nav.step(g_grown, pose, clear_ahead(250000000), 250000000);
  CHECK(nav.replans() == 2);
  CHECK_FALSE(GridPlanner::blocked(g_grown, nav.path()));
  CHECK(nav.path().cells.front() == *g_grown.cell_at({pose.x_m, pose.y_m}));
  // Now close the gap: the goal is proven unreachable and the rover stops.
  cv::rectangle(occ, cv::Point(50, 0), cv::Point(51, 59), cv::Scalar(1), cv::FILLED);
  g = known_grid(occ, 0.2);
  c = nav.step(g, pose, clear_ahead(300000000), 300000000);
  CHECK(nav.status() == NavStatus::Unreachable);
  CHECK(nav.plan_status() == PlanStatus::NoPath);
  CHECK(c.decision.action == Action::Stop);
}

TEST_CASE("the follower turns towards the path, drives when aligned, stops at the goal",
          "[planning]") {
  PathFollower f;  // lookahead 0.4 m, align 25 deg, tolerance 0.3 m
  f.set_path({{0.0, 0.0}, {1.0, 0.0}, {3.0, 0.0}});
  // Facing +y: turn right towards the carrot on the x axis.
  NavCommand c = f.follow({0.0, 0.0, kPi / 2}, clear_ahead());
  CHECK(c.source == CommandSource::Path);
  CHECK(c.decision.action == Action::TurnRight);
  CHECK(c.decision.target_heading_rad == Approx(0.0).margin(1e-9));
  // Facing -y: turn left.
  CHECK(f.follow({0.5, 0.0, -kPi / 2}, clear_ahead()).decision.action == Action::TurnLeft);
  // Nearly aligned: forward, steering to the carrot 0.4 m ahead on the path.
  c = f.follow({1.5, 0.1, 0.1}, clear_ahead());
  CHECK(c.decision.action == Action::Forward);
  CHECK(c.decision.target_heading_rad == Approx(std::atan2(-0.1, 0.4)).margin(1e-6));
  CHECK_FALSE(f.goal_reached());
  // Inside the tolerance: stop, goal reached.
  c = f.follow({2.8, 0.05, 0.0}, clear_ahead());
  CHECK(c.decision.action == Action::Stop);
  CHECK(c.source == CommandSource::Goal);
  CHECK(f.goal_reached());
}

TEST_CASE("the reactive layer's decision always wins over the plan", "[planning]") {
  PathFollower f;
  f.set_path({{0.0, 0.0}, {3.0, 0.0}});
  for (const Action a : {Action::Stop, Action::TurnLeft, Action::TurnRight, Action::Turn90Left,
                         Action::Turn90Right}) {
    Decision reactive = clear_ahead();
    reactive.action = a;
    reactive.reason = a == Action::Stop ? Reason::Cliff : Reason::BlobRight;
    reactive.target_heading_rad = 1.234;
    const NavCommand c = f.follow({0.0, 0.0, 0.0}, reactive);
    CHECK(c.source == CommandSource::Reactive);
    CHECK(c.decision.action == a);
    CHECK(c.decision.reason == reactive.reason);
    CHECK(c.decision.target_heading_rad == 1.234);
  }
  // The same holds through the navigator, during a recovery too.
  cv::Mat occ = empty_mask(40, 40);
  const PlanningGrid g = known_grid(occ, 0.1);
  GoalNavigator nav;
  nav.set_goal(center(g, 35, 20));
  Decision stop = clear_ahead();
  stop.action = Action::Stop;
  stop.reason = Reason::SonarStop;
  const NavCommand c = nav.step(g, {0.5, 1.0, 0.0}, stop, 0);
  CHECK(c.source == CommandSource::Reactive);
  CHECK(c.decision.reason == Reason::SonarStop);
}

TEST_CASE("recoveries cycle back off, rotate, replan and are counted", "[planning]") {
  RecoveryParams p;
  p.max_recoveries = 4;
  RecoveryBehaviour rec(p);
  CHECK(rec.start({0, 0, 0}, 0) == RecoveryKind::BackOff);
  // Back off: half turn counter-clockwise, then forward 0.3 m, then done.
  NavCommand c = rec.command({0, 0, 0}, 1);
  CHECK(c.source == CommandSource::Recovery);
  CHECK(c.decision.action == Action::TurnLeft);
  CHECK(std::abs(c.decision.target_heading_rad) == Approx(kPi).margin(1e-9));
  c = rec.command({0, 0, kPi}, 2);
  CHECK(c.decision.action == Action::Forward);
  CHECK(rec.active());
  c = rec.command({-0.31, 0, kPi}, 3);
  CHECK(c.decision.action == Action::Stop);
  CHECK_FALSE(rec.active());
  // Rotate: a full turn in steps.
  CHECK(rec.start({0, 0, 0}, 4) == RecoveryKind::Rotate);
  double heading = 0.0;
  int steps = 0;
  while (rec.active() && steps < 100) {
    c = rec.command({0, 0, wrap_angle(heading)}, 5 + steps);
    if (rec.active()) CHECK(c.decision.action == Action::TurnLeft);
    heading += deg_to_rad(30.0);
    ++steps;
  }
  CHECK(steps == 13);  // 12 x 30 deg, then the stop
  CHECK(rec.start({0, 0, 0}, 200) == RecoveryKind::Replan);
  CHECK_FALSE(rec.active());
  CHECK(rec.counts().back_off == 1);
  CHECK(rec.counts().rotate == 1);
  CHECK(rec.counts().replan == 1);
  CHECK_FALSE(rec.exhausted());
  // A chosen kind is counted without advancing the cycle.
  CHECK(rec.start({0, 0, 0}, 300, RecoveryKind::Replan) == RecoveryKind::Replan);
  CHECK(rec.counts().replan == 2);
  CHECK(rec.exhausted());
  rec.reset();
  CHECK(rec.counts().total() == 0);
  CHECK(rec.start({0, 0, 0}, 400) == RecoveryKind::BackOff);
}

TEST_CASE("a navigator that makes no progress recovers, then fails", "[planning]") {
  cv::Mat occ = empty_mask(40, 80);
  const PlanningGrid g = known_grid(occ, 0.1);
  GoalNavigatorParams p;
  p.stuck_time_s = 5.0;
  p.recovery.max_recoveries = 2;
  p.recovery.stage_timeout_s = 3.0;
  GoalNavigator nav(p);
  nav.set_goal(center(g, 70, 20));
  const Pose2D wedged{0.5, 1.0, 0.0};  // never moves
  NavCommand c;
  for (int k = 0; k <= 300 && nav.status() != NavStatus::Failed; ++k) {
    c = nav.step(g, wedged, clear_ahead(k * 100000000ll), k * 100000000ll);
  }
  CHECK(nav.status() == NavStatus::Failed);
  CHECK(nav.recoveries().back_off == 1);
  CHECK(nav.recoveries().rotate == 1);
  CHECK(c.decision.action == Action::Stop);
}

TEST_CASE("a navigator starting deep in the inflated band backs off first", "[planning]") {
  // A post inflated by 0.5 m; the rover 0.1 m from it: no traversable cell within the 0.3 m
  // start escape, so the plan is start_blocked and a back-off (turn round, drive out) starts.
  cv::Mat occ = empty_mask(60, 60);
  occ.at<uint8_t>(30, 30) = 1;
  const PlanningGrid g = known_grid(occ, 0.5);
  GoalNavigator nav;
  nav.set_goal(center(g, 55, 30));
  const Eigen::Vector2d p = center(g, 32, 30);
  const NavCommand c = nav.step(g, {p.x(), p.y(), 0.0}, clear_ahead(0), 0);
  CHECK(nav.plan_status() == PlanStatus::StartBlocked);
  CHECK(nav.status() == NavStatus::Recovering);
  CHECK(nav.recoveries().back_off == 1);
  CHECK(nav.recoveries().total() == 1);
  CHECK(c.source == CommandSource::Recovery);
  CHECK(c.decision.action == Action::TurnLeft);
}

TEST_CASE("the navigator drives a simulated point robot to the goal", "[planning]") {
  // Kinematic check of plan + follow: turns rotate 15 deg per step, forward moves 2 cm.
  cv::Mat occ = empty_mask(80, 80);
  cv::rectangle(occ, cv::Point(38, 0), cv::Point(41, 60), cv::Scalar(1), cv::FILLED);
  const PlanningGrid g = known_grid(occ, 0.2);
  const PlanningGrid footprint = known_grid(occ, 0.15);
  GoalNavigator nav;
  const Eigen::Vector2d goal = center(g, 70, 10);
  nav.set_goal(goal);
  Pose2D pose{0.5, 0.5, kPi};
  double driven = 0.0;
  for (int k = 0; k < 2000 && nav.status() == NavStatus::Following; ++k) {
    const NavCommand c = nav.step(g, pose, clear_ahead(k * 50000000ll), k * 50000000ll);
    const double err = wrap_angle(c.decision.target_heading_rad - pose.theta_rad);
    if (c.decision.action == Action::Forward) {
      pose.theta_rad = c.decision.target_heading_rad;
      pose.x_m += 0.02 * std::cos(pose.theta_rad);
      pose.y_m += 0.02 * std::sin(pose.theta_rad);
      driven += 0.02;
      // Corner cutting into the margin is fine; into the rover's radius is a collision.
      REQUIRE(footprint.traversable(*footprint.cell_at({pose.x_m, pose.y_m})));
    } else if (c.decision.action != Action::Stop) {
      pose.theta_rad =
          wrap_angle(pose.theta_rad + std::clamp(err, -deg_to_rad(15.0), deg_to_rad(15.0)));
    }
  }
  CHECK(nav.status() == NavStatus::Reached);
  CHECK((Eigen::Vector2d(pose.x_m, pose.y_m) - goal).norm() <= 0.3);
  CHECK(driven < 1.1 * nav.path().length_m + 0.5);
  CHECK(nav.replans() == 0);
}

TEST_CASE("online map + navigator: the rover finds the box on its way and drives round it",
          "[planning]") {
  // The synthetic room of the map2d tests (5 x 4 m, a 0.6 m box at x 2.0-2.6, y 2.5-3.1),
  // never seen before: the first plan goes straight through the unknown box; the sonars (ray
  // cast, noisy, glancing faces silent) and a stereo layer (surface points of a 60 deg, 3 m
  // field of view, 3 points per 2 deg ray) find it, the path is blocked and replanned. Kinematic
  // rover: turns 15 deg per step, forward 2 cm per step; the reactive layer stays clear, so
  // the plan alone must keep the rover off the walls.
  const auto walls = svnav::test::room_walls();
  PlanningMap map;
  map.require_region({-0.5, -0.5}, {5.5, 4.5});
  GoalNavigator nav;
  const Eigen::Vector2d goal(4.4, 2.8);
  nav.set_goal(goal);
  Pose2D pose{0.6, 2.8, 0.0};
  std::mt19937 rng(11);
  double closest_m = 1e9;
  std::vector<Eigen::Vector3f> stereo;
  auto wall_distance = [&](const Eigen::Vector2d& p) {
    double d = 1e9;
    for (const auto& w : walls) {
      const Eigen::Vector2d e = w.b - w.a;
      const double t = std::clamp((p - w.a).dot(e) / e.squaredNorm(), 0.0, 1.0);
      d = std::min(d, (w.a + t * e - p).norm());
    }
    return d;
  };
  int k = 0;
  for (; k < 3000 && nav.status() != NavStatus::Reached; ++k) {
    map.update_sonar(pose, svnav::test::sonar_readings(walls, pose, rng));
    stereo.clear();
    for (int a = -15; a <= 15; ++a) {
      bool glancing = false;
      const double bearing = pose.theta_rad + deg_to_rad(2.0 * a);
      const double r = svnav::test::cast_ray(walls, {pose.x_m, pose.y_m}, bearing, kPi, glancing);
      if (r > 3.0) continue;
      for (int n = 0; n < 3; ++n)
        stereo.emplace_back(static_cast<float>(pose.x_m + (r + 0.01) * std::cos(bearing)),
                            static_cast<float>(pose.y_m + (r + 0.01) * std::sin(bearing)), 0.1f);
    }
    map.update_points(stereo);
    const int64_t t = k * 50000000ll;
    const NavCommand c = nav.step(map.grid(), pose, clear_ahead(t), t);
    REQUIRE(nav.status() != NavStatus::Unreachable);
    REQUIRE(nav.status() != NavStatus::Failed);
    const double err = wrap_angle(c.decision.target_heading_rad - pose.theta_rad);
    if (c.decision.action == Action::Forward) {
      pose.theta_rad = c.decision.target_heading_rad;
      pose.x_m += 0.02 * std::cos(pose.theta_rad);
      pose.y_m += 0.02 * std::sin(pose.theta_rad);
    } else if (c.decision.action != Action::Stop) {
      pose.theta_rad =
          wrap_angle(pose.theta_rad + std::clamp(err, -deg_to_rad(15.0), deg_to_rad(15.0)));
    }
    closest_m = std::min(closest_m, wall_distance({pose.x_m, pose.y_m}));
  }
  CHECK(nav.status() == NavStatus::Reached);
  CHECK(nav.replans() >= 1);
  CHECK(closest_m > PlanningMapParams{}.robot_radius_m);
  INFO("steps " << k << ", closest " << closest_m << " m, replans " << nav.replans());
  CHECK(k < 1500);
}

TEST_CASE("frontiers of a half-known room; the nearest reachable one is the next goal",
          "[planning]") {
  // A 4 x 3 m room (walls on the border); the left 1.5 m are known free, the rest unknown; a
  // second known pocket at the right with its own frontier is cut off by a wall.
  cv::Mat occ = empty_mask(60, 80), known = empty_mask(60, 80);
  cv::rectangle(occ, cv::Point(0, 0), cv::Point(79, 59), cv::Scalar(1), 1);
  known(cv::Rect(0, 0, 30, 60)).setTo(1);
  const PlanningGrid g = PlanningGrid::from_masks(occ, known, kRes, {0, 0}, 0.1);
  const std::vector<Frontier> all = find_frontiers(g);
  REQUIRE(all.size() == 1);
  for (const cv::Point& c : all[0].cells) CHECK(c.x == 29);
  CHECK(all[0].cells.size() == 60 - 2 * 3);  // rows 3..56: not the inflated band along walls
  CHECK(all[0].centroid_m.x() == Approx(29.5 * kRes));
  GridPlanner planner;
  const std::vector<Frontier> ranked = ranked_frontiers(g, center(g, 10, 45), planner);
  REQUIRE(ranked.size() == 1);
  CHECK(ranked[0].reachable());
  CHECK(ranked[0].goal_m.x() == Approx(29.5 * kRes));
  CHECK(ranked[0].goal_m.y() == Approx(45.5 * kRes));
  CHECK(ranked[0].path_cost_m == Approx(19 * kRes).epsilon(1e-4));
  // Two frontiers; from behind a wall neither is reachable, from the room both are (the
  // pocket through unknown space), the nearer first.
  cv::Mat occ2 = occ.clone(), known2 = known.clone();
  cv::line(occ2, cv::Point(12, 0), cv::Point(12, 59), cv::Scalar(1));  // a wall at x = 0.6 m
  known2(cv::Rect(50, 20, 10, 10)).setTo(1);                           // a known pocket
  const PlanningGrid g2 = PlanningGrid::from_masks(occ2, known2, kRes, {0, 0}, 0.1);
  const std::vector<Frontier> r2 = ranked_frontiers(g2, center(g2, 5, 30), planner);
  REQUIRE(r2.size() == 2);
  CHECK_FALSE(r2[0].reachable());
  CHECK_FALSE(r2[1].reachable());
  const std::vector<Frontier> r3 = ranked_frontiers(g2, center(g2, 20, 30), planner);
  REQUIRE(r3.size() == 2);
  CHECK(r3[0].reachable());
  CHECK(r3[0].goal_m.x() == Approx(29.5 * kRes));
  CHECK(r3[1].path_cost_m > r3[0].path_cost_m);
}

TEST_CASE("topology of an L-shaped corridor", "[planning]") {
  // Arms 1 m wide: x in [0, 6] at y in [0, 1], and x in [5, 6] at y in [0, 6]. Cells of 5 cm.
  cv::Mat free_mask = empty_mask(120, 120);
  free_mask(cv::Rect(0, 0, 120, 20)).setTo(1);
  free_mask(cv::Rect(100, 0, 20, 120)).setTo(1);
  const TopologicalMap map = build_topology(free_mask, kRes, {0.0, 0.0});
  REQUIRE(map.places.size() == 3);
  REQUIRE(map.links.size() == 2);
  const Place* corner = nullptr;
  std::vector<const Place*> ends;
  for (const Place& p : map.places) {
    if (p.kind == PlaceKind::Corner) {
      corner = &p;
    } else {
      ends.push_back(&p);
    }
  }
  REQUIRE(corner != nullptr);
  REQUIRE(ends.size() == 2);
  // The corner is where the centre lines meet, the ends half a width from the end walls.
  CHECK(corner->position_m.x() == Approx(5.5).margin(0.15));
  CHECK(corner->position_m.y() == Approx(0.5).margin(0.15));
  CHECK(map.degree(corner->id) == 2);
  for (const Place* e : ends) {
    CHECK(e->kind == PlaceKind::End);
    CHECK(e->free_radius_m == Approx(0.5).margin(0.06));
    const bool west = e->position_m.x() < 3.0;
    CHECK(e->position_m.x() == Approx(west ? 0.5 : 5.5).margin(0.15));
    CHECK(e->position_m.y() == Approx(west ? 0.5 : 5.5).margin(0.15));
  }
  for (const Link& l : map.links) {
    CHECK(l.length_m == Approx(5.0).margin(0.3));
    CHECK(l.min_free_radius_m == Approx(0.5).margin(0.06));
  }
}

TEST_CASE("topology of two rooms joined by a door", "[planning]") {
  // Rooms 4 x 4 m: x in [0, 4] and [4.2, 8.2], y in [0, 4]; a 0.8 m door at y in [1.6, 2.4].
  cv::Mat free_mask = empty_mask(100, 164);
  free_mask(cv::Rect(0, 0, 80, 80)).setTo(1);
  free_mask(cv::Rect(84, 0, 80, 80)).setTo(1);
  free_mask(cv::Rect(80, 32, 4, 16)).setTo(1);
  // A 0.45 m pocket behind the north wall (free radius ~0.23 m): not a place.
  free_mask(cv::Rect(20, 88, 9, 9)).setTo(1);
  const TopologicalMap map = build_topology(free_mask, kRes, {0.0, 0.0});
  REQUIRE(map.places.size() == 2);
  REQUIRE(map.links.size() == 1);
  for (const Place& p : map.places) {
    CHECK(p.kind == PlaceKind::Room);
    CHECK(p.free_radius_m == Approx(2.0).margin(0.1));
    const bool west = p.position_m.x() < 4.1;
    CHECK(p.position_m.x() == Approx(west ? 2.0 : 6.2).margin(0.25));
    CHECK(p.position_m.y() == Approx(2.0).margin(0.25));
  }
  const Link& door = map.links[0];
  CHECK(door.length_m == Approx(4.2).margin(0.4));
  CHECK(door.min_free_radius_m == Approx(0.4).margin(0.06));  // the door's half width
  // JSON round trip, and a file.
  const TopologicalMap back = topology_from_json(topology_to_json(map));
  REQUIRE(back.places.size() == 2);
  CHECK(back.places[1].position_m.isApprox(map.places[1].position_m));
  CHECK(back.links[0].length_m == Approx(door.length_m));
  const fs::path file = fs::temp_directory_path() / "svnav_test_topology.json";
  save_topology_json(map, file.string());
  std::ifstream in(file);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  CHECK(topology_from_json(text).links.size() == 1);
  fs::remove(file);
  TopologyParams keep_pockets;
  keep_pockets.min_isolated_radius_m = 0.0;
  CHECK(build_topology(free_mask, kRes, {0.0, 0.0}, keep_pockets).places.size() == 3);
  CHECK_THROWS_AS(topology_from_json("{\"places\": 3}"), Error);
  CHECK_THROWS_AS(build_topology(cv::Mat(), kRes, {0, 0}), Error);
}

TEST_CASE("topology of a T junction leading to a room", "[planning]") {
  // A 1 m corridor x in [0, 10] at y in [0, 1]; a 1 m branch x in [4.5, 5.5] up to y = 4 into
  // a 4 x 3 m room x in [3.5, 7.5], y in [4, 7].
  cv::Mat free_mask = empty_mask(140, 200);
  free_mask(cv::Rect(0, 0, 200, 20)).setTo(1);
  free_mask(cv::Rect(90, 0, 20, 80)).setTo(1);
  free_mask(cv::Rect(70, 80, 80, 60)).setTo(1);
  const TopologicalMap map = build_topology(free_mask, kRes, {0.0, 0.0});
  REQUIRE(map.places.size() == 4);
  REQUIRE(map.links.size() == 3);
  int junctions = 0, rooms = 0, ends = 0;
  for (const Place& p : map.places) {
    if (p.kind == PlaceKind::Junction) {
      ++junctions;
      CHECK(p.position_m.x() == Approx(5.0).margin(0.15));
      CHECK(p.position_m.y() == Approx(0.5).margin(0.15));
      CHECK(map.degree(p.id) == 3);
    } else if (p.kind == PlaceKind::Room) {
      ++rooms;
      // The room's medial axis runs from (5, 5.5) to (6, 5.5): one place in the middle.
      CHECK(p.position_m.x() == Approx(5.5).margin(0.2));
      CHECK(p.position_m.y() == Approx(5.5).margin(0.15));
      CHECK(p.free_radius_m == Approx(1.5).margin(0.06));
    } else {
      ++ends;
      CHECK(p.kind == PlaceKind::End);
    }
  }
  CHECK(junctions == 1);
  CHECK(rooms == 1);
  CHECK(ends == 2);
}

TEST_CASE("clearance keeps the path and its shortcuts away from obstacles where there is room",
          "[planning]") {
  // A 5 x 3 m free room, a 0.3 m box in the middle; start and goal left and right of the box,
  // level with its bottom edge: the shortest path grazes the inflated band.
  cv::Mat occ = empty_mask(60, 100);
  cv::rectangle(occ, cv::Point(47, 27), cv::Point(52, 32), cv::Scalar(1), cv::FILLED);
  const PlanningGrid g = known_grid(occ, 0.2);
  cv::Mat traversable = g.cells <= PlanningGrid::kUnknown, dist;
  cv::distanceTransform(traversable, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  // Smallest distance to the blocked band along the cell path and along the waypoint polyline.
  const auto clearance = [&](const Path& path, bool polyline) {
    float d = std::numeric_limits<float>::infinity();
    if (!polyline) {
      for (const cv::Point& c : path.cells) d = std::min(d, dist.at<float>(c));
      return d;
    }
    for (std::size_t i = 1; i < path.waypoints_m.size(); ++i) {
      cv::LineIterator it(*g.cell_at(path.waypoints_m[i - 1]), *g.cell_at(path.waypoints_m[i]), 8);
      for (int k = 0; k < it.count; ++k, ++it) d = std::min(d, dist.at<float>(it.pos()));
    }
    return d;
  };
  const Eigen::Vector2d start = center(g, 10, 22), goal = center(g, 90, 22);
  PlannerParams plain;
  PlannerParams kept;
  kept.clearance_m = 0.3;
  kept.clearance_cost = 2.0;
  GridPlanner a(plain), b(kept);
  const PlanResult ra = a.plan(g, start, goal), rb = b.plan(g, start, goal);
  REQUIRE(ra.status == PlanStatus::Ok);
  REQUIRE(rb.status == PlanStatus::Ok);
  // Without clearance the path touches the band (distance 1 cell); with it, it keeps more
  // than 4 cells (0.2 m) away, the shortcuts too, for a path at most 10 % longer.
  CHECK(clearance(ra.path, false) <= 1.5f);
  CHECK(clearance(rb.path, false) > 4.0f);
  CHECK(clearance(rb.path, true) >= clearance(rb.path, false) - 1.0f);
  CHECK(rb.path.length_m <= 1.1 * ra.path.length_m);
  // cost_from(0) is the path's own cost; blocked cells make it infinite.
  CHECK(b.cost_from(g, rb.path, 0) == Approx(rb.path.cost).epsilon(1e-4));
  CHECK(b.cost_from(g, rb.path, rb.path.cells.size() / 2) < rb.path.cost);
  cv::Mat occ2 = occ.clone();
  const cv::Point mid = rb.path.cells[rb.path.cells.size() / 2];
  occ2.at<uint8_t>(mid) = 1;
  const PlanningGrid g2 = known_grid(occ2, 0.2);
  b.plan(g2, start, goal);
  CHECK(std::isinf(b.cost_from(g2, rb.path, 0)));
}

TEST_CASE("a replan keeps the current path unless the new one is clearly cheaper", "[planning]") {
  // A wall with one gap near the bottom: the path detours through it. A map change on the
  // path (a cell of it turns from free to unknown, same cost) triggers a replan after
  // replan_period_s that finds an equal path: kept. Opening a gap on the direct line (and a
  // change on the path) gives a much cheaper plan: taken.
  cv::Mat occ = empty_mask(60, 100);
  cv::rectangle(occ, cv::Point(50, 8), cv::Point(51, 59), cv::Scalar(1), cv::FILLED);
  cv::Mat known(occ.size(), CV_8UC1, cv::Scalar(1));
  const auto grid = [&] { return PlanningGrid::from_masks(occ, known, kRes, {0, 0}, 0.1); };
  PlanningGrid g = grid();
  GoalNavigatorParams params;
  params.planner.unknown_cost = 1.0;  // the drive's: unknown costs as much as free
  params.replan_min_gain = 0.1;
  GoalNavigator nav(params);
  nav.set_goal(center(g, 90, 50));
  const Pose2D pose{center(g, 10, 50).x(), center(g, 10, 50).y(), 0.0};
  nav.step(g, pose, clear_ahead(0), 0);
  const Path first = nav.path();
  REQUIRE(!first.empty());
  const cv::Point on_path = first.cells[first.cells.size() / 3];
  known.at<uint8_t>(on_path) = 0;
  g = grid();
  nav.step(g, pose, clear_ahead(3000000000), 3000000000);
  CHECK(nav.replans() == 1);
  CHECK(nav.kept_paths() == 1);
  CHECK(nav.path().cells == first.cells);
  // The same with replan_min_gain 0: the new (equal) plan is taken.
  params.replan_min_gain = 0.0;
  GoalNavigator eager(params);
  eager.set_goal(center(g, 90, 50));
  known.at<uint8_t>(on_path) = 1;
  g = grid();
  eager.step(g, pose, clear_ahead(0), 0);
  known.at<uint8_t>(on_path) = 0;
  g = grid();
  eager.step(g, pose, clear_ahead(3000000000), 3000000000);
  CHECK(eager.replans() == 1);
  CHECK(eager.kept_paths() == 0);
  // A gap on the direct line: much cheaper, taken.
  cv::rectangle(occ, cv::Point(50, 45), cv::Point(51, 55), cv::Scalar(0), cv::FILLED);
  known.at<uint8_t>(first.cells[first.cells.size() / 4]) = 0;
  g = grid();
  nav.step(g, pose, clear_ahead(6000000000), 6000000000);
  CHECK(nav.replans() == 2);
  CHECK(nav.kept_paths() == 1);
  CHECK(nav.path().length_m < 0.8 * first.length_m);
}

TEST_CASE(
    "after a reactive turn the rover drives on along the new heading before the path "
    "turns it back",
    "[planning]") {
  // Straight path east; the reactive layer turns the rover 40 deg left (a blob on the right),
  // then says Forward. The path would turn it back right at once; the escape drives on
  // escape_distance_m (0.25 m) first, then the path turns it back.
  const cv::Mat occ = empty_mask(40, 120);
  const PlanningGrid g = known_grid(occ, 0.1);
  for (const double escape_m : {0.25, 0.0}) {
    GoalNavigatorParams params;
    params.escape_distance_m = escape_m;
    GoalNavigator nav(params);
    nav.set_goal(center(g, 110, 20));
    Pose2D pose{center(g, 10, 20).x(), center(g, 10, 20).y(), 0.0};
    int64_t t = 0;
    CHECK(nav.step(g, pose, clear_ahead(t), t).decision.action == Action::Forward);
    Decision turn = clear_ahead(t);
    turn.action = Action::TurnLeft;
    turn.reason = Reason::BlobRight;
    for (int k = 0; k < 3; ++k) {
      t += 100000000;
      pose.theta_rad += deg_to_rad(40.0 / 3);
      CHECK(nav.step(g, pose, turn, t).source == CommandSource::Reactive);
    }
    // Forward from the reactive layer: 2 cm per frame along the 40 deg heading.
    int forward_frames = 0;
    NavCommand c;
    for (int k = 0; k < 30; ++k) {
      t += 100000000;
      c = nav.step(g, pose, clear_ahead(t), t);
      if (c.decision.action != Action::Forward) break;
      ++forward_frames;
      pose.x_m += 0.02 * std::cos(pose.theta_rad);
      pose.y_m += 0.02 * std::sin(pose.theta_rad);
    }
    CHECK(c.decision.action == Action::TurnRight);
    CHECK(c.source == CommandSource::Path);
    if (escape_m > 0.0) {
      CHECK(forward_frames == 13);  // 0.26 m >= 0.25 m
      CHECK(nav.escapes() == 1);
    } else {
      CHECK(forward_frames == 0);
      CHECK(nav.escapes() == 0);
    }
  }
  // A look turn (BlindScan) avoids nothing: the path turns the rover back at once.
  GoalNavigatorParams params;
  params.escape_distance_m = 0.25;
  GoalNavigator nav(params);
  nav.set_goal(center(g, 110, 20));
  Pose2D pose{center(g, 10, 20).x(), center(g, 10, 20).y(), 0.0};
  nav.step(g, pose, clear_ahead(0), 0);
  Decision look = clear_ahead(100000000);
  look.action = Action::TurnLeft;
  look.reason = Reason::BlindScan;
  pose.theta_rad = deg_to_rad(40.0);
  nav.step(g, pose, look, 100000000);
  const NavCommand c = nav.step(g, pose, clear_ahead(200000000), 200000000);
  CHECK(c.decision.action == Action::TurnRight);
  CHECK(c.source == CommandSource::Path);
  CHECK(nav.escapes() == 0);
}

TEST_CASE(
    "near the goal a sonar or memory turn away from a wall beyond it does not stop the final "
    "approach, but stops, blob turns and an obstacle on the way do",
    "[planning]") {
  // A 3 x 2 m room at 5 cm, a wall from x = 2.75 m, inflated by 0.22 m (blocked from
  // x = 2.55 m); the goal 0.275 m from the wall's face, the rover 0.6 m west of it facing it.
  cv::Mat occ = empty_mask(40, 60);
  cv::rectangle(occ, cv::Point(55, 0), cv::Point(59, 39), cv::Scalar(1), cv::FILLED);
  const PlanningGrid g = known_grid(occ, 0.22);
  const Eigen::Vector2d goal = center(g, 49, 20);
  REQUIRE(g.traversable({49, 20}));
  Decision avoid = clear_ahead();
  avoid.action = Action::TurnRight;
  avoid.reason = Reason::SonarAvoid;
  avoid.sensor = Sensor::SonarCentre;
  avoid.sensor_value_mm = 420;
  avoid.left_unknown = avoid.right_unknown = true;
  const auto drive = [&](double final_approach_m, const Decision& reactive, const cv::Mat& o,
                         int* frames) {
    GoalNavigatorParams params;
    params.final_approach_m = final_approach_m;
    GoalNavigator nav(params);
    nav.set_goal(goal);
    const PlanningGrid grid = known_grid(o, 0.22);
    Pose2D pose{center(g, 37, 20).x(), center(g, 37, 20).y(), 0.0};
    int64_t t = 0;
    nav.step(grid, pose, clear_ahead(t), t);  // the plan
    NavCommand c;
    *frames = 0;
    for (int k = 0; k < 40 && nav.status() != NavStatus::Reached; ++k) {
      t += 100000000;
      Decision r = reactive;
      r.stamp_ns = t;
      c = nav.step(grid, pose, r, t);
      if (c.decision.action != Action::Forward) break;
      ++*frames;
      pose.x_m += 0.02;  // 2 cm per frame, east
    }
    return std::make_pair(c, nav);
  };
  int frames = 0;
  {
    auto [c, nav] = drive(0.8, avoid, occ, &frames);
    CHECK(nav.status() == NavStatus::Reached);
    CHECK(frames >= 15);  // 0.3 m: from 0.6 m to 0.3 m of the goal
    CHECK(frames <= 16);
    CHECK(nav.final_approach_frames() == frames);
  }
  {
    // Off: the reactive turn wins at once.
    auto [c, nav] = drive(0.0, avoid, occ, &frames);
    CHECK(frames == 0);
    CHECK(c.source == CommandSource::Reactive);
    CHECK(c.decision.action == Action::TurnRight);
    CHECK(nav.final_approach_frames() == 0);
  }
  {
    // A remembered-echo turn (Turn90) is treated the same way.
    Decision memory = avoid;
    memory.action = Action::Turn90Left;
    memory.reason = Reason::MemoryBlocked;
    auto [c, nav] = drive(0.8, memory, occ, &frames);
    CHECK(nav.status() == NavStatus::Reached);
  }
  for (const Reason reason : {Reason::BlobLeft, Reason::SonarStop, Reason::Escape}) {
    Decision other = avoid;
    other.reason = reason;
    if (reason == Reason::SonarStop) other.action = Action::Stop;
    auto [c, nav] = drive(0.8, other, occ, &frames);
    CHECK(frames == 0);
    CHECK(c.source == CommandSource::Reactive);
    CHECK(c.decision.action == other.action);
  }
  {
    // A box on the straight line to the goal (inflated across it): the reactive turn wins.
    cv::Mat boxed = occ.clone();
    cv::rectangle(boxed, cv::Point(42, 12), cv::Point(43, 19), cv::Scalar(1), cv::FILLED);
    auto [c, nav] = drive(0.8, avoid, boxed, &frames);
    CHECK(frames == 0);
    CHECK(c.source == CommandSource::Reactive);
  }
}

TEST_CASE("planning params reject bad values with the field's name", "[planning]") {
  PlannerParams p;
  p.unknown_cost = 0.5;
  CHECK_THROWS_WITH(GridPlanner(p), Catch::Contains("unknown_cost"));
  PlanningMapParams m;
  m.robot_radius_m = 0.0;
  CHECK_THROWS_WITH(PlanningMap(m), Catch::Contains("robot_radius_m"));
  FollowerParams f;
  f.lookahead_m = -1.0;
  CHECK_THROWS_WITH(PathFollower(f), Catch::Contains("lookahead_m"));
  PlannerParams c;
  c.clearance_m = -0.1;
  CHECK_THROWS_WITH(GridPlanner(c), Catch::Contains("clearance_m"));
  GoalNavigatorParams n;
  n.replan_min_gain = 1.0;
  CHECK_THROWS_WITH(GoalNavigator(n), Catch::Contains("replan_min_gain"));
  n = GoalNavigatorParams{};
  n.escape_distance_m = -1.0;
  CHECK_THROWS_WITH(GoalNavigator(n), Catch::Contains("escape_distance_m"));
  n = GoalNavigatorParams{};
  n.final_approach_m = -0.1;
  CHECK_THROWS_WITH(GoalNavigator(n), Catch::Contains("final_approach_m"));
  TopologyParams t;
  t.room_radius_m = 0.0;
  CHECK_THROWS_WITH(build_topology(empty_mask(3, 3), kRes, {0, 0}, t),
                    Catch::Contains("room_radius_m"));
}
