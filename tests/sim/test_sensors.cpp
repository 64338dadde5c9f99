#include <catch2/catch.hpp>

#include <cmath>
#include <numeric>

#include "sim_test_util.hpp"

using namespace svnav;
using namespace svnav::sim;

namespace {

// Big room: only the wall at x = 0 is within the sonar's 4 m (the others are > 15 m away).
World big_room(const std::string& extra = "") {
  return test::square_room(20.0, extra, "{x_m: 1.0, y_m: 10.0, yaw_deg: 180}");
}

}  // namespace

TEST_CASE("sonar: range to a wall at a known distance and angle", "[sensors][sonar]") {
  Simulator sim(big_room(), test::noiseless());
  const double half = 7.5;  // default cone 15 deg
  for (double angle : {0.0, 5.0, 20.0, 35.0, 45.0}) {
    INFO("angle " << angle);
    const double along = 1.2;  // distance along the sensor axis to the wall
    const double perpendicular = along * std::cos(deg_to_rad(angle));
    const SonarReading s = test::centre_sonar_at(sim, along, angle);
    REQUIRE(s.echo);
    // Within the cone the perpendicular is the nearest point; beyond it, the cone edge nearest
    // to the normal.
    const double expected =
        angle <= half ? perpendicular : perpendicular / std::cos(deg_to_rad(angle - half));
    CHECK(s.range_m == Approx(expected).epsilon(1e-6));
    CHECK(s.echo_pulse_us == Approx(2.0 * expected / 343.0 * 1e6).epsilon(1e-9));
  }
}

TEST_CASE("sonar: no echo from a glancing wall, beyond the range, and noise statistics",
          "[sensors][sonar]") {
  SimParams p = test::noiseless();
  Simulator sim(big_room(), p);
  // Cone edge incidence = angle - 7.5 deg; the glancing threshold is 40 deg.
  CHECK(test::centre_sonar_at(sim, 1.0, 47.0).echo);
  const SonarReading glancing = test::centre_sonar_at(sim, 1.0, 48.5);
  CHECK_FALSE(glancing.echo);
  CHECK(glancing.echo_pulse_us == Approx(38000.0));
  CHECK_FALSE(test::centre_sonar_at(sim, 4.2, 0.0).echo);
  CHECK(test::centre_sonar_at(sim, 3.9, 0.0).echo);
  CHECK(test::centre_sonar_at(sim, 0.01, 0.0).range_m == Approx(0.02));  // below minimum range

  p.sonar.noise_m = 0.01;
  Simulator noisy(big_room(), p);
  std::vector<double> r;
  for (int i = 0; i < 2000; ++i) r.push_back(test::centre_sonar_at(noisy, 1.0, 0.0).range_m);
  const double mean = std::accumulate(r.begin(), r.end(), 0.0) / r.size();
  double var = 0;
  for (double x : r) var += (x - mean) * (x - mean);
  CHECK(mean == Approx(1.0).margin(0.002));
  CHECK(std::sqrt(var / (r.size() - 1)) == Approx(0.01).epsilon(0.1));
}

TEST_CASE("sonar: poles, side sensors and obstacles below the beam", "[sensors][sonar]") {
  // A pole 1 m ahead of the centre sensor; a 2 cm kerb half-way that the beam passes over.
  Simulator sim(
      test::square_room(20.0,
                        "cylinders:\n  - {center_m: [5.0, 10.0], radius_m: 0.05, height_m: 1.0}\n"
                        "boxes:\n  - {center_m: [4.5, 10.0], size_m: [0.1, 0.6, 0.02]}\n",
                        "{x_m: 3.84, y_m: 10.0, yaw_deg: 0}"),
      test::noiseless());
  const SonarReading centre = sim.sonar(1);
  REQUIRE(centre.echo);
  CHECK(centre.range_m == Approx(1.0 - 0.05).epsilon(1e-6));
  // The side sensors look 30 degrees away: the pole is outside their cones.
  CHECK_FALSE(sim.sonar(0).echo);
  CHECK_FALSE(sim.sonar(2).echo);
  // Index 0 is the left (+30 deg) sensor, 2 the right one (svnav::SonarIndex order).
  const SonarMount& left = sim.params().sonar.mounts[0];
  CHECK(left.yaw_deg == 30.0);
  CHECK(left.y_m > 0.0);
  Simulator side(test::square_room(20.0,
                                   "cylinders:\n  - {center_m: [5.0, 10.6], radius_m: 0.05, "
                                   "height_m: 1.0}\n",
                                   "{x_m: 4.0, y_m: 10.0, yaw_deg: 0}"),
                 test::noiseless());
  CHECK(side.sonar(0).echo);
  CHECK_FALSE(side.sonar(2).echo);
}

TEST_CASE("cliff sensors: flag over a ledge, floor distance", "[sensors][cliff]") {
  const World w = test::square_room(
      6.0, "ledges:\n  - {polygon_m: [[3, 0], [6, 0], [6, 6], [3, 6]], drop_m: 0.25}\n",
      "{x_m: 1.0, y_m: 3.0, yaw_deg: 0}");
  Simulator sim(w, test::noiseless());
  const CliffMount m = sim.params().cliff.mounts[0];
  CliffReading c = sim.cliff(0);
  CHECK_FALSE(c.cliff);
  CHECK(c.floor_distance_m == Approx(m.z_m));
  // Sensors (x = 0.16) beyond the edge, front wheels (x = 0.11) still on the floor.
  sim.teleport({3.0 - 0.13, 3.0, 0.0});
  for (int i = 0; i < 2; ++i) {
    c = sim.cliff(i);
    CHECK(c.cliff);
    CHECK(c.floor_distance_m == Approx(m.z_m + 0.25));
  }
  // Turned so only the left sensor is over the edge.
  sim.teleport({3.0 - 0.17, 2.9, deg_to_rad(-40.0)});
  CHECK(sim.cliff(0).cliff);
  CHECK_FALSE(sim.cliff(1).cliff);
}

TEST_CASE("compass: heading, noise statistics, bias and disturbance", "[sensors][compass]") {
  SimParams p = test::noiseless();
  {
    Simulator sim(test::square_room(6.0), p);
    for (double deg : {0.0, 37.0, 90.0, -120.0, 179.0}) {
      sim.teleport({3.0, 3.0, deg_to_rad(deg)});
      const CompassReading c = sim.compass();
      CHECK(wrap_angle(c.heading_rad - deg_to_rad(deg)) == Approx(0.0).margin(1e-9));
      // Level sensor: the vertical field is the world's, horizontal magnitude preserved.
      CHECK(c.field_gauss.z() == Approx(-0.43));
      CHECK(c.field_gauss.head<2>().norm() == Approx(0.20));
      for (int i = 0; i < 3; ++i)
        CHECK(c.raw[static_cast<std::size_t>(i)] == std::lround(c.field_gauss[i] * 1090.0));
    }
  }
  p.compass.noise_deg = 1.5;
  p.compass.bias_deg = 2.0;
  Simulator sim(test::square_room(6.0), p);
  sim.teleport({3.0, 3.0, deg_to_rad(30.0)});
  std::vector<double> err;
  for (int i = 0; i < 4000; ++i)
    err.push_back(rad_to_deg(wrap_angle(sim.compass().heading_rad - deg_to_rad(30.0))));
  const double mean = std::accumulate(err.begin(), err.end(), 0.0) / err.size();
  double var = 0;
  for (double e : err) var += (e - mean) * (e - mean);
  CHECK(mean == Approx(2.0).margin(0.1));
  CHECK(std::sqrt(var / (err.size() - 1)) == Approx(1.5).epsilon(0.1));

  // A disturbance bends the heading near it only.
  const World w = test::square_room(6.0,
                                    "magnetic_disturbances:\n  - {center_m: [1.0, 1.0], radius_m: "
                                    "0.5, field_gauss: [0.1, 0.0]}\n");
  p.compass.noise_deg = 0.0;
  p.compass.bias_deg = 0.0;
  Simulator d(w, p);
  d.teleport({1.0, 1.0, 0.0});
  CHECK(std::abs(rad_to_deg(wrap_angle(d.compass().heading_rad))) > 20.0);
  d.teleport({4.0, 4.0, 0.0});
  CHECK(std::abs(rad_to_deg(wrap_angle(d.compass().heading_rad))) < 0.01);
  p.compass.disturbances = false;
  Simulator off(w, p);
  off.teleport({1.0, 1.0, 0.0});
  CHECK(std::abs(rad_to_deg(wrap_angle(off.compass().heading_rad))) < 0.01);
}

TEST_CASE("compass: HMC5883L data registers are X, Z, Y big-endian", "[sensors][compass]") {
  const auto r = hmc5883l_data_registers({int16_t{-2}, int16_t{0x0123}, int16_t{0x7F00}});
  CHECK(r == std::array<uint8_t, 6>{0xFF, 0xFE, 0x7F, 0x00, 0x01, 0x23});
}

TEST_CASE("encoders: 400 ticks per wheel revolution over a known distance", "[sensors][encoders]") {
  Simulator sim(test::square_room(10.0, "", "{x_m: 1.0, y_m: 5.0, yaw_deg: 0}"), test::noiseless());
  sim.set_record_encoder_edges(true);
  sim.set_motor_inputs({255, false}, {255, false});
  sim.advance(10'000'000'000);  // 10 s at ~0.2 m/s
  const double d = sim.distance_travelled_m();
  CHECK(d == Approx(2.0).epsilon(0.02));
  CHECK(sim.true_pose().y_m == Approx(5.0).margin(1e-9));  // matched motors: straight
  const EncoderParams& e = sim.params().encoders;
  const int64_t expected = static_cast<int64_t>(std::floor(d / (kPi * e.wheel_diameter_m) * 400));
  const EncoderState& s = sim.encoders();
  CHECK(std::abs(s.ticks[0] - expected) <= 1);  // floating-point summation order
  CHECK(s.ticks[1] == s.ticks[0]);
  CHECK(s.wheel_angle_rad[0] == Approx(d / (0.5 * e.wheel_diameter_m)));
  // The recorded edges: rising A edges count the ticks; channels alternate in quadrature.
  std::vector<EncoderEdge> edges;
  sim.take_encoder_edges(edges);
  int64_t rising_a[2] = {0, 0}, b_edges[2] = {0, 0};
  int64_t last = -1;
  bool ordered = true;
  for (const EncoderEdge& x : edges) {
    if (x.channel == 0 && x.level) ++rising_a[x.wheel];
    if (x.channel == 1) ++b_edges[x.wheel];
    ordered = ordered && x.stamp_ns >= last;
    last = x.stamp_ns;
  }
  CHECK(ordered);
  CHECK(rising_a[0] == s.ticks[0]);
  CHECK(rising_a[1] == s.ticks[1]);
  CHECK(std::abs(b_edges[0] - 2 * s.ticks[0]) <= 2);
  CHECK(last <= sim.time_ns());
  sim.take_encoder_edges(edges);
  CHECK(edges.empty());
}

TEST_CASE("encoders: slip makes the ticks differ from the travelled distance a little",
          "[sensors][encoders]") {
  SimParams p = test::noiseless();
  p.encoders.slip_sigma = 0.02;
  Simulator sim(test::square_room(10.0, "", "{x_m: 1.0, y_m: 5.0, yaw_deg: 0}"), p);
  sim.set_motor_inputs({255, false}, {255, false});
  sim.advance(10'000'000'000);
  const double revs = sim.distance_travelled_m() / (kPi * p.encoders.wheel_diameter_m);
  const double rel = std::abs(sim.encoders().ticks[0] / (revs * 400) - 1.0);
  CHECK(rel > 1e-4);
  CHECK(rel < 0.06);
  CHECK(sim.encoders().ticks[0] != sim.encoders().ticks[1]);
}
