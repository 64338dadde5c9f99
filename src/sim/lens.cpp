#include "lens.hpp"

#include <opencv2/calib3d.hpp>

#include <vector>

namespace svnav::sim::detail {

cv::Mat undistorted_rays(const cv::Mat& K, const cv::Mat& D, cv::Size size) {
  cv::Mat out(size, CV_64FC2);
  if (D.empty() || cv::countNonZero(D) == 0) {
    const double fx = K.at<double>(0, 0), fy = K.at<double>(1, 1);
    const double cx = K.at<double>(0, 2), cy = K.at<double>(1, 2);
    for (int y = 0; y < size.height; ++y) {
      auto* o = out.ptr<cv::Vec2d>(y);
      for (int x = 0; x < size.width; ++x) o[x] = {(x - cx) / fx, (y - cy) / fy};
    }
    return out;
  }
  constexpr int kStep = 4;
  // Grid nodes at pixels -kStep, 0, kStep, ... past both borders, so bicubic interpolation has
  // its neighbours everywhere inside the image.
  const int gw = size.width / kStep + 4, gh = size.height / kStep + 4;
  std::vector<cv::Point2d> nodes;
  nodes.reserve(static_cast<std::size_t>(gw * gh));
  for (int j = 0; j < gh; ++j)
    for (int i = 0; i < gw; ++i) nodes.emplace_back((i - 1) * kStep, (j - 1) * kStep);
  std::vector<cv::Point2d> rays;
  cv::undistortPoints(
      nodes, rays, K, D, cv::noArray(), cv::noArray(),
      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-14));
  cv::Mat grid(gh, gw, CV_64FC2);
  for (int j = 0; j < gh; ++j) {
    auto* g = grid.ptr<cv::Vec2d>(j);
    for (int i = 0; i < gw; ++i) {
      const cv::Point2d& r = rays[static_cast<std::size_t>(j * gw + i)];
      g[i] = {r.x, r.y};
    }
  }
  // Separable Catmull-Rom interpolation in double precision (cv::remap quantises positions to
  // 1/32 of a grid cell, too coarse here): along x for every grid row, then along y.
  auto weights = [](double t, double w[4]) {
    const double t2 = t * t, t3 = t2 * t;
    w[0] = 0.5 * (-t3 + 2 * t2 - t);
    w[1] = 0.5 * (3 * t3 - 5 * t2 + 2);
    w[2] = 0.5 * (-3 * t3 + 4 * t2 + t);
    w[3] = 0.5 * (t3 - t2);
  };
  cv::Mat rows(gh, size.width, CV_64FC2);
  for (int x = 0; x < size.width; ++x) {
    const int i = x / kStep + 1;  // node at or left of x
    double w[4];
    weights(static_cast<double>(x % kStep) / kStep, w);
    for (int j = 0; j < gh; ++j) {
      const auto* g = grid.ptr<cv::Vec2d>(j);
      rows.at<cv::Vec2d>(j, x) = g[i - 1] * w[0] + g[i] * w[1] + g[i + 1] * w[2] + g[i + 2] * w[3];
    }
  }
  for (int y = 0; y < size.height; ++y) {
    const int j = y / kStep + 1;
    double w[4];
    weights(static_cast<double>(y % kStep) / kStep, w);
    const auto* r0 = rows.ptr<cv::Vec2d>(j - 1);
    const auto* r1 = rows.ptr<cv::Vec2d>(j);
    const auto* r2 = rows.ptr<cv::Vec2d>(j + 1);
    const auto* r3 = rows.ptr<cv::Vec2d>(j + 2);
    auto* o = out.ptr<cv::Vec2d>(y);
    for (int x = 0; x < size.width; ++x)
      o[x] = r0[x] * w[0] + r1[x] * w[1] + r2[x] * w[2] + r3[x] * w[3];
  }
  return out;
}

}  // namespace svnav::sim::detail
