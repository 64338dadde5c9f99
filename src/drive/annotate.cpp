// annotate_frame: the paper's Figure 5 view (disparity map with the near-obstacle blobs and the
// decision).
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstdio>
#include <string>

#include "svnav/drive.hpp"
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
  cv::applyColorMap(grey, out_bgr, cv::COLORMAP_JET);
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

}  // namespace svnav
