// The `real` profile: names, defaults, the per-robot odometry errors, the sonar's failure modes
// at their stated rates, people who do not give way, and the calibration a simulated robot
// drives with.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>

#include "sim_test_util.hpp"
#include "svnav/drive.hpp"
#include "svnav/error.hpp"
#include "svnav/link.hpp"

using namespace svnav;
using namespace svnav::sim;

namespace {

// Big room: only the wall at x = 0 is within the sonar's 4 m.
World big_room(const std::string& wall) {
  return parse_world(
      "name: big\nroom:\n  polygon_m: [[0, 0], [20, 0], [20, 20], [0, 20]]\n"
      "  wall: " +
          wall + "\n  floor: carpet\nstart: {x_m: 1.0, y_m: 10.0, yaw_deg: 180}\n",
      "big room");
}

/// The real profile with every random sonar effect off except those a test turns on.
SimParams quiet_real() {
  SimParams p = test::noiseless();
  p.realism = Realism::kReal;
  p.real.sonar_dropout_probability = 0.0;
  p.real.sonar_false_short_probability = 0.0;
  p.real.sonar_crosstalk_probability = 0.0;
  return p;
}

}  // namespace

TEST_CASE("realism: names, the default profile and bad values", "[realism]") {
  CHECK(std::string(to_string(Realism::kReal)) == "real");
  CHECK(std::string(to_string(Realism::kIdeal)) == "ideal");
  CHECK(parse_realism("real") == Realism::kReal);
  CHECK(parse_realism("ideal") == Realism::kIdeal);
  CHECK_THROWS_WITH(parse_realism("Real"), Catch::Contains("expected 'real' or 'ideal'"));
  CHECK(SimParams{}.realism == Realism::kReal);
  SimParams p;
  p.real.turn_slip = 0.5;
  CHECK_THROWS_WITH(p.validate(), Catch::Contains("RealismParams.turn_slip"));
}

TEST_CASE("realism: each robot's encoder wheels differ from the nominal ones by 1-2 %",
          "[realism][encoders]") {
  const World w = test::square_room(10.0, "", "{x_m: 1.0, y_m: 5.0, yaw_deg: 0}");
  SimParams ideal;
  ideal.realism = Realism::kIdeal;
  const Simulator exact(w, ideal);
  CHECK(exact.encoder_truth().wheel_diameter_m[0] == ideal.encoders.wheel_diameter_m);
  CHECK(exact.encoder_truth().track_m == ideal.encoders.track_m);
  CHECK(exact.encoder_truth().turn_slip == 0.0);

  double previous = 0.0;
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    SimParams p;
    p.seed = seed;
    const Simulator sim(w, p);
    const EncoderTruth& t = sim.encoder_truth();
    INFO("seed " << seed);
    for (double d : t.wheel_diameter_m) {
      const double rel = std::abs(d / p.encoders.wheel_diameter_m - 1.0);
      CHECK(rel >= 0.01 - 1e-12);
      CHECK(rel <= 0.02 + 1e-12);
    }
    const double track_rel = std::abs(t.track_m / p.encoders.track_m - 1.0);
    CHECK(track_rel >= 0.01 - 1e-12);
    CHECK(track_rel <= 0.02 + 1e-12);
    CHECK(t.turn_slip > 0.0);
    CHECK(t.wheel_diameter_m[0] != previous);  // another robot per seed
    previous = t.wheel_diameter_m[0];
    CHECK(Simulator(w, p).encoder_truth().wheel_diameter_m[1] == t.wheel_diameter_m[1]);
  }
}

TEST_CASE("realism: odometry from the nominal wheels is off by the drawn errors",
          "[realism][encoders]") {
  const World w = test::square_room(10.0, "", "{x_m: 2.0, y_m: 5.0, yaw_deg: 0}");
  SimParams p = quiet_real();
  p.seed = 3;
  Simulator sim(w, p);
  const EncoderParams& e = p.encoders;
  const EncoderTruth& t = sim.encoder_truth();
  // Straight: the ticks over-count where the true wheel is smaller than the nominal one.
  sim.set_motor_inputs({255, false}, {255, false});
  sim.advance(10'000'000'000);
  const double d = sim.distance_travelled_m();
  for (int s = 0; s < 2; ++s) {
    const double odo = sim.encoders().ticks[s] / 400.0 * kPi * e.wheel_diameter_m;
    CHECK(odo / d == Approx(e.wheel_diameter_m / t.wheel_diameter_m[s]).epsilon(0.001));
  }
  // On the spot: the heading from the nominal track misses the true turn by the scrub and the
  // track error, several percent.
  sim.set_motor_inputs({0, false}, {0, false});
  sim.advance(1'000'000'000);
  const int64_t l0 = sim.encoders().ticks[0], r0 = sim.encoders().ticks[1];
  const double th0 = sim.true_pose().theta_rad;
  sim.set_motor_inputs({200, true}, {200, false});
  sim.advance(3'000'000'000);
  sim.set_motor_inputs({0, false}, {0, false});
  sim.advance(1'000'000'000);
  const double per_tick = kPi * e.wheel_diameter_m / 400.0;
  const double dl = (sim.encoders().ticks[0] - l0) * per_tick;
  const double dr = (sim.encoders().ticks[1] - r0) * per_tick;
  const double odo_turn = (dr - dl) / e.track_m;
  const double true_turn = wrap_angle(sim.true_pose().theta_rad - th0);
  REQUIRE(true_turn > 0.5);
  const double expected =
      (1.0 - t.turn_slip) * t.track_m / e.track_m *
      (e.wheel_diameter_m * 2.0 / (t.wheel_diameter_m[0] + t.wheel_diameter_m[1]));
  INFO("odometry turn " << odo_turn << " rad, true " << true_turn << " rad");
  CHECK(odo_turn / true_turn == Approx(expected).epsilon(0.01));
  CHECK(std::abs(odo_turn / true_turn - 1.0) > 0.01);
}

TEST_CASE("realism: smooth walls give no echo at 30 degrees, rough ones still do",
          "[realism][sonar]") {
  // 30 deg off the normal: cone edge incidence 22.5 deg, above the 20 deg smooth limit.
  for (const char* wall : {"plain_white", "plaster", "wood"}) {
    INFO(wall);
    Simulator ideal(big_room(wall), test::noiseless());
    CHECK(test::centre_sonar_at(ideal, 1.0, 30.0).echo);
    Simulator real(big_room(wall), quiet_real());
    CHECK_FALSE(test::centre_sonar_at(real, 1.0, 30.0).echo);
    CHECK(test::centre_sonar_at(real, 1.0, 25.0).echo);  // cone edge at 17.5 deg
    CHECK(test::centre_sonar_at(real, 1.0, 0.0).echo);
  }
  Simulator brick(big_room("brick"), quiet_real());
  CHECK(test::centre_sonar_at(brick, 1.0, 30.0).echo);
  CHECK(test::centre_sonar_at(brick, 1.0, 45.0).echo);
}

TEST_CASE("realism: dropouts, false short readings and crosstalk at their stated rates",
          "[realism][sonar]") {
  SimParams p = test::noiseless();
  p.realism = Realism::kReal;
  p.real.sonar_dropout_probability = 0.05;
  p.real.sonar_false_short_probability = 0.02;
  p.real.sonar_crosstalk_probability = 0.0;
  Simulator sim(big_room("plaster"), p);
  test::centre_sonar_at(sim, 1.5, 0.0);
  const int n = 20000;
  int none = 0, short_reads = 0, right = 0;
  for (int i = 0; i < n; ++i) {
    const SonarReading s = sim.sonar(1);
    if (!s.echo)
      ++none;
    else if (s.range_m < 0.5 + 1e-9)
      ++short_reads;
    else if (std::abs(s.range_m - 1.5) < 1e-6)
      ++right;
  }
  CHECK(none + short_reads + right == n);
  // A false short reading replaces a dropout too (it is independent of it).
  CHECK(none / double(n) == Approx(0.05 * 0.98).margin(0.006));
  CHECK(short_reads / double(n) == Approx(0.02).margin(0.004));
  for (int k = 0; k < 100; ++k) {
    const SonarReading s = sim.sonar(1);
    if (s.echo) CHECK(s.range_m >= p.sonar.min_range_m);
  }

  // Crosstalk: the left sensor (looking 30 deg off the wall, beyond its cone: no echo of its
  // own from this smooth wall) hears the centre sensor's echo.
  p.real.sonar_dropout_probability = 0.0;
  p.real.sonar_false_short_probability = 0.0;
  p.real.sonar_crosstalk_probability = 0.03;
  Simulator cross(big_room("plaster"), p);
  test::centre_sonar_at(cross, 1.5, 0.0);
  int heard = 0;
  for (int i = 0; i < n; ++i) heard += cross.sonar(0).echo;
  CHECK(heard / double(n) == Approx(0.03).margin(0.005));
}

TEST_CASE("people who do not give way walk into a stopped rover; it is not its collision",
          "[realism][people]") {
  const auto world = [](bool yield) {
    return test::square_room(
        6.0,
        std::string("people:\n  - {name: p, path_m: [[1.0, 1.0], [5.0, 1.0]], speed_mps: 0.5, "
                    "pause_s: 0, loop: false, yield: ") +
            (yield ? "true" : "false") + "}\n",
        "{x_m: 3.0, y_m: 3.0, yaw_deg: 0}");
  };
  const World w = world(false);
  CHECK_FALSE(w.people[0].yield);
  CHECK(parse_world(world_to_yaml(w)).people[0].yield == false);
  CHECK(world(true).people[0].yield);

  Simulator sim(w, test::noiseless());
  sim.teleport({3.0, 1.0, kPi / 2});  // standing across the person's path
  sim.advance(6'000'000'000);
  const double fx = sim.people()[0].position_m.x();
  // It stops touching the rover (legs 0.16 + 0.065 m ahead of its centre at most).
  CHECK(fx < 3.0 - 0.5 * sim.params().rover.width_m);
  CHECK(fx > 3.0 - 0.5 * sim.params().rover.width_m - 0.3);
  CHECK(sim.person_contacts() == 1);
  CHECK(sim.collisions() == 0);
  // The rover pushing against the person who presses on it is still not its collision...
  sim.set_motor_inputs({200, true}, {200, false});  // turning on the spot into the person
  sim.advance(500'000'000);
  CHECK(sim.collisions() == 0);
  // ...but driving into a person who stands still (not pressing on it) is.
  sim.set_motor_inputs({0, false}, {0, false});
  const World standing =
      test::square_room(6.0, "people:\n  - {name: s, path_m: [[3.0, 1.5]], yield: false}\n",
                        "{x_m: 3.0, y_m: 0.5, yaw_deg: 90}");
  Simulator s2(standing, test::noiseless());
  s2.set_motor_inputs({255, false}, {255, false});
  s2.advance(5'000'000'000);
  CHECK(s2.collisions() == 1);
  CHECK(s2.person_contacts() == 0);

  // A person who yields stops short and never touches the rover.
  Simulator polite(world(true), test::noiseless());
  polite.teleport({3.0, 1.0, kPi / 2});
  polite.advance(6'000'000'000);
  CHECK(polite.person_contacts() == 0);
  CHECK(polite.people()[0].position_m.x() < fx - 0.2);
}

TEST_CASE("calibrated rig: the ideal profile keeps the truth, the real one calibrates and caches",
          "[realism][calibration]") {
  SimParams ideal;
  ideal.realism = Realism::kIdeal;
  const SimCalibration exact = calibrate_sim_rig(ideal, {});
  CHECK_FALSE(exact.calibrated);
  CHECK(cv::norm(exact.rig.P1, exact.truth.P1) == 0.0);
  CHECK(exact.error.epipolar_rms_px < 1e-9);

  SimParams p;  // real profile: the robot's own distorted, misaligned, noisy pair
  CHECK_FALSE(effective_camera(p).ideal());
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / "svnav_test_calibrated_rig";
  std::filesystem::remove_all(dir);
  SimCalibrationParams session;
  session.pairs = 12;
  const SimCalibration c = calibrate_sim_rig(p, dir, session);
  INFO("rms " << c.rms_px << " px, pairs " << c.pairs_used << ", focal " << c.error.focal_rel
              << ", baseline " << c.error.baseline_rel << ", epipolar " << c.error.epipolar_rms_px
              << " px, depth at 0.3 m " << c.error.depth_rms_rel_0_3m << ", at 1 m "
              << c.error.depth_rms_rel_1m);
  CHECK(c.calibrated);
  CHECK_FALSE(c.from_cache);
  CHECK(c.pairs_used >= 10);
  CHECK(std::filesystem::exists(c.file));
  // Not the truth, but close to it.
  CHECK(c.error.baseline_rel > 0.0);
  CHECK(c.error.epipolar_rms_px < 0.3);
  CHECK(c.error.depth_rms_rel_0_3m < 0.01);
  CHECK(c.error.depth_rms_rel_1m < 0.02);
  // The truth measured against itself has no error (the measure can tell).
  CHECK(calibration_error(c.truth, c.truth).depth_rms_rel_0_3m < 1e-5);

  const SimCalibration again = calibrate_sim_rig(p, dir, session);
  CHECK(again.from_cache);
  CHECK(cv::norm(again.rig.P1, c.rig.P1) < 1e-9);
  CHECK(again.rig.T_robot_cam.isApprox(c.rig.T_robot_cam, 1e-9));
  // Another robot (seed), another camera, another cache entry.
  p.seed = 2;
  CHECK(calibrate_sim_rig(p, dir, session).key != c.key);
  std::filesystem::remove_all(dir);
}

namespace {

/// Distance the rover has travelled at the frame after its first FORWARD decision, driving the
/// office world for 2 s with `latency` (svnav-drive's composition: boards, link, camera,
/// session, loop in simulated time).
double moved_one_frame_after_forward(DecisionLatency latency, int64_t* applied_latency_ns) {
  SimParams p;
  p.realism = Realism::kIdeal;  // a plain camera: the first decisions are FORWARD at once
  Simulator sim(resolve_world("office"), p);
  SimulatedBoards robot(sim);
  RobotLink link(robot.ports());
  SimStereoSourceParams cp;
  cp.advance_time = false;
  SimStereoSource camera(sim, cp);
  SimulatedDriveClock clock([&] { return robot.time_ns(); },
                            [&](int64_t t) { robot.advance_to(t); });
  DriveSessionParams sp;
  sp.initial_pose = sim.true_pose();
  DriveSession session(sim.rig(), &link, nullptr, sp);
  DriveLoopParams lp;
  lp.duration_ns = 2'000'000'000;
  lp.latency = latency;
  DriveLoop loop(session, camera, clock, &link, lp);
  int64_t forward_sequence = -1;
  double moved = -1.0;
  loop.run(nullptr, [&](const FrameResult& r, const StereoFrame&) {
    if (forward_sequence < 0 && r.decision.action == Action::Forward) forward_sequence = r.sequence;
    if (forward_sequence >= 0 && r.sequence == forward_sequence + 1)
      moved = sim.distance_travelled_m();
  });
  *applied_latency_ns = loop.last_latency_ns();
  return moved;
}

}  // namespace

TEST_CASE("drive loop: the decision on a frame reaches the rover a frame period later",
          "[realism][latency]") {
  CHECK(parse_decision_latency("measured") == DecisionLatency::kMeasured);
  CHECK_THROWS_WITH(parse_decision_latency("soon"), Catch::Contains("none, fixed or measured"));
  CHECK(DriveLoopParams{}.latency == DecisionLatency::kFixed);
  int64_t none_ns = -1, fixed_ns = -1;
  const double moved_none = moved_one_frame_after_forward(DecisionLatency::kNone, &none_ns);
  const double moved_fixed = moved_one_frame_after_forward(DecisionLatency::kFixed, &fixed_ns);
  INFO("moved " << moved_none << " m without latency, " << moved_fixed << " m with");
  CHECK(none_ns == 0);
  CHECK(fixed_ns == 100'000'000);  // one frame period at 10 Hz
  // Without latency the FORWARD went out at once and the rover rolled for a frame period; with
  // it the command reaches the boards only as the next frame is taken.
  CHECK(moved_none > 0.005);
  CHECK(moved_fixed >= 0.0);
  CHECK(moved_fixed < 0.001);
}
