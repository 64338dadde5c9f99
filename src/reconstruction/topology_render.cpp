// draw_topology: the topological map on svnav-reconstruct's map.png.
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "svnav/error.hpp"
#include "svnav/reconstruction.hpp"

namespace svnav {
namespace {

// BGR colour of a place kind; links in the junction blue.
cv::Scalar kind_colour(PlaceKind kind) {
  switch (kind) {
    case PlaceKind::Room:
      return {170, 40, 170};  // purple
    case PlaceKind::Junction:
      return {170, 90, 0};  // blue
    case PlaceKind::Corner:
      return {150, 150, 0};  // teal
    case PlaceKind::End:
      return {20, 100, 150};  // brown
  }
  return {0, 0, 0};
}

// "R1" for room_1: the kind's initial, upper case, and the name's number.
std::string short_label(const Place& p) {
  const std::size_t us = p.name.rfind('_');
  const std::string number = us == std::string::npos ? std::to_string(p.id) : p.name.substr(us + 1);
  return std::string(1, static_cast<char>(std::toupper(to_string(p.kind)[0]))) + number;
}

cv::Point rounded(const cv::Point2d& p) {
  return {static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y))};
}

}  // namespace

void draw_topology(cv::Mat& image_bgr, const TopologicalMap& map, const MapImageFrame& frame) {
  require(image_bgr.type() == CV_8UC3 && !image_bgr.empty(),
          "draw_topology: the image must be a non-empty BGR image (CV_8UC3)");
  require(frame.pixels_per_m > 0.0, "draw_topology: frame.pixels_per_m must be > 0");
  const int line = std::max(1, static_cast<int>(std::lround(frame.pixels_per_m * 0.025)));
  for (const Link& l : map.links) {
    std::vector<cv::Point> pts;
    for (const Eigen::Vector2d& q : l.path_m) pts.push_back(rounded(frame.pixel(q)));
    if (pts.size() < 2) continue;
    cv::polylines(image_bgr, pts, false, kind_colour(PlaceKind::Junction), line, cv::LINE_AA);
  }
  const int dot = std::max(3, 2 * line + 1);
  for (const Place& p : map.places) {
    const cv::Point c = rounded(frame.pixel(p.position_m));
    const cv::Scalar colour = kind_colour(p.kind);
    cv::circle(image_bgr, c, static_cast<int>(std::lround(p.free_radius_m * frame.pixels_per_m)),
               colour, 1, cv::LINE_AA);
    cv::circle(image_bgr, c, dot, colour, cv::FILLED, cv::LINE_AA);
    const std::string label = short_label(p);
    const cv::Point at = c + cv::Point(dot + 2, -dot - 2);
    cv::putText(image_bgr, label, at, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(255, 255, 255), 3,
                cv::LINE_AA);
    cv::putText(image_bgr, label, at, cv::FONT_HERSHEY_SIMPLEX, 0.45, colour, 1, cv::LINE_AA);
  }
}

}  // namespace svnav
