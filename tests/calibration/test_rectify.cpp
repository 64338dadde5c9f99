#include <catch2/catch.hpp>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <string>
#include <thread>
#include <vector>

#include "svnav/calibration.hpp"
#include "svnav/error.hpp"
#include "svnav/matcher.hpp"
#include "svnav/rectify.hpp"
#include "test_util.hpp"

using namespace svnav;

TEST_CASE("Rectifier on the calibrated OpenCV rig", "[rectify][badarg]") {
  SECTION("rectified OpenCV pairs have their corners on the same rows") {
    const StereoRig& rig = test::opencv_calibration().rig;
    Rectifier rectifier(rig);
    CHECK_FALSE(rectifier.pass_through());
    CHECK(rectifier.image_size() == cv::Size(640, 480));
    ChessboardDetector detector;
    VerticalMisalignmentAccumulator rows;
    cv::Mat rl, rr;
    int found = 0;
    for (int id : test::opencv_pair_ids()) {
      const cv::Mat l = cv::imread(test::opencv_image("left", id), cv::IMREAD_GRAYSCALE);
      const cv::Mat r = cv::imread(test::opencv_image("right", id), cv::IMREAD_GRAYSCALE);
      rectifier.rectify(l, r, rl, rr);
      CHECK(rl.type() == CV_8UC1);
      StereoView v;
      // alpha = 0 zooms in: a board near the edge may leave the rectified image.
      if (!detect_stereo_view(detector, rl, rr, v)) continue;
      ++found;
      rows.add(v.left_px, v.right_px);
    }
    CHECK(found >= 10);
    // Re-detected in the remapped images: the rows agree as well as the point mapping says.
    CHECK(rows.result().rms_px < 0.3);
  }
  SECTION("Rectifier reuses its output buffers and matches float-map remapping") {
    const StereoRig& rig = test::opencv_calibration().rig;
    Rectifier rectifier(rig);
    const cv::Mat l = cv::imread(test::opencv_image("left", 3));
    const cv::Mat r = cv::imread(test::opencv_image("right", 3));
    StereoFrame in{l, r, 123456789, 7}, out;
    rectifier.rectify(in, out);
    CHECK(out.stamp_ns == 123456789);
    CHECK(out.sequence == 7);
    CHECK(out.left.type() == CV_8UC3);
    const uchar* left_data = out.left.data;
    const uchar* right_data = out.right.data;
    rectifier.rectify(in, out);
    CHECK(out.left.data == left_data);
    CHECK(out.right.data == right_data);

    // Fixed-point maps (1/32 px) agree with exact float maps to a grey level or two.
    cv::Mat mx, my, exact;
    cv::initUndistortRectifyMap(rig.K1, rig.D1, rig.R1, rig.P1, rig.image_size, CV_32FC1, mx, my);
    cv::remap(l, exact, mx, my, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
    cv::Mat diff;
    cv::absdiff(exact, out.left, diff);
    CHECK(cv::mean(diff)[0] < 1.0);
  }
  SECTION("Rectifier rejects images of the wrong size and invalid rigs") {
    const StereoRig& rig = test::opencv_calibration().rig;
    Rectifier rectifier(rig);
    const cv::Mat small(240, 320, CV_8UC1, cv::Scalar(0)), good(480, 640, CV_8UC1, cv::Scalar(0));
    cv::Mat a, b;
    CHECK_THROWS_WITH(rectifier.rectify(small, good, a, b),
                      "Rectifier: left image is 320x240, the rig was calibrated for 640x480");
    CHECK_THROWS_WITH(rectifier.rectify(good, small, a, b), Catch::Contains("right image"));
    StereoRig broken = rig;
    broken.Q = cv::Mat();
    CHECK_THROWS_WITH(Rectifier{broken}, Catch::Contains("StereoRig.Q"));
  }
  SECTION("rectified preview shows both images with guide lines") {
    const DetectedViews& d = test::opencv_views();
    const StereoRig& rig = test::opencv_calibration().rig;
    const cv::Mat l = cv::imread(test::opencv_image("left", 1));
    const cv::Mat r = cv::imread(test::opencv_image("right", 1), cv::IMREAD_GRAYSCALE);
    const cv::Mat canvas = render_rectified_pair(rig, l, r, &d.views[0], {9, 6}, 40);
    CHECK(canvas.size() == cv::Size(1280, 480));
    CHECK(canvas.type() == CV_8UC3);
    // A guide line at y = 20 is pure green across both halves.
    const cv::Vec3b line_px = canvas.at<cv::Vec3b>(20, 5),
                    right_line = canvas.at<cv::Vec3b>(20, 1275);
    CHECK(line_px == cv::Vec3b(0, 255, 0));
    CHECK(right_line == cv::Vec3b(0, 255, 0));
    CHECK_THROWS_AS(render_rectified_pair(rig, l, r, nullptr, {}, 1), Error);
  }
}

TEST_CASE("pass-through Rectifier and misalignment statistics", "[rectify]") {
  SECTION("Rectifier passes images through when the rig skips rectification") {
    const StereoRig rig = StereoRig::ideal({640, 480}, 550.0, 0.063);
    Rectifier rectifier(rig);
    CHECK(rectifier.pass_through());
    const cv::Mat l = cv::imread(test::opencv_image("left", 1));
    const cv::Mat r = cv::imread(test::opencv_image("right", 1));
    cv::Mat lo, ro;
    rectifier.rectify(l, r, lo, ro);
    CHECK(cv::norm(lo, l, cv::NORM_INF) == 0.0);
    CHECK(cv::norm(ro, r, cv::NORM_INF) == 0.0);
    CHECK(lo.data != l.data);  // a copy: the caller may overwrite its input
    const std::vector<cv::Point2f> pts = {{10.5f, 20.25f}};
    std::vector<cv::Point2f> mapped;
    to_rectifier_output(rig, true, pts, mapped);
    CHECK(mapped == pts);
  }
  SECTION("vertical misalignment statistics") {
    VerticalMisalignmentAccumulator acc;
    CHECK(acc.result().points == 0);
    CHECK(acc.result().rms_px == 0.0);
    acc.add({{0, 10}, {5, 20}}, {{0, 9}, {3, 23}});
    acc.add({{1, 1}}, {{1, 1}});
    const VerticalMisalignment m = acc.result();
    CHECK(m.points == 3);
    CHECK(m.mean_px == Approx((1.0 - 3.0 + 0.0) / 3.0));
    CHECK(m.rms_px == Approx(std::sqrt((1.0 + 9.0) / 3.0)));
    CHECK(m.max_abs_px == Approx(3.0));
  }
}

namespace {

/// A rig with strong lens distortion and a rotated right camera: black borders, source rows that
/// curve across the image and neighbours outside the image.
StereoRig distorted_rig(cv::Size size) {
  StereoRig rig = StereoRig::ideal(size, 0.85 * size.width, 0.063);
  rig.D1 = (cv::Mat_<double>(1, 5) << -0.3, 0.08, 0.001, -0.0008, 0.0);
  rig.D2 = (cv::Mat_<double>(1, 5) << 0.15, -0.05, -0.0006, 0.0007, 0.0);
  const cv::Mat rvec = (cv::Mat_<double>(3, 1) << 0.02, -0.03, 0.05);
  cv::Rodrigues(rvec, rig.R2);
  rig.rectify = true;
  return rig;
}

/// cvtColor (BGR input) then cv::remap with the rig's fixed-point maps: the reference result.
cv::Mat opencv_rectified_grey(const StereoRig& rig, bool right, const cv::Mat& image) {
  cv::Mat grey = image, map1, map2, out;
  if (image.channels() == 3) cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  if (right)
    cv::initUndistortRectifyMap(rig.K2, rig.D2, rig.R2, rig.P2, rig.image_size, CV_16SC2, map1,
                                map2);
  else
    cv::initUndistortRectifyMap(rig.K1, rig.D1, rig.R1, rig.P1, rig.image_size, CV_16SC2, map1,
                                map2);
  cv::remap(grey, out, map1, map2, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  return out;
}

/// Largest grey-level difference between the Rectifier and OpenCV, over both images of a pair
/// given as grey (rectify) and as BGR (rectify_grey).
double max_difference_to_opencv(Rectifier& rectifier, const StereoRig& rig, const cv::Mat& l_bgr,
                                const cv::Mat& r_bgr) {
  cv::Mat l_grey, r_grey, lo, ro;
  cv::cvtColor(l_bgr, l_grey, cv::COLOR_BGR2GRAY);
  cv::cvtColor(r_bgr, r_grey, cv::COLOR_BGR2GRAY);
  const cv::Mat l_ref = opencv_rectified_grey(rig, false, l_grey);
  const cv::Mat r_ref = opencv_rectified_grey(rig, true, r_grey);
  rectifier.rectify(l_grey, r_grey, lo, ro);
  double worst = std::max(cv::norm(lo, l_ref, cv::NORM_INF), cv::norm(ro, r_ref, cv::NORM_INF));
  rectifier.rectify_grey(l_bgr, r_bgr, lo, ro);
  CHECK(lo.type() == CV_8UC1);
  worst = std::max(worst, cv::norm(lo, l_ref, cv::NORM_INF));
  return std::max(worst, cv::norm(ro, r_ref, cv::NORM_INF));
}

cv::Mat noise_bgr(cv::Size size, int seed) {
  cv::Mat m(size, CV_8UC3);
  cv::RNG rng(static_cast<uint64_t>(seed));
  rng.fill(m, cv::RNG::UNIFORM, 0, 256);
  return m;
}

}  // namespace

TEST_CASE("grey rectification equals cv::remap on every SIMD target", "[rectify]") {
  const std::vector<std::string> targets = available_simd_targets();
  REQUIRE_FALSE(targets.empty());
  SECTION("calibrated OpenCV pair") {
    const StereoRig& rig = test::opencv_calibration().rig;
    const cv::Mat l = cv::imread(test::opencv_image("left", 3));
    const cv::Mat r = cv::imread(test::opencv_image("right", 3));
    for (const std::string& target : targets) {
      INFO("SIMD target " << target);
      Rectifier rectifier(rig, RectifierParams{target});
      CHECK(rectifier.simd_target() == target);
      CHECK(max_difference_to_opencv(rectifier, rig, l, r) <= 1.0);
    }
  }
  SECTION("strong distortion, noise images and widths that are not a multiple of a vector") {
    for (const cv::Size size : {cv::Size(640, 480), cv::Size(203, 97), cv::Size(7, 5)}) {
      const StereoRig rig = distorted_rig(size);
      const cv::Mat l = noise_bgr(size, 1), r = noise_bgr(size, 2);
      for (const std::string& target : targets) {
        INFO("SIMD target " << target << ", " << size.width << "x" << size.height);
        Rectifier rectifier(rig, RectifierParams{target});
        CHECK(max_difference_to_opencv(rectifier, rig, l, r) <= 1.0);
      }
    }
  }
  SECTION("images too large for the kernel's tables use cv::remap") {
    const cv::Size size(3000, 2000);
    const StereoRig rig = distorted_rig(size);
    Rectifier rectifier(rig);
    CHECK(max_difference_to_opencv(rectifier, rig, noise_bgr(size, 3), noise_bgr(size, 4)) == 0.0);
  }
  SECTION("copies of a used Rectifier rectify in parallel threads") {
    const cv::Size size(640, 480);
    const StereoRig rig = distorted_rig(size);
    Rectifier a(rig);
    const cv::Mat la = noise_bgr(size, 5), ra = noise_bgr(size, 6);
    const cv::Mat lb = noise_bgr(size, 7), rb = noise_bgr(size, 8);
    cv::Mat a_left, a_right, b_left, b_right;
    a.rectify_grey(la, ra, a_left, a_right);
    Rectifier b = a;
    const cv::Mat la_ref = opencv_rectified_grey(rig, false, la);
    const cv::Mat lb_ref = opencv_rectified_grey(rig, false, lb);
    double worst_a = 0.0, worst_b = 0.0;
    std::thread other([&] {
      for (int i = 0; i < 20; ++i) {
        b.rectify_grey(lb, rb, b_left, b_right);
        worst_b = std::max(worst_b, cv::norm(b_left, lb_ref, cv::NORM_INF));
      }
    });
    for (int i = 0; i < 20; ++i) {
      a.rectify_grey(la, ra, a_left, a_right);
      worst_a = std::max(worst_a, cv::norm(a_left, la_ref, cv::NORM_INF));
    }
    other.join();
    CHECK(worst_a <= 1.0);
    CHECK(worst_b <= 1.0);
  }
  SECTION("rectify_grey reuses its outputs and converts pass-through pairs") {
    const StereoRig& rig = test::opencv_calibration().rig;
    Rectifier rectifier(rig);
    const cv::Mat l = cv::imread(test::opencv_image("left", 3));
    const cv::Mat r = cv::imread(test::opencv_image("right", 3));
    cv::Mat lo, ro;
    rectifier.rectify_grey(l, r, lo, ro);
    const uchar* data = lo.data;
    rectifier.rectify_grey(l, r, lo, ro);
    CHECK(lo.data == data);
    Rectifier pass(StereoRig::ideal({640, 480}, 550.0, 0.063));
    pass.rectify_grey(l, r, lo, ro);
    cv::Mat grey;
    cv::cvtColor(r, grey, cv::COLOR_BGR2GRAY);
    CHECK(cv::norm(ro, grey, cv::NORM_INF) == 0.0);
  }
  SECTION("bad SIMD targets and image types are rejected") {
    CHECK_THROWS_WITH(RectifierParams{"NO_SUCH_ISA"}.validate(),
                      Catch::StartsWith("RectifierParams.simd_target: SIMD target 'NO_SUCH_ISA'"));
    const StereoRig& rig = test::opencv_calibration().rig;
    CHECK_THROWS_AS(Rectifier(rig, RectifierParams{"NO_SUCH_ISA"}), Error);
    Rectifier rectifier(rig);
    const cv::Mat wide(480, 640, CV_16UC1, cv::Scalar(0)), grey(480, 640, CV_8UC1, cv::Scalar(0)),
        bgr(480, 640, CV_8UC3, cv::Scalar(0));
    cv::Mat a, b;
    CHECK_THROWS_WITH(rectifier.rectify_grey(wide, wide, a, b),
                      Catch::Contains("both be CV_8UC1 or both CV_8UC3"));
    CHECK_THROWS_AS(rectifier.rectify_grey(grey, bgr, a, b), Error);
    CHECK_THROWS_WITH(rectifier.rectify_grey(grey(cv::Rect(0, 0, 320, 240)), grey, a, b),
                      Catch::Contains("left image is 320x240"));
  }
}

TEST_CASE("Rectifier and misalignment reject bad input in every build type", "[rectify][badarg]") {
  Rectifier rectifier(StereoRig::ideal({64, 48}, 50.0, 0.063));
  cv::Mat l(48, 64, CV_8UC1, cv::Scalar(1)), r(48, 64, CV_8UC1, cv::Scalar(2));
  cv::Mat out;
  CHECK_THROWS_WITH(rectifier.rectify(l, r, l, out), Catch::Contains("must not alias"));
  CHECK_THROWS_WITH(rectifier.rectify_grey(l, r, out, r), Catch::Contains("must not alias"));
  VerticalMisalignmentAccumulator acc;
  CHECK_THROWS_WITH(acc.add({{0, 1}, {2, 3}}, {{0, 1}}), Catch::Contains("differ in length"));
}
