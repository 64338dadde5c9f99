// SIMD kernels of the block matcher and the Q reprojection (private).
//
// The kernels are written once with Google Highway and compiled for every instruction set Highway
// targets on the build architecture (x86: SSSE3, SSE4, AVX2, AVX-512 and a portable fallback;
// Arm: NEON, SVE). kernels_for() picks one table of function pointers at run time, so one binary
// runs the best code a robot's CPU supports.
//
// Why Highway rather than compiler multiversioning: GCC 12's target_clones exists on x86 only
// (not on the Arm robots), and the matcher's inner loops (per-pixel argmin over lanes, masked
// uniqueness counts, a window of right-image costs shifted one lane per pixel) do not
// auto-vectorise; explicit portable SIMD keeps the speed predictable on every target.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace svnav::detail {

/// kInvalidDisparity16 (triangulation.hpp), repeated so the kernels need no OpenCV headers.
inline constexpr int16_t kInvalidDisparity16Value = -32768;

/// Prefilter rows [y0, y1) of one image into a padded destination.
struct PrefilterJob {
  const uint8_t* src = nullptr;   ///< grey image, row 0
  std::ptrdiff_t src_stride = 0;  ///< bytes
  int width = 0, height = 0;
  uint8_t* dst = nullptr;         ///< interior pixel (0, 0) of the padded destination
  std::ptrdiff_t dst_stride = 0;  ///< bytes
  int y0 = 0, y1 = 0;             ///< rows to produce
  bool xsobel = true;             ///< x-Sobel, else normalized response
  int size = 9;                   ///< normalized-response window side (odd)
  int cap = 31;                   ///< output = clamp(response, -cap, cap) + cap
  uint16_t* colsum = nullptr;     ///< scratch: width u16 (normalized response only)
  int32_t* boxsum = nullptr;      ///< scratch: width i32 (normalized response only)
};

/// Matches rows [y0, y1) of a prefiltered, padded pair.
///
/// Lane layout: the cost vector of a pixel at column x holds `padded_disparities` (Dp) lanes;
/// lane i compares with right column x + x_offset + i, x_offset = -min_disparity - Dp + 1, i.e.
/// disparity min_disparity + Dp - 1 - i (lanes run in the right image's memory order). Lanes whose
/// disparity is >= min_disparity + num_disparities (padding) or whose right column lies outside
/// the image are never selected.
struct MatchJob {
  const uint8_t* left = nullptr;   ///< interior pixel (0, 0) of the padded prefiltered left
  const uint8_t* right = nullptr;  ///< same for the right image (same stride)
  std::ptrdiff_t stride = 0;       ///< bytes; rows -radius-1 .. height-1+radius are readable
  int width = 0, height = 0;
  int y0 = 0, y1 = 0;
  int radius = 4;  ///< window / 2
  int min_disparity = 0;
  int num_disparities = 64;
  int padded_disparities = 64;  ///< num_disparities rounded up to the kernel's u16 lane count
  int cap = 31;                 ///< prefilter cap (flat response value)
  int texture_threshold = 0;
  int uniqueness_ratio = 0;
  int lr_max_diff = -1;
  bool subpixel = true;
  // Scratch (see assign_match_scratch()).
  uint16_t* colsum = nullptr;           ///< (width + 2 radius + 1) * Dp column sums
  uint16_t* costs = nullptr;            ///< Dp window sums of the current pixel (general path)
  uint16_t* window = nullptr;           ///< 3 Dp: window sums, right costs and bests (shifted path)
  uint16_t* texture = nullptr;          ///< width + 2 radius + 1 texture column sums
  uint16_t* row_costs = nullptr;        ///< width * Dp window sums of the row (65535: no candidate)
  uint16_t* right_cost = nullptr;       ///< width + Dp: best cost per right column (general path)
  uint16_t* right_lane = nullptr;       ///< width + Dp: lane of the right column's best
  int16_t* left_lane = nullptr;         ///< width: best lane per left pixel
  uint16_t* row_cost = nullptr;         ///< width: best cost per pixel of the row
  uint16_t* row_count = nullptr;        ///< width: lanes within the uniqueness threshold
  uint16_t* row_thresh = nullptr;       ///< width: that threshold
  uint16_t* texture_sum = nullptr;      ///< width: window texture sums of the row
  uint32_t* neighbours = nullptr;       ///< width: costs next to the best (+1 | -1 << 16)
  uint16_t* right_at = nullptr;         ///< width: right image's best lane at each pixel's match
  uint16_t* exit_cost = nullptr;        ///< width + Dp + 64: a block's finished right columns
  uint16_t* exit_best = nullptr;        ///< width + Dp + 64: their best left columns
  uint16_t* merged_best = nullptr;      ///< width + Dp: best left column per right column
  uint16_t* block_min = nullptr;        ///< width * (Dp / 16 + 64): cost minimum per block
  int16_t* left_bcast = nullptr;        ///< 2 (width + 2 radius + 2) * 32: left pixels broadcast
  int16_t* disparity = nullptr;         ///< output map row 0 (rows y0..y1-1 are written), 1/16 px
  std::ptrdiff_t disparity_stride = 0;  ///< elements
};

/// u16 elements of scratch one MatchJob needs.
std::size_t match_scratch_elements(int width, int radius, int padded_disparities);
/// Points job's scratch arrays into `scratch` (128-byte aligned, match_scratch_elements() long
/// for job.width, job.radius and job.padded_disparities).
void assign_match_scratch(MatchJob& job, uint16_t* scratch);

/// Reprojects rows [y0, y1) of a CV_16S disparity map to CV_32FC3 points through Q.
struct ReprojectJob {
  const int16_t* disparity = nullptr;   ///< row 0
  std::ptrdiff_t disparity_stride = 0;  ///< elements
  float* xyz = nullptr;                 ///< row 0, 3 floats per pixel
  std::ptrdiff_t xyz_stride = 0;        ///< floats
  int width = 0, y0 = 0, y1 = 0;
  double q[4][4] = {};       ///< Q with its disparity column already divided by 16
  float max_depth_m = 0.0f;  ///< 0 = no limit
};

/// One instruction set's kernels.
struct Kernels {
  int64_t target = 0;     ///< Highway target bit
  const char* name = "";  ///< Highway's target name ("AVX3", "AVX2", "NEON", ...)
  int u16_lanes = 0;      ///< lanes of a u16 vector (Dp is a multiple of it)
  void (*prefilter)(const PrefilterJob&) = nullptr;
  void (*match)(const MatchJob&) = nullptr;
  void (*reproject)(const ReprojectJob&) = nullptr;
};

/// Kernels for the best target this CPU supports (empty name), or for the named one; throws
/// svnav::Error for a name that is not compiled in or not supported by this CPU.
Kernels kernels_for(const std::string& name);

/// Names of the targets compiled in and supported here, best first.
std::vector<std::string> available_target_names();

}  // namespace svnav::detail
