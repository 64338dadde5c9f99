// Map outputs: ROS map_server PGM + YAML, and the PNG render with trajectory and overlay.
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <system_error>

#include "svnav/error.hpp"
#include "svnav/map2d.hpp"
#include "svnav/version.hpp"

namespace svnav {
namespace {

namespace fs = std::filesystem;

// Writes through "<dir>/.<name>.tmp" and renames, so readers never see a half-written file and
// an interrupted run leaves the previous file (or none) in place.
void write_atomically(const std::string& path, const char* data, std::size_t size) {
  const fs::path target(path);
  const fs::path tmp = target.parent_path() / ("." + target.filename().string() + ".tmp");
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw Error(path + ": cannot write (directory missing or not writable)");
    out.write(data, static_cast<std::streamsize>(size));
    out.close();
    if (!out) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw Error(path + ": write failed");
    }
  }
  std::error_code ec;
  fs::rename(tmp, target, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw Error(path + ": cannot rename the temporary file into place");
  }
}

double logit(double p) {
  return std::log(p / (1.0 - p));
}

// The grid rectangle to output: observed cells (and `extra` cells) plus a margin, or all.
cv::Rect output_rect(const OccupancyGrid& grid, int margin_cells, const cv::Rect& extra = {}) {
  const cv::Rect all(0, 0, grid.cols(), grid.rows());
  cv::Rect r = grid.observed_bounds();
  if (extra.area() > 0) r = r.area() > 0 ? (r | extra) : extra;
  if (margin_cells < 0 || r.area() == 0) return all;
  r -= cv::Point(margin_cells, margin_cells);
  r += cv::Size(2 * margin_cells, 2 * margin_cells);
  return r & all;
}

std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string shortest(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

}  // namespace

void MapServerParams::validate() const {
  require(free_thresh > 0.0 && free_thresh < occupied_thresh,
          "MapServerParams.free_thresh must be in (0, occupied_thresh), got " +
              std::to_string(free_thresh));
  require(occupied_thresh < 1.0,
          "MapServerParams.occupied_thresh must be in (free_thresh, 1), got " +
              std::to_string(occupied_thresh));
  require(margin_cells >= -1,
          "MapServerParams.margin_cells must be >= -1, got " + std::to_string(margin_cells));
  require(overlay_min_points >= 0, "MapServerParams.overlay_min_points must be >= 0, got " +
                                       std::to_string(overlay_min_points));
}

cv::Mat map_server_cells(const OccupancyGrid& grid, const MapServerParams& params) {
  params.validate();
  require(!grid.empty(), "map_server_cells: the grid is empty (no reading integrated)");
  const double occupied = logit(params.occupied_thresh) * OccupancyGrid::kLogOddsScale;
  const double free = logit(params.free_thresh) * OccupancyGrid::kLogOddsScale;
  // The log-odds classified: the sonar layer, or the sum of both layers (known where either is).
  cv::Mat log_odds, observed;
  if (params.fuse_point_layer) {
    grid.fused_log_odds(log_odds);
    observed = grid.observed() | grid.point_observed();
  } else {
    grid.log_odds().convertTo(log_odds, CV_32S);
    observed = grid.observed();
  }
  cv::Mat cells(grid.rows(), grid.cols(), CV_8UC1);
  for (int row = 0; row < grid.rows(); ++row) {
    const int32_t* L = log_odds.ptr<int32_t>(row);
    const uint8_t* O = observed.ptr<uint8_t>(row);
    const uint16_t* V = grid.overlay_counts().ptr<uint16_t>(row);
    uint8_t* out = cells.ptr<uint8_t>(row);
    for (int col = 0; col < grid.cols(); ++col) {
      uint8_t v = 205;  // unknown, as map_saver writes it
      if (O[col] && L[col] > occupied) v = 0;
      if (O[col] && L[col] < free) v = 254;
      if (params.overlay_min_points > 0 && V[col] >= params.overlay_min_points) v = 0;
      out[col] = v;
    }
  }
  return cells;
}

MapServerFiles save_map_server(const OccupancyGrid& grid, const std::string& yaml_path,
                               const MapServerParams& params) {
  params.validate();
  require(!grid.empty(), "save_map_server: the grid is empty (no reading integrated)");
  MapServerFiles files;
  files.yaml_path = yaml_path;
  files.pgm_path = fs::path(yaml_path).replace_extension(".pgm").string();
  require(files.pgm_path != yaml_path, "save_map_server: " + yaml_path + " must not end in .pgm");

  const cv::Rect rect = output_rect(grid, params.margin_cells);
  std::string pgm = "P5\n# CREATOR: svnav " + std::string(kVersion) + " " +
                    fixed(grid.resolution_m(), 3) + " m/pix\n" + std::to_string(rect.width) + " " +
                    std::to_string(rect.height) + "\n255\n";
  const std::size_t header = pgm.size();
  pgm.resize(header + static_cast<std::size_t>(rect.area()));
  char* pixel = pgm.data() + header;
  const cv::Mat cells = map_server_cells(grid, params);
  // Image rows run from the highest y down (map_server's convention).
  for (int i = 0; i < rect.height; ++i) {
    const uint8_t* row = cells.ptr<uint8_t>(rect.y + rect.height - 1 - i);
    for (int col = rect.x; col < rect.x + rect.width; ++col) *pixel++ = static_cast<char>(row[col]);
  }
  const Eigen::Vector2d origin =
      grid.origin_m() + grid.resolution_m() * Eigen::Vector2d(rect.x, rect.y);
  const std::string yaml =
      "image: " + fs::path(files.pgm_path).filename().string() +
      "\nresolution: " + fixed(grid.resolution_m(), 6) + "\norigin: [" + fixed(origin.x(), 6) +
      ", " + fixed(origin.y(), 6) +
      ", 0.000000]\nnegate: 0\noccupied_thresh: " + shortest(params.occupied_thresh) +
      "\nfree_thresh: " + shortest(params.free_thresh) + "\nmode: trinary\n";
  // The image first: a YAML on disk always names a complete PGM.
  write_atomically(files.pgm_path, pgm.data(), pgm.size());
  write_atomically(files.yaml_path, yaml.data(), yaml.size());
  return files;
}

void MapRenderParams::validate() const {
  require(
      pixels_per_cell >= 1 && pixels_per_cell <= 32,
      "MapRenderParams.pixels_per_cell must be in 1..32, got " + std::to_string(pixels_per_cell));
  require(margin_cells >= -1,
          "MapRenderParams.margin_cells must be >= -1, got " + std::to_string(margin_cells));
  require(overlay_min_points >= 1, "MapRenderParams.overlay_min_points must be >= 1, got " +
                                       std::to_string(overlay_min_points));
}

namespace {

// The grid rectangle render_map draws: the observed cells and the trajectory's, plus a margin.
cv::Rect render_rect(const OccupancyGrid& grid, const std::vector<Pose2D>& trajectory,
                     const MapRenderParams& params) {
  params.validate();
  require(!grid.empty(), "render_map: the grid is empty (no reading integrated)");
  cv::Rect path_cells;
  for (const Pose2D& pose : trajectory) {
    if (const auto cell = grid.cell_at({pose.x_m, pose.y_m})) {
      const cv::Rect one(*cell, cv::Size(1, 1));
      path_cells = path_cells.area() > 0 ? (path_cells | one) : one;
    }
  }
  return output_rect(grid, params.margin_cells, path_cells);
}

MapImageFrame frame_of(const OccupancyGrid& grid, const cv::Rect& rect, int pixels_per_cell) {
  const double res = grid.resolution_m();
  MapImageFrame f;
  f.top_left_m = grid.origin_m() + res * Eigen::Vector2d(rect.x, rect.y + rect.height);
  f.pixels_per_m = pixels_per_cell / res;
  return f;
}

}  // namespace

MapImageFrame render_map_frame(const OccupancyGrid& grid, const std::vector<Pose2D>& trajectory,
                               const MapRenderParams& params) {
  return frame_of(grid, render_rect(grid, trajectory, params), params.pixels_per_cell);
}

cv::Mat render_map(const OccupancyGrid& grid, const std::vector<Pose2D>& trajectory,
                   const MapRenderParams& params) {
  const cv::Rect rect = render_rect(grid, trajectory, params);

  // Grey levels span the clamped log-odds: a cell as free as the model allows is white, one as
  // occupied as it allows is black.
  const SonarModelParams& model = grid.params().sonar;
  const PointLayerParams& points = grid.params().points;
  const bool fused = params.fuse_point_layer;
  const double l_min = model.log_odds_min + (fused ? points.log_odds_min : 0.0);
  const double l_max = model.log_odds_max + (fused ? points.log_odds_max : 0.0);
  const double p_min = 1.0 - 1.0 / (1.0 + std::exp(l_min));
  const double p_max = 1.0 - 1.0 / (1.0 + std::exp(l_max));
  cv::Mat log_odds, observed;
  if (fused) {
    grid.fused_log_odds(log_odds);
    observed = grid.observed() | grid.point_observed();
  } else {
    grid.log_odds().convertTo(log_odds, CV_32S);
    observed = grid.observed();
  }
  const double stereo_occupied = logit(0.65) * OccupancyGrid::kLogOddsScale;
  const double sonar_occupied = stereo_occupied;
  // One pixel per cell first (grid rows bottom-up), then flip and scale.
  cv::Mat cells(rect.size(), CV_8UC3);
  for (int r = 0; r < rect.height; ++r) {
    const int row = rect.y + r;
    const int32_t* L = log_odds.ptr<int32_t>(row);
    const uint8_t* O = observed.ptr<uint8_t>(row);
    const uint16_t* N = grid.overlay_counts().ptr<uint16_t>(row);
    const int16_t* PL = grid.point_log_odds().ptr<int16_t>(row);
    const int16_t* SL = grid.log_odds().ptr<int16_t>(row);
    const uint8_t* S = grid.observed().ptr<uint8_t>(row);
    cv::Vec3b* out = cells.ptr<cv::Vec3b>(r);
    for (int c = 0; c < rect.width; ++c) {
      const int col = rect.x + c;
      const double l = L[col] / static_cast<double>(OccupancyGrid::kLogOddsScale);
      const double p = 1.0 - 1.0 / (1.0 + std::exp(l));
      cv::Vec3b colour = params.unknown_colour;
      if (O[col]) {
        const double shade = std::clamp((p_max - p) / (p_max - p_min), 0.0, 1.0);
        const auto grey = static_cast<uint8_t>(std::lround(255.0 * shade));
        colour = cv::Vec3b(grey, grey, grey);
      }
      // Stereo obstacles: the point layer's occupied cells in a fused render (what the fused
      // map holds), else the overlay counts.
      const bool stereo_obstacle =
          fused ? PL[col] > stereo_occupied : N[col] >= params.overlay_min_points;
      if (stereo_obstacle) {
        colour = params.overlay_colour;
        if (S[col] && SL[col] > sonar_occupied) colour = colour * 0.6;  // both senses agree
      }
      out[c] = colour;
    }
  }
  cv::flip(cells, cells, 0);
  const int k = params.pixels_per_cell;
  cv::Mat image;
  cv::resize(cells, image, cv::Size(), k, k, cv::INTER_NEAREST);

  const double res = grid.resolution_m();
  auto to_pixel = [&](double x, double y) {
    const double u = ((x - grid.origin_m().x()) / res - rect.x) * k;
    const double v = (rect.y + rect.height - (y - grid.origin_m().y()) / res) * k;
    return cv::Point(static_cast<int>(std::lround(u)), static_cast<int>(std::lround(v)));
  };
  const cv::Scalar path_colour(params.trajectory_colour[0], params.trajectory_colour[1],
                               params.trajectory_colour[2]);
  if (!trajectory.empty()) {
    std::vector<cv::Point> points;
    points.reserve(trajectory.size());
    for (const Pose2D& pose : trajectory) points.push_back(to_pixel(pose.x_m, pose.y_m));
    cv::polylines(image, points, false, path_colour, std::max(1, k / 2), cv::LINE_AA);
    cv::circle(image, points.front(), std::max(3, 2 * k),
               cv::Scalar(params.start_colour[0], params.start_colour[1], params.start_colour[2]),
               cv::FILLED, cv::LINE_AA);
    const Pose2D& end = trajectory.back();
    const double arrow_m = 0.3;
    cv::arrowedLine(image, points.back(),
                    to_pixel(end.x_m + arrow_m * std::cos(end.theta_rad),
                             end.y_m + arrow_m * std::sin(end.theta_rad)),
                    path_colour, std::max(1, k / 2), cv::LINE_AA, 0, 0.4);
  }
  if (params.draw_scale_bar) {
    const int bar = static_cast<int>(std::lround(k / res));  // 1 m in pixels
    if (bar + 20 < image.cols && image.rows > 30) {
      const cv::Point a(10, image.rows - 10), b(10 + bar, image.rows - 10);
      cv::line(image, a, b, cv::Scalar(0, 0, 0), 2);
      cv::putText(image, "1 m", a + cv::Point(0, -6), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                  cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    }
  }
  return image;
}

void save_map_png(const OccupancyGrid& grid, const std::vector<Pose2D>& trajectory,
                  const std::string& png_path, const MapRenderParams& params) {
  const cv::Mat image = render_map(grid, trajectory, params);
  std::vector<uint8_t> png;
  if (!cv::imencode(".png", image, png)) throw Error(png_path + ": PNG encoding failed");
  write_atomically(png_path, reinterpret_cast<const char*>(png.data()), png.size());
}

}  // namespace svnav
