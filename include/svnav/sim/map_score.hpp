// Scores of a 2D occupancy map and a 3D cloud against a simulated world's ground truth
// (GroundTruth: the world file, never the map). Evaluation code for svnav-bench map and the
// tests; the mapping modules (map2d, reconstruction) do not use it. Definitions of every figure
// are in docs/reconstruction.md (section "Scoring").
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <vector>

#include "svnav/map2d.hpp"
#include "svnav/sim/ground_truth.hpp"

namespace svnav::sim {

/// Occupied-cell agreement of a map with the true occupancy over one region, at a tolerance of
/// t cells (Chebyshev distance: a cell "near" another lies in the (2t+1) x (2t+1) square
/// around it; t = 0 compares cells exactly).
///   TP = true cells with a map cell near them        FN = true_cells - TP
///   FP = map cells with no true cell near them
///   precision = (predicted_cells - FP) / predicted_cells   (0 when the map has no cell)
///   recall    = TP / true_cells  (completeness)            (0 when the region has no true cell)
///   iou       = TP / (TP + FP + FN)                          (0 when all three are 0)
/// An empty map or an empty region never scores 1.
struct CellScore {
  int tolerance_cells = 0;      ///< t
  int64_t true_cells = 0;       ///< true occupied cells counted
  int64_t predicted_cells = 0;  ///< occupied map cells counted
  int64_t true_positive = 0;    ///< TP
  int64_t false_positive = 0;   ///< FP (phantom cells outside the floor plan included)
  int64_t false_negative = 0;   ///< FN
  double precision = 0.0;       ///< share of the map's cells that are near a true cell
  double recall = 0.0;          ///< share of the true cells that have a map cell near them
  double iou = 0.0;             ///< TP / (TP + FP + FN)
  /// Map cells outside the floor plan (behind the outer walls or beyond the truth grid: phantom
  /// sonar arcs), counted in predicted_cells (whole plan only; 0 for the mapped part).
  int64_t predicted_outside_plan = 0;
  /// Of those, the ones counted as FP (no true cell near them).
  int64_t false_positive_outside_plan = 0;
};

/// Scores of one map at one tolerance.
struct MapScoreAtTolerance {
  /// Every true occupied cell of the floor plan against every occupied map cell, wherever it
  /// is (inside or outside the room): the headline figure.
  CellScore whole_plan;
  /// Only the floor-plan cells within one cell of a cell the map knows (free or occupied);
  /// map cells elsewhere are dropped, true cells elsewhere are not counted. Says how good the
  /// map is where it claims something, not how much of the world it holds.
  CellScore mapped_part;
};

/// Scores of one map.
struct MapScore {
  double resolution_m = 0.0;  ///< cell size of the map and of the truth grid, m
  /// Floor-plan cells (walls included) the map knows, as a share of all floor-plan cells.
  double known_fraction = 0.0;
  /// True occupied cells in the mapped part / all true occupied cells.
  double coverage = 0.0;
  /// One entry per requested tolerance, in the order asked.
  std::vector<MapScoreAtTolerance> at_tolerance;
};

/// Scores an occupancy map given as rasters (OccupancyRaster layout, both of the same
/// resolution and lattice): `occupied` = cells the map calls occupied, `known` = cells it
/// calls free or occupied. The truth is truth.occupancy(truth_params) with resolution_m set to
/// the map's; its floor plan is every cell not OccupancyGrid::kOutside (walls included).
/// Throws Error for rasters that do not share a lattice, an empty map raster, a tolerance
/// outside 0..100, no tolerance, or a world whose floor plan has no occupied cell.
MapScore score_occupancy_map(const OccupancyRaster& occupied, const OccupancyRaster& known,
                             const GroundTruth& truth, const std::vector<int>& tolerances_cells,
                             OccupancyParams truth_params = {});

/// How score_cloud_completeness samples the true surfaces.
struct CompletenessParams {
  double path_radius_m = 1.0;      ///< true surfaces within this 3D distance of the path, > 0
  double point_radius_m = 0.02;    ///< a surface sample is covered by a point this close, > 0
  double sample_spacing_m = 0.01;  ///< spacing of the surface samples, 0.002..1

  /// Throws Error naming the first field out of range.
  void validate() const;
};

/// Completeness of a cloud.
struct CloudCompleteness {
  int64_t surface_samples = 0;  ///< true surface samples within path_radius_m of the path
  int64_t covered_samples = 0;  ///< of those, samples with a cloud point within point_radius_m
  double completeness = 0.0;    ///< covered / surface samples
};

/// The share of the true static surfaces (GroundTruth::surface_samples every sample_spacing_m:
/// floor, walls, obstacles, ceiling) within path_radius_m (3D) of the polyline `path_world_m`
/// (e.g. the camera's true positions) that some point of `cloud_world_m` lies within
/// point_radius_m of. An empty cloud scores 0. Throws Error for invalid params, a path without
/// a point or non-finite path points, or when no surface lies near the path.
CloudCompleteness score_cloud_completeness(const GroundTruth& truth,
                                           const std::vector<Eigen::Vector3f>& cloud_world_m,
                                           const std::vector<Eigen::Vector3d>& path_world_m,
                                           const CompletenessParams& params = {});

}  // namespace svnav::sim
