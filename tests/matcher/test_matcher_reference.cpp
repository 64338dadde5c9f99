// BlockMatcher's svnav backend against a plain scalar implementation of the documented algorithm
// (reference_matcher.hpp: x-Sobel prefilter, SAD over the window, best = smallest cost with ties
// to the larger disparity, texture, uniqueness, left-right check, equiangular sub-pixel fit):
// bit-identical maps for every SIMD target, thread count and several parameter sets, including
// the drive's.
#include <catch2/catch.hpp>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "reference_matcher.hpp"
#include "svnav/matcher.hpp"

using namespace svnav;

namespace {

svnav::test::GreyImage grey_image(const cv::Mat& m) {
  svnav::test::GreyImage g{m.cols, m.rows, {}};
  for (int y = 0; y < m.rows; ++y) g.pixels.insert(g.pixels.end(), m.ptr(y), m.ptr(y) + m.cols);
  return g;
}

// The disparity map the matcher's documentation describes (reference_matcher.hpp).
cv::Mat reference_map(const svnav::test::ReferenceParams& p, const cv::Mat& left,
                      const cv::Mat& right) {
  const std::vector<int16_t> map =
      svnav::test::reference_map(p, grey_image(left), grey_image(right));
  return cv::Mat(left.size(), CV_16S, const_cast<int16_t*>(map.data())).clone();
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
  for (const svnav::test::ReferenceCase& c : svnav::test::reference_cases()) {
    MatcherParams mp;
    mp.window = c.p.window;
    mp.min_disparity = c.p.min_disparity;
    mp.num_disparities = c.p.num_disparities;
    mp.prefilter_cap = c.p.prefilter_cap;
    mp.texture_threshold = c.p.texture_threshold;
    mp.uniqueness_ratio = c.p.uniqueness_ratio;
    mp.lr_max_diff = c.p.lr_max_diff;
    mp.subpixel = c.p.subpixel;
    const cv::Mat expected = reference_map(c.p, pair.left, pair.right);
    // The map is not trivial: most pixels valid.
    CHECK(cv::countNonZero(expected != kInvalidDisparity16) >
          static_cast<int>(expected.total() / 4));
    for (const std::string& target : available_simd_targets()) {
      for (int threads : {1, 2}) {
        MatcherParams p = mp;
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
