// Chessboard detection, corner ordering, ROS-style view parameters and coverage, and
// parallel detection over image pairs.
#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "svnav/calibration.hpp"
#include "svnav/error.hpp"

namespace svnav {
namespace {

std::string size_text(cv::Size s) {
  return std::to_string(s.width) + "x" + std::to_string(s.height);
}

// Index maps new[k] = old[map[k]] for the orderings a board's symmetry allows: identity and
// reversal (a half turn) for every board, plus quarter turns for square boards.
std::vector<std::vector<int>> symmetric_orderings(cv::Size board) {
  const int w = board.width, h = board.height, n = w * h;
  std::vector<std::vector<int>> maps(1, std::vector<int>(n));
  for (int k = 0; k < n; ++k) maps[0][k] = k;
  std::vector<int> reversed(n);
  for (int k = 0; k < n; ++k) reversed[k] = n - 1 - k;
  maps.push_back(reversed);
  if (w == h) {
    std::vector<int> ccw(n), cw(n);
    for (int r = 0; r < w; ++r) {
      for (int c = 0; c < w; ++c) {
        ccw[r * w + c] = c * w + (w - 1 - r);
        cw[r * w + c] = (w - 1 - c) * w + r;
      }
    }
    maps.push_back(ccw);
    maps.push_back(cw);
  }
  return maps;
}

void apply_ordering(const std::vector<int>& map, std::vector<cv::Point2f>& corners) {
  const std::vector<cv::Point2f> old = corners;
  for (size_t k = 0; k < map.size(); ++k) corners[k] = old[static_cast<size_t>(map[k])];
}

// ROS camera_calibration's canonical order: the first corner is the upper end of the board's
// diagonal (for square boards the upper-left one).
void canonical_order(cv::Size board, std::vector<cv::Point2f>& corners) {
  const bool square = board.width == board.height;
  double best = -std::numeric_limits<double>::infinity();
  const std::vector<int>* best_map = nullptr;
  const auto maps = symmetric_orderings(board);
  for (const auto& map : maps) {
    const cv::Point2f d =
        corners[static_cast<size_t>(map.back())] - corners[static_cast<size_t>(map.front())];
    const double score = square ? d.x + d.y : d.y;
    if (score > best) {
      best = score;
      best_map = &map;
    }
  }
  apply_ordering(*best_map, corners);
}

double min_corner_spacing(const std::vector<cv::Point2f>& c, cv::Size board) {
  double d = std::numeric_limits<double>::infinity();
  for (int r = 0; r < board.height; ++r) {
    for (int col = 0; col < board.width; ++col) {
      const size_t k = static_cast<size_t>(r * board.width + col);
      if (col + 1 < board.width) d = std::min(d, static_cast<double>(cv::norm(c[k] - c[k + 1])));
      if (r + 1 < board.height)
        d = std::min(d, static_cast<double>(cv::norm(c[k] - c[k + board.width])));
    }
  }
  return d;
}

}  // namespace

// ---------------------------------------------------------------------------------------------

void ChessboardParams::validate() const {
  require(inner_corners.width >= 3 && inner_corners.height >= 3,
          "ChessboardParams.inner_corners must be at least 3x3, got " + size_text(inner_corners));
  require(square_m > 0.0 && std::isfinite(square_m),
          "ChessboardParams.square_m must be > 0, got " + std::to_string(square_m));
  require(refine_window_fraction >= 0.05 && refine_window_fraction <= 0.5,
          "ChessboardParams.refine_window_fraction must be in 0.05..0.5, got " +
              std::to_string(refine_window_fraction));
  require(detection_area_px >= 10000, "ChessboardParams.detection_area_px must be >= 10000, got " +
                                          std::to_string(detection_area_px));
  require(min_border_px >= 0,
          "ChessboardParams.min_border_px must be >= 0, got " + std::to_string(min_border_px));
}

std::vector<cv::Point3f> ChessboardParams::object_points() const {
  std::vector<cv::Point3f> pts;
  pts.reserve(static_cast<size_t>(inner_corners.area()));
  for (int r = 0; r < inner_corners.height; ++r)
    for (int c = 0; c < inner_corners.width; ++c)
      pts.emplace_back(static_cast<float>(c * square_m), static_cast<float>(r * square_m), 0.0f);
  return pts;
}

cv::Mat render_chessboard(cv::Size inner_corners, int square_px, int margin_px) {
  require(inner_corners.width >= 3 && inner_corners.height >= 3,
          "render_chessboard: inner_corners must be at least 3x3, got " + size_text(inner_corners));
  require(square_px >= 4,
          "render_chessboard: square_px must be >= 4, got " + std::to_string(square_px));
  require(margin_px >= 0,
          "render_chessboard: margin_px must be >= 0, got " + std::to_string(margin_px));
  const int nx = inner_corners.width + 1, ny = inner_corners.height + 1;
  cv::Mat board(ny * square_px + 2 * margin_px, nx * square_px + 2 * margin_px, CV_8UC1,
                cv::Scalar(255));
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      if ((i + j) % 2 == 0)
        board(cv::Rect(margin_px + i * square_px, margin_px + j * square_px, square_px, square_px))
            .setTo(0);
  return board;
}

ChessboardDetector::ChessboardDetector(const ChessboardParams& params) : params_(params) {
  params_.validate();
}

bool ChessboardDetector::detect(const cv::Mat& image, std::vector<cv::Point2f>& corners_px) {
  require(!image.empty() && image.depth() == CV_8U &&
              (image.channels() == 1 || image.channels() == 3 || image.channels() == 4),
          "ChessboardDetector::detect: the image must be a non-empty CV_8UC1, CV_8UC3 or CV_8UC4 "
          "image, got " +
              (image.empty() ? std::string("an empty one") : cv::typeToString(image.type())));
  corners_px.clear();
  const cv::Mat* gray = &image;
  if (image.channels() != 1) {
    cv::cvtColor(image, gray_, image.channels() == 3 ? cv::COLOR_BGR2GRAY : cv::COLOR_BGRA2GRAY);
    gray = &gray_;
  }
  const cv::Size board = params_.inner_corners;

  // Coarse detection on a copy of about detection_area_px pixels (the detector's cost grows
  // with the area; its corners are refined at full resolution below).
  const double scale = std::sqrt(static_cast<double>(gray->total()) /
                                 static_cast<double>(params_.detection_area_px));
  const cv::Mat* coarse = gray;
  double sx = 1.0, sy = 1.0;
  if (scale > 1.0) {
    const cv::Size small(std::max(1, static_cast<int>(gray->cols / scale)),
                         std::max(1, static_cast<int>(gray->rows / scale)));
    cv::resize(*gray, small_, small, 0, 0, cv::INTER_AREA);
    coarse = &small_;
    sx = static_cast<double>(gray->cols) / small.width;
    sy = static_cast<double>(gray->rows) / small.height;
  }

  bool found = false;
  if (params_.detector == CornerDetector::kClassic) {
    int flags = cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE;
    if (params_.fast_check) flags |= cv::CALIB_CB_FAST_CHECK;
    found = cv::findChessboardCorners(*coarse, board, corners_px, flags);
  } else {
    found = cv::findChessboardCornersSB(*coarse, board, corners_px, cv::CALIB_CB_NORMALIZE_IMAGE);
  }
  if (!found || corners_px.size() != static_cast<size_t>(board.area())) {
    corners_px.clear();
    return false;
  }
  if (coarse != gray) {
    // Pixel centres map as (x + 0.5) * s - 0.5.
    for (cv::Point2f& p : corners_px) {
      p.x = static_cast<float>((p.x + 0.5) * sx - 0.5);
      p.y = static_cast<float>((p.y + 0.5) * sy - 0.5);
    }
  }

  const float border = static_cast<float>(params_.min_border_px);
  for (const cv::Point2f& p : corners_px) {
    if (p.x < border || p.y < border || p.x > gray->cols - 1 - border ||
        p.y > gray->rows - 1 - border) {
      corners_px.clear();
      return false;
    }
  }
  canonical_order(board, corners_px);

  if (params_.detector == CornerDetector::kClassic || coarse != gray) {
    // Half-window from the board's own scale: large enough to pull a corner in from the coarse
    // estimate, small enough to stay clear of the neighbouring corners and the board's outer
    // edge (docs/calibration.md has the measurement behind the default fraction).
    const double spacing = min_corner_spacing(corners_px, board);
    const int half =
        std::max(2, static_cast<int>(std::ceil(params_.refine_window_fraction * spacing)));
    cv::cornerSubPix(*gray, corners_px, cv::Size(half, half), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-3));
  }
  return true;
}

void align_corner_order(const std::vector<cv::Point2f>& reference_px, cv::Size inner_corners,
                        std::vector<cv::Point2f>& corners_px) {
  require(reference_px.size() == corners_px.size() &&
              corners_px.size() == static_cast<size_t>(inner_corners.area()),
          "align_corner_order: reference_px and corners_px must both hold inner_corners.area() (" +
              std::to_string(inner_corners.area()) + ") corners, got " +
              std::to_string(reference_px.size()) + " and " + std::to_string(corners_px.size()));
  cv::Point2f ref_c(0, 0), c(0, 0);
  for (size_t k = 0; k < corners_px.size(); ++k) {
    ref_c += reference_px[k];
    c += corners_px[k];
  }
  ref_c *= 1.0f / static_cast<float>(corners_px.size());
  c *= 1.0f / static_cast<float>(corners_px.size());
  double best = std::numeric_limits<double>::infinity();
  const auto maps = symmetric_orderings(inner_corners);
  const std::vector<int>* best_map = &maps.front();
  for (const auto& map : maps) {
    double cost = 0.0;
    for (size_t k = 0; k < map.size(); ++k) {
      const cv::Point2f d =
          (corners_px[static_cast<size_t>(map[k])] - c) - (reference_px[k] - ref_c);
      cost += d.dot(d);
    }
    if (cost < best) {
      best = cost;
      best_map = &map;
    }
  }
  apply_ordering(*best_map, corners_px);
}

// ---------------------------------------------------------------------------------------------

ViewParams view_params(const std::vector<cv::Point2f>& corners_px, cv::Size inner_corners,
                       cv::Size image_size) {
  require(inner_corners.width >= 2 && inner_corners.height >= 2 &&
              corners_px.size() == static_cast<size_t>(inner_corners.area()),
          "view_params: corners_px must hold inner_corners.area() (" +
              std::to_string(inner_corners.area()) + ") corners, got " +
              std::to_string(corners_px.size()));
  const int w = inner_corners.width;
  const cv::Point2d up_left = corners_px.front();
  const cv::Point2d up_right = corners_px[static_cast<size_t>(w - 1)];
  const cv::Point2d down_right = corners_px.back();
  const cv::Point2d down_left = corners_px[corners_px.size() - static_cast<size_t>(w)];

  // Area of the outer quadrilateral: |p x q| / 2 with p, q its diagonals.
  const cv::Point2d a = up_right - up_left, b = down_right - up_right, c = down_left - down_right;
  const cv::Point2d p = b + c, q = a + b;
  const double area = std::abs(p.x * q.y - p.y * q.x) / 2.0;

  // Skew: twice the deviation of the up_left-up_right-down_right angle from 90 degrees.
  const cv::Point2d ab = up_left - up_right, cb = down_right - up_right;
  const double cos_angle =
      std::clamp(ab.dot(cb) / (std::hypot(ab.x, ab.y) * std::hypot(cb.x, cb.y)), -1.0, 1.0);
  const double skew = std::min(1.0, 2.0 * std::abs(kPi / 2.0 - std::acos(cos_angle)));

  double mean_x = 0.0, mean_y = 0.0;
  for (const cv::Point2f& pt : corners_px) {
    mean_x += pt.x;
    mean_y += pt.y;
  }
  mean_x /= static_cast<double>(corners_px.size());
  mean_y /= static_cast<double>(corners_px.size());

  // x and y in an image shrunk by half the board size all around, so large boards can still
  // reach 0 and 1.
  const double border = std::sqrt(area);
  ViewParams v;
  v.x = std::clamp((mean_x - border / 2.0) / (image_size.width - border), 0.0, 1.0);
  v.y = std::clamp((mean_y - border / 2.0) / (image_size.height - border), 0.0, 1.0);
  v.size = std::sqrt(area / (static_cast<double>(image_size.width) * image_size.height));
  v.skew = skew;
  return v;
}

double view_distance(const ViewParams& a, const ViewParams& b) {
  return std::abs(a.x - b.x) + std::abs(a.y - b.y) + std::abs(a.size - b.size) +
         std::abs(a.skew - b.skew);
}

void CoverageRanges::validate() const {
  auto in_range = [](double v) { return v > 0.0 && v <= 1.0; };
  require(in_range(x), "CoverageRanges.x must be in (0, 1], got " + std::to_string(x));
  require(in_range(y), "CoverageRanges.y must be in (0, 1], got " + std::to_string(y));
  require(in_range(size), "CoverageRanges.size must be in (0, 1], got " + std::to_string(size));
  require(in_range(skew), "CoverageRanges.skew must be in (0, 1], got " + std::to_string(skew));
}

Coverage coverage(const std::vector<ViewParams>& views, const CoverageRanges& ranges) {
  Coverage c;
  if (views.empty()) return c;
  ViewParams lo = views.front(), hi = views.front();
  for (const ViewParams& v : views) {
    lo.x = std::min(lo.x, v.x);
    lo.y = std::min(lo.y, v.y);
    hi.x = std::max(hi.x, v.x);
    hi.y = std::max(hi.y, v.y);
    hi.size = std::max(hi.size, v.size);
    hi.skew = std::max(hi.skew, v.skew);
  }
  // Small and straight-on views are not rewarded: size and skew count from 0.
  c.x = std::min(1.0, (hi.x - lo.x) / ranges.x);
  c.y = std::min(1.0, (hi.y - lo.y) / ranges.y);
  c.size = std::min(1.0, hi.size / ranges.size);
  c.skew = std::min(1.0, hi.skew / ranges.skew);
  return c;
}

// ---------------------------------------------------------------------------------------------

bool detect_stereo_view(ChessboardDetector& detector, const cv::Mat& left, const cv::Mat& right,
                        StereoView& view) {
  require(left.size() == right.size(),
          "detect_stereo_view: the left and right images differ in size");
  detector.detect(left, view.left_px);
  detector.detect(right, view.right_px);
  if (view.found())
    align_corner_order(view.left_px, detector.params().inner_corners, view.right_px);
  return view.found();
}

DetectedViews detect_stereo_views(const std::vector<std::string>& left_paths,
                                  const std::vector<std::string>& right_paths,
                                  const ChessboardParams& board) {
  board.validate();
  require(!left_paths.empty(), "detect_stereo_views: no image pairs given");
  require(left_paths.size() == right_paths.size(),
          "detect_stereo_views: " + std::to_string(left_paths.size()) + " left images but " +
              std::to_string(right_paths.size()) + " right images");
  const int n = static_cast<int>(left_paths.size());
  DetectedViews out;
  out.views.resize(static_cast<size_t>(n));
  std::vector<cv::Size> sizes(static_cast<size_t>(2 * n));
  std::vector<std::string> errors(static_cast<size_t>(n));

  // One task per pair; exceptions must not leave OpenCV's worker threads, so each task records
  // its error and the first one is thrown afterwards.
  cv::parallel_for_(
      cv::Range(0, n),
      [&](const cv::Range& range) {
        ChessboardDetector detector(board);
        for (int i = range.start; i < range.end; ++i) {
          const size_t k = static_cast<size_t>(i);
          try {
            const cv::Mat left = cv::imread(left_paths[k], cv::IMREAD_GRAYSCALE);
            if (left.empty()) throw Error("'" + left_paths[k] + "': cannot read the image");
            const cv::Mat right = cv::imread(right_paths[k], cv::IMREAD_GRAYSCALE);
            if (right.empty()) throw Error("'" + right_paths[k] + "': cannot read the image");
            sizes[2 * k] = left.size();
            sizes[2 * k + 1] = right.size();
            StereoView& view = out.views[k];
            view.name = std::filesystem::path(left_paths[k]).filename().string() + " / " +
                        std::filesystem::path(right_paths[k]).filename().string();
            if (left.size() == right.size()) detect_stereo_view(detector, left, right, view);
          } catch (const std::exception& e) {
            errors[k] = e.what();
          }
        }
      },
      n);

  for (const std::string& e : errors)
    if (!e.empty()) throw Error(e);
  out.image_size = sizes[0];
  for (size_t k = 0; k < static_cast<size_t>(n); ++k) {
    for (int side = 0; side < 2; ++side) {
      const cv::Size s = sizes[2 * k + static_cast<size_t>(side)];
      if (s != out.image_size)
        throw Error("'" + (side ? right_paths[k] : left_paths[k]) + "' is " + size_text(s) +
                    " but '" + left_paths[0] + "' is " + size_text(out.image_size) +
                    ": all images must have the same size");
    }
  }
  return out;
}

}  // namespace svnav
