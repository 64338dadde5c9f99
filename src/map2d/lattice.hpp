// The world-anchored cell lattice shared by OccupancyGrid and OccupancyRaster (map2d.hpp), and
// growing a stack of rasters on it (also used by the reconstruction's PoseCorrector).
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <initializer_list>

namespace svnav::map2d {

/// Integer lattice coordinates of a cell: col = floor(x / res), row = floor(y / res).
struct CellIndex {
  int64_t col = 0;
  int64_t row = 0;
};

/// floor(v / res) as an integer; clamped far outside any valid map so huge inputs stay defined
/// (the callers' extent checks then reject them).
inline int64_t lattice_floor(double v, double res) {
  return static_cast<int64_t>(std::floor(std::clamp(v / res, -1e15, 1e15)));
}

inline CellIndex cell_index(double x, double y, double res) {
  return {lattice_floor(x, res), lattice_floor(y, res)};
}

/// Lattice index of an origin that lies on the lattice (a multiple of res).
inline CellIndex lattice_index(const Eigen::Vector2d& origin_m, double res) {
  return {std::llround(origin_m.x() / res), std::llround(origin_m.y() / res)};
}

/// Whether origin_m lies on the lattice of res (to 1e-6 cell).
inline bool on_lattice(const Eigen::Vector2d& origin_m, double res) {
  const Eigen::Vector2d q = origin_m / res;
  return std::abs(q.x() - std::round(q.x())) < 1e-6 && std::abs(q.y() - std::round(q.y())) < 1e-6;
}

/// One raster of a stack that grows together: the matrix, its type and the value new cells get.
struct GrowingLayer {
  cv::Mat* cells;
  int type;
  cv::Scalar fill;
};

/// Re-allocates every layer at `size` (filled with its fill value) and copies what it held to
/// the rectangle at `old_at` (where the old top-left cell lies in the new raster). All layers
/// must have the same size before the call (or all be empty, then they just start filled).
inline void grow_layers(std::initializer_list<GrowingLayer> layers, cv::Size size,
                        cv::Point old_at) {
  for (const GrowingLayer& layer : layers) {
    cv::Mat grown(size, layer.type, layer.fill);
    if (!layer.cells->empty()) layer.cells->copyTo(grown(cv::Rect(old_at, layer.cells->size())));
    *layer.cells = grown;
  }
}

}  // namespace svnav::map2d
