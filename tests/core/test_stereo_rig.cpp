#include <catch2/catch.hpp>

#include <opencv2/core.hpp>

#include "svnav/error.hpp"
#include "svnav/stereo_rig.hpp"

using namespace svnav;

TEST_CASE("ideal rig: Q reprojects a disparity to the triangulated point", "[stereo_rig]") {
  const StereoRig rig = StereoRig::ideal({640, 480}, 550.0, 0.063);
  CHECK(rig.focal_px() == Approx(550.0));
  CHECK(rig.principal_point_px().x == Approx(319.5));
  CHECK_FALSE(rig.rectify);

  // A point 0.8 m ahead, 0.1 m right and 0.05 m up of the left camera.
  const cv::Vec3d p(0.1, -0.05, 0.8);
  const double f = 550.0, cx = 319.5, cy = 239.5;
  const double xl = f * p[0] / p[2] + cx, y = f * p[1] / p[2] + cy;
  const double xr = f * (p[0] - 0.063) / p[2] + cx;
  const cv::Mat h = rig.Q * (cv::Mat_<double>(4, 1) << xl, y, xl - xr, 1.0);
  const double w = h.at<double>(3);
  CHECK(h.at<double>(0) / w == Approx(p[0]));
  CHECK(h.at<double>(1) / w == Approx(p[1]));
  CHECK(h.at<double>(2) / w == Approx(p[2]));

  // The right projection maps the same point to xr.
  const cv::Mat q = rig.P2 * (cv::Mat_<double>(4, 1) << p[0], p[1], p[2], 1.0);
  CHECK(q.at<double>(0) / q.at<double>(2) == Approx(xr));
}

TEST_CASE("ideal rig: epipolar constraint x_r^T F x_l = 0", "[stereo_rig]") {
  const StereoRig rig = StereoRig::ideal({640, 480}, 500.0, 0.06);
  const cv::Mat xl = (cv::Mat_<double>(3, 1) << 100.0, 200.0, 1.0);
  const cv::Mat xr = (cv::Mat_<double>(3, 1) << 60.0, 200.0, 1.0);
  CHECK(cv::Mat(xr.t() * rig.F * xl).at<double>(0) == Approx(0.0).margin(1e-12));
  const cv::Mat off = (cv::Mat_<double>(3, 1) << 60.0, 210.0, 1.0);
  CHECK(std::abs(cv::Mat(off.t() * rig.F * xl).at<double>(0)) > 1e-6);
}

TEST_CASE("ideal rig rejects bad arguments", "[stereo_rig][badarg]") {
  CHECK_THROWS_AS(StereoRig::ideal({0, 480}, 550.0, 0.063), Error);
  CHECK_THROWS_AS(StereoRig::ideal({640, 480}, -1.0, 0.063), Error);
  CHECK_THROWS_WITH(StereoRig::ideal({640, 480}, 550.0, 0.0), Catch::Contains("baseline_m"));
}
