#include <catch2/catch.hpp>

#include "svnav/geometry.hpp"
#include "svnav/triangulation.hpp"

using namespace svnav;

TEST_CASE("wrap_angle maps into the half-open interval -pi..pi", "[geometry]") {
  CHECK(wrap_angle(0.0) == Approx(0.0));
  CHECK(wrap_angle(kPi) == Approx(kPi));
  CHECK(wrap_angle(-kPi) == Approx(kPi));
  CHECK(wrap_angle(3 * kPi) == Approx(kPi));
  CHECK(wrap_angle(2 * kPi + 0.5) == Approx(0.5));
  CHECK(wrap_angle(-2 * kPi - 0.5) == Approx(-0.5));
}

TEST_CASE("Pose2D composition and inverse agree with the 3D transforms", "[geometry]") {
  const Pose2D a{1.0, -2.0, 0.7}, b{0.3, 0.4, -2.0};
  const Pose2D ab = a * b;
  const Eigen::Isometry3d T = a.to_isometry() * b.to_isometry();
  CHECK(ab.x_m == Approx(T.translation().x()));
  CHECK(ab.y_m == Approx(T.translation().y()));
  CHECK(ab.theta_rad == Approx(std::atan2(T.linear()(1, 0), T.linear()(0, 0))));
  const Pose2D id = a * a.inverse();
  CHECK(id.x_m == Approx(0.0).margin(1e-12));
  CHECK(id.y_m == Approx(0.0).margin(1e-12));
  CHECK(id.theta_rad == Approx(0.0).margin(1e-12));
}

TEST_CASE("camera_mount: optical axis points forward and tilts down", "[geometry]") {
  const Eigen::Isometry3d level = camera_mount(0.2, 0.0, 0.1);
  const Eigen::Vector3d axis = level.linear() * Eigen::Vector3d::UnitZ();
  CHECK(axis.isApprox(Eigen::Vector3d::UnitX()));
  // Camera x (image right) is the robot's right (-y); camera y (image down) is -z.
  CHECK((level.linear() * Eigen::Vector3d::UnitX()).isApprox(-Eigen::Vector3d::UnitY()));
  CHECK((level.linear() * Eigen::Vector3d::UnitY()).isApprox(-Eigen::Vector3d::UnitZ()));
  CHECK(level.translation().isApprox(Eigen::Vector3d(0.1, 0.0, 0.2)));

  const double tilt = deg_to_rad(10.0);
  const Eigen::Vector3d tilted = camera_mount(0.2, tilt).linear() * Eigen::Vector3d::UnitZ();
  CHECK(tilted.x() == Approx(std::cos(tilt)));
  CHECK(tilted.z() == Approx(-std::sin(tilt)));
}

TEST_CASE("depth and disparity are inverse to each other", "[triangulation]") {
  const double f = 550.0, B = 0.063;
  for (double z : {0.2, 0.4, 1.0, 3.7}) {
    const double d = disparity_from_depth(f, B, z);
    CHECK(d == Approx(f * B / z));
    CHECK(depth_from_disparity(f, B, d) == Approx(z));
  }
  CHECK(std::isinf(depth_from_disparity(f, B, 0.0)));
  CHECK(std::isinf(depth_from_disparity(f, B, -1.0)));
}
