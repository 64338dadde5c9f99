// annotate_frame: the paper's Figure 5 view (disparity map with the near-obstacle blobs and the
// decision).
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "svnav/drive.hpp"
#include "svnav/error.hpp"
#include "svnav/triangulation.hpp"

namespace svnav {

void annotate_frame(const cv::Mat& disparity_px16, const cv::Mat& band_mask,
                    const std::vector<Blob>& blobs, double split_column_px,
                    const Decision& decision, int num_disparities, cv::Mat& out_bgr) {
  CV_Assert(disparity_px16.type() == CV_16SC1);
  CV_Assert(band_mask.empty() ||
            (band_mask.type() == CV_8UC1 && band_mask.size() == disparity_px16.size()));
  // False colour: 0 px dark blue .. num_disparities px red; invalid black.
  cv::Mat grey;
  const double scale = 255.0 / (kDisparityScale * std::max(1, num_disparities));
  disparity_px16.convertTo(grey, CV_8U, scale);
  // The colour map is looked up here, serially, instead of cv::applyColorMap on the whole
  // frame: that runs a parallel region on OpenCV's worker threads, which keep the scheduling of
  // the thread that made them (normal priority). The live view's encoder draws this view at
  // SCHED_IDLE; its colour map would otherwise run at normal priority on the workers and
  // compete with the drive loop (and while it holds OpenCV's process-wide parallel region, a
  // parallel region the loop starts runs serially). applyColorMap on a 256-entry ramp (below
  // OpenCV's threshold for going parallel) gives the same table.
  cv::Mat ramp(1, 256, CV_8UC1), table;
  for (int i = 0; i < 256; ++i) ramp.at<uint8_t>(0, i) = static_cast<uint8_t>(i);
  cv::applyColorMap(ramp, table, cv::COLORMAP_JET);
  out_bgr.create(grey.size(), CV_8UC3);
  const auto* lut = table.ptr<cv::Vec3b>(0);
  for (int y = 0; y < grey.rows; ++y) {
    const uint8_t* g = grey.ptr<uint8_t>(y);
    cv::Vec3b* o = out_bgr.ptr<cv::Vec3b>(y);
    for (int x = 0; x < grey.cols; ++x) o[x] = lut[g[x]];
  }
  out_bgr.setTo(cv::Scalar::all(0), disparity_px16 == kInvalidDisparity16);
  if (!band_mask.empty()) out_bgr.setTo(cv::Scalar(255, 255, 255), band_mask);

  const int w = out_bgr.cols, h = out_bgr.rows;
  const int split = static_cast<int>(split_column_px);
  cv::line(out_bgr, {split, 0}, {split, h - 1}, cv::Scalar(200, 200, 200), 1);
  for (const Blob& b : blobs) {
    const cv::Scalar colour =
        b.side == ImageSide::Left ? cv::Scalar(0, 255, 0) : cv::Scalar(255, 0, 255);
    cv::rectangle(out_bgr, b.bbox_px, colour, 2);
    const cv::Point c(static_cast<int>(b.centre_px.x), static_cast<int>(b.centre_px.y));
    cv::drawMarker(out_bgr, c, cv::Scalar(0, 0, 255), cv::MARKER_CROSS, 16, 2);
    char label[64];
    std::snprintf(label, sizeof label, "%.2f m %d px", b.median_depth_m, b.area_px);
    // Above the box, or inside it when the box reaches up to the banner.
    const int label_y = b.bbox_px.y >= 40 ? b.bbox_px.y - 4 : b.bbox_px.y + 40;
    cv::putText(out_bgr, label, {b.bbox_px.x + 3, label_y}, cv::FONT_HERSHEY_SIMPLEX, 0.45, colour,
                1, cv::LINE_AA);
  }
  // Halves vision cannot see (too few confident cells): marked, the policy drives on the sonars.
  for (int side = 0; side < 2; ++side) {
    const bool unknown = side == 0 ? decision.left_unknown : decision.right_unknown;
    if (!unknown) continue;
    const int x0 = side == 0 ? 0 : split, x1 = side == 0 ? split : w;
    for (int y = 30 - (x1 - x0); y < h; y += 24) {  // diagonal hatching
      cv::line(out_bgr, {x0, y}, {x1, y + (x1 - x0)}, cv::Scalar(0, 200, 255), 1);
    }
    cv::putText(out_bgr, "unknown", {x0 + 8, h / 2}, cv::FONT_HERSHEY_SIMPLEX, 0.8,
                cv::Scalar(0, 200, 255), 2, cv::LINE_AA);
  }
  // Decision banner.
  cv::rectangle(out_bgr, {0, 0}, {w - 1, 22}, cv::Scalar(0, 0, 0), cv::FILLED);
  char view[64];
  std::snprintf(view, sizeof view, ", view L %.2f R %.2f", decision.view.left_fraction,
                decision.view.right_fraction);
  const std::string head = std::string(to_string(decision.action)) + "  (" +
                           to_string(decision.reason) + ", vision " +
                           to_string(decision.vision.action) + view + ")";
  cv::putText(out_bgr, head, {6, 16}, cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(255, 255, 255), 1,
              cv::LINE_AA);
}

void annotate_source(const FrameResult& frame, cv::Mat& out_bgr) {
  CV_Assert(out_bgr.type() == CV_8UC3);
  cv::rectangle(out_bgr, {0, 0}, {out_bgr.cols - 1, 22}, cv::Scalar(0, 0, 0), cv::FILLED);
  const cv::Scalar colour = frame.source == CommandSource::Operator ? cv::Scalar(0, 200, 255)
                            : frame.source == CommandSource::Path   ? cv::Scalar(255, 200, 120)
                                                                    : cv::Scalar(255, 255, 255);
  // The reason line is long: the source and the decision's first words fit the banner.
  std::string text = frame.reason;
  if (text.size() > 70) text = text.substr(0, 67) + "...";
  cv::putText(out_bgr, text, {6, 16}, cv::FONT_HERSHEY_SIMPLEX, 0.5, colour, 1, cv::LINE_AA);
}

void annotate_plan_inset(const PlanningGrid& grid, const Pose2D& pose,
                         const std::vector<Eigen::Vector2d>& path_m,
                         const std::optional<Eigen::Vector2d>& goal_m, cv::Mat& out_bgr) {
  CV_Assert(out_bgr.type() == CV_8UC3);
  if (out_bgr.cols < 200 || out_bgr.rows < 200 || grid.cells.empty()) return;
  const int size = std::min(180, std::min(out_bgr.cols, out_bgr.rows) / 2);
  const double half_m = 3.0, px_per_m = size / (2.0 * half_m);
  cv::Mat inset = out_bgr(cv::Rect(out_bgr.cols - size - 4, out_bgr.rows - size - 4, size, size));
  // Robot frame, heading up: image (u right, v down) = (-y_robot, -x_robot) * scale + centre.
  const double c = std::cos(pose.theta_rad), s = std::sin(pose.theta_rad);
  const auto to_px = [&](const Eigen::Vector2d& w) {
    const double dx = w.x() - pose.x_m, dy = w.y() - pose.y_m;
    const double xr = c * dx + s * dy, yr = -s * dx + c * dy;
    return cv::Point2d(size / 2.0 - yr * px_per_m, size / 2.0 - xr * px_per_m);
  };
  const cv::Vec3b colours[4] = {{255, 255, 255}, {150, 150, 150}, {170, 170, 255}, {0, 0, 0}};
  for (int v = 0; v < size; ++v) {
    cv::Vec3b* row = inset.ptr<cv::Vec3b>(v);
    for (int u = 0; u < size; ++u) {
      const double yr = (size / 2.0 - (u + 0.5)) / px_per_m,
                   xr = (size / 2.0 - (v + 0.5)) / px_per_m;
      const Eigen::Vector2d w(pose.x_m + c * xr - s * yr, pose.y_m + s * xr + c * yr);
      const auto cell = grid.cell_at(w);
      row[u] = cell ? colours[std::min<int>(3, grid.cells.at<uint8_t>(*cell))] : colours[1];
    }
  }
  for (std::size_t i = 1; i < path_m.size(); ++i) {
    cv::line(inset, to_px(path_m[i - 1]), to_px(path_m[i]), cv::Scalar(255, 90, 0), 2, cv::LINE_AA);
  }
  if (goal_m) {
    cv::Point2d g = to_px(*goal_m);
    const cv::Point2d centre(size / 2.0, size / 2.0);
    const double r = std::max(std::abs(g.x - centre.x), std::abs(g.y - centre.y));
    if (r > size / 2.0 - 6) {  // off the inset: an arrow on its edge towards the goal
      g = centre + (g - centre) * ((size / 2.0 - 6) / r);
      cv::arrowedLine(inset, centre + (g - centre) * 0.7, g, cv::Scalar(200, 0, 200), 2,
                      cv::LINE_AA, 0, 0.4);
    } else {
      cv::circle(inset, g, 5, cv::Scalar(200, 0, 200), cv::FILLED, cv::LINE_AA);
    }
  }
  // The rover: a triangle pointing up.
  const cv::Point tri[3] = {
      {size / 2, size / 2 - 7}, {size / 2 - 5, size / 2 + 5}, {size / 2 + 5, size / 2 + 5}};
  cv::fillConvexPoly(inset, tri, 3, cv::Scalar(40, 40, 220), cv::LINE_AA);
  cv::rectangle(inset, {0, 0}, {size - 1, size - 1}, cv::Scalar(0, 0, 0), 1);
}

cv::Mat render_plan_map(const PlanningMap& map, const std::vector<Pose2D>& trajectory,
                        const std::vector<Eigen::Vector2d>& path_m,
                        const std::optional<Eigen::Vector2d>& goal_m, double goal_tolerance_m,
                        int pixels_per_cell) {
  const OccupancyGrid& occ = map.occupancy();
  require(!occ.empty(), "render_plan_map: the online map is empty (no reading yet)");
  MapRenderParams rp;
  rp.pixels_per_cell = pixels_per_cell;
  rp.margin_cells = -1;  // the whole grid: pixel positions follow from the grid's origin
  rp.fuse_point_layer = true;
  cv::Mat img = render_map(occ, trajectory, rp);
  const double res = occ.resolution_m();
  const int ppc = pixels_per_cell;
  const auto to_px = [&](const Eigen::Vector2d& w) {
    return cv::Point2d((w.x() - occ.origin_m().x()) / res * ppc,
                       (occ.rows() - (w.y() - occ.origin_m().y()) / res) * ppc);
  };
  // Inflated cells (the band the planner keeps the rover's centre out of), tinted red.
  const PlanningGrid& g = map.grid();
  for (int row = 0; row < occ.rows(); ++row) {
    for (int col = 0; col < occ.cols(); ++col) {
      const auto cell = g.cell_at(occ.cell_center(row, col));
      if (!cell || g.cells.at<uint8_t>(*cell) != PlanningGrid::kInflated) continue;
      const cv::Rect box(col * ppc, (occ.rows() - 1 - row) * ppc, ppc, ppc);
      cv::Mat roi = img(box);
      roi = roi * 0.6 + cv::Scalar(60, 60, 255) * 0.4;
    }
  }
  const int thick = std::max(1, ppc / 2);
  for (std::size_t i = 1; i < path_m.size(); ++i) {
    cv::line(img, to_px(path_m[i - 1]), to_px(path_m[i]), cv::Scalar(255, 90, 0), thick,
             cv::LINE_AA);
  }
  if (goal_m) {
    const cv::Point2d p = to_px(*goal_m);
    cv::circle(img, p, std::max(3, 2 * ppc), cv::Scalar(200, 0, 200), cv::FILLED, cv::LINE_AA);
    if (goal_tolerance_m > 0.0) {
      cv::circle(img, p, static_cast<int>(goal_tolerance_m / res * ppc), cv::Scalar(200, 0, 200), 1,
                 cv::LINE_AA);
    }
  }
  return img;
}

void save_plan_png(const DriveSession& session, const std::vector<Pose2D>& trajectory,
                   const std::string& png_path) {
  const PlanningMap* map = session.planning_map();
  require(map != nullptr, "save_plan_png: the session does not plan (no online map)");
  const cv::Mat img =
      render_plan_map(*map, trajectory, session.planned_path_m(), session.goal(),
                      session.params().planning.navigator.follower.goal_tolerance_m);
  const std::string tmp = png_path + ".tmp.png";
  require(cv::imwrite(tmp, img), "cannot write " + tmp);
  std::error_code ec;
  std::filesystem::rename(tmp, png_path, ec);
  require(!ec, "cannot rename " + tmp + " to " + png_path + ": " + ec.message());
}

}  // namespace svnav
