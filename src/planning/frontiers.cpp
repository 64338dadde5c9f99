// Frontiers: free cells next to unknown space, clustered with OpenCV's connected components,
// ranked by the path cost from the robot (one Dijkstra for all clusters).
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "svnav/error.hpp"
#include "svnav/planning.hpp"

namespace svnav {

void FrontierParams::validate() const {
  require(min_cluster_cells >= 1, "FrontierParams.min_cluster_cells must be >= 1, got " +
                                      std::to_string(min_cluster_cells));
}

std::vector<Frontier> find_frontiers(const PlanningGrid& grid, const FrontierParams& params) {
  params.validate();
  require(grid.cells.type() == CV_8UC1, "find_frontiers: the grid must be CV_8UC1");
  std::vector<Frontier> out;
  if (grid.cells.empty()) return out;
  const int rows = grid.rows(), cols = grid.cols();
  cv::Mat mask(rows, cols, CV_8UC1, cv::Scalar(0));
  auto unknown = [&](int x, int y) {
    return x >= 0 && y >= 0 && x < cols && y < rows &&
           grid.cells.at<uint8_t>(y, x) == PlanningGrid::kUnknown;
  };
  for (int y = 0; y < rows; ++y) {
    const uint8_t* row = grid.cells.ptr<uint8_t>(y);
    for (int x = 0; x < cols; ++x) {
      if (row[x] == PlanningGrid::kFree &&
          (unknown(x + 1, y) || unknown(x - 1, y) || unknown(x, y + 1) || unknown(x, y - 1))) {
        mask.at<uint8_t>(y, x) = 1;
      }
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

}  // namespace svnav
