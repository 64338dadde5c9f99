#include <catch2/catch.hpp>

#include <cmath>

#include "sim_test_util.hpp"
#include "svnav/error.hpp"
#include "svnav/triangulation.hpp"

using namespace svnav;
using namespace svnav::sim;

namespace {

World scored_world() {
  return test::square_room(
      4.0,
      "boxes:\n"
      "  - {name: crate, center_m: [2.0125, 2.0125], size_m: [0.4, 0.2, 0.5]}\n"
      "  - {name: shelf, center_m: [1.0, 3.0], size_m: [0.5, 0.3, 0.2], z_min_m: 1.0}\n"
      "cylinders:\n"
      "  - {name: bin, center_m: [3.0, 1.0], radius_m: 0.2, height_m: 0.4}\n"
      "ledges:\n"
      "  - {name: pit, polygon_m: [[3, 3], [4, 3], [4, 4], [3, 4]], drop_m: 0.3}\n",
      "{x_m: 0.5, y_m: 0.5, yaw_deg: 0}");
}

}  // namespace

TEST_CASE("ground truth: occupancy grid of walls, obstacles and ledges", "[ground_truth]") {
  const GroundTruth gt(scored_world());
  OccupancyParams p;
  p.resolution_m = 0.05;
  const OccupancyGrid g = gt.occupancy(p);
  CHECK(g.cells.type() == CV_8U);
  CHECK(g.origin_m.x() == Approx(-0.25));
  CHECK(g.cells.cols == 90);
  auto at = [&](double x, double y) { return g.cells.at<uchar>(g.cell_of({x, y})); };
  CHECK(at(2.0, 2.0) == OccupancyGrid::kOccupied);    // crate
  CHECK(at(2.15, 2.05) == OccupancyGrid::kOccupied);  // crate corner region
  CHECK(at(2.25, 2.0) == OccupancyGrid::kFree);
  CHECK(at(3.0, 1.0) == OccupancyGrid::kOccupied);  // bin
  CHECK(at(1.0, 3.0) == OccupancyGrid::kFree);      // shelf above the rover
  CHECK(at(3.5, 3.5) == OccupancyGrid::kDrop);      // pit
  CHECK(at(1.0, 1.0) == OccupancyGrid::kFree);
  CHECK((at(0.02, 1.0) == OccupancyGrid::kOccupied ||  // the wall x = 0 is a cell boundary
         at(-0.02, 1.0) == OccupancyGrid::kOccupied));
  CHECK(at(-0.2, 1.0) == OccupancyGrid::kOutside);
  // The crate's 0.4 x 0.2 m footprint, a quarter cell off the grid lines, meets 9 x 5 cells.
  cv::Mat crate =
      g.cells(cv::Rect(g.cell_of({1.7, 1.8}), g.cell_of({2.3, 2.2}))) == OccupancyGrid::kOccupied;
  CHECK(cv::countNonZero(crate) == 9 * 5);
  const Eigen::Vector2d c = g.cell_center(g.cell_of({1.01, 2.02}));
  CHECK(c.x() == Approx(1.025));
  CHECK(c.y() == Approx(2.025));
}

TEST_CASE("ground truth: distance to the nearest surface is exact", "[ground_truth]") {
  const GroundTruth gt(scored_world());
  CHECK(gt.distance_to_surface({1.0, 1.0, 0.0}) == Approx(0.0).margin(1e-12));  // floor
  CHECK(gt.distance_to_surface({1.0, 1.0, 0.3}) == Approx(0.3));                // above floor
  CHECK(gt.distance_to_surface({1.0, 1.0, 2.3}) == Approx(0.2));                // ceiling 2.5
  CHECK(gt.distance_to_surface({0.1, 2.0, 1.0}) == Approx(0.1));                // west wall
  CHECK(gt.distance_to_surface({1.7625, 2.0, 0.25}) == Approx(0.05));           // crate face
  CHECK(gt.distance_to_surface({2.0, 2.0, 0.45}) == Approx(0.05));              // inside, top
  CHECK(gt.distance_to_surface({2.0, 2.0, 0.6}) == Approx(0.1));                // above top
  CHECK(gt.distance_to_surface({2.3125, 2.2125, 0.6}) ==
        Approx(std::sqrt(0.01 + 0.01 + 0.01)));                                  // corner
  CHECK(gt.distance_to_surface({3.0, 1.0, 0.2}) == Approx(0.2));                 // bin axis
  CHECK(gt.distance_to_surface({3.3, 1.0, 0.2}) == Approx(0.1));                 // bin side
  CHECK(gt.distance_to_surface({1.0, 3.0, 0.9}) == Approx(0.1));                 // shelf bottom
  CHECK(gt.distance_to_surface({3.5, 3.5, -0.3}) == Approx(0.0).margin(1e-12));  // pit floor
  CHECK(gt.distance_to_surface({3.5, 3.5, -0.1}) == Approx(0.2));
  CHECK(gt.distance_to_surface({3.1, 3.5, -0.1}) == Approx(0.1));  // pit step face
  CHECK(gt.floor_height({3.5, 3.5}) == Approx(-0.3));
  CHECK(gt.floor_height({1.0, 1.0}) == 0.0);
}

TEST_CASE("ground truth: surface samples lie on the surfaces", "[ground_truth]") {
  const GroundTruth gt(scored_world());
  const auto samples = gt.surface_samples(0.05);
  // Floor + ceiling 2 x 16 m^2, walls 16 m x 2.8 m, plus obstacles: at 5 cm about 31000 points.
  CHECK(samples.size() > 25000);
  CHECK(samples.size() < 40000);
  double worst = 0;
  for (const auto& s : samples) worst = std::max(worst, gt.distance_to_surface(s.cast<double>()));
  CHECK(worst < 1e-5);
  CHECK_THROWS_AS(gt.surface_samples(0.0), Error);
}

TEST_CASE("ground truth: obstacles in the 20-40 cm band and their image half", "[ground_truth]") {
  const World w =
      test::square_room(6.0,
                        "boxes:\n"
                        "  - {name: near_left, center_m: [1.45, 3.25], size_m: [0.1, 0.2, 0.4]}\n"
                        "  - {name: far_right, center_m: [2.5, 2.7], size_m: [0.1, 0.2, 0.4]}\n",
                        "{x_m: 1.0, y_m: 3.0, yaw_deg: 0}");
  Simulator sim(w, test::noiseless());
  StereoRender r;
  sim.render(r);
  const auto& objects = sim.renderer().objects();
  auto band = obstacles_in_band(r, objects);
  REQUIRE(band.size() == 1);
  CHECK(band[0].name == "near_left");
  CHECK(band[0].kind == ObjectKind::kBox);
  CHECK(band[0].half == ImageHalf::kLeft);
  CHECK(band[0].center_px.x < 320);
  CHECK(band[0].min_depth_m == Approx(1.4 - 1.1).margin(0.002));
  CHECK(band[0].pixels > 1000);
  // Turning right by 40 degrees brings nothing into the band; the floor never is.
  sim.teleport({1.0, 3.0, deg_to_rad(-40)});
  sim.render(r);
  CHECK(obstacles_in_band(r, objects).empty());
  // A wider band sees the far box on the right too.
  sim.teleport({1.0, 3.0, 0.0});
  sim.render(r);
  BandParams wide;
  wide.far_m = 1.5;
  band = obstacles_in_band(r, objects, wide);
  REQUIRE(band.size() == 2);
  CHECK(band[1].name == "far_right");
  CHECK(band[1].half == ImageHalf::kRight);
  CHECK_THROWS_AS(obstacles_in_band(StereoRender{}, objects), Error);
}

TEST_CASE("disparity score: density, bad1, bad2 and the visibility mask", "[ground_truth]") {
  Simulator sim(test::square_room(
                    6.0, "boxes:\n  - {name: b, center_m: [1.8, 3.0], size_m: [0.1, 0.3, 1.0]}\n",
                    "{x_m: 1.0, y_m: 3.0, yaw_deg: 0}"),
                test::noiseless());
  StereoRender r;
  sim.render(r);
  const cv::Mat& gt = r.disparity_px16;
  DisparityScore s = score_disparity(gt, gt);
  CHECK(s.density == Approx(1.0));
  CHECK(s.bad1 == 0.0);
  CHECK(s.mean_abs_error_px == 0.0);
  cv::Mat shifted = gt + 24;  // +1.5 px
  shifted.setTo(kInvalidDisparity16, gt == kInvalidDisparity16);
  s = score_disparity(shifted, gt);
  CHECK(s.bad1 == Approx(1.0));
  CHECK(s.bad2 == 0.0);
  CHECK(s.mean_abs_error_px == Approx(1.5));
  cv::Mat holes = gt.clone();
  holes(cv::Rect(0, 0, 320, 480)).setTo(kInvalidDisparity16);
  s = score_disparity(holes, gt);
  CHECK(s.density == Approx(0.5).margin(0.01));
  CHECK(s.bad2 == 0.0);
  cv::Mat top = cv::Mat::zeros(gt.size(), CV_8U);
  top(cv::Rect(0, 0, 640, 100)).setTo(255);
  CHECK(score_disparity(gt, gt, top).evaluated_pixels == 640 * 100);
  CHECK_THROWS_AS(score_disparity(cv::Mat(gt.size(), CV_32F), gt), Error);

  // Occlusion: background pixels just left of the box are hidden from the right camera, as
  // wide as the disparity difference between box and wall.
  cv::Mat visible;
  visible_in_right_mask(gt, visible);
  const int y = 240;
  int box_left = -1;
  const int id = [&] {
    for (std::size_t i = 0; i < sim.renderer().objects().size(); ++i)
      if (sim.renderer().objects()[i].name == "b") return static_cast<int>(i);
    return -1;
  }();
  for (int x = 0; x < 640 && box_left < 0; ++x)
    if (r.object_id.at<uint16_t>(y, x) == id) box_left = x;
  REQUIRE(box_left > 0);
  const double d_box = gt.at<int16_t>(y, box_left + 5) / 16.0;
  const double d_wall = gt.at<int16_t>(y, box_left - 60) / 16.0;
  int hidden = 0;
  for (int x = box_left - 100; x < box_left; ++x) hidden += visible.at<uchar>(y, x) == 0;
  CHECK(hidden == Approx(d_box - d_wall).margin(2.0));
  // Beyond the right image's left border.
  CHECK(visible.at<uchar>(y, 2) == 0);
  CHECK(visible.at<uchar>(y, 600) == 255);
}
