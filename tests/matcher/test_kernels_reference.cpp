// The matcher's SIMD kernels (src/matcher/kernels.hpp) on every target compiled in and supported
// here against the scalar reference (reference_matcher.hpp), bit for bit, without OpenCV: the
// kernels run on a synthetic pair through the same padding BlockMatcher gives them. Built
// natively with the suite and cross-compiled for aarch64 (NEON, SVE), where it runs under
// qemu-user (tests/matcher/CMakeLists.txt).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "matcher/kernels.hpp"
#include "reference_matcher.hpp"

using svnav::test::GreyImage;
using svnav::test::ReferenceParams;

namespace {

uint32_t hash(uint32_t x, uint32_t y) {
  uint32_t h = x * 374761393u + y * 668265263u;
  h = (h ^ (h >> 13)) * 1274126177u;
  return h ^ (h >> 16);
}

struct Pair {
  GreyImage left, right;
};

// 400 x 40 px of texture with surfaces at disparities 30 (left part), 60 (right part) and 150 (a
// box), and a flat patch in both images where every disparity costs the same (ties, no texture).
Pair synthetic_pair() {
  const int w = 400, h = 40;
  Pair p{{w, h, std::vector<uint8_t>(w * h)}, {w, h, std::vector<uint8_t>(w * h)}};
  auto texture = [](int x, int y) {
    // Blobs of 2x2 px with some fine detail: matchable but not trivially.
    return static_cast<int>(
               hash(static_cast<uint32_t>(x + 1000) / 2, static_cast<uint32_t>(y) / 2) % 160) +
           static_cast<int>(hash(static_cast<uint32_t>(x + 1000), static_cast<uint32_t>(y)) % 40);
  };
  auto disparity = [](int x, int y) {
    if (x >= 250 && x < 330 && y >= 5 && y < 32) return 150;
    return x < 200 ? 30 : 60;
  };
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      p.left.pixels[y * w + x] = static_cast<uint8_t>(texture(x, y));
      // The right image sees the left pixel x at x - d: right(xr) = texture(xr + d).
      p.right.pixels[y * w + x] = static_cast<uint8_t>(texture(x + disparity(x, y), y));
    }
  }
  for (int y = 10; y < 30; ++y) {
    for (int x = 150; x < 210; ++x) p.left.pixels[y * w + x] = 128;
    for (int x = 100; x < 250; ++x) p.right.pixels[y * w + x] = 128;
  }
  return p;
}

// The map the kernels compute, prepared as BlockMatcher's svnav backend does with one band.
std::vector<int16_t> kernel_map(const svnav::detail::Kernels& k, const ReferenceParams& p,
                                const Pair& pair) {
  const int w = pair.left.width, h = pair.left.height, radius = p.window / 2;
  const int lanes = k.u16_lanes;
  const int dp = (p.num_disparities + lanes - 1) / lanes * lanes;
  const int pad_top = radius + 1, pad_bottom = radius;
  const int pad_left = radius + std::max(0, p.min_disparity + dp - 1);
  const int pad_right = radius + std::max(0, -p.min_disparity) + 64;
  const int stride = (w + pad_left + pad_right + 63) / 64 * 64;
  const int rows = h + pad_top + pad_bottom;
  std::vector<uint8_t> padded[2];
  std::vector<uint16_t> colsum(static_cast<std::size_t>(w));
  std::vector<int32_t> boxsum(static_cast<std::size_t>(w));
  const GreyImage* src[2] = {&pair.left, &pair.right};
  uint8_t* interior[2];
  for (int i = 0; i < 2; ++i) {
    padded[i].assign(static_cast<std::size_t>(stride) * rows, 0);
    interior[i] = padded[i].data() + pad_top * stride + pad_left;
    svnav::detail::PrefilterJob job;
    job.src = src[i]->pixels.data();
    job.src_stride = w;
    job.width = w;
    job.height = h;
    job.dst = interior[i];
    job.dst_stride = stride;
    job.y0 = 0;
    job.y1 = h;
    job.xsobel = true;
    job.cap = p.prefilter_cap;
    job.colsum = colsum.data();
    job.boxsum = boxsum.data();
    k.prefilter(job);
    for (int y = 0; y < h; ++y) {
      uint8_t* row = interior[i] + y * stride;
      std::memset(row - pad_left, row[0], static_cast<std::size_t>(pad_left));
      std::memset(row + w, row[w - 1], static_cast<std::size_t>(pad_right));
    }
    for (int y = 0; y < pad_top; ++y) {
      std::memcpy(padded[i].data() + y * stride, padded[i].data() + pad_top * stride,
                  static_cast<std::size_t>(stride));
    }
    for (int y = 0; y < pad_bottom; ++y) {
      std::memcpy(padded[i].data() + (pad_top + h + y) * stride,
                  padded[i].data() + (pad_top + h - 1) * stride, static_cast<std::size_t>(stride));
    }
  }
  std::vector<uint16_t> scratch(svnav::detail::match_scratch_elements(w, radius, dp) + 64);
  auto* aligned = reinterpret_cast<uint16_t*>(
      (reinterpret_cast<std::uintptr_t>(scratch.data()) + 127) / 128 * 128);
  std::vector<int16_t> out(static_cast<std::size_t>(w) * h, 0);
  svnav::detail::MatchJob job;
  job.left = interior[0];
  job.right = interior[1];
  job.stride = stride;
  job.width = w;
  job.height = h;
  job.y0 = 0;
  job.y1 = h;
  job.radius = radius;
  job.min_disparity = p.min_disparity;
  job.num_disparities = p.num_disparities;
  job.padded_disparities = dp;
  job.cap = p.prefilter_cap;
  job.texture_threshold = p.texture_threshold;
  job.uniqueness_ratio = p.uniqueness_ratio;
  job.lr_max_diff = p.lr_max_diff;
  job.subpixel = p.subpixel;
  svnav::detail::assign_match_scratch(job, aligned);
  job.disparity = out.data();
  job.disparity_stride = w;
  k.match(job);
  return out;
}

}  // namespace

TEST_CASE("kernels of every SIMD target match the scalar reference bit for bit",
          "[matcher][kernels]") {
  const Pair pair = synthetic_pair();
  const std::vector<std::string> targets = svnav::detail::available_target_names();
  REQUIRE(!targets.empty());
  for (const svnav::test::ReferenceCase& c : svnav::test::reference_cases()) {
    const std::vector<int16_t> expected = svnav::test::reference_map(c.p, pair.left, pair.right);
    // Not trivial: most pixels valid.
    const auto valid = std::count_if(expected.begin(), expected.end(),
                                     [](int16_t v) { return v != svnav::test::kReferenceInvalid; });
    CHECK(valid > static_cast<long>(expected.size() / 4));
    for (const std::string& target : targets) {
      const std::vector<int16_t> got = kernel_map(svnav::detail::kernels_for(target), c.p, pair);
      long differ = 0;
      for (std::size_t i = 0; i < got.size(); ++i) differ += got[i] != expected[i];
      INFO(c.what << ", " << target);
      CHECK(differ == 0);
    }
  }
}
