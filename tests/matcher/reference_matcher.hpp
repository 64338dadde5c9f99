// A plain scalar implementation of svnav's documented block-matching algorithm (x-Sobel
// prefilter, SAD over the window, best = smallest cost with ties to the larger disparity,
// texture, uniqueness, left-right check, equiangular sub-pixel fit), written the slow, obvious
// way on plain arrays: no OpenCV, no SIMD, so that it also builds for a cross-compiled matcher
// test. The tests compare svnav's kernels against it bit for bit.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <vector>

namespace svnav::test {

/// A grey image, row-major, no padding.
struct GreyImage {
  int width = 0, height = 0;
  std::vector<uint8_t> pixels;
  uint8_t at(int y, int x) const { return pixels[static_cast<std::size_t>(y) * width + x]; }
};

/// The parameters of the algorithm (MatcherParams' fields of the same names).
struct ReferenceParams {
  int window = 9;
  int min_disparity = 0;
  int num_disparities = 64;
  int prefilter_cap = 31;
  int texture_threshold = 10;
  int uniqueness_ratio = 10;
  int lr_max_diff = 1;
  bool subpixel = true;
};

inline constexpr int kReferenceNoCost = 65535;        // a disparity whose right column is outside
inline constexpr int16_t kReferenceInvalid = -32768;  // kInvalidDisparity16

inline int reference_clamp(int v, int lo, int hi) {
  return std::min(std::max(v, lo), hi);
}

/// OpenCV's x-Sobel prefilter: horizontal 3x3 Sobel, edges replicated, clamp(v, -cap, cap) + cap.
inline GreyImage reference_xsobel(const GreyImage& grey, int cap) {
  const int w = grey.width, h = grey.height;
  GreyImage out{w, h, std::vector<uint8_t>(grey.pixels.size())};
  for (int y = 0; y < h; ++y) {
    const int y0 = std::max(y - 1, 0), y2 = std::min(y + 1, h - 1);
    for (int x = 0; x < w; ++x) {
      const int xm = std::max(x - 1, 0), xp = std::min(x + 1, w - 1);
      const int v = (grey.at(y0, xp) - grey.at(y0, xm)) + 2 * (grey.at(y, xp) - grey.at(y, xm)) +
                    (grey.at(y2, xp) - grey.at(y2, xm));
      out.pixels[static_cast<std::size_t>(y) * w + x] =
          static_cast<uint8_t>(reference_clamp(v, -cap, cap) + cap);
    }
  }
  return out;
}

/// The disparity map (1/16 px, kReferenceInvalid where no match passes), row-major.
inline std::vector<int16_t> reference_map(const ReferenceParams& p, const GreyImage& left,
                                          const GreyImage& right) {
  const int w = left.width, h = left.height, r = p.window / 2, nd = p.num_disparities;
  const GreyImage pl = reference_xsobel(left, p.prefilter_cap);
  const GreyImage pr = reference_xsobel(right, p.prefilter_cap);
  // Prefiltered pixels outside the image replicate the nearest edge pixel.
  auto at = [&](const GreyImage& m, int y, int x) {
    return static_cast<int>(m.at(reference_clamp(y, 0, h - 1), reference_clamp(x, 0, w - 1)));
  };
  // cost[(y * w + x) * nd + k]: SAD of disparity min_disparity + k, kReferenceNoCost where x - d
  // is outside the right image.
  std::vector<int> cost(static_cast<std::size_t>(w) * h * nd, kReferenceNoCost);
  std::vector<int> column(static_cast<std::size_t>(w + 2 * r));
  for (int k = 0; k < nd; ++k) {
    const int d = p.min_disparity + k;
    for (int y = 0; y < h; ++y) {
      for (int xc = -r; xc < w + r; ++xc) {
        int s = 0;
        for (int t = y - r; t <= y + r; ++t) s += std::abs(at(pl, t, xc) - at(pr, t, xc - d));
        column[static_cast<std::size_t>(xc + r)] = s;
      }
      for (int x = 0; x < w; ++x) {
        if (x - d < 0 || x - d >= w) continue;
        int s = 0;
        for (int xc = x - r; xc <= x + r; ++xc) s += column[static_cast<std::size_t>(xc + r)];
        cost[(static_cast<std::size_t>(y) * w + x) * nd + k] = s;
      }
    }
  }
  auto c = [&](int y, int x, int k) {
    return k < 0 || k >= nd ? kReferenceNoCost
                            : cost[(static_cast<std::size_t>(y) * w + x) * nd + k];
  };

  std::vector<int16_t> out(static_cast<std::size_t>(w) * h, kReferenceInvalid);
  std::vector<int> best(static_cast<std::size_t>(w));
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      int b = 0;
      for (int k = 1; k < nd; ++k) {
        if (c(y, x, k) <= c(y, x, b)) b = k;  // ties: the larger disparity
      }
      best[static_cast<std::size_t>(x)] = b;
    }
    for (int x = 0; x < w; ++x) {
      const int b = best[static_cast<std::size_t>(x)];
      const int c0 = c(y, x, b);
      if (c0 == kReferenceNoCost) continue;  // no disparity of the range fits
      if (p.texture_threshold > 0) {
        int texture = 0;
        for (int t = y - r; t <= y + r; ++t) {
          for (int xc = x - r; xc <= x + r; ++xc)
            texture += std::abs(at(pl, t, xc) - p.prefilter_cap);
        }
        if (texture < p.texture_threshold) continue;
      }
      const int c_plus = c(y, x, b + 1), c_minus = c(y, x, b - 1);
      if (p.uniqueness_ratio > 0) {
        const int thresh = std::min(c0 + c0 * p.uniqueness_ratio / 100, kReferenceNoCost - 1);
        int count = 0;
        for (int k = 0; k < nd; ++k) count += c(y, x, k) <= thresh;
        if (count > 1 + (c_plus <= thresh) + (c_minus <= thresh)) continue;
      }
      if (p.lr_max_diff >= 0) {
        // The right image's own best at the matched column: smallest cost over the left pixels
        // that see it, ties to the larger disparity.
        const int xr = x - (p.min_disparity + b);
        int right_best = -1, right_cost = kReferenceNoCost + 1;
        for (int xl = 0; xl < w; ++xl) {
          const int k = xl - xr - p.min_disparity;
          if (k < 0 || k >= nd) continue;
          if (c(y, xl, k) <= right_cost) {
            right_cost = c(y, xl, k);
            right_best = k;
          }
        }
        if (std::abs(right_best - b) > p.lr_max_diff) continue;
      }
      int value = (p.min_disparity + b) * 16;
      if (p.subpixel && c_minus != kReferenceNoCost && c_plus != kReferenceNoCost) {
        const int den = std::max(c_minus, c_plus) - c0;
        const float q =
            den > 0 ? 8.0f * static_cast<float>(c_minus - c_plus) / static_cast<float>(den) : 0.0f;
        value += static_cast<int>(std::floor(q + 0.5f));
      }
      out[static_cast<std::size_t>(y) * w + x] = static_cast<int16_t>(value);
    }
  }
  return out;
}

/// The parameter sets both reference tests run: the tools' disparity ranges (16 to 256, and 300),
/// negative and positive minimum disparities, windows 5 to 21, each postfilter off and on.
struct ReferenceCase {
  const char* what;
  ReferenceParams p;
};
inline std::vector<ReferenceCase> reference_cases() {
  std::vector<ReferenceCase> cases;
  ReferenceParams p;
  p.num_disparities = 176;
  p.window = 7;
  cases.push_back({"drive (176 disparities, 7x7)", p});
  p.window = 9;
  cases.push_back({"176 disparities, 9x9", p});
  p.num_disparities = 64;
  cases.push_back({"64 disparities", p});
  p.num_disparities = 16;
  cases.push_back({"16 disparities", p});
  p.num_disparities = 256;
  p.lr_max_diff = 0;
  cases.push_back({"256 disparities, lr 0", p});
  p.num_disparities = 50;
  p.min_disparity = -3;
  p.window = 5;
  cases.push_back({"50 from -3, window 5", p});
  p = ReferenceParams();
  p.num_disparities = 160;
  p.window = 11;
  p.texture_threshold = 0;
  p.uniqueness_ratio = 0;
  p.lr_max_diff = -1;
  cases.push_back({"160, no postfilters", p});
  p = ReferenceParams();
  p.num_disparities = 33;
  p.min_disparity = 20;
  p.window = 21;
  p.uniqueness_ratio = 25;
  p.lr_max_diff = 2;
  p.subpixel = false;
  cases.push_back({"33 from 20, window 21, integer", p});
  p = ReferenceParams();
  p.num_disparities = 300;
  p.texture_threshold = 0;
  cases.push_back({"300 disparities", p});
  return cases;
}

}  // namespace svnav::test
