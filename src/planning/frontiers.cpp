// Frontiers: free cells next to unknown space, clustered with OpenCV's connected components,
// ranked by the path cost from the robot (one Dijkstra for all clusters); the exploration goal
// among them, and whether a goal's frontier is still there.
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <string>

#include "svnav/error.hpp"
#include "svnav/planning.hpp"

namespace svnav {

void FrontierParams::validate() const {
  require(min_cluster_cells >= 1, "FrontierParams.min_cluster_cells must be >= 1, got " +
                                      std::to_string(min_cluster_cells));
  require(std::isfinite(min_goal_cost_m) && min_goal_cost_m >= 0.0,
          "FrontierParams.min_goal_cost_m must be >= 0 m, got " + std::to_string(min_goal_cost_m));
  require(std::isfinite(exclusion_radius_m) && exclusion_radius_m >= 0.0,
          "FrontierParams.exclusion_radius_m must be >= 0 m, got " +
              std::to_string(exclusion_radius_m));
  require(std::isfinite(gain_weight) && gain_weight >= 0.0,
          "FrontierParams.gain_weight must be >= 0, got " + std::to_string(gain_weight));
}

namespace {

bool is_frontier_cell(const PlanningGrid& grid, int x, int y) {
  const int rows = grid.rows(), cols = grid.cols();
  auto unknown = [&](int cx, int cy) {
    return cx >= 0 && cy >= 0 && cx < cols && cy < rows &&
           grid.cells.at<uint8_t>(cy, cx) == PlanningGrid::kUnknown;
  };
  return grid.cells.at<uint8_t>(y, x) == PlanningGrid::kFree &&
         (unknown(x + 1, y) || unknown(x - 1, y) || unknown(x, y + 1) || unknown(x, y - 1));
}

}  // namespace

std::vector<Frontier> find_frontiers(const PlanningGrid& grid, const FrontierParams& params) {
  params.validate();
  require(grid.cells.type() == CV_8UC1, "find_frontiers: the grid must be CV_8UC1");
  std::vector<Frontier> out;
  if (grid.cells.empty()) return out;
  const int rows = grid.rows(), cols = grid.cols();
  cv::Mat mask(rows, cols, CV_8UC1, cv::Scalar(0));
  for (int y = 0; y < rows; ++y) {
    for (int x = 0; x < cols; ++x) {
      if (is_frontier_cell(grid, x, y)) mask.at<uint8_t>(y, x) = 1;
    }
  }
  cv::Mat labels;
  const int n = cv::connectedComponents(mask, labels, 8, CV_32S);
  std::vector<Frontier> clusters(static_cast<std::size_t>(std::max(0, n - 1)));
  for (int y = 0; y < rows; ++y) {
    const int32_t* l = labels.ptr<int32_t>(y);
    for (int x = 0; x < cols; ++x)
      if (l[x] > 0) clusters[l[x] - 1].cells.emplace_back(x, y);
  }
  for (Frontier& f : clusters) {
    if (static_cast<int>(f.cells.size()) < params.min_cluster_cells) continue;
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    for (const cv::Point& c : f.cells) sum += grid.cell_center(c);
    f.centroid_m = sum / static_cast<double>(f.cells.size());
    f.goal_m = f.centroid_m;
    out.push_back(std::move(f));
  }
  return out;
}

std::vector<Frontier> ranked_frontiers(const PlanningGrid& grid, const Eigen::Vector2d& robot_m,
                                       GridPlanner& planner, const FrontierParams& params) {
  std::vector<Frontier> frontiers = find_frontiers(grid, params);
  if (frontiers.empty()) return frontiers;
  const cv::Mat& cost = planner.cost_to_all(grid, robot_m);
  for (Frontier& f : frontiers) {
    f.path_cost_m = std::numeric_limits<double>::infinity();
    for (const cv::Point& c : f.cells) {
      const double v = cost.at<float>(c);
      if (v < f.path_cost_m) {
        f.path_cost_m = v;
        f.goal_m = grid.cell_center(c);
      }
    }
  }
  std::stable_sort(frontiers.begin(), frontiers.end(), [](const Frontier& a, const Frontier& b) {
    return a.path_cost_m < b.path_cost_m;
  });
  return frontiers;
}

std::optional<FrontierGoal> select_frontier_goal(const PlanningGrid& grid, const cv::Mat& cost,
                                                 const std::vector<Frontier>& frontiers,
                                                 const std::vector<Eigen::Vector2d>& excluded,
                                                 const FrontierParams& params) {
  params.validate();
  require(cost.type() == CV_32FC1 && cost.rows == grid.rows() && cost.cols == grid.cols(),
          "select_frontier_goal: the cost map must be CV_32FC1 of the grid's size");
  std::optional<FrontierGoal> best;
  double best_score = std::numeric_limits<double>::infinity();
  for (const Frontier& f : frontiers) {
    const double gain_m =
        params.gain_weight * static_cast<double>(f.cells.size()) * grid.resolution_m;
    for (const cv::Point& c : f.cells) {
      const double v = cost.at<float>(c);
      if (!std::isfinite(v) || v < params.min_goal_cost_m || !(v - gain_m < best_score)) continue;
      const Eigen::Vector2d w = grid.cell_center(c);
      bool excluded_here = false;
      for (const Eigen::Vector2d& e : excluded) {
        if ((e - w).norm() < params.exclusion_radius_m) {
          excluded_here = true;
          break;
        }
      }
      if (excluded_here) continue;
      best_score = v - gain_m;
      best = FrontierGoal{w, v, static_cast<int>(f.cells.size())};
    }
  }
  return best;
}

bool frontier_near(const PlanningGrid& grid, const Eigen::Vector2d& point_m, double radius_m) {
  require(grid.cells.empty() || grid.cells.type() == CV_8UC1,
          "frontier_near: the grid must be CV_8UC1");
  if (grid.cells.empty() || !(radius_m >= 0.0)) return false;
  const int r = static_cast<int>(std::ceil(radius_m / grid.resolution_m));
  const Eigen::Vector2d rel = (point_m - grid.origin_m) / grid.resolution_m;
  const int cx = static_cast<int>(std::floor(rel.x())), cy = static_cast<int>(std::floor(rel.y()));
  for (int y = std::max(0, cy - r); y <= std::min(grid.rows() - 1, cy + r); ++y) {
    for (int x = std::max(0, cx - r); x <= std::min(grid.cols() - 1, cx + r); ++x) {
      if ((grid.cell_center({x, y}) - point_m).norm() <= radius_m && is_frontier_cell(grid, x, y)) {
        return true;
      }
    }
  }
  return false;
}

}  // namespace svnav
