// Rectifier (fixed-point remap maps), point rectification and vertical misalignment.
#include "svnav/rectify.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <string>

#include "calibration/remap_kernels.hpp"
#include "svnav/error.hpp"

namespace svnav {
namespace {

std::string size_text(cv::Size s) {
  return std::to_string(s.width) + "x" + std::to_string(s.height);
}

void check_size(const cv::Mat& image, cv::Size expected, const char* which) {
  if (image.size() != expected)
    throw Error(std::string("Rectifier: ") + which + " image is " + size_text(image.size()) +
                ", the rig was calibrated for " + size_text(expected));
}

}  // namespace

void RectifierParams::validate() const {
  try {
    detail::remap_kernels_for(simd_target);
  } catch (const Error& e) {
    throw Error(std::string("RectifierParams.simd_target: ") + e.what());
  }
}

namespace {

/// Row stride of the padded source: the image, a black column on each side and 64 more bytes
/// the kernel may read past the last neighbour (its permute path reads a vector and 2 bytes; a
/// 128-byte slack in the pair image allows it for vectors of up to 32 lanes).
std::ptrdiff_t padded_stride(cv::Size size) {
  return (size.width + 2 + 64 + 63) / 64 * 64;
}

/// Output rows the kernel remaps at a time: the source rows a strip reads are converted (BGR to
/// grey) and interleaved just before, so the kernel reads them from the cache.
constexpr int kStripRows = 16;

}  // namespace

Rectifier::Table Rectifier::make_table(const cv::Mat& map1, const cv::Mat& map2) {
  Table t;
  const cv::Size size = map1.size();
  const std::ptrdiff_t stride = padded_stride(size);
  if (2 * stride * (size.height + 1) > detail::kRemapMaxPairBytes) return t;
  t.entries.resize(static_cast<std::size_t>(size.area()));
  int rows_end = 1;
  for (int y = 0; y < size.height; ++y) {
    const auto* xy = map1.ptr<cv::Vec2s>(y);
    const auto* frac = map2.ptr<uint16_t>(y);
    uint32_t* entries = t.entries.data() + static_cast<std::size_t>(y) * size.width;
    for (int x = 0; x < size.width; ++x) {
      entries[x] = detail::pack_remap_entry(xy[x][0], xy[x][1], frac[x] & (cv::INTER_TAB_SIZE2 - 1),
                                            size.width, size.height, stride);
      // Source rows sy and sy + 1 (none outside the image; row 0 for pixels wholly outside).
      if (entries[x] != 0) rows_end = std::max(rows_end, std::min(xy[x][1] + 2, size.height));
    }
    if ((y + 1) % kStripRows == 0 || y + 1 == size.height) t.source_rows_end.push_back(rows_end);
  }
  return t;
}

Rectifier::Rectifier(const StereoRig& rig, const RectifierParams& params)
    : image_size_(rig.image_size), pass_through_(!rig.rectify) {
  rig.validate();
  params.validate();
  const detail::RemapKernels kernels = detail::remap_kernels_for(params.simd_target);
  simd_target_ = kernels.name;
  pair_rows_kernel_ = kernels.pair_rows;
  remap_kernel_ = kernels.remap;
  if (pass_through_) return;
  cv::initUndistortRectifyMap(rig.K1, rig.D1, rig.R1, rig.P1, image_size_, CV_16SC2, map1_left_,
                              map2_left_);
  cv::initUndistortRectifyMap(rig.K2, rig.D2, rig.R2, rig.P2, image_size_, CV_16SC2, map1_right_,
                              map2_right_);
  left_table_ = make_table(map1_left_, map2_left_);
  right_table_ = make_table(map1_right_, map2_right_);
  if (!left_table_.entries.empty()) {
    // Black border and slack, written once: rectification only ever writes the interior.
    const int stride = static_cast<int>(padded_stride(image_size_));
    scratch_.padded = cv::Mat::zeros(image_size_.height + 2, stride, CV_8UC1);
    scratch_.pairs = cv::Mat::zeros(image_size_.height + 1, 2 * stride, CV_8UC1);
  }
}

void Rectifier::remap_grey(const cv::Mat& in, const Table& table, cv::Mat& out) {
  const int w = image_size_.width, h = image_size_.height;
  out.create(image_size_, CV_8UC1);
  detail::PairRowsJob pairs;
  pairs.padded = scratch_.padded.data;
  pairs.padded_stride = static_cast<std::ptrdiff_t>(scratch_.padded.step);
  pairs.columns = w + 2;
  pairs.pairs = scratch_.pairs.data;
  detail::RemapJob job;
  job.pairs = scratch_.pairs.data;
  job.row_slack = 2 * (pairs.padded_stride - w - 1);
  job.table = table.entries.data();
  job.width = w;
  job.dst = out.data;
  job.dst_stride = static_cast<std::ptrdiff_t>(out.step);
  int converted = 0;  // source rows [0, converted) are in the scratch buffers
  for (std::size_t strip = 0; strip < table.source_rows_end.size(); ++strip) {
    const int rows_end = std::max(converted, table.source_rows_end[strip]);
    if (rows_end > converted) {
      // Written in place: create() in cvtColor/copyTo is a no-op for the ROI's size and type.
      cv::Mat src = in.rowRange(converted, rows_end);
      cv::Mat dst = scratch_.padded(cv::Rect(1, converted + 1, w, rows_end - converted));
      const uchar* dst_data = dst.data;
      if (in.type() == CV_8UC3) {
        cv::cvtColor(src, dst, cv::COLOR_BGR2GRAY);
      } else {
        src.copyTo(dst);
      }
      assert(dst.data == dst_data && "Rectifier: the padded source was reallocated");
      (void)dst_data;
      // Pair row r holds source rows r - 1 and r; the last one (h) the last row and the border.
      pairs.pairs =
          scratch_.pairs.data + static_cast<std::ptrdiff_t>(scratch_.pairs.step) * converted;
      pairs.padded =
          scratch_.padded.data + static_cast<std::ptrdiff_t>(scratch_.padded.step) * converted;
      pairs.rows = (rows_end == h ? h + 1 : rows_end) - converted;
      pair_rows_kernel_(pairs);
      converted = rows_end;
    }
    job.y0 = static_cast<int>(strip) * kStripRows;
    job.y1 = std::min(job.y0 + kStripRows, h);
    remap_kernel_(job);
  }
}

void Rectifier::rectify(const cv::Mat& left, const cv::Mat& right, cv::Mat& left_out,
                        cv::Mat& right_out) {
  check_size(left, image_size_, "left");
  check_size(right, image_size_, "right");
  require(left.data != left_out.data && right.data != right_out.data,
          "Rectifier::rectify: the outputs must not alias the inputs");
  if (pass_through_) {
    left.copyTo(left_out);
    right.copyTo(right_out);
    return;
  }
  if (!left_table_.entries.empty() && left.type() == CV_8UC1 && right.type() == CV_8UC1) {
    remap_grey(left, left_table_, left_out);
    remap_grey(right, right_table_, right_out);
    return;
  }
  // remap calls create() on the output: a no-op when size and type are unchanged.
  cv::remap(left, left_out, map1_left_, map2_left_, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  cv::remap(right, right_out, map1_right_, map2_right_, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
}

void Rectifier::rectify_grey(const cv::Mat& left, const cv::Mat& right, cv::Mat& left_grey_out,
                             cv::Mat& right_grey_out) {
  check_size(left, image_size_, "left");
  check_size(right, image_size_, "right");
  if (left.type() != right.type() || (left.type() != CV_8UC1 && left.type() != CV_8UC3))
    throw Error("Rectifier::rectify_grey: images must both be CV_8UC1 or both CV_8UC3 (BGR)");
  require(left.data != left_grey_out.data && right.data != right_grey_out.data,
          "Rectifier::rectify_grey: the outputs must not alias the inputs");
  if (left.type() == CV_8UC1) {
    rectify(left, right, left_grey_out, right_grey_out);
  } else if (!pass_through_ && !left_table_.entries.empty()) {
    remap_grey(left, left_table_, left_grey_out);
    remap_grey(right, right_table_, right_grey_out);
  } else if (pass_through_) {
    cv::cvtColor(left, left_grey_out, cv::COLOR_BGR2GRAY);
    cv::cvtColor(right, right_grey_out, cv::COLOR_BGR2GRAY);
  } else {
    // Too large for the kernel's tables: grey first, then cv::remap.
    cv::cvtColor(left, scratch_.grey, cv::COLOR_BGR2GRAY);
    cv::remap(scratch_.grey, left_grey_out, map1_left_, map2_left_, cv::INTER_LINEAR,
              cv::BORDER_CONSTANT);
    cv::cvtColor(right, scratch_.grey, cv::COLOR_BGR2GRAY);
    cv::remap(scratch_.grey, right_grey_out, map1_right_, map2_right_, cv::INTER_LINEAR,
              cv::BORDER_CONSTANT);
  }
}

void Rectifier::rectify(const StereoFrame& in, StereoFrame& out) {
  rectify(in.left, in.right, out.left, out.right);
  out.stamp_ns = in.stamp_ns;
  out.sequence = in.sequence;
}

void rectify_points(const StereoRig& rig, bool right_camera, const std::vector<cv::Point2f>& in,
                    std::vector<cv::Point2f>& out) {
  if (in.empty()) {
    out.clear();
    return;
  }
  if (right_camera)
    cv::undistortPoints(in, out, rig.K2, rig.D2, rig.R2, rig.P2);
  else
    cv::undistortPoints(in, out, rig.K1, rig.D1, rig.R1, rig.P1);
}

void to_rectifier_output(const StereoRig& rig, bool right_camera,
                         const std::vector<cv::Point2f>& in, std::vector<cv::Point2f>& out) {
  if (rig.rectify) {
    rectify_points(rig, right_camera, in, out);
  } else if (&out != &in) {
    out = in;
  }
}

void VerticalMisalignmentAccumulator::add(const std::vector<cv::Point2f>& left_px,
                                          const std::vector<cv::Point2f>& right_px) {
  require(left_px.size() == right_px.size(),
          "VerticalMisalignmentAccumulator::add: left_px and right_px differ in length (" +
              std::to_string(left_px.size()) + " and " + std::to_string(right_px.size()) + ")");
  for (size_t i = 0; i < left_px.size(); ++i) {
    const double d = static_cast<double>(left_px[i].y) - right_px[i].y;
    sum_ += d;
    sum_sq_ += d * d;
    max_abs_ = std::max(max_abs_, std::abs(d));
    ++n_;
  }
}

VerticalMisalignment VerticalMisalignmentAccumulator::result() const {
  VerticalMisalignment m;
  if (n_ == 0) return m;
  m.rms_px = std::sqrt(sum_sq_ / n_);
  m.mean_px = sum_ / n_;
  m.max_abs_px = max_abs_;
  m.points = n_;
  return m;
}

}  // namespace svnav
