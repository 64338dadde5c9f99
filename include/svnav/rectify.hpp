// Rectification of stereo pairs with precomputed fixed-point maps, and the point mappings and
// vertical-misalignment measures that go with it.
#pragma once

#include <opencv2/core.hpp>

#include <string>
#include <vector>

#include "svnav/camera.hpp"
#include "svnav/stereo_rig.hpp"

namespace svnav {

namespace detail {
struct PairRowsJob;
struct RemapJob;
}  // namespace detail

/// Options of a Rectifier.
struct RectifierParams {
  /// SIMD instruction set of the grey remap kernel: empty = the best this CPU supports, or a
  /// Highway target name listed by available_simd_targets() (matcher.hpp), e.g. "AVX2".
  std::string simd_target;

  /// Throws svnav::Error naming the field when simd_target is not available on this CPU.
  void validate() const;
};

/// Remaps raw stereo pairs into the rectified geometry of a StereoRig (undistortion plus the
/// rectifying rotations R1/R2 and projections P1/P2). The maps are computed once, in OpenCV's
/// fixed-point form (CV_16SC2 + CV_16UC1 interpolation table: half the memory of float maps and
/// the fast remap path). When the rig says rectification is skipped (StereoRig::rectify false)
/// it passes the images through unchanged. Outputs are written into the caller's buffers, which
/// are reused: after the first pair of a given size nothing is allocated.
///
/// Grey images (CV_8UC1) go through svnav's own SIMD bilinear kernel, which gives cv::remap's
/// result (tests check at most 1 grey level of difference; measured: none) in a third of the
/// time or less; other types use cv::remap. rectify_grey() also converts BGR pairs to grey on
/// the way, strip by strip, so the grey source never leaves the cache.
class Rectifier {
 public:
  /// Throws Error when the rig or the params are invalid.
  explicit Rectifier(const StereoRig& rig, const RectifierParams& params = {});

  /// Rectifies `left`/`right` (the rig's image size, any depth/channels remap accepts) into
  /// `left_out`/`right_out` (bilinear, BORDER_CONSTANT black). Throws Error when an image's
  /// size differs from the rig's or an output aliases an input.
  void rectify(const cv::Mat& left, const cv::Mat& right, cv::Mat& left_out, cv::Mat& right_out);

  /// Rectified grey pair (CV_8UC1) of a grey (CV_8UC1) or BGR (CV_8UC3, converted as
  /// cv::COLOR_BGR2GRAY) raw pair: the same pixels as cvtColor then rectify(). Throws Error for
  /// other types, an image size that differs from the rig's, or an output aliasing an input.
  void rectify_grey(const cv::Mat& left, const cv::Mat& right, cv::Mat& left_grey_out,
                    cv::Mat& right_grey_out);

  /// Same for a StereoFrame; copies stamp_ns and sequence.
  void rectify(const StereoFrame& in, StereoFrame& out);

  /// True when images pass through unchanged (the rig skips rectification).
  bool pass_through() const { return pass_through_; }
  /// Image size the rig was calibrated for, px.
  cv::Size image_size() const { return image_size_; }
  /// Highway target name of the grey remap kernel in use ("AVX3", "AVX2", "NEON", ...).
  const std::string& simd_target() const { return simd_target_; }

 private:
  /// The SIMD kernel's view of one camera's maps.
  struct Table {
    /// Per output pixel: source offset and fractions (remap_kernels.hpp); empty when the image
    /// is too large for the packed offsets (cv::remap is used then).
    std::vector<uint32_t> entries;
    /// Per strip of output rows: the source rows it reads end before this one.
    std::vector<int> source_rows_end;
  };

  /// The table of one camera's fixed-point maps (CV_16SC2 + CV_16UC1).
  static Table make_table(const cv::Mat& map1, const cv::Mat& map2);
  /// Grey (or BGR, converted) `in` through `table` into `out` with the SIMD kernel.
  void remap_grey(const cv::Mat& in, const Table& table, cv::Mat& out);

  cv::Size image_size_;
  bool pass_through_;
  cv::Mat map1_left_, map2_left_, map1_right_, map2_right_;
  std::string simd_target_;
  void (*pair_rows_kernel_)(const detail::PairRowsJob&) = nullptr;
  void (*remap_kernel_)(const detail::RemapJob&) = nullptr;
  Table left_table_, right_table_;
  /// Buffers rectify writes. A copied Rectifier gets its own (cv::Mat copies share pixels), so
  /// copies may run in different threads.
  struct Scratch {
    cv::Mat padded;  ///< source with a one-pixel black border
    cv::Mat pairs;   ///< `padded` as interleaved row pairs, the layout the tables address
    cv::Mat grey;    ///< grey copy of a BGR image when the tables are empty

    Scratch() = default;
    Scratch(const Scratch& other) : padded(other.padded.clone()), pairs(other.pairs.clone()) {}
    Scratch& operator=(const Scratch& other) {
      if (this != &other) *this = Scratch(other);
      return *this;
    }
    Scratch(Scratch&&) = default;
    Scratch& operator=(Scratch&&) = default;
  };
  Scratch scratch_;
};

/// Maps raw pixel coordinates of the left (right_camera false) or right camera through the
/// rig's rectification: undistorted and rectified with R1/P1 (R2/P2), whatever
/// StereoRig::rectify says. `out` may be `in`.
void rectify_points(const StereoRig& rig, bool right_camera, const std::vector<cv::Point2f>& in,
                    std::vector<cv::Point2f>& out);

/// Maps raw pixel coordinates to the images a Rectifier built from `rig` produces: as
/// rectify_points, or unchanged when the rig passes through. `out` may be `in`.
void to_rectifier_output(const StereoRig& rig, bool right_camera,
                         const std::vector<cv::Point2f>& in, std::vector<cv::Point2f>& out);

/// Statistics of y(left) - y(right) over matching points, pixels.
struct VerticalMisalignment {
  double rms_px = 0.0;      ///< root mean square
  double mean_px = 0.0;     ///< mean (a constant offset: one camera sits higher or is pitched)
  double max_abs_px = 0.0;  ///< largest magnitude
  int points = 0;           ///< number of point pairs
};

/// Accumulates y(left) - y(right) of matching point sets (e.g. chessboard corners).
class VerticalMisalignmentAccumulator {
 public:
  /// Adds one set of matching points. Throws Error when the two differ in length.
  void add(const std::vector<cv::Point2f>& left_px, const std::vector<cv::Point2f>& right_px);
  /// Statistics of everything added so far (all zero when nothing was added).
  VerticalMisalignment result() const;

 private:
  double sum_ = 0.0, sum_sq_ = 0.0, max_abs_ = 0.0;
  int n_ = 0;
};

}  // namespace svnav
