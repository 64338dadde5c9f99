// Unreachable goals: wall evidence from distinct viewpoints (PlanningMap::wall_evidence) and the
// goal navigator's proof on the confirmed walls (GoalNavigator::step with the map).
#include <catch2/catch.hpp>

#include <opencv2/core.hpp>

#include <cmath>
#include <vector>

#include "svnav/planning.hpp"

using namespace svnav;

namespace {

// Stereo-like obstacle points along a segment: one every centimetre, 0.1 m above the floor
// (five per 5 cm cell, above PointLayerParams::min_points).
void add_wall(std::vector<Eigen::Vector3f>& pts, Eigen::Vector2d a, Eigen::Vector2d b,
              float z = 0.1f) {
  const int n = static_cast<int>(std::ceil((b - a).norm() / 0.01));
  for (int i = 0; i <= n; ++i) {
    const Eigen::Vector2d p = a + (b - a) * (static_cast<double>(i) / n);
    pts.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), z);
  }
}

// One sensor frame from `pose`: no sonar echo (the pose becomes the viewpoint), then the points.
void see(PlanningMap& map, const Pose2D& pose, const std::vector<Eigen::Vector3f>& pts) {
  map.update_sonar(pose, {0.0, 0.0, 0.0});
  map.update_points(pts);
}

// The closed room [0.025, 2.425]^2 (walls mid-cell on the 5 cm lattice).
std::vector<Eigen::Vector3f> room_walls() {
  std::vector<Eigen::Vector3f> pts;
  const double lo = 0.025, hi = 2.425;
  add_wall(pts, {lo, lo}, {hi, lo});
  add_wall(pts, {hi, lo}, {hi, hi});
  add_wall(pts, {hi, hi}, {lo, hi});
  add_wall(pts, {lo, hi}, {lo, lo});
  return pts;
}

// Three viewpoints at the room's centre (turned 20 deg apart).
void see_from_centre(PlanningMap& map, const std::vector<Eigen::Vector3f>& pts) {
  for (int k = 0; k < 3; ++k) see(map, {1.2, 1.2, deg_to_rad(20.0 * k)}, pts);
}

Decision clear_ahead(int64_t stamp_ns) {
  Decision d;
  d.action = Action::Forward;
  d.stamp_ns = stamp_ns;
  return d;
}

cv::Point cell(const PlanningMap& map, double x, double y) {
  return *map.grid().cell_at({x, y});
}

}  // namespace

TEST_CASE("wall evidence needs distinct viewpoints and survives clearing", "[planning]") {
  PlanningMap map;
  map.require_region({-1.0, -1.0}, {3.0, 3.0});
  std::vector<Eigen::Vector3f> blob;
  add_wall(blob, {1.005, 0.505}, {1.045, 0.505});
  // Ten frames of the same spurious obstacle from one place: an obstacle of the grid, one
  // viewpoint of evidence.
  for (int i = 0; i < 10; ++i) see(map, {0.5, 0.5, 0.0}, blob);
  const cv::Point c = cell(map, 1.025, 0.525);
  CHECK(map.grid().cells.at<uint8_t>(c) == PlanningGrid::kOccupied);
  CHECK(map.wall_evidence().at<uint8_t>(c) == 1);
  CHECK_FALSE(map.confirmed(c));
  // Turning less than viewpoint_turn_deg and moving less than viewpoint_spacing_m: still one.
  see(map, {0.55, 0.5, deg_to_rad(10.0)}, blob);
  CHECK(map.wall_evidence().at<uint8_t>(c) == 1);
  // Two more viewpoints: confirmed.
  see(map, {0.5, 0.65, 0.0}, blob);
  see(map, {0.5, 0.8, 0.0}, blob);
  CHECK(map.wall_evidence().at<uint8_t>(c) == 3);
  CHECK(map.confirmed(c));
  // Floor points over the cell clear it from the grid (the point layer's misses), not the
  // evidence: a floor point or a no-echo reading does not erase a confirmed wall.
  std::vector<Eigen::Vector3f> floor;
  add_wall(floor, {1.005, 0.505}, {1.045, 0.505}, 0.0f);
  for (int i = 0; i < 40; ++i) see(map, {0.5, 0.8, 0.0}, floor);
  CHECK(map.grid().cells.at<uint8_t>(c) != PlanningGrid::kOccupied);
  CHECK(map.confirmed(c));
  // The rover's own footprint: nothing can be where the rover stands.
  map.update_sonar({1.02, 0.52, 0.0}, {0.0, 0.0, 0.0});
  CHECK(map.wall_evidence().at<uint8_t>(c) == 0);
  CHECK_FALSE(map.confirmed(c));
}

TEST_CASE("a sonar echo adds evidence on its arc, a far echo adds none", "[planning]") {
  // A wall across x = 1.5 m straight ahead of the centre sensor (mount x 0.15 m), echoed from
  // three poses 0.12 m apart: confirmed cells, all at the wall.
  PlanningMap map;
  map.require_region({-1.0, -1.0}, {3.0, 3.0});
  for (int k = 0; k < 3; ++k) {
    const Pose2D pose{0.6 + 0.12 * k, 0.65, 0.0};
    map.update_sonar(pose, {0.0, 1.5 - (pose.x_m + 0.15), 0.0});
  }
  cv::Mat confirmed;
  cv::compare(map.wall_evidence(), map.params().confirm_viewpoints, confirmed, cv::CMP_GE);
  std::vector<cv::Point> cells;
  cv::findNonZero(confirmed, cells);
  CHECK_FALSE(cells.empty());
  // On the arc (cells at 1.475 and 1.525) or a cell beside it (the evidence is one cell wide).
  for (const cv::Point& c : cells) CHECK(std::abs(map.grid().cell_center(c).x() - 1.5) < 0.11);
  // Echoes at 2.5 m (an arc 0.66 m wide) add nothing, however often.
  PlanningMap far_map;
  far_map.require_region({-1.0, -1.0}, {4.0, 3.0});
  for (int k = 0; k < 5; ++k) far_map.update_sonar({0.5, 0.5 + 0.15 * k, 0.0}, {0.0, 2.5, 0.0});
  CHECK(cv::countNonZero(far_map.wall_evidence()) == 0);
}

TEST_CASE(
    "a goal outside a closed room is proven unreachable though the map lost a strip of "
    "its wall",
    "[planning]") {
  PlanningMap map;
  const Eigen::Vector2d goal(4.0, 1.2);
  map.require_region({-1.0, -1.0}, {5.0, 3.4});
  see_from_centre(map, room_walls());
  // Floor points wipe a 0.6 m strip of the east wall from the grid (as glancing stereo views of
  // a wall's foot do): the planning grid has a way out.
  std::vector<Eigen::Vector3f> floor;
  for (int i = 0; i < 12; ++i) {  // cell centres y 0.925 .. 1.475, x 2.275 .. 2.525
    const double y = 0.925 + 0.05 * i;
    add_wall(floor, {2.275, y}, {2.525, y}, 0.0f);
  }
  for (int i = 0; i < 40; ++i) see(map, {1.2, 1.2, deg_to_rad(40.0)}, floor);
  GridPlanner planner;
  REQUIRE(planner.plan(map.grid(), {1.2, 1.2}, goal, 0.15).status == PlanStatus::Ok);

  // On the grid alone the navigator keeps its (wrong) way out.
  GoalNavigator grid_only;
  grid_only.set_goal(goal);
  const Pose2D pose{1.2, 1.2, 0.0};
  for (int k = 0; k <= 100; ++k)
    grid_only.step(map.grid(), pose, clear_ahead(k * 100000000ll), k * 100000000ll);
  CHECK(grid_only.status() != NavStatus::Unreachable);

  // With the map, the confirmed walls prove it within proof_period_s.
  GoalNavigator nav;
  nav.set_goal(goal);
  int k = 0;
  for (; k <= 100 && nav.status() != NavStatus::Unreachable; ++k)
    nav.step(map, pose, clear_ahead(k * 100000000ll), k * 100000000ll);
  CHECK(nav.status() == NavStatus::Unreachable);
  CHECK(nav.plan_status() == PlanStatus::NoPath);
  CHECK(nav.proven_by_confirmed_walls());
  CHECK(k * 0.1 <= GoalNavigatorParams{}.proof_period_s + 0.2);
}

TEST_CASE("a goal inside a confirmed obstacle is unreachable at once", "[planning]") {
  PlanningMap map;
  map.require_region({-1.0, -1.0}, {3.4, 3.4});
  see_from_centre(map, room_walls());
  GoalNavigator nav;
  nav.set_goal({2.425, 1.2});  // in the east wall
  nav.step(map, {1.2, 1.2, 0.0}, clear_ahead(0), 0);
  CHECK(nav.status() == NavStatus::Unreachable);
  CHECK(nav.plan_status() == PlanStatus::GoalBlocked);
  CHECK(nav.proven_by_confirmed_walls());
}

TEST_CASE("an obstacle seen from one viewpoint does not prove a goal unreachable", "[planning]") {
  // The closed room, and a false wall across it seen many times from one place: the planning
  // grid has no path, the confirmed walls have one.
  PlanningMap map;
  map.require_region({-1.0, -1.0}, {3.4, 3.4});
  see_from_centre(map, room_walls());
  std::vector<Eigen::Vector3f> across;
  add_wall(across, {1.525, 0.025}, {1.525, 2.425});
  for (int i = 0; i < 10; ++i) see(map, {1.2, 1.2, 0.0}, across);
  const Eigen::Vector2d goal(2.0, 1.2);
  GridPlanner planner;
  REQUIRE(planner.plan(map.grid(), {0.6, 1.2}, goal, 0.15).status == PlanStatus::NoPath);

  GoalNavigator legacy;  // the grid alone: the false wall "proves" it
  legacy.set_goal(goal);
  legacy.step(map.grid(), {0.6, 1.2, 0.0}, clear_ahead(0), 0);
  CHECK(legacy.status() == NavStatus::Unreachable);

  const Pose2D pose{0.6, 1.2, 0.0};
  GoalNavigatorParams follow_params;
  follow_params.follow_confirmed_plan = true;
  GoalNavigator follow(follow_params);  // follows the plan on the confirmed walls instead
  follow.set_goal(goal);
  GoalNavigator nav;  // default: looks again (recoveries)
  nav.set_goal(goal);
  for (int k = 0; k <= 50; ++k) {
    const int64_t t = k * 100000000ll;
    const NavCommand c = nav.step(map, pose, clear_ahead(t), t);
    const NavCommand f = follow.step(map, pose, clear_ahead(t), t);
    REQUIRE(nav.status() != NavStatus::Unreachable);
    REQUIRE(follow.status() != NavStatus::Unreachable);
    if (k == 0) {
      CHECK(c.source == CommandSource::Recovery);
      CHECK(f.source == CommandSource::Path);
    }
  }
  CHECK(nav.recoveries().total() >= 1);
  CHECK(follow.following_confirmed_plan());
  CHECK_FALSE(follow.path().empty());

  // Seen from two more viewpoints, the wall is confirmed: unreachable within proof_period_s
  // (during the recovery) or at the next replan.
  see(map, {1.2, 0.9, 0.0}, across);
  see(map, {1.2, 1.5, 0.0}, across);
  for (int k = 51; k <= 100; ++k) {
    const int64_t t = k * 100000000ll;
    if (nav.status() != NavStatus::Unreachable) nav.step(map, pose, clear_ahead(t), t);
    if (follow.status() != NavStatus::Unreachable) follow.step(map, pose, clear_ahead(t), t);
  }
  CHECK(nav.status() == NavStatus::Unreachable);
  CHECK(nav.plan_status() == PlanStatus::NoPath);
  CHECK(follow.status() == NavStatus::Unreachable);
  CHECK(follow.plan_status() == PlanStatus::NoPath);
}
