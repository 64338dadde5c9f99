#include <catch2/catch.hpp>

#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

#include "room_sim.hpp"
#include "svnav/error.hpp"
#include "svnav/map2d.hpp"

using namespace svnav;
using namespace svnav::test;
namespace fs = std::filesystem;

namespace {

// One sonar straight ahead at the robot origin: cone geometry in plain robot coordinates.
OccupancyGridParams single_sonar() {
  OccupancyGridParams p;
  p.mounts = {{0.0, 0.0, 0.0}};
  return p;
}

int16_t log_odds_at(const OccupancyGrid& g, const Eigen::Vector2d& p) {
  const auto cell = g.cell_at(p);
  REQUIRE(cell.has_value());
  return g.log_odds().at<int16_t>(cell->y, cell->x);
}

bool observed_at(const OccupancyGrid& g, const Eigen::Vector2d& p) {
  const auto cell = g.cell_at(p);
  return cell && g.observed().at<uint8_t>(cell->y, cell->x) != 0;
}

Eigen::Vector2d polar(double r, double deg) {
  return {r * std::cos(deg_to_rad(deg)), r * std::sin(deg_to_rad(deg))};
}

std::string fresh_dir(const std::string& name) {
  const fs::path p = fs::path(SVNAV_BINARY_DIR) / "tests" / "map2d" / "tmp" / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

}  // namespace

TEST_CASE("cone geometry: cells inside the 15 degree beam are updated, outside are not",
          "[map2d]") {
  OccupancyGrid g(single_sonar());
  // Robot at a sub-cell position: the cone starts at the exact sensor position.
  const Pose2D pose{0.013, -0.021, 0.0};
  g.integrate(pose, 0, 2.0);
  const Eigen::Vector2d s(pose.x_m, pose.y_m);
  // Classify every cell by its centre: free inside the sector before the arc, occupied on the
  // arc (2.0 m +- half a cell), untouched elsewhere.
  int free = 0, arc = 0, outside = 0;
  for (int row = 0; row < g.rows(); ++row) {
    for (int col = 0; col < g.cols(); ++col) {
      const Eigen::Vector2d d = g.cell_center(row, col) - s;
      const bool in_beam = d.x() > 0 && std::abs(std::atan2(d.y(), d.x())) <= deg_to_rad(7.5);
      const int16_t l = g.log_odds().at<int16_t>(row, col);
      const bool seen = g.observed().at<uint8_t>(row, col) != 0;
      INFO("cell centre " << d.transpose() << " from the sensor");
      if (in_beam && d.norm() < 1.975 - 1e-9) {
        CHECK(l < 0);
        ++free;
      } else if (in_beam && d.norm() > 1.975 + 1e-9 && d.norm() < 2.025 - 1e-9) {
        CHECK(l > 0);
        ++arc;
      } else if (!in_beam || d.norm() > 2.025 + 1e-9) {
        CHECK_FALSE(seen);
        ++outside;
      }
    }
  }
  // The counts match the sector's area and arc length.
  const double free_area = 0.5 * deg_to_rad(15.0) * 1.975 * 1.975 / (0.05 * 0.05);
  CHECK(free == Approx(free_area).epsilon(0.05));
  CHECK(arc == Approx(deg_to_rad(15.0) * 2.0 / 0.05).epsilon(0.25));
  CHECK(outside > 0);
}

TEST_CASE("cone follows the mount and the robot heading", "[map2d]") {
  OccupancyGridParams p;
  p.mounts = {{0.2, 0.1, deg_to_rad(30.0)}};
  OccupancyGrid g(p);
  const Pose2D pose{1.0, 2.0, deg_to_rad(90.0)};
  g.integrate(pose, 0, 1.0);
  // Sensor at robot (0.2, 0.1) -> world (1.0 - 0.1, 2.0 + 0.2), axis at 120 degrees.
  const Eigen::Vector2d s(0.9, 2.2);
  CHECK(log_odds_at(g, s + polar(0.6, 120.0)) < 0);
  int max_near_echo = -1;
  for (int dr = -1; dr <= 1; ++dr)
    for (int dc = -1; dc <= 1; ++dc) {
      const cv::Point c = *g.cell_at(s + polar(1.0, 120.0)) + cv::Point(dc, dr);
      max_near_echo = std::max<int>(max_near_echo, g.log_odds().at<int16_t>(c));
    }
  CHECK(max_near_echo > 0);
  CHECK_FALSE(observed_at(g, s + polar(0.6, 90.0)));
  CHECK_FALSE(observed_at(g, s + polar(0.6, 150.0)));
}

TEST_CASE("free and occupied updates accumulate and saturate at the clamps", "[map2d]") {
  OccupancyGridParams p = single_sonar();
  p.sonar.hit_full_range_m = 2.0;  // full hits at 1.5 m
  OccupancyGrid g(p);
  const SonarModelParams& m = g.params().sonar;
  // Sensor on a cell centre: cell centres lie at exact multiples of 5 cm along the axis.
  const Pose2D pose{0.025, 0.025, 0.0};
  const Eigen::Vector2d free_cell(1.025, 0.025), arc_cell(1.525, 0.025);
  g.integrate(pose, 0, 1.5);
  CHECK(log_odds_at(g, free_cell) == std::lround(m.log_odds_miss * 1000));
  CHECK(log_odds_at(g, arc_cell) == std::lround(m.log_odds_hit * 1000));
  CHECK(g.probability(g.cell_at(arc_cell)->y, g.cell_at(arc_cell)->x) ==
        Approx(1.0 - 1.0 / (1.0 + std::exp(0.85))));
  for (int i = 0; i < 20; ++i) g.integrate(pose, 0, 1.5);
  CHECK(log_odds_at(g, free_cell) == std::lround(m.log_odds_min * 1000));
  CHECK(log_odds_at(g, arc_cell) == std::lround(m.log_odds_max * 1000));
  // The obstacle moves away: the old arc is now in free space and comes down again.
  for (int i = 0; i < 3; ++i) g.integrate(pose, 0, 2.5);
  CHECK(log_odds_at(g, arc_cell) == std::lround((m.log_odds_max + 3 * m.log_odds_miss) * 1000));
  CHECK(g.readings() == 24);
}

TEST_CASE("hits fall off with the bearing off the axis and with range", "[map2d]") {
  for (double range : {0.4, 1.6}) {
    OccupancyGrid g(single_sonar());
    const SonarModelParams& m = g.params().sonar;
    const Pose2D pose{0.025, 0.025, 0.0};
    g.integrate(pose, 0, range);
    const double full = 850.0 * std::min(1.0, m.hit_full_range_m / range);
    CHECK(log_odds_at(g, {0.025 + range, 0.025}) == std::lround(full));  // on the axis
    int arc = 0, off_axis = 0;
    for (int row = 0; row < g.rows(); ++row) {
      for (int col = 0; col < g.cols(); ++col) {
        const int16_t l = g.log_odds().at<int16_t>(row, col);
        if (l <= 0) continue;
        const Eigen::Vector2d d = g.cell_center(row, col) - Eigen::Vector2d(pose.x_m, pose.y_m);
        const double t = d.y() / (d.x() * std::tan(deg_to_rad(7.5)));
        INFO("range " << range << " cell " << d.transpose());
        CHECK(std::abs(l - full * (1.0 - (1.0 - m.hit_edge_weight) * t * t)) <= 1.0);
        ++arc;
        off_axis += std::abs(t) > 0.5 ? 1 : 0;
      }
    }
    CHECK(arc >= 1);
    if (range > 1.0) CHECK(off_axis >= 2);
  }
}

TEST_CASE("an echo's arc evidence goes to the arc cells not already free", "[map2d]") {
  OccupancyGrid fresh(single_sonar()), g(single_sonar());
  // Three readings at +10 deg with echoes at 3 m make the arc's left part confidently free.
  for (int i = 0; i < 3; ++i) g.integrate({0.0, 0.0, deg_to_rad(10.0)}, 0, 3.0);
  const Eigen::Vector2d on_axis = polar(1.0, -4.0), left = polar(1.0, 6.0);
  REQUIRE(log_odds_at(g, left) == -1200);
  REQUIRE(log_odds_at(g, on_axis) == 0);
  fresh.integrate({}, 0, 1.0);
  g.integrate({}, 0, 1.0);
  const int base_axis = log_odds_at(fresh, on_axis), base_left = log_odds_at(fresh, left);
  REQUIRE(base_axis > 0);
  // The still-open cells get more than on a fresh grid (at most 3 times), the free ones a third.
  CHECK(log_odds_at(g, on_axis) > base_axis);
  CHECK(log_odds_at(g, on_axis) <= 3 * base_axis + 1);
  CHECK(std::abs(log_odds_at(g, left) - (-1200 + base_left / 3.0)) <= 1.0);
  // hit_concentration_max = 1 turns it off.
  OccupancyGridParams off = single_sonar();
  off.sonar.hit_concentration_max = 1.0;
  OccupancyGrid plain(off);
  for (int i = 0; i < 3; ++i) plain.integrate({0.0, 0.0, deg_to_rad(10.0)}, 0, 3.0);
  plain.integrate({}, 0, 1.0);
  CHECK(log_odds_at(plain, on_axis) == base_axis);
  CHECK(log_odds_at(plain, left) == -1200 + base_left);
}

TEST_CASE("a surface the point layer holds blocks the cone: no clearing through or behind it",
          "[map2d]") {
  // A stereo-seen face 1 m ahead covering the beam's left half (bearings +1..+9 deg); the echo
  // comes from 2 m (the face is glancing, so its part of the beam went elsewhere).
  std::vector<Eigen::Vector3f> face;
  for (double deg = 1.0; deg <= 9.0; deg += 0.5) {
    const Eigen::Vector2d p = polar(1.0, deg);
    for (int i = 0; i < 5; ++i) face.emplace_back(p.x(), p.y(), 0.10f + 0.01f * i);
  }
  auto run = [&](double occluder_log_odds) {
    OccupancyGridParams params = single_sonar();
    params.sonar.occluder_log_odds = occluder_log_odds;
    OccupancyGrid g(params);
    for (int i = 0; i < 3; ++i) g.integrate_points(face);  // point layer +3.0
    for (int i = 0; i < 4; ++i) g.integrate({}, 0, 2.0);
    return g;
  };
  const OccupancyGrid blocked = run(2.0), open = run(0.0);
  const int miss = static_cast<int>(std::lround(blocked.params().sonar.log_odds_miss * 1000));
  const Eigen::Vector2d before = polar(0.6, 5.0), face_cell = polar(1.0, 5.0);
  const Eigen::Vector2d behind = polar(1.5, 5.0), beside = polar(1.5, -4.0);
  const Eigen::Vector2d arc_behind = polar(2.0, 5.0), arc_beside = polar(2.0, -4.0);
  // In front of the face and in the unblocked half the cone clears as before.
  CHECK(log_odds_at(blocked, before) == 4 * miss);
  CHECK(log_odds_at(blocked, beside) == 4 * miss);
  CHECK(log_odds_at(blocked, arc_beside) > 0);
  // The face and its shadow are untouched: not cleared, no arc, not even marked observed.
  CHECK(log_odds_at(blocked, face_cell) == 0);
  CHECK(log_odds_at(blocked, behind) == 0);
  CHECK_FALSE(observed_at(blocked, behind));
  CHECK(log_odds_at(blocked, arc_behind) == 0);
  // occluder_log_odds = 0 turns it off: the cone clears the face and what lies behind it.
  CHECK(log_odds_at(open, face_cell) == 4 * miss);
  CHECK(log_odds_at(open, behind) == 4 * miss);
  CHECK(log_odds_at(open, arc_behind) > 0);
  // A weaker point-layer cell (one frame, +1.0) does not block.
  OccupancyGrid weak(single_sonar());
  weak.integrate_points(face);
  weak.integrate({}, 0, 2.0);
  CHECK(log_odds_at(weak, behind) == miss);
}

TEST_CASE("max-range and no-echo readings clear only", "[map2d]") {
  OccupancyGridParams full_clear = single_sonar();
  full_clear.sonar.no_echo_clear_range_m = 4.0;
  for (double no_echo : {0.0, -1.0, 4.0, 7.5, std::nan("")}) {
    INFO("reading " << no_echo);
    OccupancyGrid g(full_clear);
    g.integrate({}, 0, no_echo);
    double max_log_odds, min_log_odds;
    cv::minMaxLoc(g.log_odds(), &min_log_odds, &max_log_odds);
    CHECK(max_log_odds <= 0.0);  // nothing marked occupied
    CHECK(min_log_odds < 0.0);
    CHECK(log_odds_at(g, {3.9, 0.0}) < 0);  // cleared to the no-echo range
    CHECK_FALSE(observed_at(g, {4.1, 0.0}));
  }
  // By default a lost echo clears only the first 0.3 m (glancing walls return no echo).
  OccupancyGrid g(single_sonar());
  g.integrate({}, 0, 0.0);
  CHECK(log_odds_at(g, {0.25, 0.0}) < 0);
  CHECK_FALSE(observed_at(g, {0.35, 0.0}));
  // An echo below min_range counts as one at min_range: the first cell is hit, not cleared.
  OccupancyGrid near(single_sonar());
  near.integrate({0.0, 0.025, 0.0}, 0, 0.005);
  CHECK(log_odds_at(near, {0.02, 0.03}) > 0);
  // The sensor exactly on a cell centre: the apex cell is never made free by a tiny echo.
  near.integrate({1.025, 1.025, 0.0}, 0, 0.04);
  CHECK(log_odds_at(near, {1.025, 1.025}) >= 0);
  CHECK(log_odds_at(near, {1.075, 1.025}) == 850);
}

TEST_CASE("the point layer: obstacle points hit, floor-only cells are freed, once per frame",
          "[map2d]") {
  // The sonar reading below passes the obstacle cell: no blocking here (tested on its own).
  OccupancyGridParams params = single_sonar();
  params.sonar.occluder_log_odds = 0.0;
  OccupancyGrid g(params);
  const PointLayerParams& m = g.params().points;
  std::vector<Eigen::Vector3f> frame;
  auto add = [&](float x, float y, float z, int n) {
    for (int i = 0; i < n; ++i) frame.emplace_back(x + 0.001f * i, y, z);
  };
  add(1.01f, 0.01f, 0.10f, 10);   // obstacle cell
  add(1.01f, 0.21f, 0.10f, 2);    // too few obstacle points ...
  add(1.01f, 0.21f, 0.0f, 10);    // ... with floor: not freed (the wall might be there)
  add(1.21f, 0.01f, 0.005f, 10);  // floor-only cell: freed
  add(1.41f, 0.01f, 0.50f, 10);   // above the robot: ignored
  add(1.61f, 0.01f, NAN, 10);     // not finite: ignored
  g.integrate_points(frame);
  auto at = [&](double x, double y) {
    const cv::Point c = *g.cell_at({x, y});
    return std::make_pair(g.point_log_odds().at<int16_t>(c.y, c.x),
                          g.point_observed().at<uint8_t>(c.y, c.x) != 0);
  };
  const int hit = static_cast<int>(std::lround(m.log_odds_hit * 1000));
  const int miss = static_cast<int>(std::lround(m.log_odds_miss * 1000));
  CHECK(at(1.01, 0.01) == std::make_pair(static_cast<int16_t>(hit), true));
  CHECK(at(1.01, 0.21) == std::make_pair(static_cast<int16_t>(0), false));
  CHECK(at(1.21, 0.01) == std::make_pair(static_cast<int16_t>(miss), true));
  CHECK(at(1.41, 0.01).second == false);
  CHECK(cv::countNonZero(g.log_odds()) == 0);  // the sonar layer is untouched
  // Ten points in one frame count once; repeated frames accumulate up to the clamp.
  for (int i = 0; i < 20; ++i) g.integrate_points(frame);
  CHECK(at(1.01, 0.01).first == static_cast<int16_t>(std::lround(m.log_odds_max * 1000)));
  CHECK(at(1.21, 0.01).first == static_cast<int16_t>(std::lround(m.log_odds_min * 1000)));
  // The fused log-odds are the sum of the layers.
  g.integrate({0.0, 0.0, 0.0}, 0, 1.225);  // echo at the floor-only cell: sonar says occupied
  cv::Mat fused;
  g.fused_log_odds(fused);
  const cv::Point c = *g.cell_at({1.21, 0.01});
  CHECK(fused.at<int32_t>(c.y, c.x) ==
        g.log_odds().at<int16_t>(c.y, c.x) + g.point_log_odds().at<int16_t>(c.y, c.x));
  CHECK(fused.at<int32_t>(c.y, c.x) < 0);  // the camera saw the floor 20 times
  // The map_server output: the sonar map has the echo's cell occupied, the fused map free, and
  // the obstacle cell only the point layer saw occupied.
  const std::string dir = fresh_dir("point_layer");
  MapServerParams sonar_params, fused_params;
  sonar_params.margin_cells = fused_params.margin_cells = -1;
  fused_params.fuse_point_layer = true;
  save_map_server(g, dir + "/sonar.yaml", sonar_params);
  save_map_server(g, dir + "/fused.yaml", fused_params);
  const cv::Mat sonar_pgm = cv::imread(dir + "/sonar.pgm", cv::IMREAD_UNCHANGED);
  const cv::Mat fused_pgm = cv::imread(dir + "/fused.pgm", cv::IMREAD_UNCHANGED);
  REQUIRE(sonar_pgm.size() == fused_pgm.size());
  REQUIRE(sonar_pgm.rows == g.rows());
  const cv::Point obstacle = *g.cell_at({1.01, 0.01});
  auto pixel = [&](const cv::Mat& pgm, const cv::Point& cell) {
    return pgm.at<uint8_t>(g.rows() - 1 - cell.y, cell.x);
  };
  CHECK(pixel(sonar_pgm, c) == 0);
  CHECK(pixel(fused_pgm, c) == 254);
  CHECK(pixel(sonar_pgm, obstacle) == 205);
  CHECK(pixel(fused_pgm, obstacle) == 0);
  // The fused render: the point layer's obstacle cell in the overlay colour, the echo's cell
  // that the camera saw as floor light; the sonar render has that cell dark.
  MapRenderParams render;
  render.margin_cells = -1;
  render.draw_scale_bar = false;
  const cv::Mat sonar_png = render_map(g, {}, render);
  render.fuse_point_layer = true;
  const cv::Mat fused_png = render_map(g, {}, render);
  auto colour = [&](const cv::Mat& png, const cv::Point& cell) {
    const int k = render.pixels_per_cell;
    return png.at<cv::Vec3b>((g.rows() - 1 - cell.y) * k + k / 2, cell.x * k + k / 2);
  };
  CHECK(colour(fused_png, obstacle) == render.overlay_colour);
  CHECK(colour(fused_png, c)[0] > 200);
  CHECK(colour(sonar_png, c)[0] < 100);
  // An empty frame or one without finite points changes nothing.
  const cv::Mat before = g.point_log_odds().clone();
  g.integrate_points({});
  g.integrate_points({Eigen::Vector3f(NAN, 0.f, 0.f)});
  CHECK(cv::countNonZero(before != g.point_log_odds()) == 0);
}

TEST_CASE("the grid grows to cover new readings and keeps what it had", "[map2d]") {
  OccupancyGridParams p = single_sonar();
  p.growth_margin_m = 0.5;
  OccupancyGrid g(p);
  CHECK(g.empty());
  g.integrate({}, 0, 1.0);
  const int16_t before = log_odds_at(g, {0.5, 0.0});
  const int cols_before = g.cols();
  g.integrate({-20.0, 7.0, kPi}, 0, 1.0);
  CHECK(g.cols() > cols_before);
  CHECK(log_odds_at(g, {0.5, 0.0}) == before);
  CHECK(log_odds_at(g, {-20.5, 7.0}) < 0);
  const double ox = g.origin_m().x() / 0.05, oy = g.origin_m().y() / 0.05;
  CHECK(std::abs(ox - std::round(ox)) < 1e-9);
  CHECK(std::abs(oy - std::round(oy)) < 1e-9);
  CHECK(g.origin_m().x() <= -21.5 + 1e-9);
  const cv::Rect b = g.observed_bounds();
  CHECK(b.area() > 0);
  CHECK(b.width < g.cols());
}

TEST_CASE("convergence on a synthetic room: IoU of the occupied cells >= 0.8", "[map2d]") {
  const std::vector<Segment> walls = room_walls();
  const std::vector<Pose2D> trajectory = exploring_trajectory();
  const OccupancyRaster truth = true_raster(walls, 0.05);
  // Scored inside the room (walls included): nothing observes the space behind the walls.
  OccupancyRaster room = OccupancyRaster::covering({-0.5, -0.5}, {5.5, 4.5}, 0.05);
  room.mark_polygon({walls[0].a, walls[1].a, walls[2].a, walls[3].a});
  std::mt19937 rng(7);
  OccupancyGrid g;
  for (int lap = 1; lap <= 3; ++lap) {
    for (const Pose2D& pose : trajectory) g.integrate(pose, sonar_readings(walls, pose, rng));
    const IoUScore score = occupied_iou(g.occupied_raster(), truth, 1, &room);
    INFO("lap " << lap << ": IoU " << score.iou << " TP " << score.true_positive << " FP "
                << score.false_positive << " FN " << score.false_negative);
    CHECK(score.iou >= 0.8);
    CHECK(score.true_cells == cv::countNonZero(truth.cells));  // every wall cell is scored
    // Over the whole grid, phantom arcs behind the corners add false positives, all outside
    // (and an arc just outside may match a wall cell the room's scoring leaves unmatched).
    const IoUScore everywhere = occupied_iou(g.occupied_raster(), truth, 1);
    CHECK(everywhere.true_positive >= score.true_positive);
    CHECK(everywhere.false_positive >= score.false_positive);
    if (lap == 1) {
      // Far echoes keep their full hit up to hit_full_range_m (1.5 m), so sound reflected
      // around the corners leaves more phantom arcs behind the walls: 0.69 measured.
      CHECK(everywhere.iou >= 0.6);
      // Cell-exact agreement is lower: the tolerance matters, as documented.
      CHECK(occupied_iou(g.occupied_raster(), truth, 0, &room).iou < score.iou);
    }
  }
  // The room's free interior is mapped free.
  CHECK(log_odds_at(g, {2.5, 1.5}) < 0);
  CHECK(log_odds_at(g, {1.5, 2.0}) < 0);
}

TEST_CASE("IoU with a one-cell tolerance, by hand", "[map2d]") {
  OccupancyRaster truth = OccupancyRaster::covering({0.0, 0.0}, {0.99, 0.99}, 0.1);
  REQUIRE(truth.cells.size() == cv::Size(10, 10));
  truth.mark_segment({0.05, 0.55}, {0.95, 0.55});  // row 5, 10 cells
  REQUIRE(cv::countNonZero(truth.cells) == 10);

  CHECK(occupied_iou(truth, truth, 0).iou == 1.0);
  OccupancyRaster shifted = OccupancyRaster::covering({0.0, 0.0}, {0.99, 0.99}, 0.1);
  shifted.mark_segment({0.05, 0.65}, {0.95, 0.65});  // one row up
  CHECK(occupied_iou(shifted, truth, 1).iou == 1.0);
  const IoUScore strict = occupied_iou(shifted, truth, 0);
  CHECK(strict.true_positive == 0);
  CHECK(strict.false_positive == 10);
  CHECK(strict.false_negative == 10);
  CHECK(strict.iou == 0.0);

  OccupancyRaster partial = OccupancyRaster::covering({0.0, 0.0}, {0.99, 0.99}, 0.1);
  partial.mark_segment({0.05, 0.55}, {0.45, 0.55});  // 5 of the 10 cells
  partial.mark_point({0.15, 0.15});                  // far from any true cell
  const IoUScore s = occupied_iou(partial, truth, 1);
  // Cells 0..4 are predicted; true cell 5 is within one cell of predicted cell 4.
  CHECK(s.true_positive == 6);
  CHECK(s.false_negative == 4);
  CHECK(s.false_positive == 1);
  CHECK(s.iou == Approx(6.0 / 11.0));

  // Different extents on the same lattice; a region restricts both sets.
  OccupancyRaster offset = OccupancyRaster::covering({0.5, 0.3}, {2.0, 2.0}, 0.1);
  offset.mark_segment({0.55, 0.55}, {0.95, 0.55});
  OccupancyRaster left_half = OccupancyRaster::covering({0.0, 0.0}, {0.49, 0.99}, 0.1);
  left_half.cells.setTo(255);
  CHECK(occupied_iou(offset, truth, 0).iou == Approx(5.0 / 10.0));
  const IoUScore none = occupied_iou(offset, truth, 0, &left_half);
  CHECK(none.predicted_cells == 0);
  CHECK(none.true_cells == 5);
  CHECK(none.iou == 0.0);
  // Nothing to compare scores 0, never 1.
  CHECK(occupied_iou(OccupancyRaster{}, OccupancyRaster{}, 1).iou == 0.0);
  OccupancyRaster bottom_rows = OccupancyRaster::covering({0.0, 0.0}, {0.99, 0.19}, 0.1);
  bottom_rows.cells.setTo(255);  // rows 0-1: no true cell there
  CHECK(occupied_iou(truth, truth, 1, &bottom_rows).iou == 0.0);

  // A polygon marks the cells whose centres are inside it, plus its edges.
  OccupancyRaster square = OccupancyRaster::covering({0.0, 0.0}, {0.99, 0.99}, 0.1);
  square.mark_polygon({{0.21, 0.21}, {0.59, 0.21}, {0.59, 0.59}, {0.21, 0.59}});
  CHECK(cv::countNonZero(square.cells) == 4 * 4);  // cells 2..5 in x and y
  CHECK(square.cells.at<uint8_t>(2, 2) != 0);
  CHECK(square.cells.at<uint8_t>(1, 1) == 0);
}

TEST_CASE("map_server files: exact keys, PGM header and cells parse back", "[map2d]") {
  const std::string dir = fresh_dir("map_server");
  OccupancyGrid g(single_sonar());
  // Five readings of a wall 1 m ahead, the sensor on a cell centre looking along +y.
  for (int i = 0; i < 5; ++i) g.integrate({0.025, 0.025, deg_to_rad(90.0)}, 0, 1.0);
  const MapServerFiles files = save_map_server(g, dir + "/map.yaml");
  CHECK(files.pgm_path == dir + "/map.pgm");

  std::map<std::string, std::string> keys;
  std::ifstream yaml(files.yaml_path);
  for (std::string line; std::getline(yaml, line);) {
    const auto colon = line.find(": ");
    REQUIRE(colon != std::string::npos);
    keys[line.substr(0, colon)] = line.substr(colon + 2);
  }
  const std::map<std::string, std::string> expected_keys = {{"image", "map.pgm"},
                                                            {"negate", "0"},
                                                            {"occupied_thresh", "0.65"},
                                                            {"free_thresh", "0.196"},
                                                            {"mode", "trinary"}};
  for (const auto& [key, value] : expected_keys) CHECK(keys.at(key) == value);
  CHECK(keys.size() == 7);
  CHECK(std::stod(keys.at("resolution")) == Approx(0.05));
  double ox, oy, oyaw;
  REQUIRE(std::sscanf(keys.at("origin").c_str(), "[%lf, %lf, %lf]", &ox, &oy, &oyaw) == 3);
  CHECK(oyaw == 0.0);

  std::ifstream pgm(files.pgm_path, std::ios::binary);
  std::string magic, comment;
  int width = 0, height = 0, maxval = 0;
  pgm >> magic;
  pgm.get();
  std::getline(pgm, comment);
  pgm >> width >> height >> maxval;
  pgm.get();
  CHECK(magic == "P5");
  CHECK(comment.rfind("# CREATOR: svnav", 0) == 0);
  CHECK(maxval == 255);
  const cv::Rect used = g.observed_bounds();
  CHECK(width == used.width + 20);  // 10 cells of margin each side
  CHECK(height == used.height + 20);
  std::vector<uint8_t> pixels(static_cast<std::size_t>(width * height));
  pgm.read(reinterpret_cast<char*>(pixels.data()), static_cast<std::streamsize>(pixels.size()));
  REQUIRE(pgm.gcount() == width * height);
  CHECK(pgm.peek() == EOF);
  auto pixel_at = [&](double x, double y) {  // map_server's reading of the files
    const int col = static_cast<int>(std::floor((x - ox) / 0.05));
    const int row = height - 1 - static_cast<int>(std::floor((y - oy) / 0.05));
    return pixels[static_cast<std::size_t>(row * width + col)];
  };
  CHECK(pixel_at(0.025, 1.025) == 0);     // the echo arc
  CHECK(pixel_at(0.025, 0.525) == 254);   // free before it
  CHECK(pixel_at(0.025, -0.275) == 205);  // behind the sensor: unknown
  CHECK(pixel_at(0.525, 0.525) == 205);   // outside the cone
  for (uint8_t v : pixels) CHECK((v == 0 || v == 205 || v == 254));
  // No temporary files are left behind.
  for (const auto& entry : fs::directory_iterator(dir))
    CHECK(entry.path().filename().string().front() != '.');
}

TEST_CASE("PNG render draws the map, the overlay layer and the trajectory", "[map2d]") {
  const std::string dir = fresh_dir("render");
  OccupancyGrid g(single_sonar());
  std::vector<Pose2D> path;
  for (int i = 0; i <= 20; ++i) {
    const Pose2D pose{0.05 * i, 0.0, 0.0};
    path.push_back(pose);
    g.integrate(pose, 0, 2.0);
  }
  g.add_overlay_points({{2.5, 0.3}, {2.5, 0.3}, {2.6, 0.3}, {std::nan(""), 0.0}});
  CHECK(g.overlay_raster(2).cells.at<uint8_t>(g.cell_at({2.5, 0.3})->y, g.cell_at({2.5, 0.3})->x) !=
        0);
  CHECK(cv::countNonZero(g.overlay_raster(1).cells) == 2);
  MapRenderParams rp;
  save_map_png(g, path, dir + "/map.png", rp);
  const cv::Mat png = cv::imread(dir + "/map.png", cv::IMREAD_COLOR);
  REQUIRE(!png.empty());
  const cv::Mat direct = render_map(g, path, rp);
  CHECK(cv::norm(png, direct, cv::NORM_INF) == 0.0);
  auto count_colour = [&](const cv::Vec3b& c) {
    cv::Mat mask;
    cv::inRange(png, cv::Scalar(c[0], c[1], c[2]), cv::Scalar(c[0], c[1], c[2]), mask);
    return cv::countNonZero(mask);
  };
  CHECK(count_colour(rp.overlay_colour) == 2 * 16);  // two cells of 4 x 4 pixels
  CHECK(count_colour(rp.trajectory_colour) > 20 * 4);
  CHECK(count_colour(rp.start_colour) > 10);
  CHECK(count_colour(rp.unknown_colour) > 0);
  CHECK(count_colour({255, 255, 255}) > 0);  // free cells
  CHECK(count_colour({0, 0, 0}) > 0);        // scale bar (and saturated arc cells are near black)
}

TEST_CASE("map2d rejects bad parameters and arguments", "[map2d][badarg]") {
  auto fails = [](auto mutate, const char* field) {
    OccupancyGridParams p;
    mutate(p);
    CHECK_THROWS_WITH(p.validate(), Catch::Contains(field));
    CHECK_THROWS_AS(OccupancyGrid(p), Error);
  };
  fails([](OccupancyGridParams& p) { p.resolution_m = 0.0; }, "resolution_m");
  fails([](OccupancyGridParams& p) { p.resolution_m = std::nan(""); }, "resolution_m");
  fails([](OccupancyGridParams& p) { p.sonar.beam_width_rad = deg_to_rad(90.0); }, "beam_width");
  fails([](OccupancyGridParams& p) { p.sonar.min_range_m = 0.0; }, "min_range_m");
  fails([](OccupancyGridParams& p) { p.sonar.max_range_m = 0.01; }, "max_range_m");
  fails([](OccupancyGridParams& p) { p.sonar.no_echo_clear_range_m = 5.0; }, "no_echo_clear");
  fails([](OccupancyGridParams& p) { p.sonar.hit_thickness_m = 0.0; }, "hit_thickness_m");
  fails([](OccupancyGridParams& p) { p.sonar.log_odds_hit = -1.0; }, "log_odds_hit");
  fails([](OccupancyGridParams& p) { p.sonar.log_odds_miss = 0.1; }, "log_odds_miss");
  fails([](OccupancyGridParams& p) { p.sonar.hit_concentration_max = 0.5; },
        "hit_concentration_max");
  fails([](OccupancyGridParams& p) { p.sonar.occluder_log_odds = -1.0; }, "occluder_log_odds");
  fails([](OccupancyGridParams& p) { p.sonar.log_odds_min = 0.0; }, "log_odds_min");
  fails([](OccupancyGridParams& p) { p.sonar.log_odds_max = 40.0; }, "log_odds_max");
  fails([](OccupancyGridParams& p) { p.points.obstacle_max_height_m = 0.0; },
        "PointLayerParams.obstacle_max_height_m");
  fails([](OccupancyGridParams& p) { p.points.floor_max_height_m = 0.05; },
        "PointLayerParams.floor_max_height_m");
  fails([](OccupancyGridParams& p) { p.points.min_points = 0; }, "PointLayerParams.min_points");
  fails([](OccupancyGridParams& p) { p.points.log_odds_hit = 0.0; },
        "PointLayerParams.log_odds_hit");
  fails([](OccupancyGridParams& p) { p.points.log_odds_miss = 0.0; },
        "PointLayerParams.log_odds_miss");
  fails([](OccupancyGridParams& p) { p.points.log_odds_min = 1.0; },
        "PointLayerParams.log_odds_min");
  fails([](OccupancyGridParams& p) { p.points.log_odds_max = -1.0; },
        "PointLayerParams.log_odds_max");
  fails([](OccupancyGridParams& p) { p.mounts.clear(); }, "mounts");
  fails([](OccupancyGridParams& p) { p.mounts[1].yaw_rad = INFINITY; }, "mounts[1]");
  fails([](OccupancyGridParams& p) { p.growth_margin_m = -1.0; }, "growth_margin_m");
  fails([](OccupancyGridParams& p) { p.max_extent_m = 0.0; }, "max_extent_m");

  OccupancyGrid g;
  CHECK_THROWS_WITH(g.integrate({}, 3, 1.0), Catch::Contains("sonar_index 3 out of range"));
  CHECK_THROWS_WITH(g.integrate({std::nan(""), 0.0, 0.0}, 0, 1.0),
                    Catch::Contains("pose is not finite"));
  OccupancyGridParams small;
  small.max_extent_m = 20.0;
  OccupancyGrid bounded(small);
  bounded.integrate({}, 0, 1.0);
  CHECK_THROWS_WITH(bounded.integrate({1e6, 0.0, 0.0}, 0, 1.0), Catch::Contains("max_extent_m"));
  CHECK_THROWS_WITH(OccupancyGrid(single_sonar()).integrate({}, {1.0, 1.0, 1.0}),
                    Catch::Contains("three ranges given for 1 mounts"));

  // Cells outside the grid, in every build type (Release included).
  CHECK_THROWS_WITH(OccupancyGrid().probability(0, 0), Catch::Contains("outside the 0 x 0 grid"));
  g.integrate({}, 0, 1.0);
  REQUIRE(g.rows() > 0);
  CHECK(g.probability(g.rows() - 1, g.cols() - 1) == 0.5);
  CHECK_THROWS_WITH(g.probability(g.rows(), 0), Catch::Contains("outside the"));
  CHECK_THROWS_WITH(g.probability(0, -1), Catch::Contains("col -1"));
  CHECK_THROWS_AS(g.probability(-1, 0), Error);

  // Outputs of an empty grid, bad thresholds, unwritable paths.
  CHECK_THROWS_WITH(save_map_server(OccupancyGrid(), fresh_dir("bad") + "/map.yaml"),
                    Catch::Contains("empty"));
  CHECK_THROWS_WITH(render_map(OccupancyGrid(), {}), Catch::Contains("empty"));
  MapServerParams mp;
  mp.free_thresh = 0.7;
  CHECK_THROWS_WITH(mp.validate(), Catch::Contains("free_thresh"));
  mp = {};
  mp.occupied_thresh = 1.0;
  CHECK_THROWS_WITH(mp.validate(), Catch::Contains("occupied_thresh"));
  CHECK_THROWS_WITH(save_map_server(g, "/nonexistent-dir/map.yaml"),
                    Catch::Contains("cannot write"));
  CHECK_THROWS_WITH(save_map_server(g, fresh_dir("bad") + "/map.pgm"), Catch::Contains(".pgm"));
  MapRenderParams rp;
  rp.pixels_per_cell = 0;
  CHECK_THROWS_WITH(rp.validate(), Catch::Contains("pixels_per_cell"));
  CHECK_THROWS_WITH(save_map_png(g, {}, "/nonexistent-dir/map.png"),
                    Catch::Contains("cannot write"));

  // IoU on rasters that do not line up.
  const OccupancyRaster a = OccupancyRaster::covering({0, 0}, {1, 1}, 0.05);
  const OccupancyRaster b = OccupancyRaster::covering({0, 0}, {1, 1}, 0.1);
  CHECK_THROWS_WITH(occupied_iou(a, b), Catch::Contains("one resolution"));
  OccupancyRaster c = a;
  c.origin_m.x() += 0.01;
  CHECK_THROWS_WITH(occupied_iou(a, c), Catch::Contains("multiple of resolution_m"));
  CHECK_THROWS_WITH(occupied_iou(a, a, -1), Catch::Contains("tolerance_cells"));
  CHECK_THROWS_AS(OccupancyRaster::covering({0, 0}, {1, 1}, 0.0), Error);
  CHECK_THROWS_AS(OccupancyRaster::covering({1, 0}, {0, 1}, 0.1), Error);
}

TEST_CASE(
    "sonar update rule: a repeated reading counts only after motion, rotation or a range change",
    "[map2d]") {
  const SonarUpdateRule rule{0.05, deg_to_rad(5.0), 50.0};
  const Pose2D a{1.0, 2.0, 0.3};
  CHECK_FALSE(rule.is_new(a, 1000.0, a, 1000.0));
  CHECK_FALSE(rule.is_new({1.04, 2.0, 0.3}, 1040.0, a, 1000.0));
  CHECK(rule.is_new({1.05, 2.0, 0.3}, 1000.0, a, 1000.0));
  CHECK(rule.is_new({1.0, 2.0, 0.3 + deg_to_rad(5.01)}, 1000.0, a, 1000.0));
  CHECK_FALSE(rule.is_new({1.0, 2.0, 0.3 + deg_to_rad(4.9)}, 1000.0, a, 1000.0));
  CHECK(rule.is_new(a, 1051.0, a, 1000.0));
  CHECK(rule.is_new({1.0, 2.0, 3.14}, 1000.0, {1.0, 2.0, -3.14}, 1000.0) == false);
}
