#include "svnav/segmenter.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include "svnav/error.hpp"
#include "svnav/triangulation.hpp"

namespace svnav {
namespace {

std::string num(double v) {
  std::string s = std::to_string(v);
  s.erase(s.find_last_not_of('0') + 1);
  if (!s.empty() && s.back() == '.') s.pop_back();
  return s;
}

// mask[u] = 255 where lo[u] <= d[u] <= hi. Separate function with restrict pointers so the
// compiler knows the mask does not alias the inputs and vectorises the loop.
void threshold_row(const int16_t* __restrict d, const int16_t* __restrict lo, int16_t hi,
                   uint8_t* __restrict mask, int width) {
  for (int u = 0; u < width; ++u) {
    mask[u] = static_cast<uint8_t>(-static_cast<int>((d[u] >= lo[u]) & (d[u] <= hi)));
  }
}

// Pixels of d[0..n) that hold a disparity (not kInvalidDisparity16); the compiler vectorises it.
int count_valid(const int16_t* __restrict d, int n) {
  int c = 0;
  for (int u = 0; u < n; ++u) c += d[u] != kInvalidDisparity16 ? 1 : 0;
  return c;
}

// Saturates to the int16 range of disparity maps.
int16_t clamp_px16(double v) {
  return static_cast<int16_t>(std::clamp(v, -32767.0, 32767.0));
}

}  // namespace

void SegmenterParams::validate() const {
  require(std::isfinite(min_depth_m) && min_depth_m > 0.0,
          "SegmenterParams.min_depth_m must be > 0, got " + num(min_depth_m));
  require(std::isfinite(max_depth_m) && max_depth_m > min_depth_m,
          "SegmenterParams.max_depth_m must be finite and > min_depth_m (" + num(min_depth_m) +
              "), got " + num(max_depth_m));
  require(dilation_size_px >= 1 && dilation_size_px <= 15 && dilation_size_px % 2 == 1,
          "SegmenterParams.dilation_size_px must be odd and in 1..15, got " +
              std::to_string(dilation_size_px));
  require(connectivity == 4 || connectivity == 8,
          "SegmenterParams.connectivity must be 4 or 8, got " + std::to_string(connectivity));
  require(min_area_px >= 1,
          "SegmenterParams.min_area_px must be >= 1, got " + std::to_string(min_area_px));
  require(std::isfinite(floor_margin_m) && floor_margin_m >= 0.0,
          "SegmenterParams.floor_margin_m must be >= 0, got " + num(floor_margin_m));
  require(std::isfinite(max_height_m) && max_height_m >= 0.0,
          "SegmenterParams.max_height_m must be >= 0 (0 disables), got " + num(max_height_m));
  require(max_height_m == 0.0 || !reject_floor || max_height_m > floor_margin_m,
          "SegmenterParams.max_height_m must exceed floor_margin_m (" + num(floor_margin_m) +
              "), got " + num(max_height_m));
  require(std::isfinite(min_support) && min_support >= 0.0 && min_support <= 1.0,
          "SegmenterParams.min_support must be in [0, 1], got " + num(min_support));
  require(support_window_px >= 3 && support_window_px <= 31 && support_window_px % 2 == 1,
          "SegmenterParams.support_window_px must be odd and in 3..31, got " +
              std::to_string(support_window_px));
  require(
      coverage_cell_px >= 2 && coverage_cell_px <= 64,
      "SegmenterParams.coverage_cell_px must be in 2..64, got " + std::to_string(coverage_cell_px));
  require(
      std::isfinite(coverage_min_valid) && coverage_min_valid > 0.0 && coverage_min_valid <= 1.0,
      "SegmenterParams.coverage_min_valid must be in (0, 1], got " + num(coverage_min_valid));
  require(
      coverage_strips >= 1 && coverage_strips <= 16,
      "SegmenterParams.coverage_strips must be in 1..16, got " + std::to_string(coverage_strips));
  require(std::isfinite(split_column_px),
          "SegmenterParams.split_column_px must be finite (negative = image middle)");
}

Segmenter::Segmenter(const StereoRig& rig, const SegmenterParams& params) : params_(params) {
  params_.validate();
  require(rig.image_size.width > 0 && rig.image_size.height > 0 && rig.image_size.width <= 32768 &&
              rig.image_size.height <= 32768,
          "Segmenter: StereoRig.image_size must be in 1..32768 px per side");
  require(rig.P1.rows == 3 && rig.P1.cols == 4 && rig.P1.type() == CV_64F,
          "Segmenter: StereoRig.P1 must be a 3x4 CV_64F matrix");
  require(rig.baseline_m > 0.0, "Segmenter: StereoRig.baseline_m must be > 0");
  image_size_ = rig.image_size;
  focal_px_ = rig.focal_px();
  require(focal_px_ > 0.0, "Segmenter: StereoRig focal_px() (P1(0,0)) must be > 0");
  principal_point_px_ = rig.principal_point_px();
  baseline_m_ = rig.baseline_m;
  T_robot_cam_ = rig.T_robot_cam;
  split_column_px_ =
      params_.split_column_px < 0.0 ? image_size_.width * 0.5 : params_.split_column_px;

  // Band edges in 1/16 px, rounded inwards so that every accepted pixel's depth is in the band.
  const double d_min_px = disparity_from_depth(focal_px_, baseline_m_, params_.max_depth_m);
  const double d_max_px = disparity_from_depth(focal_px_, baseline_m_, params_.min_depth_m);
  band_min_px16_ = static_cast<int>(std::ceil(d_min_px * kDisparityScale - 1e-9));
  band_max_px16_ = static_cast<int>(std::floor(d_max_px * kDisparityScale + 1e-9));
  require(band_max_px16_ <= std::numeric_limits<int16_t>::max(),
          "Segmenter: the band's largest disparity (" + num(d_max_px) +
              " px) does not fit a CV_16S disparity map; raise SegmenterParams.min_depth_m");
  require(band_min_px16_ <= band_max_px16_,
          "Segmenter: the depth band maps to less than 1/16 px of disparity");

  // Floor and overhead rejection as a per-pixel minimum disparity. Pixel (u, v) with disparity
  // d is the camera point p = (B / d) * r, r = (u - cx, v - cy, f); its height above the floor
  // is z = (B / d) * g + h with g = R_robot_cam.row(2) . r and h the camera height. For a limit
  // height m: z < m  <=>  d < B g / (m - h) when m < h (floor), and z > m  <=>  d < B g / (m - h)
  // when m > h (overhead). Both reject small disparities along a ray, so one lower bound per
  // pixel, max(band minimum, limits), covers the band and both rules.
  const double h = T_robot_cam_.translation().z();
  const bool floor_rule = params_.reject_floor;
  const bool height_rule = params_.max_height_m > 0.0;
  if (floor_rule) {
    require(h > params_.floor_margin_m,
            "Segmenter: the camera (T_robot_cam z = " + num(h) +
                " m) must be above SegmenterParams.floor_margin_m for floor rejection");
  }
  if (height_rule) {
    require(h < params_.max_height_m, "Segmenter: the camera (T_robot_cam z = " + num(h) +
                                          " m) must be below SegmenterParams.max_height_m");
  }
  if (floor_rule || height_rule) {
    const Eigen::Vector3d g_row = T_robot_cam_.linear().row(2).transpose();
    min_disparity_px16_.create(image_size_, CV_16S);
    for (int v = 0; v < image_size_.height; ++v) {
      auto* row = min_disparity_px16_.ptr<int16_t>(v);
      for (int u = 0; u < image_size_.width; ++u) {
        const Eigen::Vector3d r(u - principal_point_px_.x, v - principal_point_px_.y, focal_px_);
        const double g = g_row.dot(r);
        double lower = band_min_px16_;
        if (floor_rule) {
          lower = std::max(
              lower,
              std::floor(kDisparityScale * baseline_m_ * g / (params_.floor_margin_m - h)) + 1.0);
        }
        if (height_rule) {
          lower = std::max(
              lower,
              std::floor(kDisparityScale * baseline_m_ * g / (params_.max_height_m - h)) + 1.0);
        }
        row[u] = clamp_px16(lower);
      }
    }
  }
  // Coverage cells: each cell column's half (by its centre) and strip within the half.
  {
    const int width = image_size_.width, cell = params_.coverage_cell_px;
    const int cols = (width + cell - 1) / cell, k = params_.coverage_strips;
    cell_strip_.resize(static_cast<std::size_t>(cols));
    for (int c = 0; c < cols; ++c) {
      const int u0 = c * cell, w = std::min(cell, width - u0);
      const double centre = u0 + 0.5 * w;
      const int side = centre < split_column_px_ ? 0 : 1;
      const double start = side == 0 ? 0.0 : split_column_px_;
      const double span = side == 0 ? split_column_px_ : width - split_column_px_;
      const int strip =
          span > 0.0 ? std::clamp(static_cast<int>((centre - start) / span * k), 0, k - 1) : 0;
      cell_strip_[c] = side * k + strip;
    }
  }
  if (params_.dilation_size_px > 1) {
    dilation_kernel_ = cv::getStructuringElement(
        cv::MORPH_RECT, {params_.dilation_size_px, params_.dilation_size_px});
  }
}

const std::vector<Blob>& Segmenter::segment(const cv::Mat& disparity_px16) {
  require(disparity_px16.type() == CV_16SC1,
          "Segmenter::segment: disparity must be CV_16S (1/16 px)");
  require(disparity_px16.size() == image_size_,
          "Segmenter::segment: disparity is " + std::to_string(disparity_px16.cols) + "x" +
              std::to_string(disparity_px16.rows) + " but the rig's images are " +
              std::to_string(image_size_.width) + "x" + std::to_string(image_size_.height));
  // kInvalidDisparity16 is the int16 minimum, below every band, so invalid pixels drop out.
  if (min_disparity_px16_.empty()) {
    cv::inRange(disparity_px16, cv::Scalar(band_min_px16_), cv::Scalar(band_max_px16_), band_mask_);
  } else {
    // cv::inRange needs both bounds as arrays or both as scalars; a constant upper-bound image
    // would double the memory traffic, so this one pass compares against the per-pixel lower
    // bound and the scalar upper bound (the compiler vectorises it).
    band_mask_.create(image_size_, CV_8U);
    const int16_t hi = static_cast<int16_t>(band_max_px16_);
    const int width = image_size_.width, height = image_size_.height;
    for (int v = 0; v < height; ++v) {
      threshold_row(disparity_px16.ptr<int16_t>(v), min_disparity_px16_.ptr<int16_t>(v), hi,
                    band_mask_.ptr<uint8_t>(v), width);
    }
  }
  measure_coverage(disparity_px16);
  blobs_.clear();
  rejected_components_ = 0;
  if (cv::countNonZero(band_mask_) == 0) {  // the usual frame while driving: nothing near
    labels_.create(image_size_, CV_32S);
    if (labels_dirty_) labels_.setTo(cv::Scalar(0));
    labels_dirty_ = false;
    return blobs_;
  }
  labels_dirty_ = true;
  if (params_.min_support > 0.0) {
    // Mean of the 0/255 mask over the window (OpenCV's box filter: running sums, 8-bit out),
    // then keep the in-band pixels whose neighbourhood is dense enough.
    const int k = params_.support_window_px;
    cv::boxFilter(band_mask_, support_, CV_8U, {k, k}, {-1, -1}, true, cv::BORDER_CONSTANT);
    const double level = params_.min_support * 255.0;
    cv::compare(support_, cv::Scalar(std::max(0.0, std::ceil(level - 1e-9) - 0.5)), support_,
                cv::CMP_GT);
    cv::bitwise_and(band_mask_, support_, band_mask_);
    if (cv::countNonZero(band_mask_) == 0) {
      labels_.create(image_size_, CV_32S);
      labels_.setTo(cv::Scalar(0));
      labels_dirty_ = false;
      return blobs_;
    }
  }
  const cv::Mat* components_of = &band_mask_;
  if (!dilation_kernel_.empty()) {
    cv::dilate(band_mask_, dilated_mask_, dilation_kernel_, {-1, -1}, 1, cv::BORDER_CONSTANT,
               cv::Scalar(0));
    components_of = &dilated_mask_;
  }
  // Labels only: OpenCV 4.6's connectedComponentsWithStats costs ~2.3 ms per VGA frame even on
  // an empty mask (fixed per-call overhead, measured with 1 thread), connectedComponents ~0.3 ms;
  // the statistics the blobs need are gathered below in one pass over the foreground instead.
  const int n = cv::connectedComponents(*components_of, labels_, params_.connectivity, CV_32S);
  gather_runs(*components_of, n);
  collect_disparities(disparity_px16);
  for (int label = 1; label < n; ++label) {
    if (components_[label].slot < 0) {
      ++rejected_components_;
    } else {
      add_blob(label);
    }
  }
  std::sort(blobs_.begin(), blobs_.end(), [](const Blob& a, const Blob& b) {
    return a.area_px != b.area_px ? a.area_px > b.area_px : a.label < b.label;
  });
  return blobs_;
}

void Segmenter::measure_coverage(const cv::Mat& disparity_px16) {
  // One pass: valid pixels are summed per cell of the current cell row, then each cell is
  // judged and counted for the strip of the half its centre lies in (partial cells at the right
  // and bottom edges are judged on their own pixels).
  const int width = image_size_.width, height = image_size_.height;
  const int cell = params_.coverage_cell_px;
  const int cols = (width + cell - 1) / cell;
  const int k = params_.coverage_strips;
  cell_valid_.assign(static_cast<std::size_t>(cols), 0);
  constexpr int kMaxStrips = 16;  // SegmenterParams::validate
  int64_t confident[2 * kMaxStrips] = {}, cells[2 * kMaxStrips] = {};
  for (int v0 = 0; v0 < height; v0 += cell) {
    const int v1 = std::min(height, v0 + cell);
    std::fill(cell_valid_.begin(), cell_valid_.end(), 0);
    for (int v = v0; v < v1; ++v) {
      const int16_t* d = disparity_px16.ptr<int16_t>(v);
      for (int c = 0; c < cols; ++c) {
        const int u0 = c * cell;
        cell_valid_[c] += count_valid(d + u0, std::min(cell, width - u0));
      }
    }
    for (int c = 0; c < cols; ++c) {
      const int w = std::min(cell, width - c * cell);
      const int slot = cell_strip_[c];
      ++cells[slot];
      confident[slot] += cell_valid_[c] >= params_.coverage_min_valid * w * (v1 - v0) ? 1 : 0;
    }
  }
  // A half's fraction is that of its least confident strip (strips without cells are skipped;
  // a half without any cell has fraction 0).
  double fraction[2] = {0.0, 0.0};
  for (int side = 0; side < 2; ++side) {
    bool any = false;
    for (int j = side * k; j < side * k + k; ++j) {
      if (cells[j] == 0) continue;
      const double f = static_cast<double>(confident[j]) / cells[j];
      fraction[side] = any ? std::min(fraction[side], f) : f;
      any = true;
    }
  }
  coverage_.left_fraction = fraction[0];
  coverage_.right_fraction = fraction[1];
}

void Segmenter::gather_runs(const cv::Mat& components_of, int n) {
  components_.assign(static_cast<std::size_t>(n), ComponentStats{});
  runs_.clear();
  const int width = image_size_.width, height = image_size_.height;
  for (int v = 0; v < height; ++v) {
    const uint8_t* fg = components_of.ptr<uint8_t>(v);
    const uint8_t* in_band = band_mask_.ptr<uint8_t>(v);
    const int* lab = labels_.ptr<int>(v);
    int u = 0;
    while (u < width) {
      // Skip background eight pixels at a time (most of a frame is background).
      if (u + 8 <= width) {
        uint64_t word;
        std::memcpy(&word, fg + u, sizeof word);
        if (word == 0) {
          u += 8;
          continue;
        }
      }
      if (!fg[u]) {
        ++u;
        continue;
      }
      // A run of foreground pixels in one row is connected, so it is one component. memchr
      // finds its end with SIMD; the in-band count and sum below vectorise.
      const int start = u;
      const void* zero = std::memchr(fg + start, 0, static_cast<std::size_t>(width - start));
      u = zero ? static_cast<int>(static_cast<const uint8_t*>(zero) - fg) : width;
      int support = 0;
      int sum_u = 0;  // < width^2 / 2 fits: width <= 32768 (constructor)
      for (int k = start; k < u; ++k) {
        const int in = in_band[k] & 1;
        support += in;
        sum_u += in * k;
      }
      const int label = lab[start];
      ComponentStats& c = components_[label];
      c.area += u - start;
      c.x0 = std::min(c.x0, start);
      c.x1 = std::max(c.x1, u - 1);
      if (c.y0 < 0) c.y0 = v;
      c.y1 = v;
      c.support += support;
      c.sum_u += sum_u;
      c.sum_v += static_cast<int64_t>(support) * v;
      if (support > 0) runs_.push_back({v, start, u, label});
    }
  }
  // Components with enough in-band pixels get a disparity histogram (band values only, exact
  // to 1/16 px): the median then costs one pass over the histogram, not a selection over the
  // pixels.
  int slots = 0;
  for (ComponentStats& c : components_) {
    if (c.support >= params_.min_area_px) c.slot = slots++;
  }
  const std::size_t bins = static_cast<std::size_t>(band_max_px16_ - band_min_px16_ + 1);
  if (histograms_.size() < bins * slots) histograms_.resize(bins * slots);
  std::fill(histograms_.begin(), histograms_.begin() + bins * slots, 0);
}

void Segmenter::collect_disparities(const cv::Mat& disparity_px16) {
  const std::size_t bins = static_cast<std::size_t>(band_max_px16_ - band_min_px16_ + 1);
  for (const Run& run : runs_) {
    const int slot = components_[run.label].slot;
    if (slot < 0) continue;
    int* hist = histograms_.data() + bins * slot - band_min_px16_;
    const uint8_t* in_band = band_mask_.ptr<uint8_t>(run.v);
    const int16_t* d = disparity_px16.ptr<int16_t>(run.v);
    for (int u = run.u0; u < run.u1; ++u) {
      if (in_band[u]) ++hist[d[u]];
    }
  }
}

void Segmenter::add_blob(int label) {
  const ComponentStats& c = components_[label];
  const int area = c.support;
  Blob blob;
  blob.label = label;
  blob.bbox_px = {c.x0, c.y0, c.x1 - c.x0 + 1, c.y1 - c.y0 + 1};
  blob.centre_px = {static_cast<double>(c.sum_u) / area, static_cast<double>(c.sum_v) / area};
  blob.area_px = area;
  blob.filled_area_px = c.area;
  // Median: the element of rank area / 2 in ascending disparity (the upper middle for an even
  // count); maximum: the highest non-empty bin.
  const int bins = band_max_px16_ - band_min_px16_ + 1;
  const int* hist = histograms_.data() + static_cast<std::size_t>(bins) * c.slot;
  int median_bin = 0, seen = 0;
  while (seen + hist[median_bin] <= area / 2) seen += hist[median_bin++];
  int max_bin = bins - 1;
  while (hist[max_bin] == 0) --max_bin;
  assert(median_bin <= max_bin);
  const double median_px = static_cast<double>(band_min_px16_ + median_bin) / kDisparityScale;
  const double max_px = static_cast<double>(band_min_px16_ + max_bin) / kDisparityScale;
  blob.median_depth_m = depth_from_disparity(focal_px_, baseline_m_, median_px);
  blob.min_depth_m = depth_from_disparity(focal_px_, baseline_m_, max_px);
  const double z = blob.median_depth_m;
  const Eigen::Vector3d p_cam((blob.centre_px.x - principal_point_px_.x) * z / focal_px_,
                              (blob.centre_px.y - principal_point_px_.y) * z / focal_px_, z);
  blob.position_robot_m = T_robot_cam_ * p_cam;
  if (params_.side_rule == SideRule::ImageHalf) {
    blob.side = blob.centre_px.x < split_column_px_ ? ImageSide::Left : ImageSide::Right;
  } else {
    blob.side = blob.position_robot_m.y() > 0.0 ? ImageSide::Left : ImageSide::Right;
  }
  blobs_.push_back(blob);
}

}  // namespace svnav
