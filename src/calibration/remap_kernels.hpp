// Bilinear remap kernel of the Rectifier (private), written once with Google Highway and compiled
// for every instruction set Highway targets on the build architecture (as the matcher's kernels,
// src/matcher/kernels.hpp); remap_kernels_for() picks one at run time.
//
// Why this hand-writes what cv::remap already does: the drive pipeline rectifies a VGA pair per
// decision, and with OpenCV (2x cvtColor BGR->grey, then 2x cv::remap with CV_16SC2 maps,
// INTER_LINEAR, BORDER_CONSTANT) that stage took 2.0 ms of a ~10 ms decision that must fit in
// 8 ms. Measured on the 2-core AMD EPYC (AVX-512) build machine, 1 thread: cv::remap of one grey
// VGA image 0.94 ms with cold caches, 0.37 ms warm; this kernel 0.10 ms warm (AVX3; AVX2 0.17 ms,
// SSE4 0.27 ms), and the pipeline's rectify stage 0.73 ms instead of 2.68 ms under the same load
// (svnav-bench pipeline). How: one 32-bit table entry per pixel holds the source offset and both
// 1/32 px fractions; the source is stored as interleaved row pairs, so 32 bits hold all four
// neighbours of a pixel; a vector of output pixels whose neighbours lie in one source row (two
// thirds of the 16-pixel vectors of the bench rig) fetches them with two unaligned loads and two
// lane permutes, the others with a gather (slow on AMD Zen: a 16-lane gather alone took longer
// than the whole permute path); the blend runs in the widest vectors the CPU has. Rounding is
// OpenCV's (its 2D weights are exactly products of the 1/32 fractions, see RemapPixel), so the
// output equals cv::remap's; tests/calibration/test_rectify.cpp compares them on every target.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace svnav::detail {

/// Source layout: the image padded by one zero pixel on every side (padded pixel (-1, -1) at
/// byte 0, `padded_stride` bytes per row), stored as row pairs: row r of the pair image holds
/// padded rows r and r + 1 byte-interleaved (P[r][c], P[r + 1][c], P[r][c + 1], ...), so one
/// 4-byte load at byte 2c of row r returns all four bilinear neighbours of padded pixel (c, r).
/// Row r of the pair image starts at byte r * 2 * padded_stride.
///
/// Table entry layout: bits 0..21 half the byte offset of that load in the pair image (offsets
/// are even), bits 22..26 the x fraction (1/32 px), bits 27..31 the y fraction.
inline constexpr int kRemapOffsetBits = 22;
inline constexpr uint32_t kRemapOffsetMask = (1u << kRemapOffsetBits) - 1;
/// Largest pair image the entries address, bytes.
inline constexpr std::ptrdiff_t kRemapMaxPairBytes = std::ptrdiff_t{2} << kRemapOffsetBits;

/// The entry for a source position in OpenCV's fixed-point form (integer part `sx`, `sy` as
/// map1 of CV_16SC2 gives it, fraction index `frac` = fy * 32 + fx as map2 gives it) in an image
/// of `width` x `height` laid out as above. Positions whose four neighbours all lie outside the
/// image read only padded pixel (-1, -1) (zero), as BORDER_CONSTANT gives.
inline uint32_t pack_remap_entry(int sx, int sy, int frac, int width, int height,
                                 std::ptrdiff_t padded_stride) {
  if (sx >= width || sx < -1 || sy >= height || sy < -1) return 0;
  const auto half_offset = static_cast<uint32_t>((sy + 1) * padded_stride + (sx + 1));
  const auto fx = static_cast<uint32_t>(frac & 31), fy = static_cast<uint32_t>(frac >> 5);
  return half_offset | fx << kRemapOffsetBits | fy << (kRemapOffsetBits + 5);
}

/// Builds the row-pair image: pair rows [0, rows) from padded rows [0, rows].
struct PairRowsJob {
  const uint8_t* padded = nullptr;   ///< padded pixel (-1, -1)
  std::ptrdiff_t padded_stride = 0;  ///< bytes per padded row
  int columns = 0;                   ///< padded columns to interleave (width + 2)
  int rows = 0;                      ///< pair rows to build (height + 1)
  uint8_t* pairs = nullptr;          ///< 2 * padded_stride bytes per row
};

/// Remaps rows [y0, y1) of the output.
struct RemapJob {
  const uint8_t* pairs = nullptr;  ///< row-pair image
  /// Bytes readable after the last neighbour of any row (2 * (padded_stride - width - 1)).
  std::ptrdiff_t row_slack = 0;
  const uint32_t* table = nullptr;  ///< width entries per output row, rows contiguous
  int width = 0;                    ///< output width, px
  uint8_t* dst = nullptr;           ///< output row 0
  std::ptrdiff_t dst_stride = 0;    ///< bytes
  int y0 = 0, y1 = 0;
};

/// One instruction set's remap kernel.
struct RemapKernels {
  int64_t target = 0;     ///< Highway target bit
  const char* name = "";  ///< Highway's target name ("AVX3", "AVX2", "NEON", ...)
  void (*pair_rows)(const PairRowsJob&) = nullptr;
  void (*remap)(const RemapJob&) = nullptr;
};

/// The kernel for the best target this CPU supports (empty name), or for the named one; throws
/// svnav::Error for a name that is not compiled in or not supported by this CPU.
RemapKernels remap_kernels_for(const std::string& name);

}  // namespace svnav::detail
