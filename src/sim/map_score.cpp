#include "svnav/sim/map_score.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <unordered_map>

#include "svnav/error.hpp"

namespace svnav::sim {
namespace {

// A raster's cells on the common lattice of `resolution_m`.
struct LatticeRect {
  int64_t col0 = 0, row0 = 0, cols = 0, rows = 0;
};

LatticeRect lattice_rect(const cv::Mat& cells, const Eigen::Vector2d& origin_m, double res,
                         const char* what) {
  const Eigen::Vector2d q = origin_m / res;
  const Eigen::Vector2d r(std::round(q.x()), std::round(q.y()));
  require(origin_m.allFinite() && (q - r).cwiseAbs().maxCoeff() < 1e-6,
          std::string("score_occupancy_map: the ") + what +
              " raster's origin_m is not a multiple of its resolution_m");
  return {static_cast<int64_t>(r.x()), static_cast<int64_t>(r.y()), cells.cols, cells.rows};
}

// `cells` (nonzero = set) as a 0/255 mask placed in the window `w`.
cv::Mat place(const cv::Mat& cells, const LatticeRect& a, const LatticeRect& w) {
  cv::Mat out(static_cast<int>(w.rows), static_cast<int>(w.cols), CV_8UC1, cv::Scalar(0));
  const cv::Rect src(0, 0, cells.cols, cells.rows);
  const cv::Rect dst(static_cast<int>(a.col0 - w.col0), static_cast<int>(a.row0 - w.row0),
                     cells.cols, cells.rows);
  cv::Mat roi = out(dst);
  cv::compare(cells(src), 0, roi, cv::CMP_NE);
  return out;
}

cv::Mat near(const cv::Mat& mask, int t) {
  if (t == 0) return mask.clone();
  cv::Mat out;
  cv::dilate(mask, out, cv::getStructuringElement(cv::MORPH_RECT, {2 * t + 1, 2 * t + 1}), {-1, -1},
             1, cv::BORDER_CONSTANT, cv::Scalar(0));
  return out;
}

double ratio(int64_t num, int64_t den) {
  return den > 0 ? static_cast<double>(num) / static_cast<double>(den) : 0.0;
}

// CellScore of the map cells P against the true cells T (both already restricted to the
// region), at tolerance t; `outside` marks the cells outside the floor plan (or is empty).
CellScore cell_score(const cv::Mat& P, const cv::Mat& T, int t, const cv::Mat& outside) {
  CellScore s;
  s.tolerance_cells = t;
  const cv::Mat P_near = near(P, t), T_near = near(T, t);
  s.true_cells = cv::countNonZero(T);
  s.predicted_cells = cv::countNonZero(P);
  s.true_positive = cv::countNonZero(T & P_near);
  s.false_negative = s.true_cells - s.true_positive;
  const int64_t matched_predicted = cv::countNonZero(P & T_near);
  s.false_positive = s.predicted_cells - matched_predicted;
  s.precision = ratio(matched_predicted, s.predicted_cells);
  s.recall = ratio(s.true_positive, s.true_cells);
  s.iou = ratio(s.true_positive, s.true_positive + s.false_positive + s.false_negative);
  if (!outside.empty()) {
    const cv::Mat P_out = P & outside;
    s.predicted_outside_plan = cv::countNonZero(P_out);
    s.false_positive_outside_plan = s.predicted_outside_plan - cv::countNonZero(P_out & T_near);
  }
  return s;
}

}  // namespace

MapScore score_occupancy_map(const OccupancyRaster& occupied, const OccupancyRaster& known,
                             const GroundTruth& truth, const std::vector<int>& tolerances_cells,
                             OccupancyParams truth_params) {
  occupied.validate();
  known.validate();
  const double res = occupied.resolution_m;
  require(std::abs(known.resolution_m - res) <= 1e-9 * res,
          "score_occupancy_map: the occupied and known rasters differ in resolution");
  require(!occupied.cells.empty() && !known.cells.empty(),
          "score_occupancy_map: the map is empty (no cells)");
  require(!tolerances_cells.empty(), "score_occupancy_map: no tolerance asked for");
  for (int t : tolerances_cells)
    require(t >= 0 && t <= 100,
            "score_occupancy_map: tolerance_cells must be in 0..100, got " + std::to_string(t));
  truth_params.resolution_m = res;
  const OccupancyGrid grid = truth.occupancy(truth_params);

  // Window: the union of the truth grid and the map on the common lattice.
  const LatticeRect rt = lattice_rect(grid.cells, grid.origin_m, res, "truth");
  const LatticeRect ro = lattice_rect(occupied.cells, occupied.origin_m, res, "occupied");
  const LatticeRect rk = lattice_rect(known.cells, known.origin_m, res, "known");
  LatticeRect w = rt;
  int64_t c1 = rt.col0 + rt.cols, r1 = rt.row0 + rt.rows;
  for (const LatticeRect& q : {ro, rk}) {
    w.col0 = std::min(w.col0, q.col0);
    w.row0 = std::min(w.row0, q.row0);
    c1 = std::max(c1, q.col0 + q.cols);
    r1 = std::max(r1, q.row0 + q.rows);
  }
  w.cols = c1 - w.col0;
  w.rows = r1 - w.row0;
  require(w.cols * w.rows <= (int64_t{1} << 31),
          "score_occupancy_map: the map lies too far from the world (window too large)");

  const cv::Mat plan = place(grid.cells != OccupancyGrid::kOutside, rt, w);
  const cv::Mat T = place(grid.cells == OccupancyGrid::kOccupied, rt, w);
  const cv::Mat P = place(occupied.cells, ro, w);
  const cv::Mat K = place(known.cells, rk, w);
  const cv::Mat outside = ~plan;
  // The mapped part: floor-plan cells within one cell of a known cell, whatever the tolerance
  // (so the tolerances score the same region).
  const cv::Mat mapped = near(K, 1) & plan;

  MapScore score;
  score.resolution_m = res;
  const int64_t true_cells = cv::countNonZero(T);
  require(true_cells > 0, "score_occupancy_map: the world's floor plan has no occupied cell");
  score.known_fraction = ratio(cv::countNonZero(K & plan), cv::countNonZero(plan));
  score.coverage = ratio(cv::countNonZero(T & mapped), true_cells);
  for (int t : tolerances_cells) {
    MapScoreAtTolerance s;
    s.whole_plan = cell_score(P, T, t, outside);
    s.mapped_part = cell_score(P & mapped, T & mapped, t, cv::Mat());
    score.at_tolerance.push_back(s);
  }
  return score;
}

void CompletenessParams::validate() const {
  require(std::isfinite(path_radius_m) && path_radius_m > 0.0,
          "CompletenessParams.path_radius_m must be > 0");
  require(std::isfinite(point_radius_m) && point_radius_m > 0.0,
          "CompletenessParams.point_radius_m must be > 0");
  require(std::isfinite(sample_spacing_m) && sample_spacing_m >= 0.002 && sample_spacing_m <= 1.0,
          "CompletenessParams.sample_spacing_m must be in 0.002..1");
}

namespace {

// Points binned into cubes of edge `cell_m`, for "is any point within radius r <= cell_m of q"
// queries over the 27 cubes around q. Written here rather than taken from PCL or nanoflann:
// svnav::sim does not depend on PCL, a fixed-radius query needs no tree, and the answer is
// exact (OpenCV's FLANN index is approximate).
class PointBins {
 public:
  explicit PointBins(double cell_m) : cell_m_(cell_m) {}

  void add(const Eigen::Vector3d& p) { bins_[key(index(p))].push_back(p); }

  bool any_within(const Eigen::Vector3d& q, double r) const {
    const Eigen::Vector3i c = index(q);
    const double r2 = r * r;
    for (int dz = -1; dz <= 1; ++dz) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const auto it = bins_.find(key(c + Eigen::Vector3i(dx, dy, dz)));
          if (it == bins_.end()) continue;
          for (const Eigen::Vector3d& p : it->second)
            if ((p - q).squaredNorm() <= r2) return true;
        }
      }
    }
    return false;
  }

 private:
  Eigen::Vector3i index(const Eigen::Vector3d& p) const {
    return (p / cell_m_).array().floor().cast<int>();
  }
  static uint64_t key(const Eigen::Vector3i& c) {
    // 21 bits per axis: +-1e6 cells, enough for any room at millimetre cells.
    auto u = [](int v) { return static_cast<uint64_t>(v + (1 << 20)) & 0x1FFFFF; };
    return u(c.x()) | (u(c.y()) << 21) | (u(c.z()) << 42);
  }

  double cell_m_;
  std::unordered_map<uint64_t, std::vector<Eigen::Vector3d>> bins_;
};

}  // namespace

CloudCompleteness score_cloud_completeness(const GroundTruth& truth,
                                           const std::vector<Eigen::Vector3f>& cloud_world_m,
                                           const std::vector<Eigen::Vector3d>& path_world_m,
                                           const CompletenessParams& params) {
  params.validate();
  require(!path_world_m.empty(), "score_cloud_completeness: the path has no point");
  for (const Eigen::Vector3d& p : path_world_m)
    require(p.allFinite(), "score_cloud_completeness: the path has a non-finite point");

  // The path as points at most 1/10 of the radius apart (a distance to them is the distance to
  // the polyline within 5 % of the radius; always on the side of counting fewer surfaces).
  const double step = 0.1 * params.path_radius_m;
  PointBins path(params.path_radius_m);
  path.add(path_world_m.front());
  for (std::size_t i = 1; i < path_world_m.size(); ++i) {
    const Eigen::Vector3d a = path_world_m[i - 1], b = path_world_m[i];
    const int n = static_cast<int>(std::ceil((b - a).norm() / step));
    for (int k = 1; k <= n; ++k) path.add(a + (b - a) * (static_cast<double>(k) / n));
  }
  PointBins cloud(params.point_radius_m);
  for (const Eigen::Vector3f& p : cloud_world_m)
    if (p.allFinite()) cloud.add(p.cast<double>());

  CloudCompleteness out;
  for (const Eigen::Vector3f& s : truth.surface_samples(params.sample_spacing_m)) {
    const Eigen::Vector3d q = s.cast<double>();
    if (!path.any_within(q, params.path_radius_m)) continue;
    ++out.surface_samples;
    out.covered_samples += cloud.any_within(q, params.point_radius_m);
  }
  require(out.surface_samples > 0,
          "score_cloud_completeness: no true surface lies within path_radius_m of the path");
  out.completeness = ratio(out.covered_samples, out.surface_samples);
  return out;
}

}  // namespace svnav::sim
