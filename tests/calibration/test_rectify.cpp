#include <catch2/catch.hpp>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "svnav/calibration.hpp"
#include "svnav/error.hpp"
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
