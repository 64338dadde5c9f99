// BlockMatcher: parameter checks, the svnav backend's orchestration (grey conversion, prefilter,
// padding, row bands, speckle filter) and the OpenCV backends.
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstring>
#include <optional>
#include <string>
#include <vector>

#include "matcher/kernels.hpp"
#include "matcher/speckle.hpp"
#include "matcher/worker_pool.hpp"
#include "svnav/error.hpp"
#include "svnav/matcher.hpp"

namespace svnav {

static_assert(detail::kInvalidDisparity16Value == kInvalidDisparity16,
              "kernels and triangulation.hpp disagree on the invalid disparity");

namespace {

std::string got(int v) {
  return ", got " + std::to_string(v);
}

bool is_opencv(MatcherBackend b) {
  return b == MatcherBackend::kOpenCvBM || b == MatcherBackend::kOpenCvSGBM;
}

// Pointer into `buffer` (resized only when too small) aligned for any SIMD target.
template <class T>
T* aligned_scratch(cv::Mat& buffer, std::size_t count) {
  constexpr std::size_t kAlign = 128;
  const std::size_t bytes = count * sizeof(T) + kAlign;
  if (buffer.empty() || buffer.total() < bytes) buffer.create(1, static_cast<int>(bytes), CV_8U);
  return reinterpret_cast<T*>(cv::alignPtr(buffer.data, static_cast<int>(kAlign)));
}

}  // namespace

void MatcherParams::validate() const {
  const std::string p = "MatcherParams.";
  require(backend == MatcherBackend::kSvnav || is_opencv(backend),
          p + "backend must be kSvnav, kOpenCvBM or kOpenCvSGBM" + got(static_cast<int>(backend)));
  require(
      prefilter == Prefilter::kNormalizedResponse || prefilter == Prefilter::kXSobel,
      p + "prefilter must be kNormalizedResponse or kXSobel" + got(static_cast<int>(prefilter)));
  require(prefilter_size % 2 == 1 && prefilter_size >= 5 && prefilter_size <= 255,
          p + "prefilter_size must be odd and in 5..255" + got(prefilter_size));
  require(prefilter_cap >= 1 && prefilter_cap <= 63,
          p + "prefilter_cap must be in 1..63" + got(prefilter_cap));
  require(presmooth_sigma_px == 0.0 || (presmooth_sigma_px >= 0.3 && presmooth_sigma_px <= 5.0),
          p + "presmooth_sigma_px must be 0 (off) or in 0.3..5, got " +
              std::to_string(presmooth_sigma_px));
  require(window % 2 == 1 && window >= 5 && window <= 21,
          p + "window must be odd and in 5..21" + got(window));
  require(num_disparities >= 1, p + "num_disparities must be >= 1" + got(num_disparities));
  if (is_opencv(backend)) {
    require(num_disparities % 16 == 0,
            p + "num_disparities must be a multiple of 16 for the OpenCV backends" +
                got(num_disparities));
  }
  // Every disparity d of the range, and d * 16 with sub-pixel offsets, must fit in int16 without
  // reaching kInvalidDisparity16.
  require(
      min_disparity >= -2047 && min_disparity + num_disparities - 1 <= 2047,
      p + "min_disparity .. min_disparity + num_disparities - 1 must lie in -2047..2047 px, got " +
          std::to_string(min_disparity) + ".." +
          std::to_string(min_disparity + num_disparities - 1));
  require(texture_threshold >= 0, p + "texture_threshold must be >= 0" + got(texture_threshold));
  require(uniqueness_ratio >= 0, p + "uniqueness_ratio must be >= 0" + got(uniqueness_ratio));
  require(lr_max_diff <= 2047,
          p + "lr_max_diff must be <= 2047 (negative disables)" + got(lr_max_diff));
  require(speckle_window >= 0, p + "speckle_window must be >= 0" + got(speckle_window));
  require(speckle_range >= 0 && speckle_range <= 2047,
          p + "speckle_range must be in 0..2047" + got(speckle_range));
  require(threads >= 1 && threads <= 64, p + "threads must be in 1..64" + got(threads));
  require(sgbm_p1 >= 0, p + "sgbm_p1 must be >= 0" + got(sgbm_p1));
  require(sgbm_p2 >= 0, p + "sgbm_p2 must be >= 0" + got(sgbm_p2));
  const int p1 = sgbm_p1 > 0 ? sgbm_p1 : 8 * window * window;
  const int p2 = sgbm_p2 > 0 ? sgbm_p2 : 32 * window * window;
  require(p2 > p1, p + "sgbm_p2 must exceed sgbm_p1 (0 = default), got sgbm_p1 = " +
                       std::to_string(sgbm_p1) + ", sgbm_p2 = " + std::to_string(sgbm_p2));
  if (!simd_target.empty()) {
    const auto names = detail::available_target_names();
    if (std::find(names.begin(), names.end(), simd_target) == names.end()) {
      std::string list;
      for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
      throw Error(p + "simd_target must be empty or one of " + list + ", got '" + simd_target +
                  "'");
    }
  }
}

cv::Ptr<cv::StereoBM> make_opencv_stereo_bm(const MatcherParams& params) {
  MatcherParams p = params;
  p.backend = MatcherBackend::kOpenCvBM;
  p.validate();
  auto bm = cv::StereoBM::create(p.num_disparities, p.window);
  bm->setMinDisparity(p.min_disparity);
  bm->setPreFilterType(p.prefilter == Prefilter::kXSobel
                           ? cv::StereoBM::PREFILTER_XSOBEL
                           : cv::StereoBM::PREFILTER_NORMALIZED_RESPONSE);
  bm->setPreFilterSize(p.prefilter_size);
  bm->setPreFilterCap(p.prefilter_cap);
  bm->setTextureThreshold(p.texture_threshold);
  bm->setUniquenessRatio(p.uniqueness_ratio);
  bm->setDisp12MaxDiff(p.lr_max_diff < 0 ? -1 : p.lr_max_diff);
  bm->setSpeckleWindowSize(p.speckle_window);
  // StereoBM compares raw 1/16 px values in its speckle filter (StereoSGBM scales by 16).
  bm->setSpeckleRange(p.speckle_range * kDisparityScale);
  return bm;
}

cv::Ptr<cv::StereoSGBM> make_opencv_stereo_sgbm(const MatcherParams& params) {
  MatcherParams p = params;
  p.backend = MatcherBackend::kOpenCvSGBM;
  p.validate();
  const int p1 = p.sgbm_p1 > 0 ? p.sgbm_p1 : 8 * p.window * p.window;
  const int p2 = p.sgbm_p2 > 0 ? p.sgbm_p2 : 32 * p.window * p.window;
  return cv::StereoSGBM::create(p.min_disparity, p.num_disparities, p.window, p1, p2,
                                p.lr_max_diff < 0 ? -1 : p.lr_max_diff, p.prefilter_cap,
                                p.uniqueness_ratio, p.speckle_window, p.speckle_range);
}

std::vector<std::string> available_simd_targets() {
  return detail::available_target_names();
}

struct BlockMatcher::Impl {
  MatcherParams params;
  detail::Kernels kernels;
  std::optional<detail::WorkerPool> pool;

  // Scratch, kept between frames.
  cv::Mat grey[2];    // colour inputs converted to grey
  cv::Mat smooth[2];  // grey inputs after presmooth_sigma_px
  cv::Mat padded[2];  // prefiltered images with replicated borders
  cv::Mat prefilter_scratch;
  cv::Mat band_scratch;  // per band: MatchJob arrays
  detail::SpeckleFilter speckle;
  cv::Mat opencv_out;
  cv::Ptr<cv::StereoBM> bm;
  cv::Ptr<cv::StereoSGBM> sgbm;

  void configure(const MatcherParams& p) {
    p.validate();
    detail::Kernels k{};
    if (p.backend == MatcherBackend::kSvnav) k = detail::kernels_for(p.simd_target);
    params = p;
    kernels = k;
    if (p.backend == MatcherBackend::kSvnav && p.threads > 1) {
      if (!pool || pool->threads() != p.threads) pool.emplace(p.threads);
    } else {
      pool.reset();
    }
    configure_opencv();
  }

  void configure_opencv() {
    bm.release();
    sgbm.release();
    if (params.backend == MatcherBackend::kOpenCvBM) bm = make_opencv_stereo_bm(params);
    if (params.backend == MatcherBackend::kOpenCvSGBM) sgbm = make_opencv_stereo_sgbm(params);
  }

  // Grey view of an input: the image itself, or its conversion into grey[index].
  const cv::Mat& to_grey(const cv::Mat& image, int index) {
    if (image.channels() == 1) return image;
    cv::cvtColor(image, grey[index],
                 image.channels() == 3 ? cv::COLOR_BGR2GRAY : cv::COLOR_BGRA2GRAY);
    return grey[index];
  }

  void compute(const cv::Mat& left, const cv::Mat& right, cv::Mat& out) {
    check_inputs(left, right);
    const cv::Mat* l_in = &to_grey(left, 0);
    const cv::Mat* r_in = &to_grey(right, 1);
    if (params.presmooth_sigma_px > 0.0) {
      const double s = params.presmooth_sigma_px;
      cv::GaussianBlur(*l_in, smooth[0], {0, 0}, s, s, cv::BORDER_REPLICATE);
      cv::GaussianBlur(*r_in, smooth[1], {0, 0}, s, s, cv::BORDER_REPLICATE);
      l_in = &smooth[0];
      r_in = &smooth[1];
    }
    const cv::Mat& l = *l_in;
    const cv::Mat& r = *r_in;
    out.create(l.size(), CV_16S);
    switch (params.backend) {
      case MatcherBackend::kSvnav:
        compute_svnav(l, r, out);
        break;
      case MatcherBackend::kOpenCvBM:
        bm->compute(l, r, opencv_out);
        convert_opencv(out);
        break;
      case MatcherBackend::kOpenCvSGBM:
        sgbm->compute(l, r, opencv_out);
        convert_opencv(out);
        break;
    }
  }

  void check_inputs(const cv::Mat& left, const cv::Mat& right) const {
    const std::string f = "BlockMatcher::compute: ";
    require(!left.empty() && !right.empty(), f + "an input image is empty");
    for (const cv::Mat* m : {&left, &right}) {
      require(
          m->depth() == CV_8U && (m->channels() == 1 || m->channels() == 3 || m->channels() == 4),
          f + "images must be 8-bit with 1, 3 or 4 channels, got type " +
              cv::typeToString(m->type()));
    }
    require(left.size() == right.size(), f + "left (" + std::to_string(left.cols) + "x" +
                                             std::to_string(left.rows) + ") and right (" +
                                             std::to_string(right.cols) + "x" +
                                             std::to_string(right.rows) + ") differ in size");
    require(left.cols < 32768 && left.rows < 32768,
            f + "images must be smaller than 32768 px on each side, got " +
                std::to_string(left.cols) + "x" + std::to_string(left.rows));
    require(left.cols >= params.window && left.rows >= params.window,
            f + "images must be at least window (" + std::to_string(params.window) +
                ") px on each side, got " + std::to_string(left.cols) + "x" +
                std::to_string(left.rows));
  }

  // OpenCV marks invalid pixels with (min_disparity - 1) * 16; every valid value is
  // >= min_disparity * 16. Without sub-pixel output the value is rounded to the nearest whole
  // pixel, halves upwards: floor(v / 16 + 1/2). Floor, not C++'s truncating division, so that
  // negative disparities round like positive ones (-1.25 px -> -1, -1.75 px -> -2; truncation
  // gave 0 and -1): the rule is the same wherever zero lies in the searched range.
  void convert_opencv(cv::Mat& out) const {
    auto round_to_pixel = [](int v) {
      const int h = v + kDisparityScale / 2;
      const int q = h / kDisparityScale - (h % kDisparityScale < 0 ? 1 : 0);  // floor(h / 16)
      return q * kDisparityScale;
    };
    const int lowest = params.min_disparity * kDisparityScale;
    for (int y = 0; y < out.rows; ++y) {
      const int16_t* s = opencv_out.ptr<int16_t>(y);
      int16_t* d = out.ptr<int16_t>(y);
      for (int x = 0; x < out.cols; ++x) {
        int v = s[x];
        if (v < lowest) {
          d[x] = kInvalidDisparity16;
          continue;
        }
        if (!params.subpixel) v = round_to_pixel(v);
        d[x] = static_cast<int16_t>(v);
      }
    }
  }

  void run_tasks(int count, detail::TaskRef task) {
    if (pool) {
      pool->run(count, task);
    } else {
      for (int i = 0; i < count; ++i) task(i);
    }
  }

  void compute_svnav(const cv::Mat& l, const cv::Mat& r, cv::Mat& out) {
    const MatcherParams& p = params;
    const int w = l.cols, h = l.rows;
    const int radius = p.window / 2;
    const int lanes = kernels.u16_lanes;
    const int dp = (p.num_disparities + lanes - 1) / lanes * lanes;
    // Padding: rows -radius-1 .. h-1+radius; columns as far as the lanes reach in the right
    // image (see MatchJob), plus a vector of slack.
    const int pad_top = radius + 1, pad_bottom = radius;
    const int pad_left = radius + std::max(0, p.min_disparity + dp - 1);
    const int pad_right = radius + std::max(0, -p.min_disparity) + 64;
    const int bands = std::min(p.threads, h);

    for (auto& m : padded) m.create(h + pad_top + pad_bottom, w + pad_left + pad_right, CV_8U);
    const std::ptrdiff_t stride = static_cast<std::ptrdiff_t>(padded[0].step);
    uint8_t* interior[2] = {padded[0].ptr(pad_top) + pad_left, padded[1].ptr(pad_top) + pad_left};
    const cv::Mat* src[2] = {&l, &r};

    // Prefilter: one task per image and band.
    const std::size_t pre_per_task =
        static_cast<std::size_t>(w) * (sizeof(uint16_t) + sizeof(int32_t)) + 256;
    uint8_t* pre_base = aligned_scratch<uint8_t>(prefilter_scratch, pre_per_task * 2 * bands);
    auto prefilter = [&](int task) {
      const int image = task % 2, band = task / 2;
      detail::PrefilterJob job;
      job.src = src[image]->data;
      job.src_stride = static_cast<std::ptrdiff_t>(src[image]->step);
      job.width = w;
      job.height = h;
      job.dst = interior[image];
      job.dst_stride = stride;
      job.y0 = h * band / bands;
      job.y1 = h * (band + 1) / bands;
      job.xsobel = p.prefilter == Prefilter::kXSobel;
      job.size = p.prefilter_size;
      job.cap = p.prefilter_cap;
      uint8_t* s = pre_base + pre_per_task * static_cast<std::size_t>(task);
      job.colsum = reinterpret_cast<uint16_t*>(s);
      job.boxsum = reinterpret_cast<int32_t*>(cv::alignPtr(s + w * sizeof(uint16_t), 64));
      kernels.prefilter(job);
      // Replicate the edge columns into the horizontal padding.
      for (int y = job.y0; y < job.y1; ++y) {
        uint8_t* row = interior[image] + y * stride;
        std::memset(row - pad_left, row[0], static_cast<std::size_t>(pad_left));
        std::memset(row + w, row[w - 1], static_cast<std::size_t>(pad_right));
      }
    };
    run_tasks(2 * bands, prefilter);
    for (int image = 0; image < 2; ++image) {
      const std::size_t row_bytes = static_cast<std::size_t>(padded[image].cols);
      const uint8_t* first = padded[image].ptr(pad_top);
      const uint8_t* last = padded[image].ptr(pad_top + h - 1);
      for (int y = 0; y < pad_top; ++y) std::memcpy(padded[image].ptr(y), first, row_bytes);
      for (int y = 0; y < pad_bottom; ++y) {
        std::memcpy(padded[image].ptr(pad_top + h + y), last, row_bytes);
      }
    }

    // Matching: one task per row band, each with its own scratch.
    const std::size_t per_band = detail::match_scratch_elements(w, radius, dp);
    uint16_t* band_base = aligned_scratch<uint16_t>(band_scratch, per_band * bands);
    auto match = [&](int band) {
      detail::MatchJob job;
      job.left = interior[0];
      job.right = interior[1];
      job.stride = stride;
      job.width = w;
      job.height = h;
      job.y0 = h * band / bands;
      job.y1 = h * (band + 1) / bands;
      job.radius = radius;
      job.min_disparity = p.min_disparity;
      job.num_disparities = p.num_disparities;
      job.padded_disparities = dp;
      job.cap = p.prefilter_cap;
      job.texture_threshold = p.texture_threshold;
      job.uniqueness_ratio = p.uniqueness_ratio;
      job.lr_max_diff = p.lr_max_diff;
      job.subpixel = p.subpixel;
      detail::assign_match_scratch(job, band_base + per_band * static_cast<std::size_t>(band));
      job.disparity = out.ptr<int16_t>(0);
      job.disparity_stride = static_cast<std::ptrdiff_t>(out.step / sizeof(int16_t));
      kernels.match(job);
    };
    run_tasks(bands, match);

    if (p.speckle_window > 0) {
      speckle.apply(
          out, kInvalidDisparity16, p.speckle_window, p.speckle_range * kDisparityScale, bands,
          [](void* self, int count, detail::TaskRef task) {
            static_cast<Impl*>(self)->run_tasks(count, task);
          },
          this);
    }
  }
};

BlockMatcher::BlockMatcher(const MatcherParams& params) : impl_(std::make_unique<Impl>()) {
  impl_->configure(params);
}
BlockMatcher::~BlockMatcher() = default;
BlockMatcher::BlockMatcher(BlockMatcher&&) noexcept = default;
BlockMatcher& BlockMatcher::operator=(BlockMatcher&&) noexcept = default;

const MatcherParams& BlockMatcher::params() const {
  return impl_->params;
}

void BlockMatcher::set_params(const MatcherParams& params) {
  impl_->configure(params);
}

void BlockMatcher::compute(const cv::Mat& left, const cv::Mat& right, cv::Mat& disparity_px16) {
  impl_->compute(left, right, disparity_px16);
}

std::string BlockMatcher::simd_target() const {
  return impl_->params.backend == MatcherBackend::kSvnav ? impl_->kernels.name : "";
}

}  // namespace svnav
