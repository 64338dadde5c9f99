// BlockMatcher's svnav backend against a plain scalar implementation of the documented algorithm
// (x-Sobel prefilter, SAD over the window, best = smallest cost with ties to the larger disparity,
// texture, uniqueness, left-right check, equiangular sub-pixel fit): bit-identical maps for every
// SIMD target, thread count and several parameter sets, including the drive's.
#include <catch2/catch.hpp>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "svnav/matcher.hpp"

using namespace svnav;

namespace {

constexpr int kNoCost = 65535;  // a disparity whose right column lies outside the image

int clamp_to(int v, int lo, int hi) {
  return std::min(std::max(v, lo), hi);
}

// OpenCV's x-Sobel prefilter: horizontal 3x3 Sobel, edges replicated, clamp(v, -cap, cap) + cap.
cv::Mat xsobel(const cv::Mat& grey, int cap) {
  const int w = grey.cols, h = grey.rows;
  cv::Mat out(grey.size(), CV_8U);
  for (int y = 0; y < h; ++y) {
    const uint8_t* r0 = grey.ptr(std::max(y - 1, 0));
    const uint8_t* r1 = grey.ptr(y);
    const uint8_t* r2 = grey.ptr(std::min(y + 1, h - 1));
    for (int x = 0; x < w; ++x) {
      const int xm = std::max(x - 1, 0), xp = std::min(x + 1, w - 1);
      const int v = (r0[xp] - r0[xm]) + 2 * (r1[xp] - r1[xm]) + (r2[xp] - r2[xm]);
      out.at<uint8_t>(y, x) = static_cast<uint8_t>(clamp_to(v, -cap, cap) + cap);
    }
  }
  return out;
}

// The disparity map the matcher's documentation describes, computed the slow, obvious way.
cv::Mat reference_map(const MatcherParams& p, const cv::Mat& left, const cv::Mat& right) {
  const int w = left.cols, h = left.rows, r = p.window / 2, nd = p.num_disparities;
  const cv::Mat pl = xsobel(left, p.prefilter_cap), pr = xsobel(right, p.prefilter_cap);
  // Prefiltered pixels outside the image replicate the nearest edge pixel.
  auto at = [&](const cv::Mat& m, int y, int x) {
    return static_cast<int>(m.at<uint8_t>(clamp_to(y, 0, h - 1), clamp_to(x, 0, w - 1)));
  };
  // cost[(y * w + x) * nd + k]: SAD of disparity min_disparity + k, kNoCost where x - d is
  // outside the right image.
  std::vector<int> cost(static_cast<std::size_t>(w) * h * nd, kNoCost);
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
    return k < 0 || k >= nd ? kNoCost : cost[(static_cast<std::size_t>(y) * w + x) * nd + k];
  };

  cv::Mat out(left.size(), CV_16S, cv::Scalar(kInvalidDisparity16));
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
      if (c0 == kNoCost) continue;  // no disparity of the range fits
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
        const int thresh = std::min(c0 + c0 * p.uniqueness_ratio / 100, kNoCost - 1);
        int count = 0;
        for (int k = 0; k < nd; ++k) count += c(y, x, k) <= thresh;
        if (count > 1 + (c_plus <= thresh) + (c_minus <= thresh)) continue;
      }
      if (p.lr_max_diff >= 0) {
        // The right image's own best at the matched column: smallest cost over the left pixels
        // that see it, ties to the larger disparity.
        const int xr = x - (p.min_disparity + b);
        int right_best = -1, right_cost = kNoCost + 1;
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
      if (p.subpixel && c_minus != kNoCost && c_plus != kNoCost) {
        const int den = std::max(c_minus, c_plus) - c0;
        const float q =
            den > 0 ? 8.0f * static_cast<float>(c_minus - c_plus) / static_cast<float>(den) : 0.0f;
        value += static_cast<int>(std::floor(q + 0.5f));
      }
      out.at<int16_t>(y, x) = static_cast<int16_t>(value);
    }
  }
  return out;
}

struct Pair {
  cv::Mat left, right;
};

// A strip of Aloe (scaled to 640 px wide, as the benchmarks run it) with the left border, plus a
// flat patch in both images where every disparity costs the same (ties) and the texture is low.
Pair aloe_strip() {
  const std::string dir = SVNAV_OPENCV_DATA_DIR;
  const cv::Mat l = cv::imread(dir + "/aloeL.jpg", cv::IMREAD_GRAYSCALE);
  const cv::Mat r = cv::imread(dir + "/aloeR.jpg", cv::IMREAD_GRAYSCALE);
  REQUIRE(!l.empty());
  REQUIRE(!r.empty());
  Pair p;
  cv::Mat ls, rs;
  cv::resize(l, ls, {640, 480}, 0, 0, cv::INTER_AREA);
  cv::resize(r, rs, {640, 480}, 0, 0, cv::INTER_AREA);
  const cv::Rect strip(0, 200, 400, 40);
  p.left = ls(strip).clone();
  p.right = rs(strip).clone();
  p.left(cv::Rect(150, 10, 60, 20)).setTo(128);
  p.right(cv::Rect(100, 10, 150, 20)).setTo(128);
  return p;
}

}  // namespace

TEST_CASE("every SIMD target matches the scalar reference bit for bit", "[matcher]") {
  const Pair pair = aloe_strip();
  struct Case {
    const char* what;
    MatcherParams p;
  };
  std::vector<Case> cases;
  {
    MatcherParams p;  // the drive's matcher
    p.num_disparities = 176;
    cases.push_back({"drive (176 disparities)", p});
    p.num_disparities = 64;
    cases.push_back({"64 disparities", p});
    p.num_disparities = 256;
    p.lr_max_diff = 0;
    cases.push_back({"256 disparities, lr 0", p});
    p.num_disparities = 50;
    p.min_disparity = -3;
    p.window = 5;
    cases.push_back({"50 from -3, window 5", p});
    p = MatcherParams();
    p.num_disparities = 160;
    p.window = 11;
    p.texture_threshold = 0;
    p.uniqueness_ratio = 0;
    p.lr_max_diff = -1;
    cases.push_back({"160, no postfilters", p});
    p = MatcherParams();
    p.num_disparities = 33;
    p.min_disparity = 20;
    p.window = 21;
    p.uniqueness_ratio = 25;
    p.lr_max_diff = 2;
    p.subpixel = false;
    cases.push_back({"33 from 20, window 21, integer", p});
    p = MatcherParams();
    p.num_disparities = 300;
    p.texture_threshold = 0;
    cases.push_back({"300 disparities", p});
  }
  for (const Case& c : cases) {
    const cv::Mat expected = reference_map(c.p, pair.left, pair.right);
    // The map is not trivial: most pixels valid.
    CHECK(cv::countNonZero(expected != kInvalidDisparity16) >
          static_cast<int>(expected.total() / 4));
    for (const std::string& target : available_simd_targets()) {
      for (int threads : {1, 2}) {
        MatcherParams p = c.p;
        p.simd_target = target;
        p.threads = threads;
        BlockMatcher m(p);
        cv::Mat d;
        m.compute(pair.left, pair.right, d);
        INFO(c.what << ", " << target << ", " << threads << " threads");
        CHECK(cv::countNonZero(d != expected) == 0);
      }
    }
  }
}
