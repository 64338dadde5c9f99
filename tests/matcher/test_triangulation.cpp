// Triangulation: depth <-> disparity, the horopter, Q reprojection against direct triangulation
// and cv::reprojectImageTo3D, and bad arguments.
#include <catch2/catch.hpp>

#include <opencv2/calib3d.hpp>

#include <cmath>
#include <limits>

#include "svnav/error.hpp"
#include "svnav/stereo_rig.hpp"
#include "svnav/triangulation.hpp"

using namespace svnav;

namespace {

// A disparity map with valid values spread over [1, 100) px and some invalid pixels.
cv::Mat random_disparity(cv::Size size, uint64_t seed) {
  cv::Mat d(size, CV_16S);
  cv::RNG rng(seed);
  for (int y = 0; y < size.height; ++y) {
    for (int x = 0; x < size.width; ++x) {
      d.at<int16_t>(y, x) = rng.uniform(0, 10) == 0 ? kInvalidDisparity16
                                                    : static_cast<int16_t>(rng.uniform(16, 1600));
    }
  }
  return d;
}

// A rectified rig as cv::stereoRectify makes it from slightly misaligned cameras: the two
// principal points differ (Q(3,3) != 0), so the general form of Q is exercised.
cv::Mat general_q() {
  const cv::Mat K1 = (cv::Mat_<double>(3, 3) << 540.0, 0, 318.2, 0, 541.5, 243.7, 0, 0, 1);
  const cv::Mat K2 = (cv::Mat_<double>(3, 3) << 548.0, 0, 325.9, 0, 547.1, 236.4, 0, 0, 1);
  const cv::Mat D = cv::Mat::zeros(1, 5, CV_64F);
  cv::Mat R;
  cv::Rodrigues(cv::Vec3d(0.01, -0.02, 0.005), R);
  const cv::Mat T = (cv::Mat_<double>(3, 1) << -0.063, 0.001, 0.002);
  cv::Mat R1, R2, P1, P2, Q;
  cv::stereoRectify(K1, D, K2, D, {640, 480}, R, T, R1, R2, P1, P2, Q, 0);
  REQUIRE(std::abs(Q.at<double>(3, 3)) > 1e-6);
  return Q;
}

double rel_error(const cv::Vec3f& a, const cv::Vec3f& b) {
  return cv::norm(a - b) / cv::norm(b);
}

}  // namespace

TEST_CASE("depth from disparity inverts disparity from depth", "[triangulation]") {
  for (double f : {300.0, 550.0, 1200.0}) {
    for (double b : {0.03, 0.063, 0.12}) {
      for (double z : {0.2, 0.35, 1.0, 4.7, 30.0}) {
        CHECK(depth_from_disparity(f, b, disparity_from_depth(f, b, z)) ==
              Approx(z).epsilon(1e-12));
      }
      for (double d : {0.5, 16.0, 115.5}) {
        CHECK(disparity_from_depth(f, b, depth_from_disparity(f, b, d)) ==
              Approx(d).epsilon(1e-12));
      }
    }
  }
  CHECK(std::isinf(depth_from_disparity(550.0, 0.063, 0.0)));
  CHECK(std::isinf(depth_from_disparity(550.0, 0.063, -2.0)));
  // The paper's rig: 20-40 cm are 86.6-173.3 px of disparity.
  CHECK(disparity_from_depth(550.0, 0.063, 0.20) == Approx(173.25));
  CHECK(disparity_from_depth(550.0, 0.063, 0.40) == Approx(86.625));
}

TEST_CASE("horopter: depth range of a disparity range and back", "[triangulation]") {
  const double f = 550.0, b = 0.063;
  Horopter h;
  h.min_disparity = 8;
  h.num_disparities = 64;
  CHECK(h.max_disparity() == 71);
  CHECK(h.near_depth_m(f, b) == Approx(f * b / 71));
  CHECK(h.far_depth_m(f, b) == Approx(f * b / 8));
  h.min_disparity = 0;
  CHECK(std::isinf(h.far_depth_m(f, b)));

  // The band the paper detects obstacles in.
  const Horopter band = Horopter::for_depth_range(f, b, 0.20, 0.40);
  CHECK(band.min_disparity == 86);
  CHECK(band.max_disparity() >= 174);
  CHECK(band.near_depth_m(f, b) <= 0.20);
  CHECK(band.far_depth_m(f, b) >= 0.40);
  const Horopter opencv = Horopter::for_depth_range(f, b, 0.20, 0.40, 16);
  CHECK(opencv.num_disparities % 16 == 0);
  CHECK(opencv.num_disparities >= band.num_disparities);
  CHECK(opencv.num_disparities < band.num_disparities + 16);
  // Smallest: one disparity fewer at either end misses part of the range.
  CHECK(depth_from_disparity(f, b, band.min_disparity + 1) < 0.40);
  CHECK(depth_from_disparity(f, b, band.max_disparity() - 1) > 0.20);
  const Horopter far =
      Horopter::for_depth_range(f, b, 1.0, std::numeric_limits<double>::infinity());
  CHECK(far.min_disparity == 0);
  CHECK(far.max_disparity() == 35);
}

TEST_CASE("horopter rejects bad ranges", "[triangulation][badarg]") {
  CHECK_THROWS_WITH(Horopter::for_depth_range(0.0, 0.063, 0.2, 0.4), Catch::Contains("focal_px"));
  CHECK_THROWS_WITH(Horopter::for_depth_range(550, -1.0, 0.2, 0.4), Catch::Contains("baseline_m"));
  CHECK_THROWS_WITH(Horopter::for_depth_range(550, 0.063, 0.4, 0.2), Catch::Contains("near_m"));
  CHECK_THROWS_WITH(Horopter::for_depth_range(550, 0.063, 0.0, 0.2), Catch::Contains("near_m"));
  CHECK_THROWS_WITH(Horopter::for_depth_range(550, 0.063, 0.2, 0.4, 0),
                    Catch::Contains("multiple"));
  CHECK_THROWS_WITH(Horopter::for_depth_range(550, 0.063, 1e-4, 0.4), Catch::Contains("32767"));
}

TEST_CASE("Q reprojection equals direct triangulation on an ideal rig", "[triangulation]") {
  const StereoRig rig = StereoRig::ideal({320, 240}, 550.0, 0.063);
  const cv::Mat d = random_disparity({320, 240}, 11);
  OrganizedCloud cloud;
  reproject_to_cloud(d, rig.Q, cloud);
  REQUIRE(cloud.xyz.type() == CV_32FC3);
  REQUIRE(cloud.xyz.size() == d.size());
  CHECK(cloud.xyz.isContinuous());
  CHECK(cloud.colour.empty());
  int points = 0;
  for (int y = 0; y < d.rows; ++y) {
    for (int x = 0; x < d.cols; ++x) {
      const int16_t v = d.at<int16_t>(y, x);
      const cv::Vec3f p = cloud.xyz.at<cv::Vec3f>(y, x);
      if (v == kInvalidDisparity16) {
        CHECK(std::isnan(p[0]));
        CHECK(std::isnan(p[1]));
        CHECK(std::isnan(p[2]));
        CHECK_FALSE(cloud.has_point(y, x));
        continue;
      }
      ++points;
      const cv::Point3d t =
          triangulate(x, y, v / 16.0, rig.focal_px(), rig.principal_point_px(), rig.baseline_m);
      CHECK(rel_error(p, cv::Vec3f(t.x, t.y, t.z)) < 1e-6);
      CHECK(p[2] == Approx(depth_from_disparity(550.0, 0.063, v / 16.0)).epsilon(1e-6));
    }
  }
  CHECK(cloud.count_points() == points);
}

TEST_CASE("Q reprojection agrees with cv::reprojectImageTo3D", "[triangulation]") {
  const cv::Mat Q = general_q();
  const cv::Mat d = random_disparity({640, 480}, 12);
  OrganizedCloud cloud;
  reproject_to_cloud(d, Q, cloud);
  cv::Mat d_float, expected;
  d.convertTo(d_float, CV_32F, 1.0 / 16);
  cv::reprojectImageTo3D(d_float, expected, Q, false, CV_32F);
  double worst = 0.0;
  int compared = 0;
  for (int y = 0; y < d.rows; ++y) {
    for (int x = 0; x < d.cols; ++x) {
      const cv::Vec3f p = cloud.xyz.at<cv::Vec3f>(y, x);
      if (d.at<int16_t>(y, x) == kInvalidDisparity16) {
        CHECK(std::isnan(p[2]));
        continue;
      }
      const cv::Vec3f q = expected.at<cv::Vec3f>(y, x);
      if (!(q[2] > 0.0f)) {  // behind the cameras: no point
        CHECK(std::isnan(p[2]));
        continue;
      }
      REQUIRE_FALSE(std::isnan(p[2]));
      worst = std::max(worst, rel_error(p, q));
      ++compared;
    }
  }
  INFO("worst relative difference " << worst);
  CHECK(compared > 250000);
  CHECK(worst <= 1e-5);
}

TEST_CASE("reprojection: maximum depth, colour and reuse of the buffers", "[triangulation]") {
  const StereoRig rig = StereoRig::ideal({64, 48}, 550.0, 0.063);
  cv::Mat d(48, 64, CV_16S, cv::Scalar(16 * 50));  // 0.693 m
  d.colRange(0, 32).setTo(16 * 20);                // 1.733 m
  d.at<int16_t>(0, 40) = 0;                        // infinitely far: no point
  cv::Mat left(48, 64, CV_8UC3, cv::Scalar(10, 20, 30));
  OrganizedCloud cloud;
  reproject_to_cloud(d, rig.Q, cloud, 1.0, left);
  CHECK(cloud.count_points() == 32 * 48 - 1);
  CHECK(std::isnan(cloud.xyz.at<cv::Vec3f>(10, 10)[2]));
  CHECK(cloud.xyz.at<cv::Vec3f>(10, 40)[2] == Approx(0.693).epsilon(1e-6));
  CHECK_FALSE(cloud.has_point(0, 40));
  REQUIRE(cloud.colour.type() == CV_8UC3);
  CHECK(cloud.colour.at<cv::Vec3b>(5, 5) == cv::Vec3b(10, 20, 30));

  const void* xyz = cloud.xyz.data;
  const void* colour = cloud.colour.data;
  const cv::Mat grey(48, 64, CV_8U, cv::Scalar(77));
  reproject_to_cloud(d, rig.Q, cloud, 0.0, grey);
  CHECK(cloud.xyz.data == xyz);
  CHECK(cloud.colour.data == colour);
  CHECK(cloud.colour.at<cv::Vec3b>(5, 5) == cv::Vec3b(77, 77, 77));
  CHECK(cloud.count_points() == 64 * 48 - 1);
  reproject_to_cloud(d, rig.Q, cloud);
  CHECK(cloud.colour.empty());
}

TEST_CASE("reprojection rejects bad input", "[triangulation][badarg]") {
  const StereoRig rig = StereoRig::ideal({64, 48}, 550.0, 0.063);
  const cv::Mat d(48, 64, CV_16S, cv::Scalar(160));
  OrganizedCloud cloud;
  CHECK_THROWS_WITH(reproject_to_cloud(cv::Mat(48, 64, CV_32F), rig.Q, cloud),
                    Catch::Contains("CV_16S"));
  CHECK_THROWS_WITH(reproject_to_cloud(cv::Mat(), rig.Q, cloud), Catch::Contains("CV_16S"));
  CHECK_THROWS_WITH(reproject_to_cloud(d, cv::Mat::eye(3, 3, CV_64F), cloud),
                    Catch::Contains("4x4"));
  CHECK_THROWS_WITH(reproject_to_cloud(d, rig.Q, cloud, -1.0), Catch::Contains("max_depth_m"));
  CHECK_THROWS_WITH(reproject_to_cloud(d, rig.Q, cloud, 0.0, cv::Mat(10, 10, CV_8UC3)),
                    Catch::Contains("differ in size"));
  CHECK_THROWS_WITH(reproject_to_cloud(d, rig.Q, cloud, 0.0, cv::Mat(48, 64, CV_16U)),
                    Catch::Contains("8-bit"));
}
