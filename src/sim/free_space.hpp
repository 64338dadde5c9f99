// Where nothing blocks the rover's body (private to the simulator): the generator's proof of a
// way through and the closed loop's clearance measurement both start from it.
#pragma once

#include <opencv2/core.hpp>

#include "svnav/sim/ground_truth.hpp"
#include "svnav/sim/rover.hpp"
#include "svnav/sim/world.hpp"

namespace svnav::sim::detail {

/// CV_8U 255 where the true occupancy grid of `world` (cells of `resolution_m`, obstacles in
/// the rover body's height range) is free; 0 for obstacles, drop-offs and the outside. The
/// grid itself goes to `grid`.
inline cv::Mat body_free_cells(const World& world, const RoverParams& rover, double resolution_m,
                               OccupancyGrid& grid) {
  OccupancyParams op;
  op.resolution_m = resolution_m;
  op.z_min_m = rover.body_z_min_m;
  op.z_max_m = rover.body_z_max_m;
  grid = GroundTruth(world).occupancy(op);
  cv::Mat free;
  cv::compare(grid.cells, OccupancyGrid::kFree, free, cv::CMP_EQ);
  return free;
}

}  // namespace svnav::sim::detail
