#include <catch2/catch.hpp>

#include <Eigen/Core>

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>

#include "svnav/error.hpp"
#include "svnav/odometry.hpp"

using namespace svnav;

namespace {

constexpr int64_t kStepNs = 50'000'000;  // 20 Hz ODOMETRY frames

OdometryParams no_compass() {
  OdometryParams p;
  p.use_compass = false;
  return p;
}

double metres_per_tick(const OdometryParams& p) {
  return kPi * p.wheel_diameter_m / p.ticks_per_rev;
}

// An Odometry fed by cumulative counters that start at (left, right) and are sampled every
// 50 ms; the first sample (the reference) is taken on construction.
struct Feed {
  Odometry odo;
  int64_t t = 0;
  int32_t left, right;
  TickStatus first;
  explicit Feed(const OdometryParams& p, int32_t l0 = 0, int32_t r0 = 0, const Pose2D& pose = {})
      : odo(p, pose), left(l0), right(r0), first(odo.update_ticks(t, l0, r0)) {}
  // Advances the counters by (dl, dr) ticks per step (modulo 2^32, as the board's do).
  void drive(int steps, int dl, int dr) {
    for (int i = 0; i < steps; ++i) {
      left = static_cast<int32_t>(static_cast<uint32_t>(left) + static_cast<uint32_t>(dl));
      right = static_cast<int32_t>(static_cast<uint32_t>(right) + static_cast<uint32_t>(dr));
      REQUIRE(sample(left, right) == TickStatus::Integrated);
    }
  }
  TickStatus sample(int32_t l, int32_t r) {
    t += kStepNs;
    return odo.update_ticks(t, l, r);
  }
};

}  // namespace

TEST_CASE("odometry: compass angle conventions", "[odometry]") {
  const double north = kPi / 2;                              // east-north-up world: x east, y north
  CHECK(theta_from_compass(0.0, north) == Approx(kPi / 2));  // facing north
  CHECK(theta_from_compass(kPi / 2, north) == Approx(0.0).margin(1e-12));  // east = +x
  CHECK(theta_from_compass(kPi, north) == Approx(-kPi / 2));               // south
  CHECK(theta_from_compass(3 * kPi / 2, north) == Approx(kPi));            // west
  CHECK(compass_from_theta(0.0, north) == Approx(kPi / 2));
  CHECK(compass_from_theta(kPi / 2, north) == Approx(0.0).margin(1e-12));
  CHECK(compass_from_theta(-kPi / 2, north) == Approx(kPi));
  for (double theta = -3.0; theta <= 3.0; theta += 0.25) {
    const double h = compass_from_theta(theta, 0.4);
    CHECK(h >= 0.0);
    CHECK(h < 2 * kPi);
    CHECK(theta_from_compass(h, 0.4) == Approx(theta).margin(1e-12));
  }
  // Turning left (counter-clockwise, theta up) makes the compass heading go down.
  CHECK(compass_from_theta(0.1, north) < compass_from_theta(0.0, north));
}

TEST_CASE("odometry: straight line", "[odometry]") {
  const OdometryParams p = no_compass();
  Feed f(p, 1000, -5000, {1.0, 2.0, kPi / 6});  // arbitrary counter values at start
  REQUIRE(f.first == TickStatus::Baseline);
  const Odometry& odo = f.odo;
  f.drive(100, 15, 15);
  const double d = 1500 * metres_per_tick(p);
  CHECK(odo.pose().x_m == Approx(1.0 + d * std::cos(kPi / 6)));
  CHECK(odo.pose().y_m == Approx(2.0 + d * std::sin(kPi / 6)));
  CHECK(odo.pose().theta_rad == Approx(kPi / 6));
  CHECK(odo.distance_m() == Approx(d));
  // Backwards brings it home and still counts as path length.
  f.drive(100, -15, -15);
  CHECK(odo.pose().x_m == Approx(1.0));
  CHECK(odo.pose().y_m == Approx(2.0));
  CHECK(odo.distance_m() == Approx(2 * d));
}

TEST_CASE("odometry: pure rotation", "[odometry]") {
  const OdometryParams p = no_compass();
  Feed f(p);
  const Odometry& odo = f.odo;
  f.drive(10, -20, 20);
  const double theta = 2 * 200 * metres_per_tick(p) / p.track_width_m;
  CHECK(odo.pose().theta_rad == Approx(theta));
  CHECK(odo.pose().x_m == Approx(0.0).margin(1e-12));
  CHECK(odo.pose().y_m == Approx(0.0).margin(1e-12));
  CHECK(odo.distance_m() == Approx(0.0).margin(1e-12));
}

TEST_CASE("odometry: exact arc integration matches the analytic circle at any step size",
          "[odometry]") {
  const OdometryParams p = no_compass();
  const double m = metres_per_tick(p);
  // 600 steps of (3, 5) ticks: a left arc of total angle (Dr - Dl) / b.
  const int steps = 600;
  const double Dl = steps * 3 * m, Dr = steps * 5 * m;
  const double angle = (Dr - Dl) / p.track_width_m;
  const double radius = 0.5 * p.track_width_m * (Dl + Dr) / (Dr - Dl);
  const double x = radius * std::sin(angle), y = radius * (1 - std::cos(angle));

  Feed f(p, 7, 7);
  f.drive(steps, 3, 5);
  const Odometry& fine = f.odo;
  CHECK(fine.pose().x_m == Approx(x).margin(1e-9));
  CHECK(fine.pose().y_m == Approx(y).margin(1e-9));
  CHECK(fine.pose().theta_rad == Approx(wrap_angle(angle)).margin(1e-9));

  // The same arc in 6 big steps lands on the same pose (Euler or midpoint integration would
  // not: each step turns ~0.53 rad).
  OdometryParams fast = p;
  fast.max_wheel_speed_mps = 100.0;
  Feed c(fast);
  c.drive(6, 300, 500);
  const Odometry& coarse = c.odo;
  CHECK(coarse.pose().x_m == Approx(x).margin(1e-9));
  CHECK(coarse.pose().y_m == Approx(y).margin(1e-9));
}

TEST_CASE("odometry: int32 counter wrap-around is seamless", "[odometry]") {
  const OdometryParams p = no_compass();
  // The reversing right wheel wraps downwards.
  Feed w(p, std::numeric_limits<int32_t>::max() - 100, std::numeric_limits<int32_t>::min() + 100);
  Feed f(p);
  w.drive(40, 12, -8);
  f.drive(40, 12, -8);
  CHECK(w.left < 0);  // it did wrap
  CHECK(w.right > 0);
  const Odometry &wrapped = w.odo, &plain = f.odo;
  CHECK(wrapped.pose().x_m == Approx(plain.pose().x_m));
  CHECK(wrapped.pose().y_m == Approx(plain.pose().y_m));
  CHECK(wrapped.pose().theta_rad == Approx(plain.pose().theta_rad));
  CHECK(wrapped.jumps() == 0);
}

TEST_CASE("odometry: board reset via board_reset keeps the ticks since the reset", "[odometry]") {
  const OdometryParams p = no_compass();
  const double m = metres_per_tick(p);
  Feed f(p, 90000, 90000);
  Odometry& odo = f.odo;
  f.drive(10, 10, 10);
  const double x_before = odo.pose().x_m;
  odo.board_reset();  // HELLO: the board restarted its counters at 0
  CHECK(f.sample(12, 12) == TickStatus::Integrated);
  CHECK(odo.pose().x_m == Approx(x_before + 12 * m));
  CHECK(f.sample(24, 24) == TickStatus::Integrated);
  CHECK(odo.pose().x_m == Approx(x_before + 24 * m));
}

TEST_CASE("odometry: an unannounced reset is a jump, not a teleport", "[odometry]") {
  const OdometryParams p = no_compass();
  const double m = metres_per_tick(p);
  Feed f(p, 90000, 90000);
  const Odometry& odo = f.odo;
  f.drive(10, 10, 10);
  const Pose2D before = odo.pose();
  const Eigen::Matrix3d cov = odo.covariance();
  CHECK(f.sample(5, 5) == TickStatus::Jump);  // counters back near 0
  CHECK(odo.jumps() == 1);
  CHECK(odo.pose().x_m == before.x_m);
  CHECK(odo.pose().y_m == before.y_m);
  CHECK(odo.covariance() == cov);
  // Re-referenced at the new values: normal motion continues from there.
  CHECK(f.sample(15, 15) == TickStatus::Integrated);
  CHECK(odo.pose().x_m == Approx(before.x_m + 10 * m));
}

TEST_CASE("odometry: jump limit scales with the time between samples", "[odometry]") {
  OdometryParams p = no_compass();
  p.max_wheel_speed_mps = 1.0;
  p.jump_margin_m = 0.05;
  const double m = metres_per_tick(p);
  const auto ticks_for = [&](double metres) { return static_cast<int32_t>(metres / m); };
  Odometry odo(p);
  odo.update_ticks(0, 0, 0);
  // 100 ms: limit 0.15 m.
  CHECK(odo.update_ticks(100'000'000, ticks_for(0.14), ticks_for(0.14)) == TickStatus::Integrated);
  const int32_t base = ticks_for(0.14);
  CHECK(odo.update_ticks(200'000'000, base + ticks_for(0.16), base) == TickStatus::Jump);
  // After a 2 s gap (link outage), 1.5 m is plausible.
  CHECK(odo.update_ticks(2'200'000'000, base + ticks_for(0.16) + ticks_for(1.5),
                         base + ticks_for(1.5)) == TickStatus::Integrated);
}

TEST_CASE("odometry: repeated or older stamps are ignored without losing ticks", "[odometry]") {
  const OdometryParams p = no_compass();
  const double m = metres_per_tick(p);
  Odometry odo(p);
  CHECK(odo.update_ticks(1000, 0, 0) == TickStatus::Baseline);
  CHECK(odo.update_ticks(1000, 10, 10) == TickStatus::StaleStamp);
  CHECK(odo.update_ticks(500, 10, 10) == TickStatus::StaleStamp);
  CHECK(odo.pose().x_m == 0.0);
  CHECK(odo.update_ticks(1000 + kStepNs, 20, 20) == TickStatus::Integrated);
  CHECK(odo.pose().x_m == Approx(20 * m));
}

TEST_CASE("odometry: covariance grows with distance", "[odometry]") {
  const OdometryParams p = no_compass();
  Feed f(p);
  const Odometry& odo = f.odo;
  f.drive(100, 15, 15);  // ~1 m
  const Eigen::Matrix3d P1 = odo.covariance();
  f.drive(100, 15, 15);  // ~2 m
  const Eigen::Matrix3d P2 = odo.covariance();
  CHECK(P1(0, 0) > 0.0);
  CHECK(P2(0, 0) > P1(0, 0));
  // Heading variance is linear in the distance on a straight line, lateral variance ~ d^3.
  CHECK(P2(2, 2) == Approx(2 * P1(2, 2)).epsilon(1e-6));
  CHECK(P2(1, 1) / P1(1, 1) == Approx(8.0).epsilon(0.05));
  // Along-track variance linear: alpha * d / 2 (half the summed wheel variances).
  const double d1 = 1500 * metres_per_tick(p);
  CHECK(P1(0, 0) == Approx(p.wheel_variance_per_m * d1 / 2).epsilon(1e-6));
  // Standing still adds nothing.
  f.drive(10, 0, 0);
  CHECK(odo.covariance() == P2);
}

TEST_CASE("odometry: covariance matches a Monte Carlo of the wheel noise model", "[odometry]") {
  OdometryParams p = no_compass();
  p.wheel_variance_per_m = 4e-4;
  const double m = metres_per_tick(p);
  const int steps = 150;
  const double dl = 12 * m, dr = 18 * m;  // a left arc, ~1.1 rad in total
  // Predicted covariance from the noise-free ticks.
  Feed nominal(p);
  nominal.drive(steps, 12, 18);
  const Eigen::Matrix3d predicted = nominal.odo.covariance();

  // Sample: each step's wheel travel is perturbed per the model, then quantised cumulatively
  // into ticks (rounding does not accumulate).
  std::mt19937 rng(42);
  std::normal_distribution<double> unit(0.0, 1.0);
  const int runs = 1500;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
  for (int run = 0; run < runs; ++run) {
    Odometry odo(p);
    odo.update_ticks(0, 0, 0);
    double true_l = 0.0, true_r = 0.0;
    for (int i = 1; i <= steps; ++i) {
      true_l += dl + std::sqrt(p.wheel_variance_per_m * dl) * unit(rng);
      true_r += dr + std::sqrt(p.wheel_variance_per_m * dr) * unit(rng);
      odo.update_ticks(i * kStepNs, static_cast<int32_t>(std::lround(true_l / m)),
                       static_cast<int32_t>(std::lround(true_r / m)));
    }
    const Eigen::Vector3d x(odo.pose().x_m, odo.pose().y_m, odo.pose().theta_rad);
    mean += x;
    second += x * x.transpose();
  }
  mean /= runs;
  const Eigen::Matrix3d sample = second / runs - mean * mean.transpose();
  CAPTURE(predicted, sample);
  for (int i = 0; i < 3; ++i) {
    CHECK(sample(i, i) == Approx(predicted(i, i)).epsilon(0.12));
  }
  // Correlations agree too.
  const auto corr = [](const Eigen::Matrix3d& P, int i, int j) {
    return P(i, j) / std::sqrt(P(i, i) * P(j, j));
  };
  CHECK(corr(sample, 0, 2) == Approx(corr(predicted, 0, 2)).margin(0.06));
  CHECK(corr(sample, 1, 2) == Approx(corr(predicted, 1, 2)).margin(0.06));
}

TEST_CASE("odometry: compass fusion bounds the heading drift of a biased encoder", "[odometry]") {
  // The robot drives straight along world x for 20 m; the right encoder wheel is 1 % larger
  // than the parameters say, so dead reckoning curls left.
  OdometryParams p;
  p.compass_alignment = CompassAlignment::FixedNorth;
  p.north_theta_rad = kPi / 2;
  const double m = metres_per_tick(p);
  std::mt19937 rng(3);
  std::normal_distribution<double> compass_noise(0.0, p.compass_sigma_rad);
  auto run = [&](bool fuse) {
    OdometryParams q = p;
    q.use_compass = fuse;
    Odometry odo(q);
    odo.update_ticks(0, 0, 0);
    const double step_m = 0.01;  // 0.2 m/s at 20 Hz
    double max_heading_error = 0.0;
    for (int i = 1; i <= 2000; ++i) {
      const auto left = static_cast<int32_t>(std::lround(i * step_m / m));
      const auto right = static_cast<int32_t>(std::lround(i * step_m * 1.01 / m));
      odo.update_ticks(i * kStepNs, left, right);
      if (i % 2 == 0) {  // compass at 10 Hz
        odo.update_compass(compass_from_theta(0.0, kPi / 2) + compass_noise(rng));
      }
      // After the first readings settled (the first one sets theta with the compass's noise).
      if (i > 200) {
        max_heading_error = std::max(max_heading_error, std::abs(odo.pose().theta_rad));
      }
    }
    return std::make_pair(max_heading_error, odo);
  };
  const auto [dead_reckoning_error, dead] = run(false);
  const auto [fused_error, fused] = run(true);
  // Dead reckoning: 0.01 * 20 m / 0.25 m = 0.8 rad of drift.
  CHECK(dead_reckoning_error == Approx(0.8).epsilon(0.02));
  CHECK(fused_error < deg_to_rad(4.0));
  CHECK(std::abs(fused.pose().y_m) < 0.1 * std::abs(dead.pose().y_m));
  CHECK(fused.compass_rejections() < 10);
  // The fused heading variance stays bounded by the compass; dead reckoning's keeps growing.
  CHECK(fused.covariance()(2, 2) < p.compass_sigma_rad * p.compass_sigma_rad);
  CHECK(dead.covariance()(2, 2) > 10 * fused.covariance()(2, 2));
}

namespace {
// Drives straight along world x at 0.2 m/s for `length_m` with exact encoders and a compass at
// 10 Hz whose heading a steel cabinet bends by up to `bend_deg` around x = 3 m (a Gaussian of
// 0.6 m), lowering the horizontal field's strength by up to `weakening` with it; strength 218
// counts (0.2 gauss) elsewhere. Returns the odometry and the largest heading error.
std::pair<Odometry, double> drive_past_cabinet(const OdometryParams& p, double bend_deg,
                                               double weakening, double length_m = 6.0,
                                               double start_weakening = 0.0) {
  const double m = metres_per_tick(p);
  Odometry odo(p);
  odo.update_ticks(0, 0, 0);
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, deg_to_rad(0.5));  // per axis, as the field's
  const double step_m = 0.01;
  double worst = 0.0;
  for (int i = 1; i * step_m <= length_m; ++i) {
    const double x = i * step_m;
    const auto ticks = static_cast<int32_t>(std::lround(x / m));
    odo.update_ticks(i * kStepNs, ticks, ticks);
    if (i % 2 == 0) {
      const double k = std::exp(-(x - 3.0) * (x - 3.0) / (0.6 * 0.6));
      const double weak = k * weakening + (x < 0.5 ? start_weakening : 0.0);
      odo.update_compass(compass_from_theta(deg_to_rad(bend_deg) * k + noise(rng), kPi / 2),
                         std::round(218.0 * (1.0 - weak + noise(rng))));
    }
    worst = std::max(worst, std::abs(odo.pose().theta_rad));
  }
  return {odo, worst};
}
}  // namespace

TEST_CASE("odometry: a compass bent by steel furniture is rejected by its field strength",
          "[odometry]") {
  OdometryParams p;
  p.compass_alignment = CompassAlignment::FixedNorth;
  p.north_theta_rad = kPi / 2;
  // 10 degrees of bend with 8 % less field (a bend at 60 degrees to the earth's field).
  const auto [gated, gated_worst] = drive_past_cabinet(p, 10.0, 0.08);
  OdometryParams open = p;
  open.compass_field_tolerance = 0.0;
  const auto [followed, followed_worst] = drive_past_cabinet(open, 10.0, 0.08);
  // Without the strength check the filter follows the bend (it is too slow for the gate) and
  // the position takes the wrong heading with it.
  CHECK(followed_worst > deg_to_rad(6.0));
  CHECK(std::abs(followed.pose().y_m) > 0.05);
  CHECK(followed.compass_disturbed() == 0);
  // With it, the disturbed readings are left out; only the weak edges of the bend (below the
  // tolerance) still pull.
  CHECK(gated_worst < deg_to_rad(2.5));
  INFO("y error followed " << followed.pose().y_m << " m, gated " << gated.pose().y_m << " m");
  CHECK(std::abs(gated.pose().y_m) < 0.05);
  CHECK(std::abs(gated.pose().y_m) < 0.3 * std::abs(followed.pose().y_m));
  CHECK(gated.compass_disturbed() > 20);
  CHECK(gated.usual_field_strength() == Approx(218.0).margin(2.0));
  CHECK(gated.pose().x_m == Approx(6.0).margin(0.01));

  // A bend at right angles to the field barely changes its strength: that one still gets through
  // (the check catches most disturbances, not all).
  const auto [square, square_worst] = drive_past_cabinet(p, 10.0, 0.0);
  CHECK(square_worst > deg_to_rad(6.0));
  CHECK(square.compass_disturbed() == 0);
}

TEST_CASE("odometry: the usual field strength heals after a start inside a disturbance",
          "[odometry]") {
  OdometryParams p;
  p.compass_alignment = CompassAlignment::FixedNorth;
  p.north_theta_rad = kPi / 2;
  // The first 0.5 m read 10 % weak; no cabinet on the way.
  const auto [odo, worst] = drive_past_cabinet(p, 0.0, 0.0, 6.0, 0.10);
  // The weak start was the usual strength at first, so the true field was rejected for a while;
  // once most samples came from the true field the median moved there and readings fuse again.
  CHECK(odo.compass_disturbed() > 0);
  CHECK(odo.usual_field_strength() == Approx(218.0).margin(2.0));
  Odometry last = odo;
  CHECK(last.update_compass(compass_from_theta(0.0, kPi / 2), 218.0) == CompassStatus::Fused);
  CHECK(last.update_compass(compass_from_theta(0.0, kPi / 2), 200.0) == CompassStatus::Disturbed);
  CHECK(worst < deg_to_rad(3.0));
}

TEST_CASE("odometry: the heading is re-acquired after a disturbed stretch and after a lock-out",
          "[odometry]") {
  OdometryParams p;
  p.compass_alignment = CompassAlignment::FixedNorth;
  p.north_theta_rad = kPi / 2;
  const double m = metres_per_tick(p);
  // Straight along x; the right encoder wheel is 4 % larger than configured, so the encoders
  // alone turn the heading left by 0.16 rad per metre. From 4 m to 6 m the field is 10 % weak
  // (the compass is left out), then normal again.
  auto run = [&](const OdometryParams& q) {
    Odometry odo(q);
    odo.update_ticks(0, 0, 0);
    double worst_after = 0.0;
    for (int i = 1; i <= 900; ++i) {
      const double x = i * 0.01;
      odo.update_ticks(i * kStepNs, static_cast<int32_t>(std::lround(x / m)),
                       static_cast<int32_t>(std::lround(x * 1.04 / m)));
      if (i % 2 == 0) {
        const double field = (x > 4.0 && x < 6.0) ? 196.0 : 218.0;
        odo.update_compass(compass_from_theta(0.0, kPi / 2), field);
      }
      if (x > 6.2) worst_after = std::max(worst_after, std::abs(odo.pose().theta_rad));
    }
    return std::make_pair(odo, worst_after);
  };
  const auto [odo, worst_after] = run(p);
  CHECK(odo.compass_disturbed() > 50);
  CHECK(odo.compass_reacquisitions() == 1);
  // 2 m on the encoders alone turned the heading about 18 degrees, beyond the gate; the first
  // good reading took it back and the heading stays with the compass after.
  CHECK(worst_after < deg_to_rad(2.0));

  // A heading that is wrong by 30 degrees with a small variance (the gate rejects the compass):
  // after compass_reacquire_readings good readings in a row the compass takes it back.
  Eigen::Matrix3d P = Eigen::Matrix3d::Zero();
  P(2, 2) = deg_to_rad(1) * deg_to_rad(1);
  Odometry locked(p, {0.0, 0.0, deg_to_rad(30)}, P);
  locked.update_compass(compass_from_theta(deg_to_rad(30), kPi / 2), 218.0);  // aligns
  locked.reset_pose({0.0, 0.0, deg_to_rad(30)}, P);
  int rejected = 0;
  for (int i = 0; i < 40; ++i) {
    if (locked.update_compass(compass_from_theta(0.0, kPi / 2), 218.0) == CompassStatus::Rejected) {
      ++rejected;
    }
  }
  CHECK(rejected == p.compass_reacquire_readings);
  CHECK(locked.compass_reacquisitions() == 1);
  CHECK(std::abs(locked.pose().theta_rad) < deg_to_rad(1.0));
  // Without a field strength nothing re-acquires: the gate keeps its word.
  Odometry blind(p, {0.0, 0.0, deg_to_rad(30)}, P);
  blind.update_compass(compass_from_theta(deg_to_rad(30), kPi / 2));
  blind.reset_pose({0.0, 0.0, deg_to_rad(30)}, P);
  for (int i = 0; i < 40; ++i) blind.update_compass(compass_from_theta(0.0, kPi / 2));
  CHECK(blind.compass_reacquisitions() == 0);
  CHECK(blind.pose().theta_rad == Approx(deg_to_rad(30)));
}

TEST_CASE("odometry: compass alignment to the start pose", "[odometry]") {
  Odometry odo(OdometryParams{}, {0.0, 0.0, 0.3});
  CHECK_FALSE(odo.compass_aligned());
  CHECK(odo.update_compass(1.2) == CompassStatus::Aligned);
  CHECK(odo.compass_aligned());
  CHECK(odo.north_theta_rad() == Approx(1.5));
  CHECK(odo.pose().theta_rad == Approx(0.3));
  // The same reading again agrees exactly.
  CHECK(odo.update_compass(1.2) == CompassStatus::Fused);
  CHECK(odo.pose().theta_rad == Approx(0.3));
}

TEST_CASE("odometry: fixed north sets theta from the first reading", "[odometry]") {
  OdometryParams p;
  p.compass_alignment = CompassAlignment::FixedNorth;
  p.north_theta_rad = kPi / 2;
  Odometry odo(p, {0.0, 0.0, 0.0});
  CHECK(odo.update_compass(kPi) == CompassStatus::Aligned);  // facing south
  CHECK(odo.pose().theta_rad == Approx(-kPi / 2));
  CHECK(odo.covariance()(2, 2) == Approx(p.compass_sigma_rad * p.compass_sigma_rad));
}

TEST_CASE("odometry: compass innovation wraps around +-pi", "[odometry]") {
  OdometryParams p;
  p.compass_alignment = CompassAlignment::FixedNorth;
  p.north_theta_rad = 0.0;
  Eigen::Matrix3d P = Eigen::Matrix3d::Zero();
  P(2, 2) = deg_to_rad(5) * deg_to_rad(5);
  Odometry odo(p, {0.0, 0.0, kPi - 0.01}, P);
  odo.update_compass(compass_from_theta(kPi - 0.01, 0.0));  // aligns
  // A reading of theta = -pi + 0.01 is 0.02 rad away, not 2 pi - 0.02.
  CHECK(odo.update_compass(compass_from_theta(-kPi + 0.01, 0.0)) == CompassStatus::Fused);
  CHECK(std::abs(odo.pose().theta_rad) > kPi - 0.02);
}

TEST_CASE("odometry: the gate rejects compass outliers", "[odometry]") {
  OdometryParams p;
  Eigen::Matrix3d P = Eigen::Matrix3d::Zero();
  P(2, 2) = deg_to_rad(5) * deg_to_rad(5);
  Odometry odo(p, {}, P);
  odo.update_compass(0.0);                                        // align
  CHECK(odo.update_compass(kPi / 2) == CompassStatus::Rejected);  // 90 deg disturbance
  CHECK(odo.compass_rejections() == 1);
  CHECK(odo.pose().theta_rad == Approx(0.0).margin(1e-12));
  CHECK(odo.update_compass(-deg_to_rad(3)) == CompassStatus::Fused);  // within 3 sigma
  CHECK(odo.pose().theta_rad > 0.0);  // compass heading clockwise -> theta up

  OdometryParams open = p;
  open.compass_gate_sigmas = 0.0;
  Odometry ungated(open);
  ungated.update_compass(0.0);
  CHECK(ungated.update_compass(kPi / 2) == CompassStatus::Fused);

  OdometryParams off = p;
  off.use_compass = false;
  Odometry disabled(off);
  CHECK(disabled.update_compass(1.0) == CompassStatus::Disabled);
}

TEST_CASE("odometry: a compass fix also corrects the position it bent", "[odometry]") {
  // After an uncertain-heading run the x-y estimate is correlated with theta; fixing theta moves
  // the position along that correlation.
  OdometryParams p;
  p.compass_alignment = CompassAlignment::FixedNorth;
  p.north_theta_rad = 0.0;
  p.compass_gate_sigmas = 0.0;
  Eigen::Matrix3d P = Eigen::Matrix3d::Zero();
  P(2, 2) = 0.05;
  Odometry odo(p, {0, 0, 0}, P);
  odo.update_compass(compass_from_theta(0.0, 0.0));  // aligns: theta 0, variance R
  odo.reset_pose({0, 0, 0}, P);
  odo.update_ticks(0, 0, 0);
  odo.update_ticks(kStepNs, 100, 100);  // ~6.7 cm along x with an uncertain heading
  const double y_before = odo.pose().y_m;
  REQUIRE(odo.covariance()(1, 2) > 0.0);
  odo.update_compass(compass_from_theta(0.1, 0.0));  // the compass says theta is 0.1
  CHECK(odo.pose().theta_rad > 0.05);
  CHECK(odo.pose().y_m > y_before);
}

TEST_CASE("odometry: reset_pose", "[odometry]") {
  Odometry odo(no_compass());
  odo.update_ticks(0, 0, 0);
  odo.update_ticks(kStepNs, 30, 30);
  Eigen::Matrix3d P = Eigen::Matrix3d::Identity() * 0.01;
  odo.reset_pose({5.0, -1.0, 4.0}, P);
  CHECK(odo.pose().x_m == 5.0);
  CHECK(odo.pose().theta_rad == Approx(4.0 - 2 * kPi));
  CHECK(odo.covariance() == P);
  // The tick reference survives: the next sample integrates only its own delta.
  odo.update_ticks(2 * kStepNs, 30, 30);
  CHECK(odo.pose().x_m == 5.0);
}

TEST_CASE("odometry rejects bad parameters and covariances", "[odometry][badarg]") {
  auto fails_with = [](void (*edit)(OdometryParams&), const char* text) {
    OdometryParams p;
    edit(p);
    CHECK_THROWS_WITH(p.validate(), Catch::Contains(text));
    CHECK_THROWS_AS(Odometry(p), Error);
  };
  fails_with([](OdometryParams& p) { p.ticks_per_rev = 0; },
             "OdometryParams.ticks_per_rev must be > 0, got 0");
  fails_with([](OdometryParams& p) { p.wheel_diameter_m = -0.1; },
             "OdometryParams.wheel_diameter_m");
  fails_with([](OdometryParams& p) { p.track_width_m = 0.0; }, "OdometryParams.track_width_m");
  fails_with([](OdometryParams& p) { p.max_wheel_speed_mps = 0.0; },
             "OdometryParams.max_wheel_speed_mps");
  fails_with([](OdometryParams& p) { p.jump_margin_m = -1.0; }, "OdometryParams.jump_margin_m");
  fails_with([](OdometryParams& p) { p.wheel_variance_per_m = NAN; },
             "OdometryParams.wheel_variance_per_m");
  fails_with([](OdometryParams& p) { p.compass_sigma_rad = 0.0; },
             "OdometryParams.compass_sigma_rad");
  fails_with([](OdometryParams& p) { p.compass_gate_sigmas = -1.0; },
             "OdometryParams.compass_gate_sigmas");
  fails_with([](OdometryParams& p) { p.compass_field_tolerance = 1.0; },
             "OdometryParams.compass_field_tolerance must be in [0, 1)");
  fails_with([](OdometryParams& p) { p.compass_field_tolerance = NAN; },
             "OdometryParams.compass_field_tolerance");
  fails_with([](OdometryParams& p) { p.compass_field_sample_m = 0.0; },
             "OdometryParams.compass_field_sample_m");
  fails_with([](OdometryParams& p) { p.compass_reacquire_readings = -1; },
             "OdometryParams.compass_reacquire_readings must be >= 0");
  fails_with([](OdometryParams& p) { p.compass_field_smoothing = 0; },
             "OdometryParams.compass_field_smoothing must be in 1..1000, got 0");
  fails_with([](OdometryParams& p) { p.compass_field_window = 0; },
             "OdometryParams.compass_field_window must be in 1..100000, got 0");
  fails_with([](OdometryParams& p) { p.north_theta_rad = INFINITY; },
             "OdometryParams.north_theta_rad");
  CHECK_NOTHROW(OdometryParams{}.validate());

  Eigen::Matrix3d asymmetric = Eigen::Matrix3d::Identity();
  asymmetric(0, 1) = 0.5;
  CHECK_THROWS_WITH(Odometry({}, {}, asymmetric), Catch::Contains("symmetric"));
  Eigen::Matrix3d negative = -Eigen::Matrix3d::Identity();
  CHECK_THROWS_WITH(Odometry({}, {}, negative), Catch::Contains("positive semi-definite"));
  Odometry odo;
  CHECK_THROWS_WITH(odo.reset_pose({NAN, 0.0, 0.0}), Catch::Contains("finite"));
}
