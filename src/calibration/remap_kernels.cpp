// Bilinear remap kernel of the Rectifier, compiled for every Highway target (this file includes
// itself once per target via foreach_target.h). See remap_kernels.hpp for why and the layout.
#undef HWY_TARGET_INCLUDE
#define HWY_TARGET_INCLUDE "calibration/remap_kernels.cpp"
#include <hwy/foreach_target.h>  // IWYU pragma: keep

#include <hwy/highway.h>

#include <cstring>

#include "calibration/remap_kernels.hpp"

HWY_BEFORE_NAMESPACE();
namespace svnav::detail::HWY_NAMESPACE {
namespace hn = hwy::HWY_NAMESPACE;

namespace {

// One output pixel: OpenCV's INTER_LINEAR in fixed point. Its 2D weights (INTER_REMAP_COEF_BITS
// = 15) are exactly (32 - fx or fx) * (32 - fy or fy) * 32, so (sum + 2^14) >> 15 equals the
// separable form below with 1/32 weights and (sum + 2^9) >> 10.
inline uint8_t RemapPixel(const uint8_t* pairs, uint32_t e) {
  const uint8_t* p = pairs + 2 * (e & kRemapOffsetMask);  // p00 p10 p01 p11
  const int fx = static_cast<int>((e >> kRemapOffsetBits) & 31u);
  const int fy = static_cast<int>(e >> (kRemapOffsetBits + 5));
  const int left = p[0] * 32 + (p[1] - p[0]) * fy;
  const int right = p[2] * 32 + (p[3] - p[2]) * fy;
  return static_cast<uint8_t>((left * 32 + (right - left) * fx + 512) >> 10);
}

void PairRows(const PairRowsJob& j) {
  const hn::ScalableTag<uint8_t> d;
  const std::ptrdiff_t n = static_cast<std::ptrdiff_t>(hn::Lanes(d));
  for (int r = 0; r < j.rows; ++r) {
    const uint8_t* a = j.padded + r * j.padded_stride;
    const uint8_t* b = a + j.padded_stride;
    uint8_t* out = j.pairs + r * 2 * j.padded_stride;
    std::ptrdiff_t c = 0;
    for (; c + n <= j.columns; c += n)
      hn::StoreInterleaved2(hn::LoadU(d, a + c), hn::LoadU(d, b + c), d, out + 2 * c);
    for (; c < j.columns; ++c) {
      out[2 * c] = a[c];
      out[2 * c + 1] = b[c];
    }
  }
}

// The four neighbours of every lane's pixel (p00 p10 p01 p11, low byte first) from the pair
// image at byte offsets `offset`. When every offset lies within 4n - 2 bytes after lane 0's (one
// source row, the common case) they come from two unaligned loads, one at lane 0's offset and one
// 2 bytes later, and a lane permute of each (offsets are even: a multiple of 4 from lane 0 is a
// lane of the first load, the others are lanes of the second); otherwise from a gather.
template <class DI>
HWY_INLINE hn::Vec<DI> Neighbours(DI di, const uint8_t* pairs, hn::Vec<DI> offset,
                                  bool permute_ok) {
  const hn::RebindToUnsigned<DI> du;
  const auto n = static_cast<uint32_t>(hn::Lanes(di));
  const auto o0 = static_cast<uint32_t>(hn::GetLane(offset));
  const auto rel = hn::Sub(hn::BitCast(du, offset), hn::Set(du, o0));  // wraps when before
  const auto outside = hn::Set(du, ~(4 * n - 1));
  if (permute_ok && hn::AllTrue(du, hn::Eq(hn::And(rel, outside), hn::Zero(du)))) {
    const auto* at = reinterpret_cast<const hn::TFromD<DI>*>(pairs + o0);
    const auto* after = reinterpret_cast<const hn::TFromD<DI>*>(pairs + o0 + 2);
    const auto lanes = hn::IndicesFromVec(di, hn::BitCast(di, hn::ShiftRight<2>(rel)));
    const auto second = hn::RebindMask(di, hn::Ne(hn::And(rel, hn::Set(du, 2u)), hn::Zero(du)));
    return hn::IfThenElse(second, hn::TableLookupLanes(hn::LoadU(di, after), lanes),
                          hn::TableLookupLanes(hn::LoadU(di, at), lanes));
  }
  // Gathers read 4 bytes at any byte offset (memcpy semantics on the emulated targets).
  return hn::GatherOffset(di, reinterpret_cast<const hn::TFromD<DI>*>(pairs), offset);
}

// Bilinear blend (RemapPixel's arithmetic) of the neighbours `q` from Neighbours with the 1/32
// fractions `fx`, `fy`: output pixels in 0..255.
template <class DI>
HWY_INLINE hn::Vec<DI> Blend(DI di, hn::Vec<DI> q, hn::Vec<DI> fx, hn::Vec<DI> fy) {
#if HWY_TARGET == HWY_SCALAR
  const auto byte = hn::Set(di, 0xFF);
  const auto p00 = hn::And(q, byte), p10 = hn::And(hn::ShiftRight<8>(q), byte);
  const auto p01 = hn::And(hn::ShiftRight<16>(q), byte), p11 = hn::And(hn::ShiftRight<24>(q), byte);
  const auto left = hn::Add(hn::ShiftLeft<5>(p00), hn::Mul(hn::Sub(p10, p00), fy));
  const auto right = hn::Add(hn::ShiftLeft<5>(p01), hn::Mul(hn::Sub(p11, p01), fy));
#else
  // Vertical step in 16-bit lanes, both columns of a pixel at once: the halves of a lane of q are
  // p00 | p10 << 8 and p01 | p11 << 8; column = top * 32 + (bottom - top) * fy <= 8160.
  const hn::Repartition<int16_t, DI> d16;
  const hn::RebindToUnsigned<decltype(d16)> du16;
  const auto q16 = hn::BitCast(du16, q);
  const auto top = hn::BitCast(d16, hn::And(q16, hn::Set(du16, uint16_t{0xFF})));
  const auto bottom = hn::BitCast(d16, hn::ShiftRight<8>(q16));
  const auto fy16 = hn::BitCast(d16, hn::Or(fy, hn::ShiftLeft<16>(fy)));
  const auto column =
      hn::BitCast(di, hn::Add(hn::ShiftLeft<5>(top), hn::Mul(hn::Sub(bottom, top), fy16)));
  const auto left = hn::And(column, hn::Set(di, 0xFFFF)), right = hn::ShiftRight<16>(column);
#endif
  // Horizontal step in 32-bit lanes: left * 32 + (right - left) * fx <= 261120.
  const auto sum = hn::Add(hn::ShiftLeft<5>(left), hn::Mul(hn::Sub(right, left), fx));
  return hn::ShiftRight<10>(hn::Add(sum, hn::Set(di, 512)));
}

void Remap(const RemapJob& j) {
  const hn::ScalableTag<int32_t> di;
  const hn::RebindToUnsigned<decltype(di)> du;
  const hn::Rebind<uint8_t, decltype(di)> d8;
  const int n = static_cast<int>(hn::Lanes(di));
  // The permute path reads up to 4n + 2 bytes from a pixel's neighbours on. On SSSE3/SSE4 a
  // 32-bit lane permute is a byte shuffle with computed indices, slower than the 4 scalar loads
  // of an emulated gather (SSE4: 0.38 against 0.27 ms per VGA image).
  const bool permute_ok =
      j.row_slack >= 4 * n + 2 && HWY_TARGET != HWY_SSE4 && HWY_TARGET != HWY_SSSE3;
  const auto offset_mask = hn::Set(du, kRemapOffsetMask);
  const auto frac_mask = hn::Set(du, 31u);
  for (int y = j.y0; y < j.y1; ++y) {
    const uint32_t* table = j.table + static_cast<std::ptrdiff_t>(y) * j.width;
    uint8_t* out = j.dst + y * j.dst_stride;
    auto block = [&](int x) {
      const auto e = hn::LoadU(du, table + x);
      const auto offset = hn::BitCast(di, hn::ShiftLeft<1>(hn::And(e, offset_mask)));
      const auto fx = hn::BitCast(di, hn::And(hn::ShiftRight<kRemapOffsetBits>(e), frac_mask));
      const auto fy = hn::BitCast(di, hn::ShiftRight<kRemapOffsetBits + 5>(e));
      const auto q = Neighbours(di, j.pairs, offset, permute_ok);
      hn::StoreU(hn::DemoteTo(d8, Blend(di, q, fx, fy)), d8, out + x);
    };
    int x = 0;
    for (; x + n <= j.width; x += n) block(x);
    if (x < j.width) {
      if (j.width >= n) {
        block(j.width - n);  // the last full vector again, overlapping: same values
      } else {
        for (; x < j.width; ++x) out[x] = RemapPixel(j.pairs, table[x]);
      }
    }
  }
}

}  // namespace

RemapKernels GetRemapKernels() {
  RemapKernels k;
  k.target = HWY_TARGET;
  k.name = hwy::TargetName(HWY_TARGET);
  k.pair_rows = &PairRows;
  k.remap = &Remap;
  return k;
}

}  // namespace svnav::detail::HWY_NAMESPACE
HWY_AFTER_NAMESPACE();

#if HWY_ONCE
#include "svnav/error.hpp"

namespace svnav::detail {

HWY_EXPORT(GetRemapKernels);

RemapKernels remap_kernels_for(const std::string& name) {
  if (name.empty()) return HWY_DYNAMIC_DISPATCH(GetRemapKernels)();
  std::string known;
  for (int64_t t : hwy::SupportedAndGeneratedTargets()) {
    known += (known.empty() ? "" : ", ") + std::string(hwy::TargetName(t));
    if (name != hwy::TargetName(t)) continue;
    // The dispatch table index of a CPU whose best target is t (as hwy::ChosenTarget computes).
    const int64_t mask = (HWY_CHOSEN_TARGET_SHIFT(t) | HWY_CHOSEN_TARGET_MASK_SCALAR) &
                         HWY_CHOSEN_TARGET_MASK_TARGETS;
    const RemapKernels k = HWY_DISPATCH_TABLE(
        GetRemapKernels)[hwy::Num0BitsBelowLS1Bit_Nonzero64(static_cast<uint64_t>(mask))]();
    if (k.target == t) return k;
  }
  throw Error("SIMD target '" + name + "' is not available on this CPU (available: " + known + ")");
}

}  // namespace svnav::detail
#endif  // HWY_ONCE
