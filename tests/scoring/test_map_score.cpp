#include <catch2/catch.hpp>

#include <opencv2/imgproc.hpp>

#include "sim_test_util.hpp"
#include "svnav/error.hpp"
#include "svnav/sim/map_score.hpp"

using namespace svnav;
using namespace svnav::sim;

namespace {

constexpr double kRes = 0.05;

// A 4 x 4 m room with one box; the scorer's truth is GroundTruth::occupancy of this world.
World room() {
  return test::square_room(
      4.0, "boxes:\n  - {name: crate, center_m: [2.0, 2.0], size_m: [0.4, 0.4, 0.5]}\n");
}

// A hand-built map on the truth's lattice: `occupied` where `occupied_mask` is set, known on
// the whole floor plan.
struct HandMap {
  OccupancyRaster occupied, known;
};

HandMap map_from_truth(const GroundTruth& gt) {
  OccupancyParams p;
  p.resolution_m = kRes;
  const sim::OccupancyGrid g = gt.occupancy(p);
  HandMap m;
  for (OccupancyRaster* r : {&m.occupied, &m.known}) {
    r->resolution_m = kRes;
    r->origin_m = g.origin_m;
  }
  m.occupied.cells = g.cells == sim::OccupancyGrid::kOccupied;
  m.known.cells = g.cells != sim::OccupancyGrid::kOutside;
  return m;
}

int64_t true_cell_count(const GroundTruth& gt) {
  OccupancyParams p;
  p.resolution_m = kRes;
  return cv::countNonZero(gt.occupancy(p).cells == sim::OccupancyGrid::kOccupied);
}

}  // namespace

TEST_CASE("map score: a perfect map scores 1 at tolerance 0 and 1", "[map_score]") {
  const GroundTruth gt(room());
  const HandMap m = map_from_truth(gt);
  const MapScore s = score_occupancy_map(m.occupied, m.known, gt, {0, 1});
  REQUIRE(s.at_tolerance.size() == 2);
  CHECK(s.coverage == 1.0);
  CHECK(s.known_fraction == 1.0);
  for (const MapScoreAtTolerance& a : s.at_tolerance) {
    for (const CellScore& c : {a.whole_plan, a.mapped_part}) {
      CHECK(c.true_cells == true_cell_count(gt));
      CHECK(c.predicted_cells == c.true_cells);
      CHECK(c.iou == 1.0);
      CHECK(c.precision == 1.0);
      CHECK(c.recall == 1.0);
      CHECK(c.false_positive == 0);
      CHECK(c.false_negative == 0);
    }
    CHECK(a.whole_plan.predicted_outside_plan == 0);
  }
  CHECK(s.at_tolerance[0].whole_plan.tolerance_cells == 0);
  CHECK(s.at_tolerance[1].whole_plan.tolerance_cells == 1);
}

TEST_CASE("map score: an empty map scores 0, a map without cells is an error", "[map_score]") {
  const GroundTruth gt(room());
  HandMap m = map_from_truth(gt);
  m.occupied.cells.setTo(0);
  const MapScore s = score_occupancy_map(m.occupied, m.known, gt, {0, 1});
  for (const MapScoreAtTolerance& a : s.at_tolerance) {
    for (const CellScore& c : {a.whole_plan, a.mapped_part}) {
      CHECK(c.predicted_cells == 0);
      CHECK(c.iou == 0.0);
      CHECK(c.precision == 0.0);
      CHECK(c.recall == 0.0);
      CHECK(c.false_negative == c.true_cells);
    }
  }
  // Nothing known: the mapped part is empty and scores 0, the whole plan still counts.
  HandMap blind = map_from_truth(gt);
  blind.known.cells.setTo(0);
  const MapScore b = score_occupancy_map(blind.occupied, blind.known, gt, {1});
  CHECK(b.coverage == 0.0);
  CHECK(b.known_fraction == 0.0);
  CHECK(b.at_tolerance[0].mapped_part.true_cells == 0);
  CHECK(b.at_tolerance[0].mapped_part.predicted_cells == 0);
  CHECK(b.at_tolerance[0].mapped_part.iou == 0.0);
  CHECK(b.at_tolerance[0].whole_plan.iou == 1.0);

  OccupancyRaster none;
  none.resolution_m = kRes;
  CHECK_THROWS_WITH(score_occupancy_map(none, m.known, gt, {1}), Catch::Contains("empty"));
  CHECK_THROWS_WITH(score_occupancy_map(m.occupied, m.known, gt, {}),
                    Catch::Contains("no tolerance"));
  CHECK_THROWS_WITH(score_occupancy_map(m.occupied, m.known, gt, {-1}),
                    Catch::Contains("tolerance_cells"));
  OccupancyRaster off = m.occupied;
  off.origin_m.x() += 0.01;
  CHECK_THROWS_WITH(score_occupancy_map(off, m.known, gt, {1}),
                    Catch::Contains("multiple of resolution_m"));
}

TEST_CASE("map score: walls three cells thick are not perfect at tolerance 0", "[map_score]") {
  const GroundTruth gt(room());
  HandMap m = map_from_truth(gt);
  const cv::Mat thin = m.occupied.cells.clone();
  cv::dilate(thin, m.occupied.cells, cv::getStructuringElement(cv::MORPH_RECT, {3, 3}));
  const MapScore s = score_occupancy_map(m.occupied, m.known, gt, {0, 1});
  const CellScore& exact = s.at_tolerance[0].whole_plan;
  CHECK(exact.recall == 1.0);
  CHECK(exact.precision < 0.6);  // a 1-2 cell true wall in a band of 3-4 cells
  CHECK(exact.iou < 0.6);
  CHECK(exact.false_positive == exact.predicted_cells - exact.true_cells);
  // The one-cell tolerance cannot tell the thick walls from the true ones (why both are given).
  CHECK(s.at_tolerance[1].whole_plan.iou == 1.0);
}

TEST_CASE("map score: phantom cells outside the room are false positives", "[map_score]") {
  const GroundTruth gt(room());
  const HandMap perfect = map_from_truth(gt);
  // Grow the map 1 m beyond the truth grid (margin 0.25 m) and draw a phantom arc behind the
  // east wall, 0.5 m outside the room: 20 cells, none near a true cell.
  HandMap m;
  m.occupied = OccupancyRaster::covering({-1.5, -1.5}, {5.5, 5.5}, kRes);
  m.known = OccupancyRaster::covering({-1.5, -1.5}, {5.5, 5.5}, kRes);
  m.known.mark_polygon({{0, 0}, {4, 0}, {4, 4}, {0, 4}});
  cv::Mat roi = m.occupied.cells(
      cv::Rect(static_cast<int>(
                   std::lround((perfect.occupied.origin_m.x() - m.occupied.origin_m.x()) / kRes)),
               static_cast<int>(
                   std::lround((perfect.occupied.origin_m.y() - m.occupied.origin_m.y()) / kRes)),
               perfect.occupied.cells.cols, perfect.occupied.cells.rows));
  perfect.occupied.cells.copyTo(roi);
  const int64_t phantom = 20;
  m.occupied.mark_segment({4.6, 1.0}, {4.6, 1.0 + (phantom - 1) * kRes});
  const MapScore s = score_occupancy_map(m.occupied, m.known, gt, {0, 1});
  for (const MapScoreAtTolerance& a : s.at_tolerance) {
    const CellScore& w = a.whole_plan;
    CHECK(w.predicted_outside_plan == phantom);
    CHECK(w.false_positive_outside_plan == phantom);
    CHECK(w.false_positive == phantom);
    CHECK(w.recall == 1.0);
    CHECK(w.precision == Approx(static_cast<double>(w.true_cells) / (w.true_cells + phantom)));
    CHECK(w.iou < 1.0);
    // The mapped part drops them: that is what it is, not the headline.
    CHECK(a.mapped_part.false_positive == 0);
    CHECK(a.mapped_part.iou == 1.0);
  }
}

TEST_CASE("map score: an unobserved wall lowers the whole-plan recall", "[map_score]") {
  const GroundTruth gt(room());
  HandMap m = map_from_truth(gt);
  // The map knows and holds only the western part (x < 3 m): the east wall and the north and
  // south walls beyond x = 3 m were never observed.
  const int col_3m = static_cast<int>(std::lround((3.0 - m.occupied.origin_m.x()) / kRes));
  m.occupied.cells.colRange(col_3m, m.occupied.cells.cols).setTo(0);
  m.known.cells.colRange(col_3m, m.known.cells.cols).setTo(0);
  const MapScore s = score_occupancy_map(m.occupied, m.known, gt, {0, 1});
  const CellScore& w = s.at_tolerance[0].whole_plan;
  CHECK(w.precision == 1.0);
  CHECK(w.recall < 0.85);
  CHECK(w.recall > 0.5);
  CHECK(w.iou == Approx(w.recall));  // no false positives: IoU = TP / |truth|
  CHECK(s.coverage < 1.0);
  // Over the mapped part the map is perfect at tolerance 1: only the whole plan sees the gap.
  CHECK(s.at_tolerance[1].mapped_part.recall == 1.0);
  CHECK(s.at_tolerance[1].mapped_part.iou == 1.0);
  CHECK(s.at_tolerance[1].whole_plan.recall < 0.85);
}

TEST_CASE("cloud completeness: a cloud over half a wall covers about half", "[map_score]") {
  const GroundTruth gt(test::square_room(4.0));
  // One path point at mid-height 0.5 m from the west wall: the only surface within 1 m is a
  // disc of radius 0.87 m on that wall (floor and ceiling are 1.25 m away, the other walls 2 m).
  const std::vector<Eigen::Vector3d> path = {{0.5, 2.0, 1.25}};
  auto wall_cloud = [](double y_max, double x) {
    std::vector<Eigen::Vector3f> cloud;
    for (double y = 0.0; y < y_max; y += 0.01)
      for (double z = 0.0; z <= 2.5; z += 0.01)
        cloud.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z));
    return cloud;
  };
  const CloudCompleteness half = score_cloud_completeness(gt, wall_cloud(2.0, 0.0), path);
  INFO("samples " << half.surface_samples << " covered " << half.covered_samples);
  CHECK(half.surface_samples > 1000);
  CHECK(half.completeness == Approx(0.5).margin(0.03));
  CHECK(score_cloud_completeness(gt, wall_cloud(4.0, 0.0), path).completeness == 1.0);
  // Points 5 cm in front of the wall are beyond the 2 cm point radius.
  CHECK(score_cloud_completeness(gt, wall_cloud(4.0, 0.05), path).completeness == 0.0);
  const CloudCompleteness empty = score_cloud_completeness(gt, {}, path);
  CHECK(empty.covered_samples == 0);
  CHECK(empty.completeness == 0.0);
  // A path along the wall (y 1..3 m) sees a band of it, symmetric about y = 2 m.
  const CloudCompleteness band =
      score_cloud_completeness(gt, wall_cloud(2.0, 0.0), {{0.5, 1.0, 1.25}, {0.5, 3.0, 1.25}});
  CHECK(band.completeness == Approx(0.5).margin(0.03));

  CHECK_THROWS_WITH(score_cloud_completeness(gt, {}, {}), Catch::Contains("no point"));
  CHECK_THROWS_WITH(score_cloud_completeness(gt, {}, {{2.0, 2.0, 1.25}}),
                    Catch::Contains("no true surface"));
  CompletenessParams bad;
  bad.point_radius_m = 0.0;
  CHECK_THROWS_WITH(score_cloud_completeness(gt, {}, path, bad), Catch::Contains("point_radius_m"));
}
