// Block matching: the disparity map of a rectified stereo pair.
//
// BlockMatcher is the paper's three-step matcher: prefilter (normalise brightness, enhance
// texture), a Sum-of-Absolute-Differences search along rectified rows over the horopter
// [min_disparity, min_disparity + num_disparities), and a postfilter that drops weak and ambiguous
// matches. The default backend is svnav's own SIMD implementation; OpenCV's StereoBM and
// StereoSGBM sit behind the same interface so a robot can swap them by changing one field.
//
// Every backend writes CV_16S maps in 1/16 px (kDisparityScale) in the left image's geometry, with
// kInvalidDisparity16 for pixels without a match (see triangulation.hpp).
#pragma once

#include <opencv2/core.hpp>

#include <memory>
#include <string>
#include <vector>

#include "svnav/triangulation.hpp"

namespace cv {
class StereoBM;
class StereoSGBM;
}  // namespace cv

namespace svnav {

/// Which implementation computes the disparity map.
enum class MatcherBackend {
  kSvnav,      ///< svnav's SAD matcher: SIMD with run-time dispatch, row-band threads
  kOpenCvBM,   ///< cv::StereoBM (num_disparities must be a multiple of 16)
  kOpenCvSGBM  ///< cv::StereoSGBM, semi-global (num_disparities must be a multiple of 16)
};

/// Prefilter applied to both images before matching (the two kinds OpenCV's StereoBM offers).
enum class Prefilter {
  /// 5-point smoothed pixel minus the mean of a prefilter_size window, times 4, clamped to
  /// +-prefilter_cap (OpenCV's PREFILTER_NORMALIZED_RESPONSE).
  kNormalizedResponse,
  /// Horizontal 3x3 Sobel derivative clamped to +-prefilter_cap (OpenCV's PREFILTER_XSOBEL).
  kXSobel
};

/// Matcher parameters. Field names are shared by all backends where they mean the same thing;
/// the comment says where a backend ignores or restricts a field.
struct MatcherParams {
  MatcherBackend backend = MatcherBackend::kSvnav;  ///< implementation
  Prefilter prefilter = Prefilter::kXSobel;         ///< prefilter kind (SGBM always uses x-Sobel)
  /// Gaussian smoothing of both grey images before the prefilter (every backend), sigma in px;
  /// 0 (default) disables, else 0.3..5. With the x-Sobel prefilter this is a derivative of a
  /// Gaussian: it passes the coarse texture of real surfaces and damps the pixel noise of cheap
  /// webcams, which the bare 3x3 Sobel amplifies (docs/navigation.md, "Perception that copes").
  double presmooth_sigma_px = 0.0;
  int prefilter_size = 9;    ///< normalized-response window side, px; odd, 5..255
  int prefilter_cap = 31;    ///< clamp of the prefiltered response; 1..63
  int window = 9;            ///< SAD window side, px; odd, 5..21
  int min_disparity = 0;     ///< smallest disparity searched, px (may be negative)
  int num_disparities = 64;  ///< disparities searched, >= 1 (OpenCV backends: multiple of 16)
  /// Minimum texture: sum over the window of |prefiltered - prefilter_cap| (the distance from a
  /// flat response). Below it the pixel is invalid. 0 disables; SGBM ignores it.
  int texture_threshold = 10;
  /// Percent. Invalid when a disparity other than the best and its two neighbours costs
  /// <= best_cost * (1 + uniqueness_ratio / 100). 0 disables.
  int uniqueness_ratio = 10;
  /// Left-right consistency: invalid when the right image's own best disparity at the matched
  /// pixel differs by more than this, px. Negative disables. (OpenCV: disp12MaxDiff.)
  int lr_max_diff = 1;
  /// Speckle filter: 4-connected regions (neighbours within speckle_range) of at most this many
  /// px are invalidated; 0 (default) disables. About 100 removes isolated false matches that
  /// could pass for small obstacles, for about 15 % more matching time.
  int speckle_window = 0;
  int speckle_range = 2;  ///< max disparity step between neighbours of one region, px; >= 0
  /// Sub-pixel refinement (equiangular fit of the SAD costs around the best disparity). false:
  /// integer disparities (OpenCV backends' output is rounded).
  bool subpixel = true;
  /// Row bands matched in parallel by the svnav backend (its own worker threads), >= 1. OpenCV
  /// backends use OpenCV's thread pool (cv::setNumThreads) and ignore this.
  int threads = 1;
  /// SIMD instruction set for the svnav backend: "" picks the best this CPU supports; a name from
  /// available_simd_targets() forces that one (e.g. "SSSE3" reproduces an old Atom's code path).
  std::string simd_target;
  int sgbm_p1 = 0;  ///< SGBM penalty for disparity changes of 1 between neighbours; 0 = 8*window^2
  int sgbm_p2 = 0;  ///< SGBM penalty for larger changes; 0 = 32*window^2; must exceed sgbm_p1

  /// Throws Error naming the first field that breaks its rule, e.g.
  /// "MatcherParams.window must be odd and in 5..21, got 4".
  void validate() const;
};

/// Computes disparity maps. Keeps its scratch buffers (prefiltered images, cost sums, worker
/// threads) between calls: after the first frame of a given size nothing is allocated per frame.
/// Not thread-safe: use one instance per thread.
class BlockMatcher {
 public:
  /// Validates `params` (throws Error) and prepares the backend.
  explicit BlockMatcher(const MatcherParams& params = MatcherParams());
  ~BlockMatcher();
  BlockMatcher(BlockMatcher&&) noexcept;
  BlockMatcher& operator=(BlockMatcher&&) noexcept;
  BlockMatcher(const BlockMatcher&) = delete;
  BlockMatcher& operator=(const BlockMatcher&) = delete;

  /// Current parameters.
  const MatcherParams& params() const;
  /// Replaces the parameters (validated first; on error nothing changes). Buffers are kept.
  void set_params(const MatcherParams& params);

  /// Disparity map of a rectified pair, in the left image's geometry: CV_16S, 1/16 px,
  /// kInvalidDisparity16 where no match passes the postfilter. `left` and `right` are CV_8UC1
  /// grey, or CV_8UC3 (BGR) / CV_8UC4 (BGRA), converted to grey; same size, at least window px
  /// on each side. `disparity_px16` is (re)allocated only when its size or type differs.
  /// Pixels whose full disparity range does not fit in the right image (x - d < 0 near the left
  /// border) are matched over the disparities that do fit. Throws Error on bad input.
  void compute(const cv::Mat& left, const cv::Mat& right, cv::Mat& disparity_px16);

  /// SIMD instruction set the svnav backend runs with (e.g. "AVX3", "AVX2", "NEON"); "" for the
  /// OpenCV backends.
  std::string simd_target() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The cv::StereoBM that MatcherBackend::kOpenCvBM runs, configured from `params` (validated as
/// for that backend; `backend` itself is ignored). Raw OpenCV output: invalid pixels hold
/// (min_disparity - 1) * 16. For benchmarks and for code that needs OpenCV's own object.
cv::Ptr<cv::StereoBM> make_opencv_stereo_bm(const MatcherParams& params);
/// The same for cv::StereoSGBM (MatcherBackend::kOpenCvSGBM).
cv::Ptr<cv::StereoSGBM> make_opencv_stereo_sgbm(const MatcherParams& params);

/// SIMD instruction sets the svnav backend was compiled for and this CPU supports, best first
/// (here: {"AVX3", "AVX2", "SSE4", "SSSE3", "SCALAR"}; SCALAR or EMU128 is portable fallback code).
std::vector<std::string> available_simd_targets();

}  // namespace svnav
