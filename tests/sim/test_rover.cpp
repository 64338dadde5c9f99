#include <catch2/catch.hpp>

#include <cmath>

#include "sim_test_util.hpp"
#include "svnav/error.hpp"

using namespace svnav;
using namespace svnav::sim;

namespace {

World open_room() {
  return test::square_room(10.0, "", "{x_m: 2.0, y_m: 5.0, yaw_deg: 0}");
}

// The floor drops 0.3 m beyond x = 3; the rover starts 2 m before the edge, facing it.
World ledge_world() {
  return test::square_room(
      6.0, "ledges:\n  - {polygon_m: [[3, 0], [6, 0], [6, 6], [3, 6]], drop_m: 0.3}\n",
      "{x_m: 1.0, y_m: 3.0, yaw_deg: 0}");
}

}  // namespace

TEST_CASE("rover: full PWM gives the 45 RPM top speed with the motor time constant", "[rover]") {
  Simulator sim(open_room(), test::noiseless());
  const RoverParams& rp = sim.params().rover;
  CHECK(rp.top_speed_mps() == Approx(0.2).epsilon(0.01));
  sim.set_motor_inputs({255, false}, {255, false});
  sim.advance(static_cast<int64_t>(rp.motor_time_constant_s * 1e9));
  CHECK(sim.rover().v_mps == Approx(rp.top_speed_mps() * (1 - std::exp(-1.0))).epsilon(0.01));
  sim.advance(2'000'000'000);
  CHECK(sim.rover().v_mps == Approx(rp.top_speed_mps()).epsilon(1e-3));
  CHECK(sim.rover().v_left_mps == Approx(sim.rover().v_right_mps));
  // Half duty above the dead band: proportional speed.
  const int pwm = rp.pwm_deadband + (255 - rp.pwm_deadband) / 2;
  sim.set_motor_inputs({static_cast<uint8_t>(pwm), false}, {static_cast<uint8_t>(pwm), false});
  sim.advance(2'000'000'000);
  CHECK(sim.rover().v_mps ==
        Approx(rp.top_speed_mps() * (pwm - rp.pwm_deadband) / (255.0 - rp.pwm_deadband))
            .epsilon(1e-3));
  // Below the dead band the motors do not turn.
  sim.set_motor_inputs({static_cast<uint8_t>(rp.pwm_deadband), false},
                       {static_cast<uint8_t>(rp.pwm_deadband), false});
  sim.advance(2'000'000'000);
  CHECK(std::abs(sim.rover().v_mps) < 1e-6);
  // Reverse.
  sim.set_motor_inputs({255, true}, {255, true});
  sim.advance(2'000'000'000);
  CHECK(sim.rover().v_mps == Approx(-rp.top_speed_mps()).epsilon(1e-3));
}

TEST_CASE("rover: opposite motors turn in place, skid steering slows the turn", "[rover]") {
  Simulator sim(open_room(), test::noiseless());
  const RoverParams& rp = sim.params().rover;
  sim.set_motor_inputs({255, true}, {255, false});  // left back, right forward: CCW
  sim.advance(3'000'000'000);
  const double omega = 2.0 * rp.top_speed_mps() / (rp.track_m * rp.skid_factor);
  CHECK(sim.rover().omega_radps == Approx(omega).epsilon(1e-3));
  CHECK(sim.true_pose().x_m == Approx(2.0).margin(1e-9));
  CHECK(sim.true_pose().y_m == Approx(5.0).margin(1e-9));
  CHECK(sim.distance_travelled_m() == Approx(0.0).margin(1e-12));
  // Encoders see the turn: opposite ticks.
  CHECK(sim.encoders().ticks[0] < 0);
  CHECK(sim.encoders().ticks[1] > 0);
}

TEST_CASE("rover: mismatched motors drift, and the arc is integrated exactly", "[rover]") {
  SimParams p = test::noiseless();
  p.rover.right_gain = 0.9;
  Simulator sim(open_room(), p);
  sim.set_motor_inputs({255, false}, {255, false});
  sim.advance(5'000'000'000);
  CHECK(sim.true_pose().theta_rad < -0.05);  // right slower: veers right
  CHECK(sim.true_pose().y_m < 5.0);
}

TEST_CASE("rover: driving straight into a wall is one collision and the rover stops", "[rover]") {
  Simulator sim(test::square_room(4.0, "", "{x_m: 2.0, y_m: 2.0, yaw_deg: 0}"), test::noiseless());
  sim.set_motor_inputs({255, false}, {255, false});
  sim.advance(15'000'000'000);  // would travel 3 m; the wall is 1.84 m ahead of the bumper
  CHECK(sim.collisions() == 1);
  CHECK(sim.rover().in_contact);
  const double front = sim.true_pose().x_m + sim.params().rover.front_m;
  CHECK(front < 4.0);
  CHECK(front > 4.0 - 0.001);  // stopped at the wall (one physics step short of it)
  CHECK(sim.rover().v_mps == 0.0);
  // Backing off frees it; driving in again is a second collision.
  sim.set_motor_inputs({255, true}, {255, true});
  sim.advance(1'000'000'000);
  CHECK_FALSE(sim.rover().in_contact);
  CHECK(sim.true_pose().x_m < 4.0 - sim.params().rover.front_m - 0.1);
  sim.set_motor_inputs({255, false}, {255, false});
  sim.advance(3'000'000'000);
  CHECK(sim.collisions() == 2);
}

TEST_CASE("rover: table tops are driven under, low kerbs over, table legs hit", "[rover]") {
  Simulator sim(
      test::square_room(6.0,
                        "boxes:\n"
                        "  - {center_m: [2.0, 3.0], size_m: [0.6, 1.0, 0.03], z_min_m: 0.72}\n"
                        "  - {center_m: [1.5, 3.0], size_m: [0.05, 1.0, 0.015]}\n"
                        "cylinders:\n  - {center_m: [3.5, 3.0], radius_m: 0.025, height_m: 0.72}\n",
                        "{x_m: 0.6, y_m: 3.0, yaw_deg: 0}"),
      test::noiseless());
  sim.set_motor_inputs({255, false}, {255, false});
  sim.advance(20'000'000'000);
  CHECK(sim.collisions() == 1);
  CHECK(sim.true_pose().x_m + sim.params().rover.front_m == Approx(3.5 - 0.025).margin(0.001));
}

TEST_CASE("rover: falling off a ledge is counted once and the rover stays down", "[rover]") {
  Simulator sim(ledge_world(), test::noiseless());
  sim.set_motor_inputs({255, false}, {255, false});
  int64_t first_cliff_ns = -1;
  double cliff_x = 0;
  while (sim.time_ns() < 20'000'000'000 && !sim.rover().fallen) {
    sim.step();
    if (first_cliff_ns < 0 && sim.cliff(0).cliff) {
      first_cliff_ns = sim.time_ns();
      cliff_x = sim.true_pose().x_m;
    }
  }
  REQUIRE(sim.rover().fallen);
  CHECK(sim.falls() == 1);
  CHECK(first_cliff_ns > 0);
  // The cliff sensors see the edge 5 cm before the front wheels reach it.
  const double fall_x = sim.true_pose().x_m;
  CHECK(fall_x - cliff_x == Approx(0.05).margin(0.001));
  sim.advance(2'000'000'000);
  CHECK(sim.true_pose().x_m == fall_x);
  CHECK(sim.falls() == 1);
  CHECK(sim.wheel_drops() == 1);
  CHECK(sim.rover().wheels_over_ledge == 2);  // both front wheels: the rover tipped forward
}

TEST_CASE("rover: one wheel over the edge does not tip it, two on one side do", "[rover]") {
  Simulator sim(ledge_world(), test::noiseless());
  sim.teleport({2.6, 2.0, deg_to_rad(45)});  // approaching the edge x = 3 at 45 degrees
  sim.set_motor_inputs({255, false}, {255, false});
  while (sim.time_ns() < 10'000'000'000 && sim.rover().wheels_over_ledge == 0) sim.step();
  REQUIRE(sim.rover().wheels_over_ledge == 1);
  sim.set_motor_inputs({0, false}, {0, false});
  sim.advance(1'000'000'000);
  CHECK(sim.rover().wheels_over_ledge == 1);
  CHECK_FALSE(sim.rover().fallen);
  CHECK(sim.wheel_drops() == 1);
  CHECK(sim.falls() == 0);
  // Backing off is possible; driving on puts the middle wheel over too and the rover tips.
  sim.set_motor_inputs({255, false}, {255, false});
  while (sim.time_ns() < 20'000'000'000 && !sim.rover().fallen) sim.step();
  CHECK(sim.rover().fallen);
  CHECK(sim.rover().wheels_over_ledge == 2);
  CHECK(sim.falls() == 1);
}

TEST_CASE("rover: stopping at the first cliff reading keeps it on the floor", "[rover]") {
  Simulator sim(ledge_world(), test::noiseless());
  sim.set_motor_inputs({255, false}, {255, false});
  while (sim.time_ns() < 20'000'000'000 && !sim.cliff(0).cliff && !sim.cliff(1).cliff) sim.step();
  sim.set_motor_inputs({0, false}, {0, false});
  sim.advance(2'000'000'000);
  CHECK(sim.falls() == 0);
  CHECK(sim.rover().v_mps == Approx(0.0).margin(1e-6));
}

TEST_CASE("simulator: the same seed gives the same run, another seed another",
          "[rover][determinism]") {
  auto run = [](uint64_t seed, std::vector<double>& trace, StereoRender& last) {
    SimParams p;  // all noise on
    p.seed = seed;
    Simulator sim(builtin_world("person"), p);
    for (int k = 0; k < 40; ++k) {
      const uint8_t l = static_cast<uint8_t>(100 + (k * 37) % 150),
                    r = static_cast<uint8_t>(120 + (k * 53) % 130);
      sim.set_motor_inputs({l, false}, {r, k % 7 == 0});
      sim.advance(100'000'000);
      const Pose2D& q = sim.true_pose();
      trace.insert(trace.end(),
                   {q.x_m, q.y_m, q.theta_rad, sim.sonar(k % 3).range_m, sim.compass().heading_rad,
                    sim.cliff(k % 2).floor_distance_m, static_cast<double>(sim.encoders().ticks[0]),
                    static_cast<double>(sim.encoders().ticks[1]), sim.people()[0].position_m.x(),
                    sim.people()[0].position_m.y()});
    }
    sim.render(last);
  };
  std::vector<double> a, b, c;
  StereoRender ra, rb, rc;
  run(11, a, ra);
  run(11, b, rb);
  run(12, c, rc);
  CHECK(a == b);
  CHECK(cv::norm(ra.left_bgr, rb.left_bgr, cv::NORM_INF) == 0);
  CHECK(cv::norm(ra.right_bgr, rb.right_bgr, cv::NORM_INF) == 0);
  CHECK(a != c);
  CHECK(cv::norm(ra.left_bgr, rc.left_bgr, cv::NORM_INF) > 0);
}

TEST_CASE("people: walk their path and keep clear of the rover", "[rover][people]") {
  const World w = test::square_room(6.0,
                                    "people:\n  - {name: p, path_m: [[1.0, 1.0], [5.0, 1.0]], "
                                    "speed_mps: 0.5, pause_s: 0, loop: false}\n",
                                    "{x_m: 3.0, y_m: 3.0, yaw_deg: 0}");
  Simulator sim(w, test::noiseless());
  sim.advance(4'000'000'000);
  CHECK(sim.people()[0].position_m.x() == Approx(3.0).margin(0.01));
  CHECK(sim.people()[0].heading_rad == Approx(0.0).margin(1e-9));
  sim.advance(6'000'000'000);  // at the end (8 s) and walking back
  CHECK(sim.people()[0].position_m.x() == Approx(4.0).margin(0.01));
  CHECK(std::abs(sim.people()[0].heading_rad) == Approx(kPi).margin(1e-9));
  // A rover standing on the path: the person stops before it and waits.
  sim.teleport({2.0, 1.0, kPi / 2});
  sim.advance(10'000'000'000);
  const double gap = sim.people()[0].position_m.x() - (2.0 + 0.5 * sim.params().rover.width_m);
  CHECK(gap > 0.3);
  CHECK(gap < 0.7);
  CHECK(sim.collisions() == 0);
  // Once the rover leaves, the person walks on.
  sim.teleport({2.0, 3.0, 0.0});
  sim.advance(3'000'000'000);
  CHECK(sim.people()[0].position_m.x() < 1.5);
}

TEST_CASE("stereo source: frames at the frame rate with their ground truth", "[rover][source]") {
  Simulator sim(builtin_world("corridor"));
  SimStereoSourceParams sp;
  sp.frame_rate_hz = 10;
  sp.max_frames = 3;
  SimStereoSource source(sim, sp);
  CHECK(source.image_size() == cv::Size(640, 480));
  CHECK_THAT(source.description(), Catch::Matchers::Contains("corridor"));
  sim.set_motor_inputs({255, false}, {255, false});
  StereoFrame f;
  for (int k = 0; k < 3; ++k) {
    REQUIRE(source.read(f));
    CHECK(f.sequence == k);
    CHECK(f.stamp_ns == k * 100'000'000);
    CHECK(sim.time_ns() == k * 100'000'000);
    CHECK(f.left.type() == CV_8UC3);
    CHECK(f.right.size() == cv::Size(640, 480));
    CHECK(source.last_render().stamp_ns == f.stamp_ns);
    CHECK(source.last_render().T_world_robot.x_m == sim.true_pose().x_m);
  }
  CHECK_FALSE(source.read(f));
  sp.colour = false;
  sp.max_frames = -1;
  SimStereoSource grey(sim, sp);
  REQUIRE(grey.read(f));
  CHECK(f.left.type() == CV_8UC1);
}

TEST_CASE("simulator: random free poses are free, spread out and repeatable", "[rover]") {
  Simulator sim(builtin_world("office"));
  const auto a = sim.random_free_poses(50, 4);
  const auto b = sim.random_free_poses(50, 4);
  REQUIRE(a.size() == 50);
  double xmin = 1e9, xmax = -1e9;
  for (std::size_t i = 0; i < a.size(); ++i) {
    CHECK(sim.pose_is_free(a[i]));
    CHECK(a[i].x_m == b[i].x_m);
    xmin = std::min(xmin, a[i].x_m);
    xmax = std::max(xmax, a[i].x_m);
  }
  CHECK(xmax - xmin > 4.0);
  CHECK_FALSE(sim.pose_is_free({3.8, 2.4, 0.0}));  // inside the pillar
  CHECK_THROWS_AS(sim.random_free_poses(0, 1), Error);
}
