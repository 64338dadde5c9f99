// SIMD kernels of the block matcher and the Q reprojection, written once with Google Highway and
// compiled for every target (this file includes itself once per target via foreach_target.h).
// See kernels.hpp for the data layout.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "matcher/kernels.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep

#include <hwy/highway.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <type_traits>

#include "matcher/kernels.hpp"

HWY_BEFORE_NAMESPACE();
namespace svnav::detail::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

namespace {

#if defined(__clang__)
#define SVNAV_UNROLL_TEXTURE _Pragma("unroll")
#else
#define SVNAV_UNROLL_TEXTURE _Pragma("GCC unroll 16")
#endif

inline int clamp_int(int v, int lo, int hi) {
  return v < lo ? lo : (v > hi ? hi : v);
}

// ---------------------------------------------------------------------------------------------
// Prefilters

// clamp(v, -cap, cap) + cap for one pixel.
inline uint8_t cap_response(int v, int cap) {
  return static_cast<uint8_t>(clamp_int(v, -cap, cap) + cap);
}

void PrefilterXSobel(const PrefilterJob& j) {
  const hn::ScalableTag<int16_t> di;
  const hn::Rebind<uint8_t, decltype(di)> d8;
  const int n = static_cast<int>(hn::Lanes(di));
  const int w = j.width;
  const auto vcap = hn::Set(di, static_cast<int16_t>(j.cap));
  const auto vncap = hn::Set(di, static_cast<int16_t>(-j.cap));
  for (int y = j.y0; y < j.y1; ++y) {
    const uint8_t* r0 = j.src + std::max(y - 1, 0) * j.src_stride;
    const uint8_t* r1 = j.src + y * j.src_stride;
    const uint8_t* r2 = j.src + std::min(y + 1, j.height - 1) * j.src_stride;
    uint8_t* out = j.dst + y * j.dst_stride;
    // Border columns replicate the edge pixel.
    auto scalar = [&](int x) {
      const int xm = std::max(x - 1, 0), xp = std::min(x + 1, w - 1);
      const int v = (r0[xp] - r0[xm]) + 2 * (r1[xp] - r1[xm]) + (r2[xp] - r2[xm]);
      out[x] = cap_response(v, j.cap);
    };
    int x = 1;
    for (; x + n <= w - 1; x += n) {
      const auto a = hn::Sub(hn::PromoteTo(di, hn::LoadU(d8, r0 + x + 1)),
                             hn::PromoteTo(di, hn::LoadU(d8, r0 + x - 1)));
      const auto b = hn::Sub(hn::PromoteTo(di, hn::LoadU(d8, r1 + x + 1)),
                             hn::PromoteTo(di, hn::LoadU(d8, r1 + x - 1)));
      const auto c = hn::Sub(hn::PromoteTo(di, hn::LoadU(d8, r2 + x + 1)),
                             hn::PromoteTo(di, hn::LoadU(d8, r2 + x - 1)));
      auto v = hn::Add(hn::Add(a, c), hn::Add(b, b));
      v = hn::Add(hn::Min(hn::Max(v, vncap), vcap), vcap);
      hn::StoreU(hn::DemoteTo(d8, v), d8, out + x);
    }
    for (; x < w - 1; ++x) scalar(x);
    scalar(0);
    scalar(w - 1);
  }
}

// OpenCV StereoBM's normalized response, same integer arithmetic: 4 * (cross-smoothed pixel -
// window mean), clamped. Window sums replicate the border.
void PrefilterNormalized(const PrefilterJob& j) {
  const hn::ScalableTag<uint16_t> du;
  const hn::Rebind<uint8_t, decltype(du)> d8;
  const int n = static_cast<int>(hn::Lanes(du));
  const int w = j.width, h = j.height, half = j.size / 2;
  const int scale_g0 = j.size * j.size / 8;
  const int scale_s = (1024 + scale_g0) / (scale_g0 * 2);
  const int scale_g = scale_g0 * scale_s;
  auto row = [&](int y) { return j.src + clamp_int(y, 0, h - 1) * j.src_stride; };
  uint16_t* colsum = j.colsum;
  // Vertical window sums for row y0 (u16: at most 255 rows * 255).
  std::fill(colsum, colsum + w, uint16_t{0});
  for (int t = j.y0 - half; t <= j.y0 + half; ++t) {
    const uint8_t* s = row(t);
    for (int x = 0; x < w; ++x) colsum[x] = static_cast<uint16_t>(colsum[x] + s[x]);
  }
  for (int y = j.y0; y < j.y1; ++y) {
    if (y > j.y0) {
      const uint8_t* add = row(y + half);
      const uint8_t* sub = row(y - half - 1);
      int x = 0;
      for (; x + n <= w; x += n) {
        auto c = hn::LoadU(du, colsum + x);
        c = hn::Add(c, hn::PromoteTo(du, hn::LoadU(d8, add + x)));
        c = hn::Sub(c, hn::PromoteTo(du, hn::LoadU(d8, sub + x)));
        hn::StoreU(c, du, colsum + x);
      }
      for (; x < w; ++x) colsum[x] = static_cast<uint16_t>(colsum[x] + add[x] - sub[x]);
    }
    // Horizontal window sums, replicating the border columns.
    int32_t sum = 0;
    for (int k = -half; k <= half; ++k) sum += colsum[clamp_int(k, 0, w - 1)];
    j.boxsum[0] = sum;
    for (int x = 1; x < w; ++x) {
      sum += colsum[std::min(x + half, w - 1)] - colsum[std::max(x - half - 1, 0)];
      j.boxsum[x] = sum;
    }
    const uint8_t* up = row(y - 1);
    const uint8_t* mid = row(y);
    const uint8_t* down = row(y + 1);
    uint8_t* out = j.dst + y * j.dst_stride;
    for (int x = 0; x < w; ++x) {
      const int cross =
          4 * mid[x] + mid[std::max(x - 1, 0)] + mid[std::min(x + 1, w - 1)] + up[x] + down[x];
      // Arithmetic shift (floor), as OpenCV.
      const int v = (cross * scale_g - j.boxsum[x] * scale_s) >> 10;
      out[x] = cap_response(v, j.cap);
    }
  }
}

void Prefilter(const PrefilterJob& j) {
  if (j.xsobel) {
    PrefilterXSobel(j);
  } else {
    PrefilterNormalized(j);
  }
}

// ---------------------------------------------------------------------------------------------
// Block matching

using DU16 = hn::ScalableTag<uint16_t>;
using VU16 = hn::Vec<DU16>;
constexpr int kMaxCost = std::numeric_limits<uint16_t>::max();

// Smallest lane of a u16 vector. On x86 the vector is folded to 128 bits first, where SSE4's
// PHMINPOSUW finds the minimum in one instruction (Highway's generic reduction goes through
// 32-bit lanes).
HWY_INLINE uint16_t ReduceMin(DU16 du, VU16 v) {
#if HWY_TARGET == HWY_AVX3 || HWY_TARGET == HWY_AVX3_DL
  (void)du;
  const __m256i h =
      _mm256_min_epu16(_mm512_castsi512_si256(v.raw), _mm512_extracti64x4_epi64(v.raw, 1));
  const __m128i q = _mm_min_epu16(_mm256_castsi256_si128(h), _mm256_extracti128_si256(h, 1));
  return static_cast<uint16_t>(_mm_cvtsi128_si32(_mm_minpos_epu16(q)));
#elif HWY_TARGET == HWY_AVX2
  (void)du;
  const __m128i q =
      _mm_min_epu16(_mm256_castsi256_si128(v.raw), _mm256_extracti128_si256(v.raw, 1));
  return static_cast<uint16_t>(_mm_cvtsi128_si32(_mm_minpos_epu16(q)));
#elif HWY_TARGET == HWY_SSE4
  (void)du;
  return static_cast<uint16_t>(_mm_cvtsi128_si32(_mm_minpos_epu16(v.raw)));
#else
  return hn::GetLane(hn::MinOfLanes(du, v));
#endif
}

// a <= b for u16 lanes (Highway 1.0 has no unsigned ordered comparisons on x86; AVX-512 has
// the instruction).
HWY_INLINE hn::Mask<DU16> LessEqual(VU16 a, VU16 b) {
#if HWY_TARGET == HWY_AVX3 || HWY_TARGET == HWY_AVX3_DL
  return hn::Mask<DU16>{_mm512_cmple_epu16_mask(a.raw, b.raw)};
#else
  return hn::Eq(hn::Min(a, b), a);
#endif
}

// Cost comparisons of the per-pixel decision. SSSE3 (old Atoms) has no unsigned 16-bit min or
// compare, which Highway emulates with three or four instructions each; there the costs are
// compared as signed values after flipping their sign bit, which keeps their order. Elsewhere
// these are the plain unsigned operations.
struct Decide {
#if HWY_TARGET == HWY_SSSE3
  static constexpr bool kFlip = true;
#else
  static constexpr bool kFlip = false;
#endif
  using DI = hn::RebindToSigned<DU16>;
  // Cost (0..65535) into the compared domain and back.
  static HWY_INLINE VU16 Enter(VU16 v) {
    return kFlip ? hn::Xor(v, hn::Set(DU16(), 0x8000)) : v;
  }
  static HWY_INLINE VU16 Set(int cost) {
    return hn::Set(DU16(), static_cast<uint16_t>(kFlip ? cost ^ 0x8000 : cost));
  }
  static HWY_INLINE VU16 Min(VU16 a, VU16 b) {
    if constexpr (kFlip) {
      return hn::BitCast(DU16(), hn::Min(hn::BitCast(DI(), a), hn::BitCast(DI(), b)));
    } else {
      return hn::Min(a, b);
    }
  }
  static HWY_INLINE hn::Mask<DU16> LessEqual(VU16 a, VU16 b) {
    if constexpr (kFlip) {
      return hn::RebindMask(DU16(), hn::Not(hn::Gt(hn::BitCast(DI(), a), hn::BitCast(DI(), b))));
    } else {
      return svnav::detail::HWY_NAMESPACE::LessEqual(a, b);
    }
  }
  // Smallest cost of a vector in the compared domain, as a plain cost.
  static HWY_INLINE int Reduce(VU16 v) {
    if constexpr (kFlip) {
      return static_cast<uint16_t>(hn::GetLane(hn::MinOfLanes(DI(), hn::BitCast(DI(), v)))) ^
             0x8000;
    } else {
      return ReduceMin(DU16(), v);
    }
  }
};

// The shifted matching path (MatchShifted) needs vectors that can live in arrays: not the
// scalable SVE/RVV ones, and not Highway's one-lane scalar fallback.
#if !HWY_HAVE_SCALABLE && HWY_TARGET != HWY_SCALAR
#define SVNAV_FIXED_MATCH 1
#else
#define SVNAV_FIXED_MATCH 0
#endif

#if SVNAV_FIXED_MATCH
// The per-vector loops of MatchShifted must unroll completely for its arrays to become registers;
// their bodies are larger than GCC's default limit for that.
#if defined(__clang__)
#define SVNAV_UNROLL _Pragma("unroll")
#else
#define SVNAV_UNROLL _Pragma("GCC unroll 16")
#endif
// For the lambdas that hold a pixel's work: the register arrays they use survive only inlined.
#define SVNAV_LAMBDA_INLINE __attribute__((always_inline))

// One bit per lane, lane 0 in bit 0 (vectors have at most 64 u16 lanes where this is used).
HWY_INLINE uint64_t MaskBits(DU16 du, hn::Mask<DU16> m) {
#if HWY_TARGET == HWY_AVX3 || HWY_TARGET == HWY_AVX3_DL
  (void)du;
  return m.raw;
#else
  uint64_t bits = 0;
  hn::StoreMaskBits(du, m, reinterpret_cast<uint8_t*>(&bits));
  return bits;
#endif
}

// Lane bits of the vectors v .. v + kVectorsPerWord - 1 (fewer at the end, nv in all), lane 0 of
// vector v in bit 0: a 64-lane word. mask(k) gives the mask of vector k. AVX-512 joins two
// 32-lane mask registers in one instruction.
constexpr int kVectorsPerWord = 64 / static_cast<int>(hn::MaxLanes(DU16())) > 0
                                    ? 64 / static_cast<int>(hn::MaxLanes(DU16()))
                                    : 1;
template <class MaskOf>
HWY_INLINE uint64_t WordBits(int nv, int v, MaskOf mask) {
  const DU16 du;
#if HWY_TARGET == HWY_AVX3 || HWY_TARGET == HWY_AVX3_DL
  if (v + 1 < nv) {
    return _cvtmask64_u64(_mm512_kunpackd(static_cast<__mmask64>(mask(v + 1).raw),
                                          static_cast<__mmask64>(mask(v).raw)));
  }
  return MaskBits(du, mask(v));
#else
  const int n = static_cast<int>(hn::Lanes(du));
  uint64_t word = 0;
  for (int k = 0; k < kVectorsPerWord && v + k < nv; ++k) {
    word |= MaskBits(du, mask(v + k)) << (k * n);
  }
  return word;
#endif
}

#endif  // SVNAV_FIXED_MATCH

// Geometry and parameters shared by both matching paths.
struct MatchGeometry {
  int n, dp, nv, r, w, x_offset, pad_lanes, top;
  // Lanes [lo, hi) are real candidates at column x: not padding, right column inside the image.
  int lane_lo(int x) const { return std::max(pad_lanes, -x - x_offset); }
  int lane_hi(int x) const { return std::min(dp, w - x - x_offset); }
  // Vectors below this one hold no candidate at column x (right columns left of the image).
  int first_vector(int x) const { return std::min(nv, std::max(0, -x - x_offset) / n); }
  explicit MatchGeometry(const MatchJob& j)
      : n(static_cast<int>(hn::Lanes(DU16()))),
        dp(j.padded_disparities),
        nv(dp / n),
        r(j.radius),
        w(j.width),
        x_offset(-j.min_disparity - dp + 1),
        pad_lanes(dp - j.num_disparities),
        top(j.min_disparity + dp - 1) {}
};

// Lanes of vector v outside [lo, hi) as all-ones, the rest zero: OR-ing it into window sums
// makes the lanes that are no candidates never win.
HWY_INLINE VU16 Penalty(DU16 du, int v, int n, int lo, int hi) {
  const int first = v * n;
  const auto below = hn::FirstN(du, static_cast<size_t>(clamp_int(lo - first, 0, n)));
  const auto upto = hn::FirstN(du, static_cast<size_t>(clamp_int(hi - first, 0, n)));
  return hn::VecFromMask(du, hn::Not(hn::AndNot(below, upto)));
}

// |right - left| for the lanes of a vector of right-image bytes widened to i16, `left` a vector
// (a broadcast). The widened right bytes come first: on the two-operand SSE targets the
// subtraction then overwrites that temporary instead of a copy of the broadcast, and a broadcast
// read from memory becomes the subtraction's memory operand (one instruction fewer per absolute
// difference; the value is the same, |a - b| = |b - a|).
template <class D8, class VI>
HWY_INLINE VI AbsDiffWidened(D8 d8, const uint8_t* right, VI left) {
  const hn::Rebind<int16_t, D8> di;
  return hn::Abs(hn::Sub(hn::PromoteTo(di, hn::LoadU(d8, right)), left));
}

// Column sums for row y0: rows y0-r-1 .. y0+r-1, so that each row step adds row y+r and
// subtracts row y-r-1. Column x' (from -r-1 to w-1+r) lives at colsum + (x'+r+1)*dp; column
// -r-1 stays zero so the first window sums need no special case. Vectors that no pixel using
// column x' has a candidate in (below first_vector(x' + r)) stay zero too: the shifted path
// never updates them, and a window sum that slides over them subtracts zeros.
void InitColumnSums(const MatchJob& j, const MatchGeometry& g) {
  const DU16 du;
  const hn::RebindToSigned<DU16> di;
  const hn::Rebind<uint8_t, decltype(di)> d8;
  std::fill(j.colsum, j.colsum + static_cast<std::ptrdiff_t>(g.w + 2 * g.r + 1) * g.dp,
            uint16_t{0});
  std::fill(j.texture, j.texture + g.w + 2 * g.r + 1, uint16_t{0});
  uint16_t* texture = j.texture + g.r + 1;
  for (int t = j.y0 - g.r - 1; t <= j.y0 + g.r - 1; ++t) {
    const uint8_t* lrow = j.left + t * j.stride;
    const uint8_t* rrow = j.right + t * j.stride;
    for (int xp = -g.r; xp <= g.w - 1 + g.r; ++xp) {
      const auto vl = hn::Set(di, static_cast<int16_t>(lrow[xp]));
      const uint8_t* rp = rrow + xp + g.x_offset;
      uint16_t* c = j.colsum + static_cast<std::ptrdiff_t>(xp + g.r + 1) * g.dp;
      for (int v = g.first_vector(xp + g.r); v < g.nv; ++v) {
        const auto ad = AbsDiffWidened(d8, rp + v * g.n, vl);
        hn::Store(hn::Add(hn::Load(du, c + v * g.n), hn::BitCast(du, ad)), du, c + v * g.n);
      }
      texture[xp] = static_cast<uint16_t>(texture[xp] + std::abs(lrow[xp] - j.cap));
    }
  }
}

// Texture column sums slide down to row y.
void SlideTexture(const MatchJob& j, const MatchGeometry& g, int y) {
  const uint8_t* lnew = j.left + (y + g.r) * j.stride;
  const uint8_t* lold = j.left + (y - g.r - 1) * j.stride;
  uint16_t* texture = j.texture + g.r + 1;
  for (int xp = -g.r; xp <= g.w - 1 + g.r; ++xp) {
    texture[xp] = static_cast<uint16_t>(texture[xp] + std::abs(lnew[xp] - j.cap) -
                                        std::abs(lold[xp] - j.cap));
  }
}

// Moves the window down one row and right one column: column x' of the column sums gains the
// absolute differences of row y+r and loses those of row y-r-1; delta() is what the window sum
// of the pixel x' - r gains (the new column minus the one leaving the window).
class ColumnSlider {
 public:
  // Plain values (no vectors: sizeless SVE vectors cannot be members).
  struct At {
    int16_t left_new, left_old;
    const uint8_t* right_new;
    const uint8_t* right_old;
    uint16_t* column;
    const uint16_t* leaving;
  };

  ColumnSlider(const MatchJob& j, const MatchGeometry& g, int y)
      : g_(g),
        left_new_(j.left + (y + g.r) * j.stride),
        left_old_(j.left + (y - g.r - 1) * j.stride),
        right_new_(j.right + (y + g.r) * j.stride + g.x_offset),
        right_old_(j.right + (y - g.r - 1) * j.stride + g.x_offset),
        colsum_(j.colsum) {}

  At at(int xp) const {
    return {static_cast<int16_t>(left_new_[xp]),
            static_cast<int16_t>(left_old_[xp]),
            right_new_ + xp,
            right_old_ + xp,
            colsum_ + static_cast<std::ptrdiff_t>(xp + g_.r + 1) * g_.dp,
            colsum_ + static_cast<std::ptrdiff_t>(std::max(xp - g_.r, 0)) * g_.dp};
  }

#if HWY_TARGET == HWY_SSE4
  // Vectors v and v + 1 at once, for the same result as delta(a, v) and delta(a, v + 1): the
  // absolute differences of 16 bytes per row in u8 lanes (|r - l| as (r -sat l) | (l -sat r):
  // three instructions for 16 lanes instead of three for 8 on widened bytes), their difference
  // (-126..126) in i8, widened to i16 once. Vector ALU operations per 16 lanes: 16 instead of 20.
  static constexpr bool kPairs = true;
  HWY_INLINE void delta_pair(const At& a, int v, VU16& d0, VU16& d1) const {
    const DU16 du;
    const hn::RebindToSigned<DU16> di;
    const hn::Repartition<uint8_t, DU16> d8;
    const hn::Repartition<int8_t, DU16> di8;
    const hn::Half<decltype(di8)> dh;
    const int o = v * g_.n;
    const auto ln = hn::Set(d8, static_cast<uint8_t>(a.left_new));
    const auto lo = hn::Set(d8, static_cast<uint8_t>(a.left_old));
    const auto rn = hn::LoadU(d8, a.right_new + o);
    const auto ro = hn::LoadU(d8, a.right_old + o);
    const auto an = hn::Or(hn::SaturatedSub(rn, ln), hn::SaturatedSub(ln, rn));
    const auto ao = hn::Or(hn::SaturatedSub(ro, lo), hn::SaturatedSub(lo, ro));
    const auto diff = hn::BitCast(di8, hn::Sub(an, ao));
    const auto c0 = hn::Add(hn::Load(du, a.column + o),
                            hn::BitCast(du, hn::PromoteTo(di, hn::LowerHalf(dh, diff))));
    const auto c1 = hn::Add(hn::Load(du, a.column + o + g_.n),
                            hn::BitCast(du, hn::PromoteTo(di, hn::UpperHalf(dh, diff))));
    hn::Store(c0, du, a.column + o);
    hn::Store(c1, du, a.column + o + g_.n);
    d0 = hn::Sub(c0, hn::Load(du, a.leaving + o));
    d1 = hn::Sub(c1, hn::Load(du, a.leaving + o + g_.n));
  }
#else
  static constexpr bool kPairs = false;
  HWY_INLINE void delta_pair(const At&, int, VU16&, VU16&) const {}
#endif

  HWY_INLINE VU16 delta(const At& a, int v) const {
    const DU16 du;
    const hn::RebindToSigned<DU16> di;
    const hn::Rebind<uint8_t, decltype(di)> d8;
    const int o = v * g_.n;
    const auto an = AbsDiffWidened(d8, a.right_new + o, hn::Set(di, a.left_new));
    const auto ao = AbsDiffWidened(d8, a.right_old + o, hn::Set(di, a.left_old));
    const auto cn = hn::Add(hn::Load(du, a.column + o), hn::BitCast(du, hn::Sub(an, ao)));
    hn::Store(cn, du, a.column + o);
    return hn::Sub(cn, hn::Load(du, a.leaving + o));
  }

 private:
  const MatchGeometry& g_;
  const uint8_t* left_new_;
  const uint8_t* left_old_;
  const uint8_t* right_new_;
  const uint8_t* right_old_;
  uint16_t* colsum_;
};

HWY_INLINE int UniquenessThreshold(int cost, int ratio) {
  return std::min(cost + cost * ratio / 100, kMaxCost - 1);
}

// Window texture sums of row (FinishRow): 2r+1 shifted loads per vector, the loop over them
// unrolled for the radii of the windows 5..21 (R > 0; 0: any radius).
template <int R>
void WindowTextureSums(const MatchJob& j, const MatchGeometry& g) {
  const DU16 du;
  const int nu = static_cast<int>(hn::Lanes(du));
  const int w = g.w, r = R > 0 ? R : g.r;
  const uint16_t* HWY_RESTRICT texture = j.texture + g.r + 1;
  uint16_t* HWY_RESTRICT texture_sum = j.texture_sum;
  int x = 0;
  for (; x + nu <= w; x += nu) {
    auto sum = hn::LoadU(du, texture + x - r);
    SVNAV_UNROLL_TEXTURE
    for (int k = -r + 1; k <= r; ++k) sum = hn::Add(sum, hn::LoadU(du, texture + x + k));
    hn::StoreU(sum, du, texture_sum + x);
  }
  for (; x < w; ++x) {
    int sum = 0;
    for (int k = -r; k <= r; ++k) sum += texture[x + k];
    texture_sum[x] = static_cast<uint16_t>(sum);
  }
}

void WindowTextureSums(const MatchJob& j, const MatchGeometry& g) {
  switch (g.r) {
    case 2:
      return WindowTextureSums<2>(j, g);
    case 3:
      return WindowTextureSums<3>(j, g);
    case 4:
      return WindowTextureSums<4>(j, g);
    case 5:
      return WindowTextureSums<5>(j, g);
    case 6:
      return WindowTextureSums<6>(j, g);
    default:
      return WindowTextureSums<0>(j, g);
  }
}

// Pass 2: texture, uniqueness, left-right check, sub-pixel refinement and output of row y. The
// lookups that depend on each pixel's best lane are scalar loads (faster than vector gathers);
// the decisions are vectorised over the pixels of the row in 32-bit lanes.
// neighbours_done: the caller has filled j.neighbours (FindBest), row_costs is not read.
void FinishRow(const MatchJob& j, const MatchGeometry& g, int y, bool neighbours_done = false) {
  const hn::ScalableTag<int32_t> d32;
  const hn::RebindToUnsigned<decltype(d32)> du32;
  const hn::ScalableTag<float> df;
  const hn::Rebind<int16_t, decltype(d32)> d16;
  const hn::Rebind<uint16_t, decltype(d32)> du16;
  const int m = static_cast<int>(hn::Lanes(d32));
  const bool use_texture = j.texture_threshold > 0;
  const bool use_unique = j.uniqueness_ratio > 0;
  const bool use_lr = j.lr_max_diff >= 0;
  const int w = g.w, dp = g.dp;

  // Window texture sums: 2r+1 shifted loads per vector (u16: at most 21 * 21 * 63).
  if (use_texture) WindowTextureSums(j, g);
  const uint16_t* texture_sum = j.texture_sum;
  // Costs at disparity + 1 (low half) and - 1 (high half) next to the best; kMaxCost where that
  // lane is no candidate (scalar loads: faster than vector gathers).
  uint32_t* HWY_RESTRICT neighbours = j.neighbours;
  // The right image's best lane at each pixel's match.
  uint16_t* HWY_RESTRICT right_at = j.right_at;
  const int16_t* HWY_RESTRICT left_lane = j.left_lane;
  auto neighbours_of = [&](int x) {
    const int b = left_lane[x];
    const uint16_t* pc = j.row_costs + static_cast<std::ptrdiff_t>(x) * dp;
    const uint32_t c_plus = b > 0 ? pc[b - 1] : kMaxCost;
    const uint32_t c_minus = b < dp - 1 ? pc[b + 1] : kMaxCost;
    neighbours[x] = c_plus | c_minus << 16;
  };
  if (!neighbours_done && use_lr) {  // one pass for both
    for (int x = 0; x < w; ++x) {
      neighbours_of(x);
      right_at[x] = j.right_lane[x + left_lane[x]];
    }
  } else if (!neighbours_done) {
    for (int x = 0; x < w; ++x) neighbours_of(x);
  } else if (use_lr) {
    for (int x = 0; x < w; ++x) right_at[x] = j.right_lane[x + left_lane[x]];
  }

  // One pixel, in exactly the arithmetic of the vector loop below.
  auto scalar = [&](int x) -> int16_t {
    const int b = j.left_lane[x];
    const int c0 = j.row_cost[x];
    const int c_plus = static_cast<int>(neighbours[x] & 0xFFFF);
    const int c_minus = static_cast<int>(neighbours[x] >> 16);
    bool ok = g.lane_lo(x) < g.lane_hi(x);
    if (use_texture) ok = ok && texture_sum[x] >= j.texture_threshold;
    if (use_unique) {
      // Only the best and its two neighbours may come within the threshold.
      const int t = j.row_thresh[x];
      ok = ok && j.row_count[x] <= 1 + (c_plus <= t) + (c_minus <= t);
    }
    if (use_lr) ok = ok && std::abs(right_at[x] - b) <= j.lr_max_diff;
    int value = (g.top - b) * 16;
    if (j.subpixel && c_minus != kMaxCost && c_plus != kMaxCost) {
      // Equiangular (V) fit, the better model for SAD costs than a parabola.
      const int den = std::max(c_minus, c_plus) - c0;
      const float q =
          den > 0 ? 8.0f * static_cast<float>(c_minus - c_plus) / static_cast<float>(den) : 0.0f;
      value += static_cast<int>(std::floor(q + 0.5f));
    }
    return ok ? static_cast<int16_t>(value) : kInvalidDisparity16Value;
  };

  int16_t* out = j.disparity + y * j.disparity_stride;
  const auto vmax = hn::Set(d32, kMaxCost);
  const auto vzero = hn::Zero(d32);
  const auto vone = hn::Set(d32, 1);
  // Iota with a run-time start is lanes stored one by one and loaded as a vector on x86 (a failed
  // store-to-load forwarding: perf put a fifth of FinishRow's time on its first use).
  const auto lane_index = hn::Iota(d32, 0);
  int x = 0;
  for (; x + m <= w; x += m) {
    const auto xs = hn::Add(lane_index, hn::Set(d32, x));
    const auto b = hn::PromoteTo(d32, hn::LoadU(d16, j.left_lane + x));
    const auto c0 = hn::PromoteTo(d32, hn::LoadU(du16, j.row_cost + x));
    const auto pairs = hn::LoadU(du32, neighbours + x);
    const auto c_plus = hn::BitCast(d32, hn::And(pairs, hn::Set(du32, 0xFFFF)));
    const auto c_minus = hn::BitCast(d32, hn::ShiftRight<16>(pairs));
    const auto lo = hn::Max(hn::Set(d32, g.pad_lanes), hn::Sub(hn::Set(d32, -g.x_offset), xs));
    const auto hi = hn::Min(hn::Set(d32, dp), hn::Sub(hn::Set(d32, w - g.x_offset), xs));
    auto ok = hn::Lt(lo, hi);
    if (use_texture) {
      ok = hn::And(ok, hn::Not(hn::Lt(hn::PromoteTo(d32, hn::LoadU(du16, texture_sum + x)),
                                      hn::Set(d32, j.texture_threshold))));
    }
    if (use_unique) {
      const auto t = hn::PromoteTo(d32, hn::LoadU(du16, j.row_thresh + x));
      const auto count = hn::PromoteTo(d32, hn::LoadU(du16, j.row_count + x));
      auto allowed = hn::Add(vone, hn::IfThenElseZero(hn::Not(hn::Gt(c_plus, t)), vone));
      allowed = hn::Add(allowed, hn::IfThenElseZero(hn::Not(hn::Gt(c_minus, t)), vone));
      ok = hn::And(ok, hn::Not(hn::Gt(count, allowed)));
    }
    if (use_lr) {
      const auto rl = hn::PromoteTo(d32, hn::LoadU(du16, right_at + x));
      ok = hn::And(ok, hn::Not(hn::Gt(hn::Abs(hn::Sub(rl, b)), hn::Set(d32, j.lr_max_diff))));
    }
    auto value = hn::ShiftLeft<4>(hn::Sub(hn::Set(d32, g.top), b));
    if (j.subpixel) {
      const auto refine = hn::And(hn::Ne(c_minus, vmax), hn::Ne(c_plus, vmax));
      const auto den = hn::Sub(hn::Max(c_minus, c_plus), c0);
      const auto use = hn::And(refine, hn::Gt(den, vzero));
      const auto num = hn::Mul(hn::Set(df, 8.0f), hn::ConvertTo(df, hn::Sub(c_minus, c_plus)));
      const auto q = hn::Div(num, hn::ConvertTo(df, hn::Max(den, vone)));
      const auto rounded = hn::ConvertTo(d32, hn::Floor(hn::Add(q, hn::Set(df, 0.5f))));
      value = hn::Add(value, hn::IfThenElseZero(use, rounded));
    }
    value = hn::IfThenElse(ok, value, hn::Set(d32, kInvalidDisparity16Value));
    hn::StoreU(hn::DemoteTo(d16, value), d16, out + x);
  }
  for (; x < w; ++x) out[x] = scalar(x);
}

#if SVNAV_FIXED_MATCH
// Lanes 1..N-1 of lo followed by lane 0 of hi (a one-lane shift across a vector pair).
HWY_INLINE VU16 ShiftDownOneLane(DU16 du, VU16 lo, VU16 hi) {
#if HWY_TARGET == HWY_AVX3 || HWY_TARGET == HWY_AVX3_DL
  alignas(64) static constexpr uint16_t kIndex[32] = {1,  2,  3,  4,  5,  6,  7,  8,  9,  10, 11,
                                                      12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22,
                                                      23, 24, 25, 26, 27, 28, 29, 30, 31, 32};
  return VU16{_mm512_permutex2var_epi16(lo.raw, hn::Load(du, kIndex).raw, hi.raw)};
#elif HWY_TARGET == HWY_AVX2
  return hn::CombineShiftRightBytes<2>(du, hn::ConcatLowerUpper(du, hi, lo), lo);
#else
  return hn::CombineShiftRightBytes<2>(du, hi, lo);
#endif
}

// The right window's best left column: vx (this pixel's column) where `take`, else best_in.
// Every column in best_in is an earlier pixel's (or 0), smaller than vx, so this is also the
// signed maximum of best_in and vx-or-zero (columns < 32768): on SSSE3, which has no blend, an
// AND and a maximum instead of AND, ANDNOT and OR (callgrind, 64 disparities: 189.6 M -> 184.3 M
// instructions per VGA frame). On SSE4 and AVX2 the blend is cheaper (132.7 M against 130.0 M,
// 82.8 M against 81.7 M).
HWY_INLINE VU16 TakeColumn(hn::Mask<DU16> take, VU16 vx, VU16 best_in) {
#if HWY_TARGET == HWY_SSSE3
  const DU16 du;
  const hn::RebindToSigned<DU16> di;
  return hn::BitCast(
      du, hn::Max(hn::BitCast(di, best_in), hn::BitCast(di, hn::IfThenElseZero(take, vx))));
#else
  return hn::IfThenElse(take, vx, best_in);
#endif
}

// First lane holding the minimum `cost` of pixel x's stored costs (the largest disparity among
// ties), and the number of lanes within the uniqueness threshold, from the lane bits gathered 64
// at a time; into the row arrays FinishRow reads.
// Sum of the u16 lanes of v (each at most 65535 / lanes); small: each at most 127, where x86
// adds the low bytes with PSADBW.
HWY_INLINE int SumLanes(VU16 v, bool small) {
#if HWY_TARGET == HWY_SSE4 || HWY_TARGET == HWY_SSSE3 || HWY_TARGET == HWY_AVX2
#if HWY_TARGET == HWY_AVX2
  const __m128i q =
      _mm_add_epi16(_mm256_castsi256_si128(v.raw), _mm256_extracti128_si256(v.raw, 1));
#else
  const __m128i q = v.raw;
#endif
  if (small) {
    const __m128i b = _mm_sad_epu8(q, _mm_setzero_si128());
    return _mm_cvtsi128_si32(b) + _mm_extract_epi16(b, 4);
  }
  __m128i s = _mm_madd_epi16(q, _mm_set1_epi16(1));
  s = _mm_add_epi32(s, _mm_shuffle_epi32(s, 0x4E));
  s = _mm_add_epi32(s, _mm_shuffle_epi32(s, 0xB1));
  return _mm_cvtsi128_si32(s);
#else
  (void)small;
  const hn::Repartition<uint32_t, DU16> du32;
  const auto lo = hn::And(hn::BitCast(du32, v), hn::Set(du32, 0xFFFFu));
  const auto hi = hn::ShiftRight<16>(hn::BitCast(du32, v));
  return static_cast<int>(hn::GetLane(hn::SumOfLanes(du32, hn::Add(lo, hi))));
#endif
}

#if HWY_TARGET == HWY_SSE4 || HWY_TARGET == HWY_AVX2
// Lane bits of two u16 masks (as vectors), a's lanes in the low n bits: one pack and one byte
// movemask for both (Highway's StoreMaskBits takes a pack and a movemask for each).
HWY_INLINE uint64_t PairBits(VU16 a, VU16 b) {
#if HWY_TARGET == HWY_AVX2
  const __m256i packed = _mm256_permute4x64_epi64(_mm256_packs_epi16(a.raw, b.raw), 0xD8);
  return static_cast<uint32_t>(_mm256_movemask_epi8(packed));
#else
  return static_cast<uint32_t>(_mm_movemask_epi8(_mm_packs_epi16(a.raw, b.raw)));
#endif
}

// FinishPixel for SSE4 and AVX2 (same results): the lane bits of the equality masks two vectors
// per pack and movemask, and the uniqueness count as a per-lane sum of (cost <= threshold) masks,
// each a saturating subtraction compared with zero, added across lanes once (sums of bytes).
HWY_INLINE void FinishPixel(const MatchJob& j, int nv, int dp, int x, int cost) {
  const DU16 du;
  const int n = static_cast<int>(hn::Lanes(du));
  const uint16_t* HWY_RESTRICT pc = j.row_costs + static_cast<std::ptrdiff_t>(x) * dp;
  auto m = [&](int v) { return hn::Load(du, pc + v * n); };
  const auto vcost = hn::Set(du, static_cast<uint16_t>(cost));
  const int thresh = UniquenessThreshold(cost, j.uniqueness_ratio);
  const auto vt = hn::Set(du, static_cast<uint16_t>(thresh));
  const auto zero = hn::Zero(du);
  int best = kMaxCost;
  SVNAV_UNROLL
  for (int v = 0; v < nv; v += kVectorsPerWord) {
    uint64_t equal = 0;
    SVNAV_UNROLL
    for (int k = 0; k < kVectorsPerWord && v + k < nv; k += 2) {
      const auto a = hn::VecFromMask(du, hn::Eq(m(v + k), vcost));
      const auto b = v + k + 1 < nv ? hn::VecFromMask(du, hn::Eq(m(v + k + 1), vcost)) : zero;
      equal |= PairBits(a, b) << (k * n);
    }
    const auto lane = static_cast<uint32_t>(
        v * n + static_cast<int>(hwy::Num0BitsBelowLS1Bit_Nonzero64(equal | (uint64_t{1} << 63))));
    if (nv <= kVectorsPerWord) {
      best = static_cast<int>(lane);
    } else {
      const uint32_t none = 0u - static_cast<uint32_t>(equal == 0);
      best = std::min(best, static_cast<int>((lane & ~none) | (kMaxCost & none)));
    }
  }
  int count = 0;
  if (j.uniqueness_ratio > 0) {
    auto within = zero;  // per lane: how many of its costs are <= thresh (at most nv)
    SVNAV_UNROLL
    for (int v = 0; v < nv; ++v) {
      within = hn::Sub(within, hn::VecFromMask(du, hn::Eq(hn::SaturatedSub(m(v), vt), zero)));
    }
    count = SumLanes(within, nv <= 127);
  }
  j.left_lane[x] = static_cast<int16_t>(best);
  j.row_cost[x] = static_cast<uint16_t>(cost);
  j.row_count[x] = static_cast<uint16_t>(count);
  j.row_thresh[x] = static_cast<uint16_t>(thresh);
}
#else
HWY_INLINE void FinishPixel(const MatchJob& j, int nv, int dp, int x, int cost) {
  const DU16 du;
  const int n = static_cast<int>(hn::Lanes(du));
  const uint16_t* HWY_RESTRICT pc = j.row_costs + static_cast<std::ptrdiff_t>(x) * dp;
  auto m = [&](int v) { return Decide::Enter(hn::Load(du, pc + v * n)); };
  const auto vcost = Decide::Set(cost);
  const int thresh = UniquenessThreshold(cost, j.uniqueness_ratio);
  const auto vt = Decide::Set(thresh);
  // The minimum over the words of (first lane of the word holding the cost, or kMaxCost where
  // none does), with masks rather than a conditional: the compiler turns that into branches,
  // which mispredict as the best disparity moves between words.
  int best = kMaxCost;
  int count = 0;
  SVNAV_UNROLL
  for (int v = 0; v < nv; v += kVectorsPerWord) {
    const uint64_t equal = WordBits(nv, v, [&](int k) { return hn::Eq(m(k), vcost); });
    const auto lane = static_cast<uint32_t>(
        v * n + static_cast<int>(hwy::Num0BitsBelowLS1Bit_Nonzero64(equal | (uint64_t{1} << 63))));
    if (nv <= kVectorsPerWord) {
      best = static_cast<int>(lane);  // one word: it holds the minimum
    } else {
      const uint32_t none = 0u - static_cast<uint32_t>(equal == 0);  // all ones: not here
      best = std::min(best, static_cast<int>((lane & ~none) | (kMaxCost & none)));
    }
    if (j.uniqueness_ratio > 0) {
      count += static_cast<int>(
          hwy::PopCount(WordBits(nv, v, [&](int k) { return Decide::LessEqual(m(k), vt); })));
    }
  }
  j.left_lane[x] = static_cast<int16_t>(best);
  j.row_cost[x] = static_cast<uint16_t>(cost);
  j.row_count[x] = static_cast<uint16_t>(count);
  j.row_thresh[x] = static_cast<uint16_t>(thresh);
}
#endif

// The per-pixel decision after the sweep, once per row (all targets but AVX-512): each pixel's
// smallest stored cost, the first lane holding it (the largest disparity among ties) and the
// number of lanes within the uniqueness threshold, all in vector registers. Done inside the
// sweep (FinishPixel, one pixel behind) it cost more than the SAD search itself on AVX2 at 176
// disparities: callgrind counted 639 instructions per interior pixel (58 per 16 disparities),
// of which the lane-bit gathering (vpmovmskb, pext, shifts, ors, popcnt: about 100) and the
// scalar pointers and counters it kept live (about 90 stack loads and stores, as the 33 state
// vectors already fill AVX2's registers) were half. Here the lane of the minimum is the
// smallest of (lane index where the cost equals the minimum, else 0x7FFF), a signed 16-bit
// minimum (one instruction on every x86 target); the count is a per-lane sum of the
// comparison masks, added across lanes once per pixel. The costs are read back from the sweep's
// ring of the last kStrip pixels (row_costs, in L1; see kStrip). With these, AVX2 at 176
// disparities went from 1.57x to 1.85x StereoBM's speed (CPU time, same runs) and SSSE3 from
// 0.73x to 0.84x; the sweep is now about 60 % of the time and this pass 35 % (perf).
HWY_INLINE int ReduceMinKey(hn::Vec<hn::RebindToSigned<DU16>> key) {
#if HWY_TARGET == HWY_SSE4 || HWY_TARGET == HWY_AVX2 || HWY_TARGET == HWY_AVX3 || \
    HWY_TARGET == HWY_AVX3_DL
  return ReduceMin(DU16(), hn::BitCast(DU16(), key));  // keys <= 0x7FFF: same order unsigned
#else
  return hn::GetLane(hn::MinOfLanes(hn::RebindToSigned<DU16>(), key));
#endif
}

// Pixels per strip of the cost ring: the sweep stores each pixel's costs in a ring of kStrip
// pixels (row_costs, 11 KB at 176 disparities: in L1) and decides a strip as soon as it is
// complete. With a whole row of costs (225 KB at VGA and 176 disparities) plus the column sums
// (232 KB) the sweep ran out of this machine's 512 KB L2: AVX2 executed 3.3x fewer
// instructions than StereoBM (callgrind) but took only 1.6x less time.
constexpr int kStrip = 32;

// Pixels [x0, x1) of the row, their costs at row_costs + (x % kStrip) * dp (see above); also
// the costs next to each best for FinishRow (j.neighbours, as there).
// NV > 0: nv = NV (the loops unroll); 0: any count.
template <int NV>
void FindBest(const MatchJob& j, const MatchGeometry& g, int x0, int x1) {
  const DU16 du;
  const hn::RebindToSigned<DU16> di;
  const int n = g.n, dp = g.dp, nv = NV > 0 ? NV : g.nv;
  const int ratio = j.uniqueness_ratio;
  const auto none = hn::Set(di, int16_t{0x7FFF});
  const auto step = hn::Set(di, static_cast<int16_t>(n));
  for (int x = x0; x < x1; ++x) {
    const uint16_t* HWY_RESTRICT pc =
        j.row_costs + static_cast<std::ptrdiff_t>(x & (kStrip - 1)) * dp;
    auto vmin = Decide::Enter(hn::Load(du, pc));
    SVNAV_UNROLL
    for (int v = 1; v < nv; ++v) vmin = Decide::Min(vmin, Decide::Enter(hn::Load(du, pc + v * n)));
    const int cost = Decide::Reduce(vmin);
    const int thresh = UniquenessThreshold(cost, ratio);
    const auto vcost = hn::Set(du, static_cast<uint16_t>(cost));
    const auto vt = Decide::Set(thresh);
    auto key = none;
    auto within = hn::Zero(du);  // per lane: how many of its costs are <= thresh
    auto lanes = hn::Iota(di, 0);
    SVNAV_UNROLL
    for (int v = 0; v < nv; ++v) {
      const auto m = hn::Load(du, pc + v * n);
      key = hn::Min(key, hn::IfThenElse(hn::RebindMask(di, hn::Eq(m, vcost)), lanes, none));
      if (ratio > 0) {
        within = hn::Sub(within, hn::VecFromMask(du, Decide::LessEqual(Decide::Enter(m), vt)));
      }
      lanes = hn::Add(lanes, step);
    }
    const int b = ReduceMinKey(key);
    j.left_lane[x] = static_cast<int16_t>(b);
    j.row_cost[x] = static_cast<uint16_t>(cost);
    j.row_count[x] = static_cast<uint16_t>(ratio > 0 ? SumLanes(within, nv <= 127) : 0);
    j.row_thresh[x] = static_cast<uint16_t>(thresh);
    const uint32_t c_plus = b > 0 ? pc[b - 1] : kMaxCost;
    const uint32_t c_minus = b < dp - 1 ? pc[b + 1] : kMaxCost;
    j.neighbours[x] = c_plus | c_minus << 16;
  }
}

// Whether MatchShifted<NV> decides per strip (FindBest) rather than in the sweep (FinishPixel).
// Only beyond 8 vectors, where the sweep's 3 NV state vectors do not fit in the registers
// anyway: at 64 disparities (CPU time against StereoBM's in the same runs) the strips made AVX2
// (4 vectors) 2.41x -> 2.25x and SSSE3 (8) 1.15x -> 1.04x, while at 176 disparities AVX2 (11)
// went 1.57x -> 1.74x and SSSE3 (22) 0.76x -> 0.80x. AVX-512 keeps the decision in the sweep
// at every count: its 32 registers hold the whole state, and it could not be measured on the
// machine this was tuned on. (Reduction trees instead of the linear chains in FindBest: no
// gain on AVX2, and SSSE3 spilled them, 0.80x -> 0.65x.)
template <int NV>
constexpr bool RowDecision() {
#if HWY_TARGET == HWY_AVX3 || HWY_TARGET == HWY_AVX3_DL
  return false;
#else
  return NV == 0 || NV > 8;
#endif
}

// Fast path: the window sums of a pixel and the right image's best-so-far window (for the
// left-right check) as 3 * nv vectors. NV > 0: nv = NV and the vectors are a local array that
// the compiler keeps in registers as far as they go (the loops unroll completely); NV == 0:
// nv = padded_disparities / lanes, and they live in the job's `window` scratch (aligned, so each
// load is forwarded from the previous pixel's store).
//
// Registers are the limit (AVX-512 has 32, AVX2 16): besides the 3 * NV state vectors only the
// first vector's padding penalty is kept, and the right window records the left column of its
// best (one broadcast per pixel) instead of the lane (a constant vector per sum vector).
template <int NV>
void MatchShifted(const MatchJob& j) {
  constexpr bool kRowDecision = RowDecision<NV>();
  const DU16 du;
  const MatchGeometry g(j);
  const int n = g.n, dp = g.dp, r = g.r, w = g.w;
  const int nv = NV > 0 ? NV : g.nv;
  const bool use_lr = j.lr_max_diff >= 0;
  const auto vmax = hn::Set(du, static_cast<uint16_t>(kMaxCost));
  const auto entered_max = Decide::Enter(vmax);
  uint16_t* HWY_RESTRICT row_costs = j.row_costs;
  uint16_t* HWY_RESTRICT right_lane = j.right_lane;
  // Interior columns: only the padding lanes (all in vector 0) are no candidates.
  const int x_in0 = clamp_int(-g.x_offset - g.pad_lanes, 0, w);
  const int x_in1 = clamp_int(w - g.x_offset - dp + 1, x_in0, w);
  const auto pad_penalty = Penalty(du, 0, n, g.pad_lanes, dp);  // zero without padding

  VU16 registers[NV > 0 ? 3 * NV : 1];
  VU16* const state = NV > 0 ? registers : reinterpret_cast<VU16*>(j.window);
  VU16* const sums = state;
  VU16* const right_cost = state + nv;      // lane i: right column x + x_offset + i
  VU16* const right_best = state + 2 * nv;  // the left column of that best

  auto finish = [&](int x, int cost) SVNAV_LAMBDA_INLINE { FinishPixel(j, nv, dp, x, cost); };

  InitColumnSums(j, g);
  for (int y = j.y0; y < j.y1; ++y) {
    SlideTexture(j, g, y);
    int pending_cost = 0;
    SVNAV_UNROLL
    for (int v = 0; v < nv; ++v) {
      sums[v] = hn::Zero(du);
      right_cost[v] = entered_max;
      right_best[v] = hn::Zero(du);
    }
    const ColumnSlider slide(j, g, y);
    // Slides the window sums to column xp (the window of pixel xp - r). kBorder: near the left
    // border the first vectors hold no candidates; their sums are not needed until a pixel that
    // uses this column has some there (see InitColumnSums).
    auto slide_to = [&](int xp, auto border) SVNAV_LAMBDA_INLINE {
      constexpr bool kBorder = decltype(border)::value;
      const ColumnSlider::At at = slide.at(xp);
      const int first_delta = kBorder ? g.first_vector(xp + r) : 0;
      SVNAV_UNROLL
      for (int v = 0; v < nv; v += 2) {
        if (ColumnSlider::kPairs && v + 1 < nv && (!kBorder || v >= first_delta)) {
          VU16 d0, d1;
          slide.delta_pair(at, v, d0, d1);
          sums[v] = hn::Add(sums[v], d0);
          sums[v + 1] = hn::Add(sums[v + 1], d1);
          continue;
        }
        if (!kBorder || v >= first_delta) sums[v] = hn::Add(sums[v], slide.delta(at, v));
        if (v + 1 < nv && (!kBorder || v + 1 >= first_delta)) {
          sums[v + 1] = hn::Add(sums[v + 1], slide.delta(at, v + 1));
        }
      }
    };
    // Pixel x; kBorder: some lanes other than the padding are no candidates.
    auto pixel = [&](int x, auto border) SVNAV_LAMBDA_INLINE {
      constexpr bool kBorder = decltype(border)::value;
      slide_to(x + r, border);
      uint16_t* pc =
          row_costs + static_cast<std::ptrdiff_t>(kRowDecision ? x & (kStrip - 1) : x) * dp;
      // The column leaving the right window is final.
      if (use_lr && x > 0) {
        right_lane[x - 1] = static_cast<uint16_t>(x - 1 - hn::GetLane(right_best[0]));
      }
      const auto vx = hn::Set(du, static_cast<uint16_t>(x));
      auto vmin = entered_max;
      const int first = kBorder ? g.first_vector(x) : 0;
      const int lo = kBorder ? g.lane_lo(x) : 0, hi = kBorder ? g.lane_hi(x) : dp;
      SVNAV_UNROLL
      for (int v = 0; v < nv; ++v) {
        if (kBorder && v < first) {
          // No candidate: its costs as such for finish() and FinishRow. The right window's
          // lanes here are right columns left of the image, never read; when the vector gets
          // candidates, its top lane (the one right column that enters the image) arrives by
          // the shift from vector v + 1.
          hn::Store(vmax, du, pc + v * n);
          continue;
        }
        auto m = sums[v];
        if (kBorder) {
          // Left of the right border (hi == dp) only vector `first` is partly no candidate.
          if (v == first || hi < dp) m = hn::Or(m, Penalty(du, v, n, lo, hi));
        } else if (v == 0) {
          m = hn::Or(m, pad_penalty);
        }
        hn::Store(m, du, pc + v * n);
        m = Decide::Enter(m);
        if (!kRowDecision) vmin = Decide::Min(vmin, m);
        if (use_lr) {
          // Align the right window with column x (lane i <-> right column x + x_offset + i);
          // vector v + 1 is still the previous pixel's. Ties go to the larger left column, i.e.
          // the larger disparity, as on the left side.
          const auto cost_in =
              ShiftDownOneLane(du, right_cost[v], v + 1 < nv ? right_cost[v + 1] : entered_max);
          const auto best_in =
              ShiftDownOneLane(du, right_best[v], v + 1 < nv ? right_best[v + 1] : hn::Zero(du));
          right_cost[v] = Decide::Min(m, cost_in);
          right_best[v] = TakeColumn(Decide::LessEqual(m, cost_in), vx, best_in);
        }
      }
      if (kRowDecision) {
        if (((x + 1) & (kStrip - 1)) == 0) FindBest<NV>(j, g, x + 1 - kStrip, x + 1);
      } else {
        const int cost = Decide::Reduce(vmin);
        // The index and uniqueness of the previous pixel, from its stored costs: two shorter
        // dependency chains interleave better than one long one.
        if (x > 0) finish(x - 1, pending_cost);
        pending_cost = cost;
      }
    };
    for (int xp = -r; xp < r; ++xp) slide_to(xp, std::true_type());
    for (int x = 0; x < x_in0; ++x) pixel(x, std::true_type());
    for (int x = x_in0; x < x_in1; ++x) pixel(x, std::false_type());
    for (int x = x_in1; x < w; ++x) pixel(x, std::true_type());
    if (kRowDecision) {
      if (w & (kStrip - 1)) FindBest<NV>(j, g, w & ~(kStrip - 1), w);
    } else {
      finish(w - 1, pending_cost);
    }
    if (use_lr) {
      // right_lane[c] = the lane of right column c + x_offset's best = c - its left column.
      SVNAV_UNROLL
      for (int v = 0; v < nv; ++v) {
        hn::StoreU(hn::Sub(hn::Iota(du, static_cast<uint16_t>(w - 1 + v * n)), right_best[v]), du,
                   right_lane + (w - 1) + v * n);
      }
    }
    FinishRow(j, g, y, kRowDecision);
  }
}

// Disparity-blocked path, for 128-bit vectors beyond 64 disparities (SSE4, NEON; see Match()).
// MatchShifted keeps a pixel's whole state (window sums, right window's costs and bests: 3 * nv
// vectors) in registers, which only AVX-512's 32 registers hold at the drive's 176 disparities; at
// 11 AVX2 or 22 SSE vectors the compiler spills and reloads most of it in every pixel (perf: a
// fifth of the SSE4 kernel's cycles went to register moves and reloads). Here a row is swept once
// per block of kBlockVectors vectors, whose 3 * kBlockVectors state vectors stay in registers with
// the temporaries. What a block cannot finish alone is passed on through memory:
// - each block stores the pixel's costs (row_costs, as before) and their minimum (block_min);
//   after the last block FinishBlocks takes the pixel's minimum from the block minima, finds
//   the first lane holding it in the first block whose minimum it is, and counts the lanes
//   within the uniqueness threshold only in the blocks whose minimum is within it (usually one
//   or two): a fifth of the vector work of searching all costs;
// - a right column's best spans blocks: each block's right window hands the column leaving its
//   lowest lane to exit_cost / exit_best (one unaligned store per pixel, the overwritten lanes
//   being the ones not final yet), and after the sweep the block's exits are merged into the
//   row's (right_cost, merged_best). Blocks run from the lowest lanes (the largest disparities,
//   later pixels of a right column) up, so a later block replaces only a strictly smaller cost:
//   ties keep the larger left column, as in MatchShifted.
// The left pixels' broadcasts are computed once per row (left_bcast) and read as memory
// operands by every block. The column sums keep their layout (dp lanes per column); a block
// reads its slice of each column and the hardware prefetcher follows the stride.
// Three vectors (24 disparities per sweep): 9 state vectors and the temporaries about fill SSE's
// 16 registers. Measured at 176 disparities on SSE4 (CPU time against StereoBM's, three runs
// each): 2 vectors 1.01-1.02x, 3 vectors 1.07-1.08x, 4 vectors 1.00-1.09x.
constexpr int kBlockVectors = 3;

// Block minima per pixel: lanes rounded up to whole vectors, the rest kMaxCost.
HWY_INLINE int BlockStride(int nblocks, int n) {
  return (nblocks + n - 1) / n * n;
}

// One row of one block of NB vectors starting at vector vb (block index bi).
template <int NB>
HWY_INLINE void SweepBlock(const MatchJob& j, const MatchGeometry& g, int y, int bi, int x_in0,
                           int x_in1, int bstride) {
  const DU16 du;
  const hn::RebindToSigned<DU16> di;
  const hn::Rebind<uint8_t, decltype(di)> d8;
  const int n = g.n, dp = g.dp, r = g.r, w = g.w, vb = bi * kBlockVectors;
  const bool use_lr = j.lr_max_diff >= 0;
  const auto vmax = hn::Set(du, static_cast<uint16_t>(kMaxCost));
  const auto entered_max = Decide::Enter(vmax);
  uint16_t* HWY_RESTRICT row_costs = j.row_costs + vb * n;
  uint16_t* HWY_RESTRICT exit_cost = j.exit_cost;
  uint16_t* HWY_RESTRICT exit_best = j.exit_best;
  uint16_t* HWY_RESTRICT block_min = j.block_min + bi;
  const int16_t* HWY_RESTRICT bnew = j.left_bcast + (r + 1) * n;  // column x' at (x' + r + 1) n
  const int16_t* HWY_RESTRICT bold = bnew + (w + 2 * r + 1) * n;
  const uint8_t* right_new = j.right + (y + r) * j.stride + g.x_offset + vb * n;
  const uint8_t* right_old = j.right + (y - r - 1) * j.stride + g.x_offset + vb * n;
  uint16_t* HWY_RESTRICT colsum = j.colsum + vb * n;
  const auto pad_penalty = Penalty(du, 0, n, g.pad_lanes, dp);  // used by vector 0 only

  VU16 sums[NB], right_cost[NB], right_best[NB];
  SVNAV_UNROLL
  for (int v = 0; v < NB; ++v) {
    sums[v] = hn::Zero(du);
    right_cost[v] = entered_max;
    right_best[v] = hn::Zero(du);
  }
  // As ColumnSlider, for this block's lanes and with the broadcasts from memory.
  auto slide_to = [&](int xp, auto border) SVNAV_LAMBDA_INLINE {
    constexpr bool kBorder = decltype(border)::value;
    const auto ln = hn::Load(di, bnew + (xp + r + 1) * n);
    const auto lo = hn::Load(di, bold + (xp + r + 1) * n);
    uint16_t* column = colsum + static_cast<std::ptrdiff_t>(xp + r + 1) * dp;
    const uint16_t* leaving = colsum + static_cast<std::ptrdiff_t>(std::max(xp - r, 0)) * dp;
    const int first_delta = kBorder ? g.first_vector(xp + r) - vb : 0;
    SVNAV_UNROLL
    for (int v = 0; v < NB; ++v) {
      if (kBorder && v < first_delta) continue;
      const int o = v * n;
      const auto an = AbsDiffWidened(d8, right_new + xp + o, ln);
      const auto ao = AbsDiffWidened(d8, right_old + xp + o, lo);
      const auto cn = hn::Add(hn::Load(du, column + o), hn::BitCast(du, hn::Sub(an, ao)));
      hn::Store(cn, du, column + o);
      sums[v] = hn::Add(sums[v], hn::Sub(cn, hn::Load(du, leaving + o)));
    }
  };
  auto vx = hn::Zero(du);
  const auto one = hn::Set(du, uint16_t{1});
  auto pixel = [&](int x, auto border) SVNAV_LAMBDA_INLINE {
    constexpr bool kBorder = decltype(border)::value;
    slide_to(x + r, border);
    uint16_t* pc = row_costs + static_cast<std::ptrdiff_t>(x) * dp;
    const int first = kBorder ? g.first_vector(x) - vb : 0;
    const int lo = kBorder ? g.lane_lo(x) : 0, hi = kBorder ? g.lane_hi(x) : dp;
    auto vmin = entered_max;
    SVNAV_UNROLL
    for (int v = 0; v < NB; ++v) {
      if (kBorder && v < first) {
        hn::Store(vmax, du, pc + v * n);  // no candidate (see MatchShifted)
        continue;
      }
      auto m = sums[v];
      if (kBorder) {
        if (v == first || hi < dp) m = hn::Or(m, Penalty(du, vb + v, n, lo, hi));
      } else if (vb + v == 0) {
        m = hn::Or(m, pad_penalty);
      }
      hn::Store(m, du, pc + v * n);
      m = Decide::Enter(m);
      vmin = Decide::Min(vmin, m);
      if (use_lr) {
        const auto cost_in =
            ShiftDownOneLane(du, right_cost[v], v + 1 < NB ? right_cost[v + 1] : entered_max);
        const auto best_in =
            ShiftDownOneLane(du, right_best[v], v + 1 < NB ? right_best[v + 1] : hn::Zero(du));
        right_cost[v] = Decide::Min(m, cost_in);
        right_best[v] = TakeColumn(Decide::LessEqual(m, cost_in), vx, best_in);
      }
    }
    block_min[static_cast<std::ptrdiff_t>(x) * bstride] =
        static_cast<uint16_t>(Decide::Reduce(vmin));
    if (use_lr) {
      // Lane 0 is final for this block; the other lanes are overwritten by later pixels.
      hn::StoreU(right_cost[0], du, exit_cost + x);
      hn::StoreU(right_best[0], du, exit_best + x);
    }
    vx = hn::Add(vx, one);
  };
  for (int xp = -r; xp < r; ++xp) slide_to(xp, std::true_type());
  for (int x = 0; x < x_in0; ++x) pixel(x, std::true_type());
  for (int x = x_in0; x < x_in1; ++x) pixel(x, std::false_type());
  for (int x = x_in1; x < w; ++x) pixel(x, std::true_type());
  if (!use_lr) return;
  SVNAV_UNROLL
  for (int v = 0; v < NB; ++v) {
    hn::StoreU(right_cost[v], du, exit_cost + (w - 1) + v * n);
    hn::StoreU(right_best[v], du, exit_best + (w - 1) + v * n);
  }
  // Merge exits [0, w - 1 + NB * n) into the row's right columns from vb * n on.
  const int count = w - 1 + NB * n;
  uint16_t* HWY_RESTRICT merged_cost = j.right_cost + vb * n;
  uint16_t* HWY_RESTRICT merged_best = j.merged_best + vb * n;
  int c = 0;
  for (; c + n <= count; c += n) {
    const auto e = hn::LoadU(du, exit_cost + c);
    const auto old = hn::LoadU(du, merged_cost + c);
    const auto keep = Decide::LessEqual(old, e);
    hn::StoreU(hn::IfThenElse(keep, old, e), du, merged_cost + c);
    hn::StoreU(hn::IfThenElse(keep, hn::LoadU(du, merged_best + c), hn::LoadU(du, exit_best + c)),
               du, merged_best + c);
  }
  const int flip = Decide::kFlip ? 0x8000 : 0;
  for (; c < count; ++c) {
    if ((exit_cost[c] ^ flip) < (merged_cost[c] ^ flip)) {
      merged_cost[c] = exit_cost[c];
      merged_best[c] = exit_best[c];
    }
  }
}

// SweepBlock<nb> for a block of nb <= NB vectors.
template <int NB>
HWY_INLINE void SweepBlockOf(int nb, const MatchJob& j, const MatchGeometry& g, int y, int bi,
                             int x_in0, int x_in1, int bstride) {
  if constexpr (NB > 1) {
    if (nb < NB) return SweepBlockOf<NB - 1>(nb, j, g, y, bi, x_in0, x_in1, bstride);
  }
  SweepBlock<NB>(j, g, y, bi, x_in0, x_in1, bstride);
}

// FinishPixel's results for pixel x from the block minima (see above); nv vectors in nblocks
// blocks (at most 64).
HWY_INLINE void FinishBlocks(const MatchJob& j, int nv, int dp, int nblocks, int bstride, int x) {
  const DU16 du;
  const int n = static_cast<int>(hn::Lanes(du));
  const uint16_t* HWY_RESTRICT bm = j.block_min + static_cast<std::ptrdiff_t>(x) * bstride;
  const uint16_t* HWY_RESTRICT pc = j.row_costs + static_cast<std::ptrdiff_t>(x) * dp;
  auto vmin = Decide::Enter(hn::Load(du, bm));
  for (int k = n; k < bstride; k += n)
    vmin = Decide::Min(vmin, Decide::Enter(hn::Load(du, bm + k)));
  const int cost = Decide::Reduce(vmin);
  const auto vcost = Decide::Set(cost);
  const int thresh = UniquenessThreshold(cost, j.uniqueness_ratio);
  const auto vt = Decide::Set(thresh);
  const bool use_unique = j.uniqueness_ratio > 0;
  uint64_t equal = 0, within = 0;
  for (int k = 0; k < bstride; k += n) {
    const auto m = Decide::Enter(hn::Load(du, bm + k));
    equal |= MaskBits(du, hn::Eq(m, vcost)) << k;
    if (use_unique) within |= MaskBits(du, Decide::LessEqual(m, vt)) << k;
  }
  // Lanes of the block-minimum padding hold kMaxCost: not blocks.
  const uint64_t blocks = nblocks >= 64 ? ~uint64_t{0} : (uint64_t{1} << nblocks) - 1;
  equal &= blocks;
  within &= blocks;
  auto block_vectors = [&](int b) { return std::min(kBlockVectors, nv - b * kBlockVectors); };
  auto m = [&](int v) { return Decide::Enter(hn::Load(du, pc + v * n)); };
  const int b = static_cast<int>(hwy::Num0BitsBelowLS1Bit_Nonzero64(equal));
  uint64_t bits = 0;
  SVNAV_UNROLL
  for (int v = 0; v < kBlockVectors; ++v) {
    if (v < block_vectors(b)) {
      bits |= MaskBits(du, hn::Eq(m(b * kBlockVectors + v), vcost)) << (v * n);
    }
  }
  const int best =
      b * kBlockVectors * n + static_cast<int>(hwy::Num0BitsBelowLS1Bit_Nonzero64(bits));
  int count = 0;
  while (within != 0) {
    const int bb = static_cast<int>(hwy::Num0BitsBelowLS1Bit_Nonzero64(within));
    within &= within - 1;
    SVNAV_UNROLL
    for (int v = 0; v < kBlockVectors; ++v) {
      if (v < block_vectors(bb)) {
        count +=
            static_cast<int>(hn::CountTrue(du, Decide::LessEqual(m(bb * kBlockVectors + v), vt)));
      }
    }
  }
  j.left_lane[x] = static_cast<int16_t>(best);
  j.row_cost[x] = static_cast<uint16_t>(cost);
  j.row_count[x] = static_cast<uint16_t>(count);
  j.row_thresh[x] = static_cast<uint16_t>(thresh);
}

// NV > 0: nv = NV, so that the per-pixel loops over the vectors unroll; 0: any count.
template <int NV>
void MatchBlocked(const MatchJob& j) {
  const DU16 du;
  const hn::RebindToSigned<DU16> di;
  const MatchGeometry g(j);
  const int n = g.n, dp = g.dp, nv = NV > 0 ? NV : g.nv, w = g.w, r = g.r;
  const bool use_lr = j.lr_max_diff >= 0;
  const int x_in0 = clamp_int(-g.x_offset - g.pad_lanes, 0, w);
  const int x_in1 = clamp_int(w - g.x_offset - dp + 1, x_in0, w);
  const auto entered_max = Decide::Enter(hn::Set(du, static_cast<uint16_t>(kMaxCost)));
  const int nblocks = (nv + kBlockVectors - 1) / kBlockVectors;
  const int bstride = BlockStride(nblocks, n);
  std::fill(j.block_min, j.block_min + static_cast<std::ptrdiff_t>(w) * bstride,
            static_cast<uint16_t>(kMaxCost));
  InitColumnSums(j, g);
  for (int y = j.y0; y < j.y1; ++y) {
    SlideTexture(j, g, y);
    if (use_lr) {
      std::fill(j.right_cost, j.right_cost + w + dp, hn::GetLane(entered_max));
      std::fill(j.merged_best, j.merged_best + w + dp, uint16_t{0});
    }
    // The left pixels entering and leaving the window, broadcast.
    const uint8_t* lnew = j.left + (y + r) * j.stride;
    const uint8_t* lold = j.left + (y - r - 1) * j.stride;
    int16_t* bnew = j.left_bcast + (r + 1) * n;
    int16_t* bold = bnew + (w + 2 * r + 1) * n;
    for (int xp = -r; xp <= w - 1 + r; ++xp) {
      hn::Store(hn::Set(di, static_cast<int16_t>(lnew[xp])), di, bnew + (xp + r + 1) * n);
      hn::Store(hn::Set(di, static_cast<int16_t>(lold[xp])), di, bold + (xp + r + 1) * n);
    }
    for (int bi = 0; bi < nblocks; ++bi) {
      SweepBlockOf<kBlockVectors>(std::min(kBlockVectors, nv - bi * kBlockVectors), j, g, y, bi,
                                  x_in0, x_in1, bstride);
    }
    if (nblocks <= 64) {
      for (int x = 0; x < w; ++x) FinishBlocks(j, nv, dp, nblocks, bstride, x);
    } else {
      for (int x = 0; x < w; ++x) {
        const uint16_t* pc = j.row_costs + static_cast<std::ptrdiff_t>(x) * dp;
        auto vmin = Decide::Enter(hn::Load(du, pc));
        for (int v = 1; v < nv; ++v) {
          vmin = Decide::Min(vmin, Decide::Enter(hn::Load(du, pc + v * n)));
        }
        FinishPixel(j, nv, dp, x, Decide::Reduce(vmin));
      }
    }
    if (use_lr) {
      // right_lane[c] = the lane of right column c + x_offset's best = c - its left column.
      for (int c = 0; c < w + dp; ++c) {
        j.right_lane[c] = static_cast<uint16_t>(c - j.merged_best[c]);
      }
    }
    FinishRow(j, g, y);
  }
}
#endif  // SVNAV_FIXED_MATCH

// Path of the scalable (SVE, RVV) and one-lane targets: the window sums and the right image's
// best-so-far live in memory, indexed by column.
void MatchGeneric(const MatchJob& j) {
  const DU16 du;
  const MatchGeometry g(j);
  const int n = g.n, dp = g.dp, nv = g.nv, r = g.r, w = g.w;
  const bool use_lr = j.lr_max_diff >= 0;
  const auto vmax = hn::Set(du, static_cast<uint16_t>(kMaxCost));
  uint16_t* const costs = j.costs;

  InitColumnSums(j, g);
  for (int y = j.y0; y < j.y1; ++y) {
    SlideTexture(j, g, y);
    if (use_lr) std::fill(j.right_cost, j.right_cost + w + dp, static_cast<uint16_t>(kMaxCost));
    std::fill(costs, costs + dp, uint16_t{0});
    const ColumnSlider slide(j, g, y);
    for (int xp = -r; xp <= w - 1 + r; ++xp) {
      const ColumnSlider::At at = slide.at(xp);
      for (int v = 0; v < nv; ++v) {
        hn::Store(hn::Add(hn::Load(du, costs + v * n), slide.delta(at, v)), du, costs + v * n);
      }
      const int x = xp - r;
      if (x < 0) continue;

      const int lo = g.lane_lo(x), hi = g.lane_hi(x);
      uint16_t* pc = j.row_costs + static_cast<std::ptrdiff_t>(x) * dp;
      auto vmin = vmax;
      for (int v = 0; v < nv; ++v) {
        const auto m = hn::Or(hn::Load(du, costs + v * n), Penalty(du, v, n, lo, hi));
        hn::Store(m, du, pc + v * n);
        vmin = hn::Min(vmin, m);
        if (use_lr) {
          uint16_t* rc = j.right_cost + x + v * n;
          uint16_t* rl = j.right_lane + x + v * n;
          const auto old = hn::LoadU(du, rc);
          const auto take = LessEqual(m, old);
          hn::StoreU(hn::Min(m, old), du, rc);
          hn::StoreU(
              hn::IfThenElse(take, hn::Iota(du, static_cast<uint16_t>(v * n)), hn::LoadU(du, rl)),
              du, rl);
        }
      }
      const int cost = ReduceMin(du, vmin);
      const auto vcost = hn::Set(du, static_cast<uint16_t>(cost));
      auto vlane = vmax;
      int count = 0;
      const int thresh = UniquenessThreshold(cost, j.uniqueness_ratio);
      const auto vt = hn::Set(du, static_cast<uint16_t>(thresh));
      for (int v = 0; v < nv; ++v) {
        const auto m = hn::Load(du, pc + v * n);
        vlane = hn::Min(vlane, hn::IfThenElse(hn::Eq(m, vcost),
                                              hn::Iota(du, static_cast<uint16_t>(v * n)), vmax));
        if (j.uniqueness_ratio > 0) count += static_cast<int>(hn::CountTrue(du, LessEqual(m, vt)));
      }
      j.left_lane[x] = static_cast<int16_t>(ReduceMin(du, vlane));
      j.row_cost[x] = static_cast<uint16_t>(cost);
      j.row_count[x] = static_cast<uint16_t>(count);
      j.row_thresh[x] = static_cast<uint16_t>(thresh);
    }
    FinishRow(j, g, y);
  }
}

#if SVNAV_FIXED_MATCH
// Runs MatchShifted<NV> for the NV among Counts that equals nv; false if none does.
template <int... Counts>
bool MatchShiftedIfOneOf(const MatchJob& j, int nv) {
  return ((nv == Counts && (MatchShifted<Counts>(j), true)) || ...);
}
// The same for MatchBlocked<NV>.
template <int... Counts>
bool MatchBlockedIfOneOf(const MatchJob& j, int nv) {
  return ((nv == Counts && (MatchBlocked<Counts>(j), true)) || ...);
}
#endif

void Match(const MatchJob& j) {
#if SVNAV_FIXED_MATCH
  // Register arrays for the common counts. AVX-512 (32 registers) spills nothing up to 8 vectors
  // (256 disparities). Beyond the register file the compiler's spills of a local array still beat
  // state in the job's scratch, which every store through the row pointers may alias (AVX2 at
  // the drive's 176 disparities, 11 vectors: about 20 % faster than scratch). With 128-bit
  // vectors beyond 8 (64 disparities) the disparity-blocked path is faster on SSE4 (176
  // disparities, CPU time against StereoBM's in the same run, runs alternating between the two
  // paths: 1.07-1.08x against 0.92-0.98x); it is not on AVX2 (its per-block reductions and
  // right-column merges cost as much as the spills they save: 1.5x either way at 176, 1.3x
  // against 2.3x at 64) nor on SSSE3 (no PHMINPOSUW for the block minima: 0.70x against 0.74x),
  // nor on SSE4 up to 64 disparities (1.28x against 1.42x).
  // NEON takes the SSE4 choice (32 registers, but 22 vectors at 176 disparities).
  constexpr int kLanes = static_cast<int>(hn::MaxLanes(DU16()));
  const int nv = j.padded_disparities / kLanes;
  constexpr bool kBlocked = kLanes == 8 && HWY_TARGET != HWY_SSSE3;
  if constexpr (kBlocked) {
    if (nv > 8) {
      if (MatchBlockedIfOneOf<11, 12, 16, 22, 24, 32>(j, nv)) return;
      MatchBlocked<0>(j);
      return;
    }
  }
  if (MatchShiftedIfOneOf<1, 2, 3, 4, 5, 6, 7, 8>(j, nv)) return;
  if constexpr (kLanes == 16) {  // AVX2: 176, 192 and 256 disparities
    if (MatchShiftedIfOneOf<11, 12, 16>(j, nv)) return;
  }
  if constexpr (kLanes == 8 && !kBlocked) {  // SSSE3: 88, 96, 128, 176 and 192 disparities
    if (MatchShiftedIfOneOf<11, 12, 16, 22, 24>(j, nv)) return;
  }
  MatchShifted<0>(j);
#else
  MatchGeneric(j);
#endif
}
#undef SVNAV_FIXED_MATCH

// ---------------------------------------------------------------------------------------------
// Q reprojection

// W, the homogeneous coordinate, is computed in double precision: for far points it is a small
// difference of large terms, and its relative error is the relative error of the whole point.
// Everything else is single precision, in lanes as wide as a double vector.
void Reproject(const ReprojectJob& j) {
  const hn::ScalableTag<double> dd;
  const hn::Rebind<float, decltype(dd)> df;
  const hn::Rebind<int32_t, decltype(dd)> di;
  const hn::Rebind<int16_t, decltype(dd)> d16;
  const int n = static_cast<int>(hn::Lanes(dd));
  const float nan = std::numeric_limits<float>::quiet_NaN();
  // Largest depth kept; the largest finite float when there is no limit (drops infinities).
  const float max_z = j.max_depth_m > 0.0f ? j.max_depth_m : std::numeric_limits<float>::max();
  const auto vnan = hn::Set(df, nan);
  const auto vzero = hn::Zero(df);
  const auto vmaxz = hn::Set(df, max_z);
  const auto vinvalid = hn::Set(di, static_cast<int32_t>(kInvalidDisparity16Value));
  const auto vone = hn::Set(df, 1.0f);
  float qx[3], qd[3];
  for (int i = 0; i < 3; ++i) {
    qx[i] = static_cast<float>(j.q[i][0]);
    qd[i] = static_cast<float>(j.q[i][2]);
  }
  const double wx = j.q[3][0], wd = j.q[3][2];
  for (int y = j.y0; y < j.y1; ++y) {
    const int16_t* disp = j.disparity + y * j.disparity_stride;
    float* out = j.xyz + y * j.xyz_stride;
    float qc[3];
    for (int i = 0; i < 3; ++i) qc[i] = static_cast<float>(j.q[i][1] * y + j.q[i][3]);
    const double wc = j.q[3][1] * y + j.q[3][3];
    auto scalar = [&](int x) {
      float* p = out + 3 * x;
      const int v = disp[x];
      const float fx = static_cast<float>(x), fd = static_cast<float>(v);
      const float iw = 1.0f / static_cast<float>(wx * x + (wd * v + wc));
      const float px = (qx[0] * fx + (qd[0] * fd + qc[0])) * iw;
      const float py = (qx[1] * fx + (qd[1] * fd + qc[1])) * iw;
      const float pz = (qx[2] * fx + (qd[2] * fd + qc[2])) * iw;
      const bool ok = v != kInvalidDisparity16Value && pz > 0.0f && pz <= max_z;
      p[0] = ok ? px : nan;
      p[1] = ok ? py : nan;
      p[2] = ok ? pz : nan;
    };
    int x = 0;
    for (; x + n <= j.width; x += n) {
      const auto vi = hn::PromoteTo(di, hn::LoadU(d16, disp + x));
      const auto fd = hn::ConvertTo(df, vi);
      const auto fx = hn::Iota(df, static_cast<float>(x));
      const auto w =
          hn::MulAdd(hn::Set(dd, wx), hn::Iota(dd, static_cast<double>(x)),
                     hn::MulAdd(hn::Set(dd, wd), hn::PromoteTo(dd, vi), hn::Set(dd, wc)));
      const auto iw = hn::Div(vone, hn::DemoteTo(df, w));
      auto px = hn::Mul(hn::MulAdd(hn::Set(df, qx[0]), fx,
                                   hn::MulAdd(hn::Set(df, qd[0]), fd, hn::Set(df, qc[0]))),
                        iw);
      auto py = hn::Mul(hn::MulAdd(hn::Set(df, qx[1]), fx,
                                   hn::MulAdd(hn::Set(df, qd[1]), fd, hn::Set(df, qc[1]))),
                        iw);
      auto pz = hn::Mul(hn::MulAdd(hn::Set(df, qx[2]), fx,
                                   hn::MulAdd(hn::Set(df, qd[2]), fd, hn::Set(df, qc[2]))),
                        iw);
      const auto ok = hn::And(hn::RebindMask(df, hn::Ne(vi, vinvalid)),
                              hn::And(hn::Gt(pz, vzero), hn::Le(pz, vmaxz)));
      px = hn::IfThenElse(ok, px, vnan);
      py = hn::IfThenElse(ok, py, vnan);
      pz = hn::IfThenElse(ok, pz, vnan);
      hn::StoreInterleaved3(px, py, pz, df, out + 3 * x);
    }
    for (; x < j.width; ++x) scalar(x);
  }
}

}  // namespace

Kernels GetKernels() {
  Kernels k;
  k.target = HWY_TARGET;
  k.name = hwy::TargetName(HWY_TARGET);
  k.u16_lanes = static_cast<int>(hn::Lanes(hn::ScalableTag<uint16_t>()));
  k.prefilter = &Prefilter;
  k.match = &Match;
  k.reproject = &Reproject;
  return k;
}

}  // namespace svnav::detail::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include "svnav/error.hpp"

namespace svnav::detail {

HWY_EXPORT(GetKernels);

namespace {

// Index of `target` in a Highway dispatch table, computed as hwy::ChosenTarget::GetIndex() does
// for a CPU whose best target is `target`.
std::size_t dispatch_index(int64_t target) {
  const int64_t mask = (HWY_CHOSEN_TARGET_SHIFT(target) | HWY_CHOSEN_TARGET_MASK_SCALAR) &
                       HWY_CHOSEN_TARGET_MASK_TARGETS;
  return hwy::Num0BitsBelowLS1Bit_Nonzero64(static_cast<uint64_t>(mask));
}

}  // namespace

std::vector<std::string> available_target_names() {
  std::vector<std::string> names;
  for (int64_t t : hwy::SupportedAndGeneratedTargets()) names.emplace_back(hwy::TargetName(t));
  return names;
}

Kernels kernels_for(const std::string& name) {
  if (name.empty()) return HWY_DYNAMIC_DISPATCH(GetKernels)();
  for (int64_t t : hwy::SupportedAndGeneratedTargets()) {
    if (name != hwy::TargetName(t)) continue;
    const Kernels k = HWY_DISPATCH_TABLE(GetKernels)[dispatch_index(t)]();
    if (k.target != t) break;  // table layout not as expected: refuse rather than mislabel
    return k;
  }
  std::string known;
  for (const auto& n : available_target_names()) known += (known.empty() ? "" : ", ") + n;
  throw Error("SIMD target '" + name + "' is not available on this CPU (available: " + known + ")");
}

namespace {

// Calls f(pointer member, element count) for every scratch array of a MatchJob, in layout order.
template <class F>
void for_each_scratch(MatchJob& job, F f) {
  const auto w = static_cast<std::size_t>(job.width);
  const auto cols = w + 2 * static_cast<std::size_t>(job.radius) + 1;
  const auto dp = static_cast<std::size_t>(job.padded_disparities);
  f(job.colsum, cols * dp);
  f(job.costs, dp);
  f(job.window, 3 * dp);
  f(job.texture, cols);
  f(job.row_costs, w * dp);
  f(job.right_cost, w + dp);
  f(job.right_lane, w + dp);
  f(job.left_lane, w);
  f(job.row_cost, w);
  f(job.row_count, w);
  f(job.row_thresh, w);
  f(job.texture_sum, w);  // u16
  f(job.neighbours, w);
  f(job.right_at, w);
  f(job.exit_cost, w + dp + 64);
  f(job.exit_best, w + dp + 64);
  f(job.merged_best, w + dp);
  f(job.block_min, w * (dp / 16 + 64));    // blocks of >= 16 lanes, rounded up to a vector
  f(job.left_bcast, 2 * (cols + 1) * 32);  // 32: the most lanes of a blocked target
}

// Pieces start on 64-element (128-byte) boundaries.
std::size_t aligned_elements(std::size_t bytes) {
  return (bytes / sizeof(uint16_t) + 63) / 64 * 64;
}

}  // namespace

std::size_t match_scratch_elements(int width, int radius, int padded_disparities) {
  MatchJob job;
  job.width = width;
  job.radius = radius;
  job.padded_disparities = padded_disparities;
  std::size_t total = 0;
  for_each_scratch(job, [&](auto*, std::size_t count) {
    total += aligned_elements(count * sizeof(uint32_t));  // bound for every element type
  });
  return total;
}

void assign_match_scratch(MatchJob& job, uint16_t* scratch) {
  for_each_scratch(job, [&](auto*& member, std::size_t count) {
    using T = std::remove_reference_t<decltype(*member)>;
    member = reinterpret_cast<T*>(scratch);
    scratch += aligned_elements(count * sizeof(T));
  });
}

}  // namespace svnav::detail
#endif  // HWY_ONCE
