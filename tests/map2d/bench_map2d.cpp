// OccupancyGrid update micro benchmark (not a test). Drives the exploring trajectory of the
// synthetic room (room_sim.hpp) several times and times each update of three sonar readings.
//   bench_map2d [LAPS] [RESOLUTION_M]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "room_sim.hpp"

int main(int argc, char** argv) {
  using Clock = std::chrono::steady_clock;
  const int laps = argc > 1 ? std::stoi(argv[1]) : 5;
  svnav::OccupancyGridParams params;
  if (argc > 2) params.resolution_m = std::stod(argv[2]);
  const auto walls = svnav::test::room_walls();
  const auto trajectory = svnav::test::exploring_trajectory();
  std::mt19937 rng(1);
  // Readings are simulated up front so only the map update is timed.
  std::vector<std::array<double, 3>> readings;
  for (const auto& pose : trajectory)
    readings.push_back(svnav::test::sonar_readings(walls, pose, rng));
  int no_echo = 0;
  for (const auto& r : readings) no_echo += static_cast<int>(std::count(r.begin(), r.end(), 0.0));

  svnav::OccupancyGrid grid(params);
  std::vector<double> us;
  for (int lap = 0; lap < laps; ++lap) {
    for (std::size_t i = 0; i < trajectory.size(); ++i) {
      const auto t0 = Clock::now();
      grid.integrate(trajectory[i], readings[i]);
      us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
    }
  }
  const double first = us.front();
  std::sort(us.begin(), us.end());
  const auto at = [&](double q) { return us[static_cast<std::size_t>(q * (us.size() - 1))]; };
  svnav::OccupancyRaster room =
      svnav::OccupancyRaster::covering({-0.5, -0.5}, {5.5, 4.5}, params.resolution_m);
  room.mark_polygon({walls[0].a, walls[1].a, walls[2].a, walls[3].a});
  const svnav::IoUScore score = svnav::occupied_iou(
      grid.occupied_raster(), svnav::test::true_raster(walls, params.resolution_m), 1, &room);
  std::printf(
      "{\"updates\": %zu, \"readings_per_update\": 3, \"no_echo_share\": %.3f, "
      "\"resolution_m\": %.3f, \"update_us_median\": %.1f, \"update_us_p95\": %.1f, "
      "\"update_us_max\": %.1f, \"first_update_us\": %.1f, \"grid\": [%d, %d], \"room_iou\": "
      "%.3f}\n",
      us.size(), no_echo / (3.0 * readings.size()), params.resolution_m, at(0.5), at(0.95),
      us.back(), first, grid.cols(), grid.rows(), score.iou);
  return 0;
}
