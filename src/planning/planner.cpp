// GridPlanner: A* on the 8-connected planning grid.
//
// Hand-written rather than a library's: OpenCV has no graph search, and Boost.Graph's A* would
// need the 160k-cell grid wrapped as an implicit graph with property maps for a search that is
// ~100 lines here, with buffers kept across calls (no allocation per replan). Full A* rather
// than D* Lite: a full replan of a 400 x 400 grid is a few milliseconds (bench_planner), far
// below the 20 ms budget, so D* Lite's incremental repair would add state to keep consistent
// with a growing grid for no gain the drive can see.
//
// Moves: 8 neighbours; a diagonal move needs both orthogonal neighbours traversable (no
// squeezing between two blocked cells touching at a corner). Step cost = step length * cost of
// the entered cell (free 1, unknown unknown_cost). Heuristic: octile distance * the cheapest cell
// cost (1), consistent, so weight 1 is optimal on this graph.
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <string>

#include "svnav/error.hpp"
#include "svnav/planning.hpp"

namespace svnav {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr double kSqrt2 = 1.41421356237309504880;

double octile(int dx, int dy) {
  dx = std::abs(dx);
  dy = std::abs(dy);
  return std::max(dx, dy) + (kSqrt2 - 1.0) * std::min(dx, dy);
}

}  // namespace

const char* to_string(PlanStatus status) {
  switch (status) {
    case PlanStatus::Ok:
      return "ok";
    case PlanStatus::StartOutside:
      return "start_outside";
    case PlanStatus::GoalOutside:
      return "goal_outside";
    case PlanStatus::StartBlocked:
      return "start_blocked";
    case PlanStatus::GoalBlocked:
      return "goal_blocked";
    case PlanStatus::NoPath:
      return "no_path";
  }
  return "unknown";
}

void PlannerParams::validate() const {
  require(std::isfinite(unknown_cost) && unknown_cost >= 1.0 && unknown_cost <= 100.0,
          "PlannerParams.unknown_cost must be in [1, 100], got " + std::to_string(unknown_cost));
  require(
      heuristic_weight >= 0.0 && heuristic_weight <= 5.0,
      "PlannerParams.heuristic_weight must be in [0, 5], got " + std::to_string(heuristic_weight));
  require(start_escape_m >= 0.0 && start_escape_m <= 10.0,
          "PlannerParams.start_escape_m must be in [0, 10], got " + std::to_string(start_escape_m));
  require(std::isfinite(clearance_m) && clearance_m >= 0.0 && clearance_m <= 5.0,
          "PlannerParams.clearance_m must be in [0, 5], got " + std::to_string(clearance_m));
  require(
      std::isfinite(clearance_cost) && clearance_cost >= 0.0 && clearance_cost <= 100.0,
      "PlannerParams.clearance_cost must be in [0, 100], got " + std::to_string(clearance_cost));
}

GridPlanner::GridPlanner(const PlannerParams& params) : params_(params) {
  params_.validate();
}

void GridPlanner::reset(const PlanningGrid& grid) {
  // Padded by one blocked cell on every side: neighbours need no bounds checks.
  const int w = grid.cols() + 2, h = grid.rows() + 2;
  const std::size_t n = static_cast<std::size_t>(w) * h;
  g_.assign(n, kInf);
  parent_.resize(n);
  closed_.assign(n, 0);
  step_cost_.assign(n, 0.0f);
  const float unknown_cost = static_cast<float>(params_.unknown_cost);
  for (int r = 0; r < grid.rows(); ++r) {
    const uint8_t* row = grid.cells.ptr<uint8_t>(r);
    float* out = step_cost_.data() + static_cast<std::size_t>(r + 1) * w + 1;
    for (int c = 0; c < grid.cols(); ++c) {
      out[c] = row[c] == PlanningGrid::kFree      ? 1.0f
               : row[c] == PlanningGrid::kUnknown ? unknown_cost
                                                  : 0.0f;
    }
  }
  if (params_.clearance_m > 0.0 && params_.clearance_cost > 0.0) {
    // Distance of every traversable cell to the nearest blocked one, cells (outside the grid
    // counts as free: the grid's edge is no obstacle).
    cv::compare(grid.cells, cv::Scalar(PlanningGrid::kUnknown), traversable_, cv::CMP_LE);
    cv::distanceTransform(traversable_, distance_, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
    const float reach = static_cast<float>(params_.clearance_m / grid.resolution_m);
    const float extra = static_cast<float>(params_.clearance_cost);
    for (int r = 0; r < grid.rows(); ++r) {
      const float* d = distance_.ptr<float>(r);
      float* out = step_cost_.data() + static_cast<std::size_t>(r + 1) * w + 1;
      for (int c = 0; c < grid.cols(); ++c) {
        // distanceTransform gives the distance to the nearest blocked cell's centre.
        if (out[c] > 0.0f && d[c] < reach) out[c] += extra * (1.0f - d[c] / reach);
      }
    }
  }
  heap_.clear();
}

std::optional<cv::Point> GridPlanner::start_cell(const PlanningGrid& grid,
                                                 const Eigen::Vector2d& p) const {
  const std::optional<cv::Point> cell = grid.cell_at(p);
  if (!cell) return std::nullopt;
  if (grid.traversable(*cell)) return cell;
  const int k = static_cast<int>(std::floor(params_.start_escape_m / grid.resolution_m));
  std::optional<cv::Point> best;
  int best_d2 = std::numeric_limits<int>::max();
  for (int dy = -k; dy <= k; ++dy) {
    for (int dx = -k; dx <= k; ++dx) {
      const int d2 = dx * dx + dy * dy;
      const cv::Point c(cell->x + dx, cell->y + dy);
      if (d2 <= k * k && d2 < best_d2 && grid.traversable(c)) {
        best = c;
        best_d2 = d2;
      }
    }
  }
  return best;
}

void GridPlanner::search(const PlanningGrid& grid, int start, int goal, double tolerance_cells,
                         bool stop_at_goal, PlanResult* result) {
  // start and goal are cell indices of the unpadded grid; the search runs on the padded one.
  const int cols = grid.cols(), w = cols + 2;
  const auto padded = [&](int idx) { return (idx / cols + 1) * w + idx % cols + 1; };
  const double res = grid.resolution_m;
  const int gx = goal % cols + 1, gy = goal / cols + 1;
  const double hw = stop_at_goal ? params_.heuristic_weight : 0.0;
  const double tol_h = tolerance_cells * 1.0824;  // octile <= 1.0824 * euclidean
  auto h = [&](int idx) {
    if (hw == 0.0) return 0.0f;
    const double d = octile(idx % w - gx, idx / w - gy) - tol_h;
    return static_cast<float>(hw * res * std::max(0.0, d));
  };
  // Min f, ties broken towards the larger g (deeper nodes): far fewer expansions in open
  // space, still optimal.
  const auto cmp = [](const HeapEntry& a, const HeapEntry& b) {
    return a.f > b.f || (a.f == b.f && a.g < b.g);
  };
  const float* cost = step_cost_.data();
  const int32_t s0 = padded(start);
  g_[s0] = 0.0f;
  parent_[s0] = -1;
  heap_.push_back({h(s0), 0.0f, s0});
  const double tol2 = tolerance_cells * tolerance_cells;
  const int32_t off[8] = {1, -1, w, -w, w + 1, -w + 1, w - 1, -w - 1};
  const int32_t ox[8] = {1, -1, 0, 0, 1, 1, -1, -1};  // the orthogonal parts of the diagonals
  const int32_t oy[8] = {0, 0, w, -w, w, -w, w, -w};
  const float step_len[2] = {static_cast<float>(res), static_cast<float>(kSqrt2 * res)};
  int expanded = 0;
  int reached = -1;
  while (!heap_.empty()) {
    std::pop_heap(heap_.begin(), heap_.end(), cmp);
    const int32_t cur = heap_.back().idx;
    heap_.pop_back();
    if (closed_[cur]) continue;
    closed_[cur] = 1;
    ++expanded;
    if (stop_at_goal) {
      const double dx = cur % w - gx, dy = cur / w - gy;
      if (dx * dx + dy * dy <= tol2 + 1e-9) {
        reached = cur;
        break;
      }
    }
    const float gc = g_[cur];
    for (int i = 0; i < 8; ++i) {
      const int32_t n = cur + off[i];
      const float c = cost[n];
      if (c == 0.0f || closed_[n]) continue;
      if (i >= 4 && (cost[cur + ox[i]] == 0.0f || cost[cur + oy[i]] == 0.0f)) continue;
      const float gn = gc + step_len[i >= 4] * c;
      if (gn < g_[n]) {
        g_[n] = gn;
        parent_[n] = cur;
        heap_.push_back({gn + h(n), gn, n});
        std::push_heap(heap_.begin(), heap_.end(), cmp);
      }
    }
  }
  if (!result) return;
  result->expanded = expanded;
  if (reached < 0) {
    result->status = PlanStatus::NoPath;
    return;
  }
  result->status = PlanStatus::Ok;
  Path& path = result->path;
  for (int32_t c = reached; c >= 0; c = parent_[c]) path.cells.emplace_back(c % w - 1, c / w - 1);
  std::reverse(path.cells.begin(), path.cells.end());
  path.cost = g_[reached];
  path.length_m = 0.0;
  for (std::size_t i = 1; i < path.cells.size(); ++i) {
    const cv::Point d = path.cells[i] - path.cells[i - 1];
    path.length_m += (d.x != 0 && d.y != 0 ? kSqrt2 : 1.0) * res;
  }
  // Waypoints: greedy line-of-sight shortcuts. A shortcut may only cross traversable cells and,
  // when the cell path between its ends stayed in free space, only free cells.
  const std::size_t n = path.cells.size();
  if (!params_.shortcut || n <= 2) {
    for (const cv::Point& c : path.cells) path.waypoints_m.push_back(grid.cell_center(c));
    return;
  }
  // With a clearance cost, a shortcut also crosses no cell costlier than the dearest cell of
  // the cell path it replaces: a path that bent away from an obstacle is not cut back to it.
  const bool by_cost = params_.clearance_m > 0.0 && params_.clearance_cost > 0.0;
  const auto cell_cost = [&](const cv::Point& p) {
    return cost[static_cast<std::size_t>(p.y + 1) * w + p.x + 1];
  };
  auto visible = [&](const cv::Point& a, const cv::Point& b, uint8_t max_class, float max_cost) {
    cv::LineIterator it(a, b, 4);
    for (int i = 0; i < it.count; ++i, ++it) {
      const cv::Point p = it.pos();
      if (!grid.contains(p) || grid.cells.at<uint8_t>(p) > max_class) return false;
      if (by_cost && cell_cost(p) > max_cost + 1e-4f) return false;
    }
    return true;
  };
  std::size_t anchor = 0;
  path.waypoints_m.push_back(grid.cell_center(path.cells[0]));
  uint8_t max_class = grid.cells.at<uint8_t>(path.cells[0]);
  float max_cost = cell_cost(path.cells[0]);
  for (std::size_t j = 1; j < n; ++j) {
    const uint8_t cls = std::max(max_class, grid.cells.at<uint8_t>(path.cells[j]));
    const float mc = std::max(max_cost, cell_cost(path.cells[j]));
    if (!visible(path.cells[anchor], path.cells[j], cls, mc)) {
      anchor = j - 1;
      path.waypoints_m.push_back(grid.cell_center(path.cells[anchor]));
      max_class = std::max(grid.cells.at<uint8_t>(path.cells[anchor]),
                           grid.cells.at<uint8_t>(path.cells[j]));
      max_cost = std::max(cell_cost(path.cells[anchor]), cell_cost(path.cells[j]));
    } else {
      max_class = cls;
      max_cost = mc;
    }
  }
  path.waypoints_m.push_back(grid.cell_center(path.cells[n - 1]));
}

double GridPlanner::cost_from(const PlanningGrid& grid, const Path& path, std::size_t from) const {
  const int w = grid.cols() + 2;
  if (step_cost_.size() != static_cast<std::size_t>(w) * (grid.rows() + 2))
    return std::numeric_limits<double>::infinity();
  double cost = 0.0;
  for (std::size_t i = from; i < path.cells.size(); ++i) {
    const cv::Point& c = path.cells[i];
    if (!grid.contains(c)) return std::numeric_limits<double>::infinity();
    const float k = step_cost_[static_cast<std::size_t>(c.y + 1) * w + c.x + 1];
    if (k == 0.0f) return std::numeric_limits<double>::infinity();
    if (i == from) continue;
    const cv::Point d = c - path.cells[i - 1];
    cost += (d.x != 0 && d.y != 0 ? kSqrt2 : 1.0) * grid.resolution_m * k;
  }
  return cost;
}

PlanResult GridPlanner::plan(const PlanningGrid& grid, const Eigen::Vector2d& start_m,
                             const Eigen::Vector2d& goal_m, double goal_tolerance_m) {
  require(std::isfinite(goal_tolerance_m) && goal_tolerance_m >= 0.0,
          "GridPlanner::plan: goal_tolerance_m must be >= 0");
  require(grid.cells.type() == CV_8UC1, "GridPlanner::plan: the grid must be CV_8UC1");
  PlanResult result;
  const std::optional<cv::Point> start_raw = grid.cell_at(start_m);
  if (!start_raw) {
    result.status = PlanStatus::StartOutside;
    return result;
  }
  const std::optional<cv::Point> goal = grid.cell_at(goal_m);
  if (!goal) {
    result.status = PlanStatus::GoalOutside;
    return result;
  }
  const double tol_cells = goal_tolerance_m / grid.resolution_m;
  bool goal_ok = false;
  if (grid.cells.at<uint8_t>(*goal) != PlanningGrid::kOccupied) {
    const int k = static_cast<int>(std::floor(tol_cells));
    for (int dy = -k; dy <= k && !goal_ok; ++dy)
      for (int dx = -k; dx <= k && !goal_ok; ++dx)
        goal_ok = dx * dx + dy * dy <= tol_cells * tol_cells + 1e-9 &&
                  grid.traversable({goal->x + dx, goal->y + dy});
  }
  if (!goal_ok) {
    result.status = PlanStatus::GoalBlocked;
    return result;
  }
  const std::optional<cv::Point> start = start_cell(grid, start_m);
  if (!start) {
    result.status = PlanStatus::StartBlocked;
    return result;
  }
  reset(grid);
  search(grid, start->y * grid.cols() + start->x, goal->y * grid.cols() + goal->x, tol_cells, true,
         &result);
  return result;
}

const cv::Mat& GridPlanner::cost_to_all(const PlanningGrid& grid, const Eigen::Vector2d& start_m) {
  require(grid.cells.type() == CV_8UC1, "GridPlanner::cost_to_all: the grid must be CV_8UC1");
  const std::optional<cv::Point> start = start_cell(grid, start_m);
  require(start.has_value(),
          "GridPlanner::cost_to_all: the start is outside the grid or inside an obstacle");
  reset(grid);
  search(grid, start->y * grid.cols() + start->x, 0, 0.0, false, nullptr);
  cost_.create(grid.rows(), grid.cols(), CV_32FC1);
  const int w = grid.cols() + 2;
  for (int r = 0; r < grid.rows(); ++r)
    std::copy_n(g_.begin() + static_cast<std::ptrdiff_t>(r + 1) * w + 1, grid.cols(),
                cost_.ptr<float>(r));
  return cost_;
}

bool GridPlanner::blocked(const PlanningGrid& grid, const Path& path) {
  for (const cv::Point& c : path.cells)
    if (!grid.traversable(c)) return true;
  return false;
}

}  // namespace svnav
