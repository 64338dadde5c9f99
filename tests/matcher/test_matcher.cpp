// BlockMatcher: recovery of known disparities on synthetic pairs, the postfilters, the left-border
// rule, agreement with OpenCV and the accuracy target on Aloe, SIMD targets and threads agreeing
// bit for bit, and bad arguments.
#include <catch2/catch.hpp>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "svnav/error.hpp"
#include "svnav/matcher.hpp"

using namespace svnav;

namespace {

// Random texture, blurred a little so that it can be resampled at sub-pixel offsets.
cv::Mat random_texture(cv::Size size, uint64_t seed, double blur_sigma = 0.8) {
  cv::Mat noise(size, CV_8U);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
  if (blur_sigma <= 0.0) return noise;
  cv::Mat smooth;
  cv::GaussianBlur(noise, smooth, cv::Size(0, 0), blur_sigma);
  cv::Mat stretched;
  cv::normalize(smooth, stretched, 0, 255, cv::NORM_MINMAX);
  return stretched;
}

// Right image of a scene whose left image is `left` and whose disparity at left pixel (x, y) is
// disparity_px(x, y): right(x - d, y) = left(x, y), built by sampling left at x_r + d with
// linear interpolation (exact for integer d). d must vary slowly along the rows.
template <class F>
cv::Mat right_view(const cv::Mat& left, F disparity_px) {
  cv::Mat map_x(left.size(), CV_32F), map_y(left.size(), CV_32F);
  for (int y = 0; y < left.rows; ++y) {
    for (int x = 0; x < left.cols; ++x) {
      map_x.at<float>(y, x) = static_cast<float>(x + disparity_px(x, y));
      map_y.at<float>(y, x) = static_cast<float>(y);
    }
  }
  cv::Mat right;
  cv::remap(left, right, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_REFLECT);
  return right;
}

MatcherParams plain_params() {
  MatcherParams p;
  p.num_disparities = 48;
  p.lr_max_diff = -1;
  p.speckle_window = 0;
  return p;
}

cv::Mat match(const MatcherParams& p, const cv::Mat& left, const cv::Mat& right) {
  BlockMatcher m(p);
  cv::Mat d;
  m.compute(left, right, d);
  return d;
}

bool valid(int16_t v) {
  return v != kInvalidDisparity16;
}

// Share of pixels of `region` that are valid, and the errors (px) of those against `truth`.
struct Stats {
  double density = 0.0;
  std::vector<double> errors;
  double median_abs() const {
    std::vector<double> e = errors;
    for (double& v : e) v = std::abs(v);
    std::sort(e.begin(), e.end());
    return e.empty() ? 1e9 : e[e.size() / 2];
  }
  double share_within(double tol) const {
    if (errors.empty()) return 0.0;
    return static_cast<double>(std::count_if(errors.begin(), errors.end(),
                                             [&](double e) { return std::abs(e) <= tol; })) /
           errors.size();
  }
};

template <class Truth>
Stats stats(const cv::Mat& d, cv::Rect region, Truth truth) {
  Stats s;
  long total = 0;
  for (int y = region.y; y < region.y + region.height; ++y) {
    for (int x = region.x; x < region.x + region.width; ++x) {
      ++total;
      const int16_t v = d.at<int16_t>(y, x);
      if (!valid(v)) continue;
      s.errors.push_back(v / 16.0 - truth(x, y));
    }
  }
  s.density = static_cast<double>(s.errors.size()) / total;
  return s;
}

std::string data(const std::string& name) {
  return std::string(SVNAV_OPENCV_DATA_DIR) + "/" + name;
}

struct AloeHalf {
  cv::Mat left, right, gt;  // gt in px, 0 = unknown
};

const AloeHalf& aloe_half() {
  static const AloeHalf a = [] {
    AloeHalf h;
    const cv::Mat l = cv::imread(data("aloeL.jpg"), cv::IMREAD_GRAYSCALE);
    const cv::Mat r = cv::imread(data("aloeR.jpg"), cv::IMREAD_GRAYSCALE);
    const cv::Mat g = cv::imread(data("aloeGT.png"), cv::IMREAD_UNCHANGED);
    REQUIRE(!l.empty());
    REQUIRE(!r.empty());
    REQUIRE(!g.empty());
    const cv::Size half(641, 555);
    cv::resize(l, h.left, half, 0, 0, cv::INTER_AREA);
    cv::resize(r, h.right, half, 0, 0, cv::INTER_AREA);
    cv::Mat gf;
    g.convertTo(gf, CV_32F);
    cv::resize(gf, h.gt, half, 0, 0, cv::INTER_NEAREST);
    h.gt *= 641.0 / l.cols;
    return h;
  }();
  return a;
}

}  // namespace

// ---- synthetic pairs ----------------------------------------------------------------------------

TEST_CASE("integer shifts are recovered exactly", "[matcher]") {
  const cv::Mat left = random_texture({320, 120}, 1, 0.0);
  for (int shift : {0, 7, 23, 40}) {
    const cv::Mat right = right_view(left, [&](int, int) { return shift; });
    MatcherParams p = plain_params();
    p.subpixel = GENERATE(true, false);
    const cv::Mat d = match(p, left, right);
    // Where the whole window sees the shifted texture.
    const Stats s = stats(d, {60, 8, 240, 104}, [&](int, int) { return shift; });
    INFO("shift " << shift << " subpixel " << p.subpixel << " median |error| " << s.median_abs());
    CHECK(s.density > 0.99);
    if (p.subpixel) {
      // Refinement moves the estimate by the asymmetry of the neighbouring costs.
      CHECK(s.share_within(0.25) > 0.99);
      CHECK(s.median_abs() <= 1.0 / 16);
    } else {
      CHECK(s.share_within(0.0) > 0.99);
    }
  }
}

TEST_CASE("a disparity range starting above zero or below zero is searched", "[matcher]") {
  const cv::Mat left = random_texture({320, 100}, 2, 0.0);
  struct Case {
    int min_disparity, shift;
  };
  for (const Case c : {Case{16, 30}, Case{-20, -12}, Case{-8, 5}}) {
    const cv::Mat right = right_view(left, [&](int, int) { return c.shift; });
    MatcherParams p = plain_params();
    p.subpixel = false;
    p.min_disparity = c.min_disparity;
    p.num_disparities = 37;  // not a multiple of 16 or of any vector width
    const cv::Mat d = match(p, left, right);
    const Stats s = stats(d, {80, 8, 160, 84}, [&](int, int) { return c.shift; });
    INFO("min_disparity " << c.min_disparity << " shift " << c.shift);
    CHECK(s.density > 0.99);
    CHECK(s.share_within(0.0) > 0.99);
  }
}

TEST_CASE("sub-pixel shifts are recovered to a small fraction of a pixel", "[matcher]") {
  const cv::Mat left = random_texture({320, 120}, 3, 1.0);
  for (double shift : {12.25, 12.5, 12.75, 20.4}) {
    const cv::Mat right = right_view(left, [&](int, int) { return shift; });
    const cv::Mat d = match(plain_params(), left, right);
    const Stats s = stats(d, {60, 8, 240, 104}, [&](int, int) { return shift; });
    double mean = 0.0;
    for (double e : s.errors) mean += e;
    mean /= static_cast<double>(s.errors.size());
    INFO("shift " << shift << " median |error| " << s.median_abs() << " mean error " << mean);
    CHECK(s.density > 0.99);
    CHECK(s.median_abs() <= 0.1);
    CHECK(std::abs(mean) <= 0.1);
    CHECK(s.share_within(0.25) > 0.9);
  }
}

TEST_CASE("slanted planes are followed", "[matcher]") {
  const cv::Mat left = random_texture({320, 160}, 4, 1.0);
  SECTION("disparity growing down the image (a floor)") {
    auto truth = [](int, int y) { return 6.0 + 30.0 * y / 160.0; };
    const cv::Mat d = match(plain_params(), left, right_view(left, truth));
    const Stats s = stats(d, {60, 8, 240, 144}, truth);
    INFO("median |error| " << s.median_abs());
    CHECK(s.density > 0.98);
    CHECK(s.median_abs() <= 0.15);
    CHECK(s.share_within(0.5) > 0.95);
  }
  SECTION("disparity growing to the right (a wall seen at an angle)") {
    // d = 10 + 0.05 x: right(x - d) = left(x) needs the inverse mapping x = (x_r + 10) / 0.95.
    auto truth = [](double x, int) { return 10.0 + 0.05 * x; };
    cv::Mat map_x(left.size(), CV_32F), map_y(left.size(), CV_32F);
    for (int y = 0; y < left.rows; ++y) {
      for (int x = 0; x < left.cols; ++x) {
        map_x.at<float>(y, x) = static_cast<float>((x + 10.0) / 0.95);
        map_y.at<float>(y, x) = static_cast<float>(y);
      }
    }
    cv::Mat right;
    cv::remap(left, right, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_REFLECT);
    const cv::Mat d = match(plain_params(), left, right);
    const Stats s = stats(d, {60, 8, 240, 144}, [&](int x, int y) { return truth(x, y); });
    INFO("median |error| " << s.median_abs());
    CHECK(s.density > 0.98);
    CHECK(s.median_abs() <= 0.15);
    CHECK(s.share_within(0.5) > 0.95);
  }
}

TEST_CASE("textureless regions are invalid", "[matcher]") {
  cv::Mat left = random_texture({320, 120}, 5, 0.0);
  left.colRange(160, 320).setTo(128);  // a blank wall on the right half
  const cv::Mat right = right_view(left, [](int, int) { return 10; });
  MatcherParams p = plain_params();
  const cv::Mat d = match(p, left, right);
  const Stats blank = stats(d, {170, 0, 150, 120}, [](int, int) { return 10; });
  const Stats textured = stats(d, {60, 8, 90, 104}, [](int, int) { return 10; });
  CHECK(blank.density == 0.0);
  CHECK(textured.density > 0.99);
  // Without the texture threshold and the uniqueness test the blank wall gets arbitrary values.
  p.texture_threshold = 0;
  p.uniqueness_ratio = 0;
  CHECK(stats(match(p, left, right), {170, 0, 150, 120}, [](int, int) { return 10; }).density >
        0.9);
}

TEST_CASE("the uniqueness ratio rejects a repeated pattern", "[matcher]") {
  // Vertical stripes with a period of 12 px: every 12th disparity matches equally well.
  cv::Mat left(120, 320, CV_8U);
  for (int x = 0; x < left.cols; ++x) left.col(x).setTo((x % 12) * 20);
  const cv::Mat right = right_view(left, [](int, int) { return 15; });
  MatcherParams p = plain_params();
  p.texture_threshold = 0;
  p.uniqueness_ratio = 0;
  const cv::Rect inner(60, 8, 240, 104);
  CHECK(stats(match(p, left, right), inner, [](int, int) { return 15; }).density > 0.99);
  p.uniqueness_ratio = 15;
  CHECK(stats(match(p, left, right), inner, [](int, int) { return 15; }).density < 0.01);
}

TEST_CASE("the left-right check rejects occluded pixels", "[matcher]") {
  // Background at disparity 8, a square in front at disparity 28. In the left image the 20 px
  // strip just left of the square is hidden from the right camera.
  const cv::Mat background = random_texture({360, 160}, 6, 0.0);
  const cv::Mat square = random_texture({100, 80}, 7, 0.0);
  const cv::Rect sq(160, 40, 100, 80);  // in the left image
  cv::Mat left = background.clone();
  square.copyTo(left(sq));
  cv::Mat right(left.size(), CV_8U);
  for (int y = 0; y < right.rows; ++y) {
    for (int x = 0; x < right.cols; ++x)
      right.at<uint8_t>(y, x) = background.at<uint8_t>(y, std::min(x + 8, 359));
  }
  square.copyTo(right(cv::Rect(sq.x - 28, sq.y, sq.width, sq.height)));

  const cv::Rect occluded(sq.x - 20 + 5, sq.y + 5, 10, sq.height - 10);  // away from the edges
  auto wrong = [&](const cv::Mat& d) {
    int n = 0;
    for (int y = occluded.y; y < occluded.y + occluded.height; ++y) {
      for (int x = occluded.x; x < occluded.x + occluded.width; ++x) {
        const int16_t v = d.at<int16_t>(y, x);
        n += valid(v) && std::abs(v / 16.0 - 8.0) > 1.0;
      }
    }
    return static_cast<double>(n) / occluded.area();
  };
  MatcherParams p = plain_params();
  p.uniqueness_ratio = 0;
  p.subpixel = false;
  const double without = wrong(match(p, left, right));
  p.lr_max_diff = 1;
  const cv::Mat checked = match(p, left, right);
  const double with = wrong(checked);
  INFO("occluded strip matched wrongly: " << without << " without, " << with << " with the check");
  CHECK(without > 0.5);
  CHECK(with < 0.05);
  // Visible background and the square keep their disparities.
  CHECK(stats(checked, {40, 10, 80, 140}, [](int, int) { return 8; }).share_within(0.0) > 0.99);
  CHECK(stats(checked, {175, 45, 70, 70}, [](int, int) { return 28; }).density > 0.99);
}

TEST_CASE("near the left border the disparities that fit are searched", "[matcher]") {
  // OpenCV leaves the first num_disparities - 1 columns invalid; columns whose match is inside
  // the right image get their disparity here.
  const cv::Mat left = random_texture({320, 100}, 8, 0.0);
  const int shift = 10;
  const cv::Mat right = right_view(left, [&](int, int) { return shift; });
  MatcherParams p = plain_params();
  p.num_disparities = 64;
  p.lr_max_diff = 1;
  p.subpixel = false;
  const cv::Mat d = match(p, left, right);
  const Stats border =
      stats(d, {shift + 5, 8, 63 - shift - 5, 84}, [&](int, int) { return shift; });
  CHECK(border.density > 0.98);
  CHECK(border.share_within(0.0) > 0.98);

  // The pixels left of `shift` have no match in the right image: the check drops most of them.
  const Stats unseen = stats(d, {0, 8, shift - 2, 84}, [&](int, int) { return shift; });
  CHECK(unseen.density < 0.2);

  MatcherParams bm = p;
  bm.backend = MatcherBackend::kOpenCvBM;
  const cv::Mat d_bm = match(bm, left, right);
  CHECK(stats(d_bm, {shift + 5, 8, 63 - shift - 5, 84}, [&](int, int) { return shift; }).density ==
        0.0);
}

TEST_CASE("small images and disparity ranges wider than the image", "[matcher]") {
  const cv::Mat tiny = random_texture({9, 9}, 9, 0.0);
  MatcherParams p;
  p.num_disparities = 64;
  cv::Mat d = match(p, tiny, tiny);
  CHECK(d.size() == tiny.size());
  // Nothing of the range fits: every pixel invalid.
  const cv::Mat small = random_texture({40, 30}, 10, 0.0);
  p.min_disparity = 100;
  d = match(p, small, small);
  CHECK(cv::countNonZero(d != kInvalidDisparity16) == 0);
  p.min_disparity = -200;
  p.num_disparities = 50;
  d = match(p, small, small);
  CHECK(cv::countNonZero(d != kInvalidDisparity16) == 0);
  // One row per thread.
  p = plain_params();
  p.threads = 8;
  const cv::Mat strip = small.rowRange(0, 9).clone();
  d = match(p, strip, strip);
  CHECK(d.rows == 9);
}

// ---- real images
// ----------------------------------------------------------------------------------

TEST_CASE("agrees with OpenCV StereoBM on Aloe where both are valid", "[matcher]") {
  const AloeHalf& a = aloe_half();
  for (const Prefilter prefilter : {Prefilter::kXSobel, Prefilter::kNormalizedResponse}) {
    MatcherParams p;
    p.num_disparities = 128;
    p.prefilter = prefilter;
    p.lr_max_diff = -1;
    const cv::Mat ours = match(p, a.left, a.right);
    p.backend = MatcherBackend::kOpenCvBM;
    const cv::Mat bm = match(p, a.left, a.right);
    std::vector<double> diff;
    for (int y = 0; y < ours.rows; ++y) {
      for (int x = 0; x < ours.cols; ++x) {
        const int16_t u = ours.at<int16_t>(y, x), v = bm.at<int16_t>(y, x);
        if (valid(u) && valid(v)) diff.push_back(std::abs(u - v) / 16.0);
      }
    }
    REQUIRE(diff.size() > 100000u);
    std::sort(diff.begin(), diff.end());
    const double median = diff[diff.size() / 2];
    const double p90 = diff[diff.size() * 9 / 10];
    INFO((prefilter == Prefilter::kXSobel ? "x-Sobel" : "normalized response")
         << ": median |difference| " << median << " px, 90th percentile " << p90 << " px");
    CHECK(median <= 0.25);
    CHECK(p90 <= 1.0);
  }
}

TEST_CASE("Aloe at half size: density >= 0.75 with bad2 <= 0.05", "[matcher]") {
  const AloeHalf& a = aloe_half();
  MatcherParams p;  // defaults, as `svnav-bench stereo` uses them
  p.num_disparities = 128;
  p.window = 9;
  const cv::Mat d = match(p, a.left, a.right);
  long known = 0, good = 0, bad2 = 0;
  for (int y = 0; y < d.rows; ++y) {
    for (int x = 0; x < d.cols; ++x) {
      const float g = a.gt.at<float>(y, x);
      if (!(g > 0.0f)) continue;
      ++known;
      const int16_t v = d.at<int16_t>(y, x);
      if (!valid(v)) continue;
      ++good;
      bad2 += std::abs(v / 16.0 - g) > 2.0;
    }
  }
  const double density = static_cast<double>(good) / known;
  const double bad2_share = static_cast<double>(bad2) / good;
  INFO("density " << density << ", bad2 " << bad2_share);
  CHECK(density >= 0.75);
  CHECK(bad2_share <= 0.05);
}

// ---- implementation equivalences
// ------------------------------------------------------------------

TEST_CASE("every SIMD target and thread count gives the same map", "[matcher]") {
  // A part of Aloe with the left border (the portable targets are slow on the whole image).
  const cv::Rect part(0, 150, 256, 160);
  AloeHalf a;
  a.left = aloe_half().left(part).clone();
  a.right = aloe_half().right(part).clone();
  const std::vector<std::string> targets = available_simd_targets();
  REQUIRE(!targets.empty());
  for (int disparities : {64, 128, 50}) {
    MatcherParams p;
    p.num_disparities = disparities;
    p.speckle_window = 100;
    p.min_disparity = disparities == 50 ? -3 : 0;
    BlockMatcher reference_matcher(p);
    cv::Mat reference;
    reference_matcher.compute(a.left, a.right, reference);
    for (const std::string& target : targets) {
      for (int threads : {1, 3}) {
        p.simd_target = target;
        p.threads = threads;
        BlockMatcher m(p);
        CHECK(m.simd_target() == target);
        cv::Mat d;
        m.compute(a.left, a.right, d);
        INFO(target << " " << threads << " threads, " << disparities << " disparities");
        CHECK(cv::countNonZero(d != reference) == 0);
      }
    }
  }
}

TEST_CASE("the speckle filter removes what cv::filterSpeckles removes", "[matcher]") {
  const AloeHalf& a = aloe_half();
  MatcherParams p;
  p.num_disparities = 128;
  p.speckle_window = 0;
  cv::Mat expected = match(p, a.left, a.right);
  struct Case {
    int window, range;
  };
  for (const Case c : {Case{20, 1}, Case{100, 2}, Case{400, 0}}) {
    p.speckle_window = c.window;
    p.speckle_range = c.range;
    p.threads = c.window == 100 ? 3 : 1;  // bands are filtered in parallel and joined
    cv::Mat reference = expected.clone();
    cv::filterSpeckles(reference, kInvalidDisparity16, c.window, c.range * 16);
    INFO("window " << c.window << " range " << c.range << " threads " << p.threads);
    CHECK(cv::countNonZero(match(p, a.left, a.right) != reference) == 0);
  }
}

TEST_CASE("colour input is converted to grey", "[matcher]") {
  const AloeHalf& a = aloe_half();
  cv::Mat lc, rc;
  cv::cvtColor(a.left, lc, cv::COLOR_GRAY2BGR);
  cv::cvtColor(a.right, rc, cv::COLOR_GRAY2BGRA);
  MatcherParams p;
  p.num_disparities = 64;
  CHECK(cv::countNonZero(match(p, lc, rc) != match(p, a.left, a.right)) == 0);
}

TEST_CASE("OpenCV backends behind the same interface", "[matcher]") {
  const AloeHalf& a = aloe_half();
  MatcherParams p;
  p.num_disparities = 64;
  p.speckle_window = 50;
  p.speckle_range = 2;
  SECTION("StereoBM with the same parameters, invalid pixels mapped") {
    p.backend = MatcherBackend::kOpenCvBM;
    auto bm = cv::StereoBM::create(64, 9);
    bm->setPreFilterType(cv::StereoBM::PREFILTER_XSOBEL);
    bm->setPreFilterCap(p.prefilter_cap);
    bm->setTextureThreshold(p.texture_threshold);
    bm->setUniquenessRatio(p.uniqueness_ratio);
    bm->setDisp12MaxDiff(p.lr_max_diff);
    bm->setSpeckleWindowSize(50);
    bm->setSpeckleRange(2 * 16);
    cv::Mat raw;
    bm->compute(a.left, a.right, raw);
    const cv::Mat d = match(p, a.left, a.right);
    const cv::Mat raw_invalid = raw < 0;
    CHECK(cv::countNonZero(raw_invalid != (d == kInvalidDisparity16)) == 0);
    cv::Mat raw_valid = raw.clone();
    raw_valid.setTo(kInvalidDisparity16, raw_invalid);
    CHECK(cv::countNonZero(raw_valid != d) == 0);
  }
  SECTION("StereoSGBM gives a plausible map") {
    p.backend = MatcherBackend::kOpenCvSGBM;
    BlockMatcher m(p);
    CHECK(m.simd_target().empty());
    cv::Mat d;
    m.compute(a.left, a.right, d);
    CHECK(d.type() == CV_16S);
    CHECK(cv::countNonZero(d != kInvalidDisparity16) > static_cast<int>(d.total() / 2));
  }
  SECTION("integer output when sub-pixel refinement is off") {
    p.backend = MatcherBackend::kOpenCvBM;
    p.subpixel = false;
    const cv::Mat d = match(p, a.left, a.right);
    int fractional = 0;
    for (int y = 0; y < d.rows; ++y) {
      for (int x = 0; x < d.cols; ++x) {
        const int16_t v = d.at<int16_t>(y, x);
        fractional += valid(v) && v % 16 != 0;
      }
    }
    CHECK(fractional == 0);
  }
}

TEST_CASE("OpenCV backend rounds negative disparities to the nearest pixel", "[matcher]") {
  // Shifts of -1.25 and -1.75 px (the right image's features lie right of the left one's) in a
  // range starting at -16 px: StereoBM's sub-pixel values, rounded to the nearest whole pixel,
  // give -1 and -2 (truncating division gave 0 and -1).
  const cv::Mat left = random_texture({320, 120}, 11, 1.0);
  for (const auto& [shift, expected_px] : {std::pair{-1.25, -1}, std::pair{-1.75, -2}}) {
    const cv::Mat right = right_view(left, [&](int, int) { return shift; });
    MatcherParams p = plain_params();
    p.backend = MatcherBackend::kOpenCvBM;
    p.min_disparity = -16;
    p.num_disparities = 32;
    p.subpixel = true;
    const cv::Mat fine = match(p, left, right);
    p.subpixel = false;
    const cv::Mat whole = match(p, left, right);
    std::vector<int> values;
    int checked = 0, mismatched = 0;
    for (int y = 20; y < 100; ++y) {
      for (int x = 60; x < 260; ++x) {
        const int16_t f = fine.at<int16_t>(y, x), w = whole.at<int16_t>(y, x);
        REQUIRE(valid(f) == valid(w));
        if (!valid(f)) continue;
        ++checked;
        // Each integer value is the sub-pixel one rounded to the nearest pixel (halves up).
        mismatched += w != static_cast<int>(std::floor(f / 16.0 + 0.5)) * 16;
        values.push_back(w);
      }
    }
    INFO("shift " << shift);
    REQUIRE(checked > 10000);
    CHECK(mismatched == 0);
    std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
    CHECK(values[values.size() / 2] == expected_px * 16);
  }
}

// ---- buffers
// --------------------------------------------------------------------------------------

namespace {

// Counts allocations of cv::Mat buffers (every Mat created without its own allocator).
class CountingAllocator : public cv::MatAllocator {
 public:
  explicit CountingAllocator(cv::MatAllocator* base) : base_(base) {}
  cv::UMatData* allocate(int dims, const int* sizes, int type, void* data, size_t* step,
                         cv::AccessFlag flags, cv::UMatUsageFlags usage) const override {
    if (data == nullptr) ++count;
    return base_->allocate(dims, sizes, type, data, step, flags, usage);
  }
  bool allocate(cv::UMatData* data, cv::AccessFlag flags, cv::UMatUsageFlags usage) const override {
    return base_->allocate(data, flags, usage);
  }
  void deallocate(cv::UMatData* data) const override { base_->deallocate(data); }
  mutable int count = 0;

 private:
  cv::MatAllocator* base_;
};

}  // namespace

TEST_CASE("no buffer is allocated after the first frame", "[matcher]") {
  const AloeHalf& a = aloe_half();
  cv::Mat lc;
  cv::cvtColor(a.left, lc, cv::COLOR_GRAY2BGR);
  for (int threads : {1, 2}) {
    MatcherParams p;
    p.threads = threads;
    p.speckle_window = 100;
    BlockMatcher m(p);
    cv::Mat d;
    m.compute(lc, a.right, d);
    const void* first = d.data;
    static CountingAllocator counter(cv::Mat::getStdAllocator());  // outlives what it allocates
    counter.count = 0;
    cv::Mat::setDefaultAllocator(&counter);
    for (int i = 0; i < 3; ++i) m.compute(lc, a.right, d);
    cv::Mat::setDefaultAllocator(cv::Mat::getStdAllocator());
    INFO(threads << " threads");
    CHECK(counter.count == 0);
    CHECK(d.data == first);
    // The counter sees the first frame's buffers.
    cv::Mat::setDefaultAllocator(&counter);
    BlockMatcher fresh(p);
    cv::Mat d2;
    fresh.compute(lc, a.right, d2);
    cv::Mat::setDefaultAllocator(cv::Mat::getStdAllocator());
    CHECK(counter.count > 0);
  }
}

// ---- bad arguments
// --------------------------------------------------------------------------------

TEST_CASE("MatcherParams::validate names the broken field", "[matcher][badarg]") {
  CHECK_NOTHROW(MatcherParams().validate());
  struct Case {
    void (*set)(MatcherParams&);
    const char* message;
  };
  const Case cases[] = {
      {[](MatcherParams& p) { p.window = 4; },
       "MatcherParams.window must be odd and in 5..21, got 4"},
      {[](MatcherParams& p) { p.window = 23; },
       "MatcherParams.window must be odd and in 5..21, got 23"},
      {[](MatcherParams& p) { p.prefilter_size = 4; }, "MatcherParams.prefilter_size"},
      {[](MatcherParams& p) { p.prefilter_cap = 0; },
       "MatcherParams.prefilter_cap must be in 1..63"},
      {[](MatcherParams& p) { p.prefilter_cap = 64; }, "MatcherParams.prefilter_cap"},
      {[](MatcherParams& p) { p.num_disparities = 0; },
       "MatcherParams.num_disparities must be >= 1"},
      {[](MatcherParams& p) {
         p.backend = MatcherBackend::kOpenCvBM;
         p.num_disparities = 50;
       },
       "multiple of 16 for the OpenCV backends, got 50"},
      {[](MatcherParams& p) { p.min_disparity = 2040; }, "MatcherParams.min_disparity"},
      {[](MatcherParams& p) { p.texture_threshold = -1; }, "MatcherParams.texture_threshold"},
      {[](MatcherParams& p) { p.uniqueness_ratio = -1; }, "MatcherParams.uniqueness_ratio"},
      {[](MatcherParams& p) { p.speckle_window = -1; }, "MatcherParams.speckle_window"},
      {[](MatcherParams& p) { p.speckle_range = -1; }, "MatcherParams.speckle_range"},
      {[](MatcherParams& p) { p.threads = 0; }, "MatcherParams.threads must be in 1..64, got 0"},
      {[](MatcherParams& p) {
         p.sgbm_p1 = 100;
         p.sgbm_p2 = 50;
       },
       "MatcherParams.sgbm_p2 must exceed"},
      {[](MatcherParams& p) { p.simd_target = "MMX"; },
       "MatcherParams.simd_target must be empty or one of"},
  };
  for (const Case& c : cases) {
    MatcherParams p;
    c.set(p);
    CHECK_THROWS_WITH(p.validate(), Catch::Contains(c.message));
    CHECK_THROWS_AS(BlockMatcher(p), Error);
  }
  // set_params leaves the matcher as it was when the new parameters are bad.
  BlockMatcher m;
  MatcherParams bad;
  bad.window = 8;
  CHECK_THROWS_AS(m.set_params(bad), Error);
  CHECK(m.params().window == 9);
}

TEST_CASE("compute rejects bad images", "[matcher][badarg]") {
  BlockMatcher m;
  const cv::Mat grey(100, 120, CV_8U, cv::Scalar(0));
  cv::Mat d;
  CHECK_THROWS_WITH(m.compute(cv::Mat(), grey, d), Catch::Contains("empty"));
  CHECK_THROWS_WITH(m.compute(grey, cv::Mat(100, 120, CV_16S), d), Catch::Contains("8-bit"));
  CHECK_THROWS_WITH(m.compute(cv::Mat(100, 120, CV_8UC2), grey, d), Catch::Contains("8-bit"));
  CHECK_THROWS_WITH(m.compute(grey, cv::Mat(100, 121, CV_8U), d),
                    Catch::Contains("differ in size"));
  CHECK_THROWS_WITH(m.compute(cv::Mat(8, 120, CV_8U), cv::Mat(8, 120, CV_8U), d),
                    Catch::Contains("at least window"));
  CHECK_THROWS_WITH(m.compute(cv::Mat(10, 40000, CV_8U), cv::Mat(10, 40000, CV_8U), d),
                    Catch::Contains("smaller than 32768"));
  CHECK(d.empty());
}
