// OccupancyRaster helpers and the tolerant IoU score (definition in map2d.hpp).
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "lattice.hpp"
#include "svnav/error.hpp"
#include "svnav/map2d.hpp"

namespace svnav {
namespace {

// A raster's cell rectangle on the lattice.
struct LatticeRect {
  int64_t col0, row0, cols, rows;
};

LatticeRect lattice_rect(const OccupancyRaster& r) {
  const map2d::CellIndex o = map2d::lattice_index(r.origin_m, r.resolution_m);
  return {o.col, o.row, r.cells.cols, r.cells.rows};
}

// `r` as a 0/1 mask placed in the window `w` (cells outside r are 0).
cv::Mat place(const OccupancyRaster& r, const LatticeRect& w) {
  cv::Mat out(static_cast<int>(w.rows), static_cast<int>(w.cols), CV_8UC1, cv::Scalar(0));
  const LatticeRect a = lattice_rect(r);
  const int64_t c0 = std::max(a.col0, w.col0), r0 = std::max(a.row0, w.row0);
  const int64_t c1 = std::min(a.col0 + a.cols, w.col0 + w.cols);
  const int64_t r1 = std::min(a.row0 + a.rows, w.row0 + w.rows);
  if (c1 <= c0 || r1 <= r0) return out;
  const cv::Rect src(static_cast<int>(c0 - a.col0), static_cast<int>(r0 - a.row0),
                     static_cast<int>(c1 - c0), static_cast<int>(r1 - r0));
  const cv::Rect dst(static_cast<int>(c0 - w.col0), static_cast<int>(r0 - w.row0), src.width,
                     src.height);
  cv::Mat roi = out(dst);
  cv::compare(r.cells(src), 0, roi, cv::CMP_NE);
  return out / 255;
}

}  // namespace

OccupancyRaster OccupancyRaster::covering(const Eigen::Vector2d& min_m,
                                          const Eigen::Vector2d& max_m, double resolution_m) {
  require(resolution_m > 0.0 && std::isfinite(resolution_m),
          "OccupancyRaster::covering: resolution_m must be > 0");
  require(min_m.allFinite() && max_m.allFinite() && (max_m.array() >= min_m.array()).all(),
          "OccupancyRaster::covering: the box must be finite with max_m >= min_m");
  const map2d::CellIndex lo = map2d::cell_index(min_m.x(), min_m.y(), resolution_m);
  const map2d::CellIndex hi = map2d::cell_index(max_m.x(), max_m.y(), resolution_m);
  require((hi.col - lo.col + 1) * (hi.row - lo.row + 1) <= (int64_t{1} << 31),
          "OccupancyRaster::covering: the box holds too many cells");
  OccupancyRaster r;
  r.resolution_m = resolution_m;
  r.origin_m =
      Eigen::Vector2d(static_cast<double>(lo.col), static_cast<double>(lo.row)) * resolution_m;
  r.cells = cv::Mat(static_cast<int>(hi.row - lo.row + 1), static_cast<int>(hi.col - lo.col + 1),
                    CV_8UC1, cv::Scalar(0));
  return r;
}

void OccupancyRaster::mark_point(const Eigen::Vector2d& p_m) {
  if (!p_m.allFinite()) return;
  const map2d::CellIndex c = map2d::cell_index(p_m.x(), p_m.y(), resolution_m);
  const map2d::CellIndex o = map2d::lattice_index(origin_m, resolution_m);
  const int64_t col = c.col - o.col, row = c.row - o.row;
  if (col < 0 || row < 0 || col >= cells.cols || row >= cells.rows) return;
  cells.at<uint8_t>(static_cast<int>(row), static_cast<int>(col)) = 255;
}

void OccupancyRaster::mark_segment(const Eigen::Vector2d& a_m, const Eigen::Vector2d& b_m) {
  const double length = (b_m - a_m).norm();
  if (!std::isfinite(length)) return;
  const int64_t n = static_cast<int64_t>(std::ceil(length / (resolution_m / 8.0)));
  for (int64_t i = 0; i <= n; ++i) {
    const double t = n == 0 ? 0.0 : static_cast<double>(i) / static_cast<double>(n);
    mark_point(a_m + t * (b_m - a_m));
  }
}

void OccupancyRaster::mark_polygon(const std::vector<Eigen::Vector2d>& vertices_m) {
  if (vertices_m.empty() || cells.empty()) return;
  // Cell centres are at (col + 0.5, row + 0.5) in raster cell units; cv::fillPoly fills pixel
  // centres inside the polygon given in those units (fixed point, 8 fractional bits).
  constexpr int kShift = 8;
  std::vector<cv::Point> poly;
  for (const Eigen::Vector2d& v : vertices_m) {
    if (!v.allFinite()) return;
    const Eigen::Vector2d q = (v - origin_m) / resolution_m - Eigen::Vector2d(0.5, 0.5);
    poly.emplace_back(static_cast<int>(std::lround(q.x() * (1 << kShift))),
                      static_cast<int>(std::lround(q.y() * (1 << kShift))));
  }
  cv::fillPoly(cells, std::vector<std::vector<cv::Point>>{poly}, cv::Scalar(255), cv::LINE_8,
               kShift);
  for (std::size_t i = 0; i < vertices_m.size(); ++i)
    mark_segment(vertices_m[i], vertices_m[(i + 1) % vertices_m.size()]);
}

void OccupancyRaster::validate() const {
  require(cells.empty() || cells.type() == CV_8UC1, "OccupancyRaster.cells must be CV_8UC1");
  require(resolution_m > 0.0 && std::isfinite(resolution_m),
          "OccupancyRaster.resolution_m must be > 0");
  require(origin_m.allFinite() && map2d::on_lattice(origin_m, resolution_m),
          "OccupancyRaster.origin_m must be a multiple of resolution_m");
}

IoUScore occupied_iou(const OccupancyRaster& predicted, const OccupancyRaster& truth,
                      int tolerance_cells, const OccupancyRaster* region) {
  predicted.validate();
  truth.validate();
  if (region) region->validate();
  require(
      tolerance_cells >= 0 && tolerance_cells <= 100,
      "occupied_iou: tolerance_cells must be in 0..100, got " + std::to_string(tolerance_cells));
  const double res = truth.resolution_m;
  auto same_resolution = [&](const OccupancyRaster& r) {
    return std::abs(r.resolution_m - res) <= 1e-9 * res;
  };
  require(same_resolution(predicted) && (!region || same_resolution(*region)),
          "occupied_iou: rasters must share one resolution, got " +
              std::to_string(predicted.resolution_m) + " and " + std::to_string(res) + " m");

  // Window: the union of the non-empty rasters (the region only restricts).
  IoUScore score;  // iou 0 when there is nothing to compare: an empty input never scores 1
  std::vector<LatticeRect> parts;
  for (const OccupancyRaster* r : {&predicted, &truth})
    if (!r->cells.empty()) parts.push_back(lattice_rect(*r));
  if (parts.empty()) return score;
  int64_t c0 = parts[0].col0, r0 = parts[0].row0;
  int64_t c1 = c0 + parts[0].cols, r1 = r0 + parts[0].rows;
  for (const LatticeRect& q : parts) {
    c0 = std::min(c0, q.col0);
    r0 = std::min(r0, q.row0);
    c1 = std::max(c1, q.col0 + q.cols);
    r1 = std::max(r1, q.row0 + q.rows);
  }
  require((c1 - c0) * (r1 - r0) <= (int64_t{1} << 31),
          "occupied_iou: the rasters are too far apart (window too large)");
  const LatticeRect window{c0, r0, c1 - c0, r1 - r0};
  cv::Mat P = place(predicted, window), T = place(truth, window);
  if (region) {
    const cv::Mat R = place(*region, window);
    P &= R;
    T &= R;
  }
  const int k = 2 * tolerance_cells + 1;
  const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_RECT, {k, k});
  cv::Mat P_near, T_near;
  cv::dilate(P, P_near, kernel, {-1, -1}, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::dilate(T, T_near, kernel, {-1, -1}, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  score.predicted_cells = cv::countNonZero(P);
  score.true_cells = cv::countNonZero(T);
  score.true_positive = cv::countNonZero(T & P_near);
  score.false_negative = score.true_cells - score.true_positive;
  score.false_positive = score.predicted_cells - cv::countNonZero(P & T_near);
  const int64_t denominator = score.true_positive + score.false_positive + score.false_negative;
  score.iou = denominator == 0
                  ? 0.0
                  : static_cast<double>(score.true_positive) / static_cast<double>(denominator);
  return score;
}

}  // namespace svnav
