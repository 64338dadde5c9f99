#include <catch2/catch.hpp>

#include <cmath>
#include <string>
#include <vector>

#include "svnav/error.hpp"
#include "svnav/geometry.hpp"
#include "svnav/navigation.hpp"

using namespace svnav;

namespace {

constexpr int64_t kFrameNs = 50'000'000;  // 20 Hz

Blob blob(ImageSide side, int area_px = 2000, double depth_m = 0.30) {
  Blob b;
  b.side = side;
  b.area_px = area_px;
  b.filled_area_px = area_px;
  b.median_depth_m = depth_m;
  b.centre_px = {side == ImageSide::Left ? 160.0 : 480.0, 240.0};
  return b;
}

const std::vector<Blob> kNone;
const std::vector<Blob> kLeft{blob(ImageSide::Left)};
const std::vector<Blob> kRight{blob(ImageSide::Right)};
const std::vector<Blob> kBoth{blob(ImageSide::Left, 3000), blob(ImageSide::Right, 1000)};

// Drives a policy frame by frame with a simulated clock and heading.
struct Driver {
  NavigationPolicy policy;
  SensorSnapshot s;
  ViewCoverage view;  // both halves fully confident unless a test says otherwise
  explicit Driver(const NavigationParams& p = {}) : policy(p) {}
  Decision step(const std::vector<Blob>& blobs) {
    s.stamp_ns += kFrameNs;
    const Decision d = policy.decide(blobs, s, view);
    s.estop_event = false;
    return d;
  }
  // Runs clear frames until the policy drives forward; returns the number of frames it took.
  int start_forward() {
    for (int i = 1; i <= 20; ++i) {
      if (step(kNone).action == Action::Forward) return i;
    }
    return -1;
  }
};

double deg(double d) {
  return deg_to_rad(d);
}

}  // namespace

TEST_CASE("navigation: the paper's vision rule", "[navigation]") {
  VisionVerdict v = NavigationPolicy::vision_rule(kNone);
  CHECK(v.action == VisionAction::Forward);
  CHECK(v.nearest_blob == -1);
  CHECK(NavigationPolicy::vision_rule(kLeft).action == VisionAction::TurnRight);
  CHECK(NavigationPolicy::vision_rule(kRight).action == VisionAction::TurnLeft);
  const std::vector<Blob> three{blob(ImageSide::Left, 500, 0.35), blob(ImageSide::Right, 800, 0.25),
                                blob(ImageSide::Left, 700, 0.31)};
  v = NavigationPolicy::vision_rule(three);
  CHECK(v.action == VisionAction::Turn90);
  CHECK(v.left_blobs == 2);
  CHECK(v.right_blobs == 1);
  CHECK(v.left_area_px == 1200);
  CHECK(v.right_area_px == 800);
  CHECK(v.nearest_blob == 1);
  CHECK(v.nearest_depth_m == Approx(0.25));
  const std::vector<Blob> two_left{blob(ImageSide::Left), blob(ImageSide::Left)};
  CHECK(NavigationPolicy::vision_rule(two_left).action == VisionAction::TurnRight);
}

TEST_CASE("navigation: starts stopped, drives forward once the path is confirmed clear",
          "[navigation]") {
  NavigationParams p;
  p.clear_frames = 3;
  Driver drv(p);
  drv.s.heading_rad = 0.7;
  Decision d = drv.step(kNone);
  CHECK(d.action == Action::Stop);
  CHECK(d.reason == Reason::Startup);
  d = drv.step(kNone);
  CHECK(d.action == Action::Stop);
  CHECK(d.continuing);
  d = drv.step(kNone);
  CHECK(d.action == Action::Forward);
  CHECK(d.reason == Reason::PathClear);
  CHECK_FALSE(d.continuing);
  CHECK(d.target_heading_rad == Approx(0.7));
  // Forward holds the heading latched when it started, not the current one.
  drv.s.heading_rad = 0.75;
  d = drv.step(kNone);
  CHECK(d.action == Action::Forward);
  CHECK(d.continuing);
  CHECK(d.target_heading_rad == Approx(0.7));
  CHECK(d.turn_angle_rad == 0.0);
}

TEST_CASE("navigation: blob left -> turn right, blob right -> turn left", "[navigation]") {
  NavigationParams p;
  p.confirm_frames = 1;
  for (const bool left : {true, false}) {
    Driver drv(p);
    drv.s.heading_rad = 1.0;
    REQUIRE(drv.start_forward() > 0);
    const Decision d = drv.step(left ? kLeft : kRight);
    CHECK(d.action == (left ? Action::TurnRight : Action::TurnLeft));
    CHECK(d.reason == (left ? Reason::BlobLeft : Reason::BlobRight));
    CHECK(d.turn_angle_rad == Approx(left ? -deg(20) : deg(20)));
    CHECK(d.target_heading_rad == Approx(1.0 + d.turn_angle_rad));
    CHECK(d.vision.action == (left ? VisionAction::TurnRight : VisionAction::TurnLeft));
    CHECK(d.sensor == Sensor::None);
  }
}

TEST_CASE("navigation: one noisy frame does not interrupt forward driving", "[navigation]") {
  NavigationParams p;
  p.confirm_frames = 2;
  Driver drv(p);
  REQUIRE(drv.start_forward() > 0);
  Decision d = drv.step(kLeft);
  CHECK(d.action == Action::Forward);
  CHECK(d.reason == Reason::ObstacleUnconfirmed);
  CHECK(d.vision.action == VisionAction::TurnRight);  // the raw verdict is still reported
  d = drv.step(kNone);
  CHECK(d.action == Action::Forward);
  CHECK(d.reason == Reason::PathClear);
  d = drv.step(kLeft);
  CHECK(d.action == Action::Forward);
  d = drv.step(kLeft);  // second consecutive frame: confirmed
  CHECK(d.action == Action::TurnRight);
  CHECK(d.reason == Reason::BlobLeft);
}

TEST_CASE("navigation: a turn is committed until its target heading is reached", "[navigation]") {
  NavigationParams p;
  p.confirm_frames = 1;
  p.clear_frames = 2;
  Driver drv(p);
  drv.s.heading_rad = 0.0;
  REQUIRE(drv.start_forward() > 0);
  Decision d = drv.step(kLeft);
  REQUIRE(d.action == Action::TurnRight);
  const double target = d.target_heading_rad;
  CHECK(target == Approx(-deg(20)));
  // Mid-turn the blob jumps to the right half (noise): the turn does not reverse.
  drv.s.heading_rad = -deg(8);
  d = drv.step(kRight);
  CHECK(d.action == Action::TurnRight);
  CHECK(d.continuing);
  CHECK(d.target_heading_rad == Approx(target));
  drv.s.heading_rad = -deg(12);
  CHECK(drv.step(kNone).action == Action::TurnRight);
  // Within the 5 degree tolerance: done; clear for 2 frames already -> forward at this heading.
  drv.s.heading_rad = -deg(16);
  d = drv.step(kNone);
  CHECK(d.action == Action::Forward);
  CHECK(d.reason == Reason::PathClear);
  CHECK(d.target_heading_rad == Approx(-deg(16)));
}

TEST_CASE("navigation: after a turn, an unconfirmed clear view waits stopped", "[navigation]") {
  NavigationParams p;
  p.confirm_frames = 1;
  p.clear_frames = 3;
  Driver drv(p);
  REQUIRE(drv.start_forward() > 0);
  REQUIRE(drv.step(kRight).action == Action::TurnLeft);
  drv.s.heading_rad = deg(20);  // reached while the blob is still in view
  drv.step(kRight);             // -> another step (still blocked)
  drv.s.heading_rad = deg(40);
  Decision d = drv.step(kNone);  // reached; clear for only 1 frame
  CHECK(d.action == Action::Stop);
  CHECK(d.reason == Reason::ClearUnconfirmed);
  d = drv.step(kNone);
  CHECK(d.action == Action::Stop);
  CHECK(d.continuing);
  d = drv.step(kNone);
  CHECK(d.action == Action::Forward);
  CHECK(d.target_heading_rad == Approx(deg(40)));
}

TEST_CASE("navigation: keeps the turn direction while the obstacle stays in view", "[navigation]") {
  for (const bool keep : {true, false}) {
    NavigationParams p;
    p.confirm_frames = 1;
    p.keep_turn_direction = keep;
    Driver drv(p);
    REQUIRE(drv.start_forward() > 0);
    REQUIRE(drv.step(kLeft).action == Action::TurnRight);
    drv.s.heading_rad = -deg(20);
    // Step done; a wide obstacle's centre has crossed to the right half.
    const Decision d = drv.step(kRight);
    CAPTURE(keep);
    if (keep) {
      CHECK(d.action == Action::TurnRight);
      CHECK(d.reason == Reason::KeepDirection);
      CHECK(d.target_heading_rad == Approx(-deg(40)));
    } else {
      CHECK(d.action == Action::TurnLeft);
      CHECK(d.reason == Reason::BlobRight);
      CHECK(d.target_heading_rad == Approx(0.0).margin(1e-12));
    }
  }
}

TEST_CASE("navigation: blobs in both halves -> TURN_90 towards the freer side", "[navigation]") {
  NavigationParams p;
  p.confirm_frames = 1;
  auto turn90 = [&](int left_mm, int right_mm, const std::vector<Blob>& blobs) {
    Driver drv(p);
    drv.s.sonar_mm = {left_mm, kSonarNoEcho, right_mm};
    drv.s.heading_rad = 3.0;
    REQUIRE(drv.start_forward() > 0);
    return drv.step(blobs);
  };
  // 1) side sonars: more free range on the left.
  Decision d = turn90(2500, 600, kBoth);
  CHECK(d.action == Action::Turn90Left);
  CHECK(d.reason == Reason::BlobsBothSides);
  CHECK(d.turn_angle_rad == Approx(kPi / 2));
  CHECK(d.target_heading_rad == Approx(wrap_angle(3.0 + kPi / 2)));  // wrapped past +pi
  CHECK(d.target_heading_rad < 0.0);
  d = turn90(600, kSonarNoEcho, kBoth);  // no echo = free up to the maximum range
  CHECK(d.action == Action::Turn90Right);
  CHECK(d.turn_angle_rad == Approx(-kPi / 2));
  // 2) sonars within side_margin_mm: the half with less blob area (kBoth: left 3000, right 1000).
  CHECK(turn90(1000, 1050, kBoth).action == Action::Turn90Right);
  const std::vector<Blob> more_right{blob(ImageSide::Left, 500), blob(ImageSide::Right, 900)};
  CHECK(turn90(kSonarNoEcho, kSonarNoEcho, more_right).action == Action::Turn90Left);
}

TEST_CASE("navigation: TURN_90 tie goes the way of the previous turn", "[navigation]") {
  NavigationParams p;
  p.confirm_frames = 1;
  p.clear_frames = 1;
  const std::vector<Blob> even{blob(ImageSide::Left, 1000), blob(ImageSide::Right, 1000)};
  Driver drv(p);
  REQUIRE(drv.start_forward() > 0);
  REQUIRE(drv.step(kLeft).action == Action::TurnRight);  // previous turn: right
  drv.s.heading_rad = -deg(20);
  REQUIRE(drv.step(kNone).action == Action::Forward);
  CHECK(drv.step(even).action == Action::Turn90Right);
}

TEST_CASE("navigation: sonar below the stop distance stops before anything else", "[navigation]") {
  NavigationParams p;
  p.confirm_frames = 1;
  p.stop_hold_ms = 300;
  Driver drv(p);
  REQUIRE(drv.start_forward() > 0);
  drv.s.sonar_mm = {kSonarNoEcho, 150, 900};
  Decision d = drv.step(kLeft);  // vision says turn right; the sonar wins
  CHECK(d.action == Action::Stop);
  CHECK(d.reason == Reason::SonarStop);
  CHECK(d.sensor == Sensor::SonarCentre);
  CHECK(d.sensor_value_mm == 150);
  CHECK(d.vision.action == VisionAction::TurnRight);
  // Held for 300 ms = 6 frames at 20 Hz (5 more after the first).
  for (int i = 0; i < 5; ++i) {
    d = drv.step(kNone);
    CHECK(d.action == Action::Stop);
    CHECK(d.reason == Reason::SonarStop);
    CHECK(d.continuing);
  }
  // Then decide: vision clear but the centre sonar still sees it -> no forward: turn 90
  // towards the freer side (left: no echo).
  d = drv.step(kNone);
  CHECK(d.action == Action::Turn90Left);
  CHECK(d.reason == Reason::SonarAvoid);
  CHECK(d.sensor == Sensor::SonarCentre);
  CHECK(d.sensor_value_mm == 150);
  // Turning in place next to the obstacle is allowed: no new stop while the sonar still sees it.
  drv.s.heading_rad = deg(30);
  CHECK(drv.step(kNone).action == Action::Turn90Left);
}

TEST_CASE("navigation: after a stop, vision decides when the sonar is clear", "[navigation]") {
  NavigationParams p;
  p.stop_hold_ms = 100;
  Driver drv(p);
  REQUIRE(drv.start_forward() > 0);
  drv.s.sonar_mm = {kSonarNoEcho, 180, kSonarNoEcho};
  REQUIRE(drv.step(kNone).action == Action::Stop);
  drv.s.sonar_mm = {kSonarNoEcho, kSonarNoEcho, kSonarNoEcho};  // a person walked away
  CHECK(drv.step(kRight).action == Action::Stop);               // still holding (100 ms)
  const Decision d = drv.step(kRight);
  CHECK(d.action == Action::TurnLeft);
  CHECK(d.reason == Reason::BlobRight);
}

TEST_CASE("navigation: side sonar below the avoid distance steers away", "[navigation]") {
  NavigationParams p;
  p.confirm_frames = 2;
  Driver drv(p);
  REQUIRE(drv.start_forward() > 0);
  drv.s.sonar_mm = {250, 1500, 2000};  // left sonar between stop (200) and avoid (300)
  Decision d = drv.step(kNone);
  CHECK(d.action == Action::Forward);  // not confirmed yet
  CHECK(d.reason == Reason::ObstacleUnconfirmed);
  d = drv.step(kNone);
  CHECK(d.action == Action::TurnRight);
  CHECK(d.reason == Reason::SonarAvoid);
  CHECK(d.sensor == Sensor::SonarLeft);
  CHECK(d.sensor_value_mm == 250);
  // Never forward while a sonar is below the avoid distance, even with a clear view.
  drv.s.heading_rad = -deg(20);
  d = drv.step(kNone);
  CHECK(d.action == Action::TurnRight);
  drv.s.sonar_mm = {kSonarNoEcho, 1500, 2000};
  drv.s.heading_rad = -deg(40);
  for (int i = 0; i < 5 && d.action != Action::Forward; ++i) d = drv.step(kNone);
  CHECK(d.action == Action::Forward);
}

TEST_CASE("navigation: sonar avoidance turns away even right after a turn the other way",
          "[navigation]") {
  NavigationParams p;
  p.confirm_frames = 1;
  Driver drv(p);
  REQUIRE(drv.start_forward() > 0);
  REQUIRE(drv.step(kRight).action == Action::TurnLeft);
  drv.s.heading_rad = deg(20);
  drv.s.sonar_mm = {260, kSonarNoEcho, kSonarNoEcho};  // now something close on the left
  const Decision d = drv.step(kNone);
  CHECK(d.action == Action::TurnRight);
  CHECK(d.reason == Reason::SonarAvoid);
  CHECK(d.sensor == Sensor::SonarLeft);
}

TEST_CASE("navigation: boxed in by both side sonars, the robot turns 90 degrees one way round",
          "[navigation]") {
  NavigationParams p;
  p.confirm_frames = 1;
  Driver drv(p);
  REQUIRE(drv.start_forward() > 0);
  // A narrow gap: both side sonars inside the avoid distance (300 mm), the left one nearer.
  // A 20 degree step away from the nearer side would bring the other side nearer, and stepping
  // away from whichever is nearer would swing the robot on the spot.
  drv.s.sonar_mm = {210, kSonarNoEcho, 280};
  Decision d = drv.step(kNone);
  CHECK(d.action == Action::Turn90Left);  // the sides differ by less than side_margin_mm:
  CHECK(d.reason == Reason::SonarAvoid);  // the previous turn's way round (initially left)
  CHECK(d.sensor == Sensor::SonarLeft);
  // The turn completes, the sides have swapped (the right one is nearer now): the same way
  // round again, not back.
  drv.s.heading_rad = deg(90);
  drv.s.sonar_mm = {280, kSonarNoEcho, 210};
  d = drv.step(kNone);
  CHECK(d.action == Action::Turn90Left);
  CHECK(d.reason == Reason::SonarAvoid);
  // One side only, right after that turn: step away from it (the measured side wins).
  drv.s.heading_rad = deg(180);
  drv.s.sonar_mm = {250, kSonarNoEcho, kSonarNoEcho};
  d = drv.step(kNone);
  CHECK(d.action == Action::TurnRight);
  CHECK(d.reason == Reason::SonarAvoid);
}

TEST_CASE("navigation: sides that trigger in turn do not swing the robot back and forth",
          "[navigation]") {
  NavigationParams p;
  p.confirm_frames = 1;
  Driver drv(p);
  REQUIRE(drv.start_forward() > 0);
  // In a narrow spot only one side sonar sees its wall at a time: the left first...
  drv.s.sonar_mm = {211, kSonarNoEcho, kSonarNoEcho};
  Decision d = drv.step(kNone);
  CHECK(d.action == Action::TurnRight);
  CHECK(d.reason == Reason::SonarAvoid);
  // ...then, the 20 degree step done, the right one. Stepping left would undo the step and
  // bring the left wall back; the robot keeps turning right, a whole 90 degrees.
  drv.s.heading_rad = -deg(20);
  drv.s.sonar_mm = {kSonarNoEcho, kSonarNoEcho, 276};
  d = drv.step(kNone);
  CHECK(d.action == Action::Turn90Right);
  CHECK(d.reason == Reason::SonarAvoid);
  CHECK(d.sensor == Sensor::SonarRight);
  // Without the hysteresis it steps back (the paper's per-frame rule).
  NavigationParams q = p;
  q.keep_turn_direction = false;
  Driver plain(q);
  REQUIRE(plain.start_forward() > 0);
  plain.s.sonar_mm = {211, kSonarNoEcho, kSonarNoEcho};
  REQUIRE(plain.step(kNone).action == Action::TurnRight);
  plain.s.heading_rad = -deg(20);
  plain.s.sonar_mm = {kSonarNoEcho, kSonarNoEcho, 276};
  CHECK(plain.step(kNone).action == Action::TurnLeft);
}

TEST_CASE("navigation: no-echo sonars do not block", "[navigation]") {
  Driver drv;
  drv.s.sonar_mm = {kSonarNoEcho, kSonarNoEcho, kSonarNoEcho};
  REQUIRE(drv.start_forward() > 0);
  for (int i = 0; i < 10; ++i) CHECK(drv.step(kNone).action == Action::Forward);
}

TEST_CASE("navigation: cliff stops from any state, then turns 90 away from it", "[navigation]") {
  NavigationParams p;
  p.confirm_frames = 1;
  p.stop_hold_ms = 100;
  Driver drv(p);
  REQUIRE(drv.start_forward() > 0);
  REQUIRE(drv.step(kLeft).action == Action::TurnRight);  // turning when the cliff appears
  drv.s.cliff_left = true;
  Decision d = drv.step(kNone);
  CHECK(d.action == Action::Stop);
  CHECK(d.reason == Reason::Cliff);
  CHECK(d.sensor == Sensor::CliffLeft);
  CHECK(drv.step(kNone).action == Action::Stop);  // hold
  d = drv.step(kNone);
  CHECK(d.action == Action::Turn90Right);  // away from the left cliff
  CHECK(d.reason == Reason::Cliff);
  // Still over the edge while turning: the turn goes on (only a new cliff edge stops).
  drv.s.heading_rad = -deg(45);
  CHECK(drv.step(kNone).action == Action::Turn90Right);
  // Done turning but the flag is still set: never forward; turn again.
  drv.s.heading_rad = -deg(90);
  CHECK(drv.step(kNone).action == Action::Turn90Right);

  Driver right(p);
  REQUIRE(right.start_forward() > 0);
  right.s.cliff_right = true;
  d = right.step(kNone);
  CHECK(d.action == Action::Stop);
  CHECK(d.sensor == Sensor::CliffRight);
  right.step(kNone);
  CHECK(right.step(kNone).action == Action::Turn90Left);

  Driver both(p);
  both.s.sonar_mm = {400, kSonarNoEcho, 3000};
  REQUIRE(both.start_forward() > 0);
  both.s.cliff_left = both.s.cliff_right = true;
  CHECK(both.step(kNone).sensor == Sensor::CliffBoth);
  both.step(kNone);
  CHECK(both.step(kNone).action == Action::Turn90Right);  // right sonar is freer
}

TEST_CASE("navigation: firmware e-stop event stops and its latched flag does not block forever",
          "[navigation]") {
  NavigationParams p;
  p.stop_hold_ms = 100;
  p.clear_frames = 1;
  Driver drv(p);
  REQUIRE(drv.start_forward() > 0);
  drv.s.estop_event = true;
  drv.s.estop_active = true;
  Decision d = drv.step(kNone);
  CHECK(d.action == Action::Stop);
  CHECK(d.reason == Reason::EStop);
  CHECK(d.sensor == Sensor::EStop);
  CHECK(drv.step(kNone).action == Action::Stop);
  // Flag still latched by the firmware (it clears on the next command), sensors clear:
  d = drv.step(kNone);
  CHECK(d.action == Action::Forward);
  // A rising edge of the flag alone also stops.
  drv.s.estop_active = false;
  drv.step(kNone);
  drv.s.estop_active = true;
  CHECK(drv.step(kNone).reason == Reason::EStop);
}

TEST_CASE("navigation: link down stops and holds after the link returns", "[navigation]") {
  NavigationParams p;
  p.stop_hold_ms = 100;
  p.clear_frames = 1;
  Driver drv(p);
  REQUIRE(drv.start_forward() > 0);
  drv.s.link_up = false;
  for (int i = 0; i < 5; ++i) {
    const Decision d = drv.step(kNone);
    CHECK(d.action == Action::Stop);
    CHECK(d.reason == Reason::LinkDown);
    CHECK(d.sensor == Sensor::Link);
  }
  drv.s.link_up = true;
  CHECK(drv.step(kNone).action == Action::Stop);  // held 100 ms after the last link-down frame
  CHECK(drv.step(kNone).action == Action::Forward);
}

TEST_CASE("navigation: a turn that never completes times out", "[navigation]") {
  NavigationParams p;
  p.confirm_frames = 1;
  p.clear_frames = 1;
  p.turn_timeout_ms = 1000;
  Driver drv(p);
  REQUIRE(drv.start_forward() > 0);
  REQUIRE(drv.step(kLeft).action == Action::TurnRight);
  int frames = 0;
  Decision d;
  do {
    d = drv.step(kNone);  // heading stuck at 0 (wheels blocked)
    ++frames;
  } while (d.action == Action::TurnRight && frames < 100);
  CHECK(frames == 20);  // 1000 ms at 20 Hz
  CHECK(d.action == Action::Forward);
}

TEST_CASE("navigation: turn completion across the +-pi wrap", "[navigation]") {
  NavigationParams p;
  p.confirm_frames = 1;
  p.clear_frames = 1;
  Driver drv(p);
  drv.s.heading_rad = kPi - deg(5);
  REQUIRE(drv.start_forward() > 0);
  const Decision d = drv.step(kRight);  // turn left by 20 deg -> past +pi
  REQUIRE(d.action == Action::TurnLeft);
  CHECK(d.target_heading_rad == Approx(-kPi + deg(15)));
  drv.s.heading_rad = kPi;
  CHECK(drv.step(kNone).action == Action::TurnLeft);
  drv.s.heading_rad = -kPi + deg(12);
  CHECK(drv.step(kNone).action == Action::Forward);
}

TEST_CASE("navigation: describe() names the action, reason, evidence and sensor", "[navigation]") {
  Decision d;
  d.action = Action::Stop;
  d.reason = Reason::SonarStop;
  d.sensor = Sensor::SonarCentre;
  d.sensor_value_mm = 150;
  d.vision = NavigationPolicy::vision_rule(kBoth);
  const std::string text = describe(d);
  CHECK_THAT(text, Catch::StartsWith("STOP sonar_stop"));
  CHECK_THAT(text, Catch::Contains("vision TURN_90: left 1 blobs 3000 px"));
  CHECK_THAT(text, Catch::Contains("right 1 blobs 1000 px"));
  CHECK_THAT(text, Catch::Contains("sonar_centre 150 mm"));
  CHECK(std::string(to_string(Action::Turn90Right)) == "TURN_90_RIGHT");
  CHECK(std::string(to_string(Reason::BlobsBothSides)) == "blobs_both_sides");
  CHECK(std::string(to_string(Sensor::CliffBoth)) == "cliff_both");
  CHECK(std::string(to_string(VisionAction::Turn90)) == "TURN_90");
}

TEST_CASE("navigation: reset returns to the startup state", "[navigation]") {
  NavigationParams p;
  p.clear_frames = 2;
  Driver drv(p);
  REQUIRE(drv.start_forward() == 2);
  drv.policy.reset();
  const Decision d = drv.step(kNone);
  CHECK(d.action == Action::Stop);
  CHECK(d.reason == Reason::Startup);
  CHECK(drv.step(kNone).action == Action::Forward);
}

TEST_CASE("navigation rejects bad parameters", "[navigation][badarg]") {
  auto fails_with = [](void (*edit)(NavigationParams&), const char* text) {
    NavigationParams p;
    edit(p);
    CHECK_THROWS_WITH(p.validate(), Catch::Contains(text));
    CHECK_THROWS_AS(NavigationPolicy(p), Error);
  };
  fails_with([](NavigationParams& p) { p.stop_distance_mm = 0; },
             "NavigationParams.stop_distance_mm must be > 0, got 0");
  fails_with([](NavigationParams& p) { p.avoid_distance_mm = 150; },
             "NavigationParams.avoid_distance_mm");
  fails_with([](NavigationParams& p) { p.sonar_max_range_mm = 300; },
             "NavigationParams.sonar_max_range_mm");
  fails_with([](NavigationParams& p) { p.confirm_frames = 0; }, "NavigationParams.confirm_frames");
  fails_with([](NavigationParams& p) { p.clear_frames = 0; }, "NavigationParams.clear_frames");
  fails_with([](NavigationParams& p) { p.stop_hold_ms = -1; }, "NavigationParams.stop_hold_ms");
  fails_with([](NavigationParams& p) { p.turn_step_deg = 90.0; }, "NavigationParams.turn_step_deg");
  fails_with([](NavigationParams& p) { p.heading_tolerance_deg = 25.0; },
             "NavigationParams.heading_tolerance_deg");
  fails_with([](NavigationParams& p) { p.heading_tolerance_deg = 0.0; },
             "NavigationParams.heading_tolerance_deg");
  fails_with([](NavigationParams& p) { p.turn_timeout_ms = 0; },
             "NavigationParams.turn_timeout_ms");
  fails_with([](NavigationParams& p) { p.side_margin_mm = -1; }, "NavigationParams.side_margin_mm");
  fails_with([](NavigationParams& p) { p.min_confident_fraction = 1.0; },
             "NavigationParams.min_confident_fraction must be in [0, 1)");
  fails_with([](NavigationParams& p) { p.blind_avoid_distance_mm = 250; },
             "NavigationParams.blind_avoid_distance_mm must be >= avoid_distance_mm");
  fails_with([](NavigationParams& p) { p.stall_timeout_ms = -1; },
             "NavigationParams.stall_timeout_ms");
  fails_with([](NavigationParams& p) { p.stall_distance_m = 0.0; },
             "NavigationParams.stall_distance_m");
  fails_with([](NavigationParams& p) { p.escape_turn_deg = 200.0; },
             "NavigationParams.escape_turn_deg");
  fails_with([](NavigationParams& p) { p.weak_confident_fraction = 0.1; },
             "NavigationParams.weak_confident_fraction");
  fails_with([](NavigationParams& p) { p.weak_hold_ms = -1; }, "NavigationParams.weak_hold_ms");
  fails_with([](NavigationParams& p) { p.weak_leg_m = -0.1; }, "NavigationParams.weak_leg_m");
  fails_with([](NavigationParams& p) { p.blob_memory_half_m = -0.1; },
             "NavigationParams.blob_memory_half_m");
  fails_with([](NavigationParams& p) { p.blob_parallax_m = 0.04; },
             "NavigationParams.blob_parallax_m must be > blob_confirm_m");
  fails_with([](NavigationParams& p) { p.near_guard_m = -0.1; }, "NavigationParams.near_guard_m");
  CHECK_NOTHROW(NavigationParams{}.validate());
}

TEST_CASE("navigation: a snapshot stamp earlier than the previous one throws", "[navigation]") {
  NavigationPolicy policy;
  SensorSnapshot s;
  s.stamp_ns = 1'000'000'000;
  policy.decide(kNone, s);
  s.stamp_ns -= 1;
  CHECK_THROWS_WITH(policy.decide(kNone, s), Catch::Contains("stamps must not decrease"));
  CHECK_THROWS_AS(policy.decide(kNone, s), Error);
  s.stamp_ns += 1;  // equal stamps are allowed
  CHECK_NOTHROW(policy.decide(kNone, s));
}

TEST_CASE("navigation: an image half without confident pixels is unknown, not free",
          "[navigation]") {
  NavigationParams p;
  p.confirm_frames = 1;
  p.clear_frames = 1;
  Driver drv(p);
  drv.view.left_fraction = 0.02;  // e.g. a plain wall fills the left half
  Decision d = drv.step(kNone);
  d = drv.step(kNone);
  REQUIRE(d.action == Action::Forward);
  CHECK(d.reason == Reason::VisionUnknown);
  CHECK(d.reduced_speed);
  CHECK(d.left_unknown);
  CHECK_FALSE(d.right_unknown);
  CHECK_THAT(describe(d), Catch::Contains("vision_unknown") &&
                              Catch::Contains("left half unknown") &&
                              Catch::Contains("reduced speed"));
  // On the sonars alone the path counts as blocked from blind_avoid_distance_mm on, farther
  // than with vision (avoid_distance_mm): a 400 mm echo turns the robot away.
  drv.s.sonar_mm = {400, kSonarNoEcho, kSonarNoEcho};
  d = drv.step(kNone);
  CHECK(d.action == Action::TurnRight);
  CHECK(d.reason == Reason::SonarAvoid);
  // The same echo with the whole view confident does not block (400 > avoid_distance_mm).
  Driver seeing(p);
  REQUIRE(seeing.start_forward() > 0);
  seeing.s.sonar_mm = {400, kSonarNoEcho, kSonarNoEcho};
  d = seeing.step(kNone);
  CHECK(d.action == Action::Forward);
  CHECK(d.reason == Reason::PathClear);
  CHECK_FALSE(d.reduced_speed);
}

TEST_CASE("navigation: a blob in the half vision sees still decides; confidence returns full speed",
          "[navigation]") {
  NavigationParams p;
  p.confirm_frames = 1;
  p.clear_frames = 1;
  Driver drv(p);
  drv.view.right_fraction = 0.0;
  REQUIRE(drv.start_forward() > 0);
  Decision d = drv.step(kNone);
  CHECK(d.reason == Reason::VisionUnknown);
  CHECK(d.reduced_speed);
  drv.view.right_fraction = 0.5;
  d = drv.step(kNone);
  CHECK(d.action == Action::Forward);
  CHECK(d.reason == Reason::PathClear);
  CHECK_FALSE(d.reduced_speed);
  drv.view.right_fraction = 0.0;
  d = drv.step(kLeft);  // an obstacle is an obstacle, whatever the other half shows
  CHECK(d.action == Action::TurnRight);
  CHECK(d.reason == Reason::BlobLeft);
  CHECK_FALSE(d.reduced_speed);
}

TEST_CASE("navigation: min_confident_fraction 0 never calls a half unknown", "[navigation]") {
  NavigationParams p;
  p.min_confident_fraction = 0.0;
  Driver drv(p);
  drv.view = {0.0, 0.0};
  REQUIRE(drv.start_forward() > 0);
  const Decision d = drv.step(kNone);
  CHECK(d.reason == Reason::PathClear);
  CHECK_FALSE(d.left_unknown);
}

TEST_CASE("navigation: no progress for stall_timeout_ms starts an escape towards the open side",
          "[navigation]") {
  NavigationParams p;
  p.confirm_frames = 1;
  p.clear_frames = 1;
  p.stall_timeout_ms = 2000;
  p.stall_distance_m = 0.5;
  Driver drv(p);
  REQUIRE(drv.start_forward() > 0);
  // Moving: progress restarts the timer, no escape however long it runs.
  for (int i = 0; i < 100; ++i) {
    drv.s.x_m += 0.02;  // 0.4 m/s
    REQUIRE(drv.step(kNone).reason != Reason::Escape);
  }
  // Stuck in front of something vision sees on the left, the right sonar farther than the left:
  // after the policy's own steps the stall turns the robot 135 degrees to the right.
  drv.s.sonar_mm = {600, kSonarNoEcho, 1500};
  int frames = 0;
  Decision d;
  do {
    d = drv.step(kLeft);
    ++frames;
  } while (d.reason != Reason::Escape && frames < 200);
  CHECK(frames == 2000 / 50);
  CHECK(d.action == Action::TurnRight);
  CHECK_FALSE(d.continuing);
  CHECK(d.turn_angle_rad == Approx(-deg(135.0)));
  CHECK(d.target_heading_rad == Approx(wrap_angle(drv.s.heading_rad - deg(135.0))));
  // Committed like any turn: continues until the heading is reached (or 1.5x the timeout).
  d = drv.step(kLeft);
  CHECK(d.reason == Reason::Escape);
  CHECK(d.continuing);
  drv.s.heading_rad = d.target_heading_rad;
  d = drv.step(kNone);
  CHECK(d.reason != Reason::Escape);
  // The timer restarted at the escape: no second escape before another timeout.
  for (int i = 0; i < 2000 / 50 - 3; ++i) CHECK(drv.step(kNone).reason != Reason::Escape);
}

TEST_CASE("navigation: stall escape is disabled with stall_timeout_ms 0", "[navigation]") {
  NavigationParams p;
  p.stall_timeout_ms = 0;
  Driver drv(p);
  for (int i = 0; i < 2000; ++i) REQUIRE(drv.step(kLeft).reason != Reason::Escape);
}

// ---- driving blind: sonar memory, corridor, look turns, blocked turns ----------------------

namespace {

// A policy driving blind (both halves below min_confident_fraction) whose position follows its
// decisions: FORWARD moves `speed_mps` along the heading, turns reach their target heading
// after `turn_frames` frames.
struct BlindDriver : Driver {
  double speed_mps = 0.11;
  int turn_frames = 4;
  int turning_for = 0;
  explicit BlindDriver(const NavigationParams& p = {}) : Driver(p) { view = {0.0, 0.0}; }
  Decision move(const std::vector<Blob>& blobs = kNone) {
    const Decision d = step(blobs);
    if (d.action == Action::Forward) {
      s.x_m += speed_mps * kFrameNs * 1e-9 * std::cos(s.heading_rad);
      s.y_m += speed_mps * kFrameNs * 1e-9 * std::sin(s.heading_rad);
      turning_for = 0;
    } else if (d.action != Action::Stop && ++turning_for >= turn_frames) {
      s.heading_rad = d.target_heading_rad;
      turning_for = 0;
    }
    return d;
  }
};

NavigationParams blind_params() {
  NavigationParams p;
  p.confirm_frames = 1;
  p.clear_frames = 1;
  p.stall_timeout_ms = 0;
  return p;
}

}  // namespace

TEST_CASE("navigation: blind, a remembered echo in the corridor blocks although the sonars miss it",
          "[navigation][blind]") {
  NavigationParams p = blind_params();
  p.blind_leg_m = 0.0;  // no look turns: only the memory
  BlindDriver drv(p);
  // The centre sonar sees a wall 0.6 m ahead (beyond blind_avoid_distance_mm) for two frames,
  // then nothing: the wall is smooth and the robot's heading drifts into a glancing angle.
  drv.s.sonar_mm = {kSonarNoEcho, 600, kSonarNoEcho};
  drv.move();  // the first reading; the second confirms it
  Decision d = drv.move();
  REQUIRE(d.action == Action::Forward);
  CHECK(d.reason == Reason::VisionUnknown);
  drv.s.sonar_mm = {kSonarNoEcho, kSonarNoEcho, kSonarNoEcho};
  // Wall at x = 0.16 + 0.6 = 0.76 m; the corridor reaches 0.16 + 0.35 = 0.51 m ahead of the
  // origin: blocked once the robot has driven about 0.25 m.
  int frames = 0;
  do {
    d = drv.move();
    ++frames;
  } while (d.action == Action::Forward && frames < 200);
  CHECK(d.reason == Reason::MemoryBlocked);
  CHECK(drv.s.x_m == Approx(0.76 - 0.51).margin(0.02));
  CHECK(d.action != Action::Forward);
  CHECK_THAT(describe(d), Catch::Contains("memory_blocked"));

  // Without the memory the same run drives on into the wall.
  p.memory_ms = 0;
  BlindDriver forgetful(p);
  forgetful.s.sonar_mm = {kSonarNoEcho, 600, kSonarNoEcho};
  forgetful.move();
  forgetful.move();
  forgetful.s.sonar_mm = {kSonarNoEcho, kSonarNoEcho, kSonarNoEcho};
  for (int i = 0; i < 200; ++i) REQUIRE(forgetful.move().action == Action::Forward);
  CHECK(forgetful.s.x_m > 1.0);
}

TEST_CASE("navigation: blind, a single (unconfirmed) short echo is not remembered",
          "[navigation][blind]") {
  NavigationParams p = blind_params();
  p.blind_leg_m = 0.0;
  BlindDriver drv(p);
  drv.move();
  REQUIRE(drv.move().action == Action::Forward);
  // One reading of 600 mm between readings without echo (a false short, or a moving person):
  // never confirmed by the same sonar's next reading.
  drv.s.sonar_mm = {kSonarNoEcho, 600, kSonarNoEcho};
  drv.move();
  drv.s.sonar_mm = {kSonarNoEcho, kSonarNoEcho, kSonarNoEcho};
  for (int i = 0; i < 200; ++i) REQUIRE(drv.move().action == Action::Forward);
  // Two readings 100 mm apart (more than memory_confirm_mm) are not one echo either.
  drv.s.sonar_mm = {kSonarNoEcho, 600, kSonarNoEcho};
  drv.move();
  drv.s.sonar_mm = {kSonarNoEcho, 700, kSonarNoEcho};
  drv.move();
  drv.s.sonar_mm = {kSonarNoEcho, kSonarNoEcho, kSonarNoEcho};
  for (int i = 0; i < 200; ++i) REQUIRE(drv.move().action == Action::Forward);
}

TEST_CASE("navigation: blind, echoes are forgotten after memory_ms", "[navigation][blind]") {
  NavigationParams p = blind_params();
  p.blind_leg_m = 0.0;
  p.memory_ms = 2000;
  BlindDriver drv(p);
  drv.speed_mps = 0.0;  // e.g. waiting: the robot does not move, time passes
  drv.s.sonar_mm = {kSonarNoEcho, 600, kSonarNoEcho};
  drv.move();
  drv.move();
  drv.s.sonar_mm = {kSonarNoEcho, kSonarNoEcho, kSonarNoEcho};
  for (int i = 0; i < 2000 / 50 + 1; ++i) drv.move();
  // Now it moves up to where the wall was remembered: nothing blocks.
  drv.speed_mps = 0.11;
  for (int i = 0; i < 120; ++i) REQUIRE(drv.move().action == Action::Forward);
}

TEST_CASE(
    "navigation: blind, the turn goes to the side the memory leaves open, not to a silent one",
    "[navigation][blind]") {
  NavigationParams p = blind_params();
  p.blind_leg_m = 0.0;
  p.avoid_distance_mm = 200;
  p.blind_avoid_distance_mm = 200;
  BlindDriver drv(p);
  // Facing +y (90 deg) the centre sonar measured a wall 0.25 m away (0.41 m from the origin):
  // on the robot's left once it faces 0 deg.
  drv.s.heading_rad = deg(90.0);
  drv.s.sonar_mm = {kSonarNoEcho, 250, kSonarNoEcho};
  drv.step(kNone);
  drv.step(kNone);  // confirmed: the policy turns away from it (memory_blocked)
  drv.s.sonar_mm = {kSonarNoEcho, kSonarNoEcho, kSonarNoEcho};
  drv.speed_mps = 0.0;
  for (int i = 0; i < 40 && drv.move().action != Action::Forward; ++i) {
  }
  drv.s.heading_rad = 0.0;  // back to 0 deg (turned in place)
  REQUIRE(drv.step(kNone).action == Action::Forward);
  // Ahead an obstacle at 0.19 m that only the centre sonar hears; both side sonars silent (the
  // smooth wall on the left is at a glancing angle to the left sonar).
  drv.s.sonar_mm = {kSonarNoEcho, 190, kSonarNoEcho};
  Decision d = drv.step(kNone);
  REQUIRE(d.reason == Reason::SonarStop);
  for (int i = 0; i < 20 && d.action == Action::Stop; ++i) d = drv.step(kNone);
  // Without memory the silent left side counts as 4 m free and the previous turn direction
  // (left) breaks the tie; the memory knows the left is a wall: turn right.
  // (The obstacle ahead is remembered too by now: the reason may be either.)
  CHECK((d.reason == Reason::SonarAvoid || d.reason == Reason::MemoryBlocked));
  CHECK((d.action == Action::Turn90Right || d.action == Action::TurnRight));
  p.memory_ms = 0;
  BlindDriver forgetful(p);
  forgetful.s.heading_rad = deg(90.0);
  forgetful.s.sonar_mm = {kSonarNoEcho, 250, kSonarNoEcho};
  forgetful.step(kNone);
  forgetful.step(kNone);
  forgetful.s.sonar_mm = {kSonarNoEcho, kSonarNoEcho, kSonarNoEcho};
  forgetful.speed_mps = 0.0;
  for (int i = 0; i < 40 && forgetful.move().action != Action::Forward; ++i) {
  }
  forgetful.s.heading_rad = 0.0;  // back to 0 deg (turned in place)
  REQUIRE(forgetful.step(kNone).action == Action::Forward);
  forgetful.s.sonar_mm = {kSonarNoEcho, 190, kSonarNoEcho};
  d = forgetful.step(kNone);
  for (int i = 0; i < 20 && d.action == Action::Stop; ++i) d = forgetful.step(kNone);
  CHECK(d.action == Action::Turn90Left);
}

TEST_CASE("navigation: blind legs end in look turns to alternate sides; seeing drives straight",
          "[navigation][blind]") {
  NavigationParams p = blind_params();
  p.blind_leg_m = 0.3;
  p.blind_scan_deg = 30.0;
  BlindDriver drv(p);
  std::vector<double> scans;
  double last_x = 0.0, last_y = 0.0;
  std::vector<double> legs;
  for (int i = 0; i < 600 && scans.size() < 4; ++i) {
    const Decision d = drv.move();
    if (d.reason == Reason::BlindScan && !d.continuing) {
      scans.push_back(d.turn_angle_rad);
      legs.push_back(std::hypot(drv.s.x_m - last_x, drv.s.y_m - last_y));
      last_x = drv.s.x_m;
      last_y = drv.s.y_m;
    }
  }
  REQUIRE(scans.size() == 4);
  CHECK(scans[0] == Approx(deg(30.0)));
  CHECK(scans[1] == Approx(deg(-60.0)));
  CHECK(scans[2] == Approx(deg(60.0)));
  CHECK(scans[3] == Approx(deg(-60.0)));
  for (double leg : legs) CHECK(leg == Approx(0.3).margin(0.01));
  // The zigzag keeps the mean direction: +30 -60 +60 (the fourth just begun) is +30.
  CHECK(wrap_angle(drv.s.heading_rad) == Approx(deg(30.0)).margin(1e-9));

  // With vision the same drive never makes a look turn.
  BlindDriver seeing(p);
  seeing.view = {0.5, 0.5};
  for (int i = 0; i < 600; ++i) REQUIRE(seeing.move().reason != Reason::BlindScan);
  CHECK(seeing.s.x_m > 2.0);
}

TEST_CASE("navigation: a turn that does not move the heading is reversed once", "[navigation]") {
  NavigationParams p = blind_params();
  p.turn_blocked_ms = 1500;
  Driver drv(p);
  REQUIRE(drv.start_forward() > 0);
  Decision d = drv.step(kLeft);
  REQUIRE(d.action == Action::TurnRight);
  const int frames = 1500 / 50;
  for (int i = 1; i < frames; ++i) REQUIRE(drv.step(kLeft).action == Action::TurnRight);
  d = drv.step(kLeft);  // 1.5 s without a heading change: a corner is against something
  CHECK(d.action == Action::TurnLeft);
  CHECK_FALSE(d.continuing);
  CHECK(d.turn_angle_rad == Approx(deg(20.0)));
  // Once only: blocked again, it keeps turning left until the turn times out.
  for (int i = 0; i < frames + 5; ++i) REQUIRE(drv.step(kLeft).action == Action::TurnLeft);
  // A turn that moves is not reversed.
  Driver moving(p);
  REQUIRE(moving.start_forward() > 0);
  d = moving.step(kLeft);
  for (int i = 0; i < 2 * frames; ++i) {
    moving.s.heading_rad -= deg(0.2);  // slow, but turning
    d = moving.step(kLeft);
    if (d.action != Action::TurnRight) break;
  }
  CHECK(d.reason != Reason::BlobRight);
}

TEST_CASE("navigation: FORWARD without motion is a bump: remembered, turned away from, not retried",
          "[navigation][blind]") {
  NavigationParams p = blind_params();
  p.blind_leg_m = 0.0;
  p.forward_blocked_ms = 1200;
  BlindDriver drv(p);
  for (int i = 0; i < 40; ++i) REQUIRE(drv.move().action == Action::Forward);
  // A box corner no sensor sees: the robot stands still while it commands FORWARD.
  drv.speed_mps = 0.0;
  Decision d;
  int frames = 0;
  do {
    d = drv.move();
    ++frames;
  } while (d.action == Action::Forward && frames < 100);
  // 1.2 s after the last 3 cm of progress (measured every 3 cm: up to 5 frames before the stop).
  CHECK(frames <= 1200 / 50);
  CHECK(frames >= 1200 / 50 - 6);
  CHECK(d.reason == Reason::Bumped);
  CHECK(std::abs(d.turn_angle_rad) == Approx(deg(90.0)));
  CHECK_THAT(describe(d), Catch::Contains("bumped"));
  // Turned back to the old heading, the remembered bump blocks the corridor.
  drv.speed_mps = 0.11;
  while (drv.move().action != Action::Forward) {
  }
  drv.s.heading_rad = 0.0;
  d = drv.step(kNone);
  d = drv.step(kNone);
  CHECK(d.action != Action::Forward);
  CHECK(d.reason == Reason::MemoryBlocked);
  // Moving forward, slowly but steadily, is no bump.
  BlindDriver slow(p);
  slow.speed_mps = 0.03;
  for (int i = 0; i < 400; ++i) REQUIRE(slow.move().reason != Reason::Bumped);
}

TEST_CASE("navigation: standing still on the host's command (host_override) is no bump",
          "[navigation][blind]") {
  NavigationParams p = blind_params();
  p.blind_leg_m = 0.0;
  p.forward_blocked_ms = 1200;
  BlindDriver drv(p);
  for (int i = 0; i < 40; ++i) REQUIRE(drv.move().action == Action::Forward);
  // An operator hold (or a path follower's turn) keeps the robot still for 3 s while the
  // policy itself still decides FORWARD: the host says so and the policy does not call it a bump.
  drv.speed_mps = 0.0;
  drv.s.host_override = true;
  for (int i = 0; i < 60; ++i) REQUIRE(drv.move().reason != Reason::Bumped);
  // Released: the robot moves again, no bump either.
  drv.s.host_override = false;
  drv.speed_mps = 0.11;
  for (int i = 0; i < 60; ++i) REQUIRE(drv.move().reason != Reason::Bumped);
  // The same stand-still without the flag is a bump (the rule is still on).
  drv.speed_mps = 0.0;
  Decision d;
  for (int i = 0; i < 60 && d.reason != Reason::Bumped; ++i) d = drv.move();
  CHECK(d.reason == Reason::Bumped);
}

// ---- weak vision: a half seen only in part (dim light) -----------------------------------

namespace {

// A smooth wall met at a glancing angle: the centre sonar hears it twice at 0.6 m while the
// robot drives at 0.2 m/s seeing `view`, then it is silent and the view becomes `after`.
BlindDriver glancing_wall(const NavigationParams& p, ViewCoverage view, ViewCoverage after) {
  BlindDriver drv(p);
  drv.view = view;
  drv.speed_mps = 0.2;
  drv.start_forward();
  drv.s.sonar_mm = {kSonarNoEcho, 600, kSonarNoEcho};
  drv.move();
  drv.move();
  drv.s.sonar_mm = {kSonarNoEcho, kSonarNoEcho, kSonarNoEcho};
  drv.view = after;
  return drv;
}

}  // namespace

TEST_CASE("navigation: weak vision drives at full speed but with look turns and the memory",
          "[navigation][weak]") {
  NavigationParams p = blind_params();
  p.weak_leg_m = 0.3;
  // Both halves above min_confident_fraction (0.15), one below weak_confident_fraction (0.3).
  BlindDriver drv(p);
  drv.view = {0.5, 0.25};
  drv.speed_mps = 0.2;
  int scans = 0;
  double first_scan_x = -1.0;
  for (int i = 0; i < 200; ++i) {
    const Decision d = drv.move();
    CHECK_FALSE(d.reduced_speed);  // vision still vouches for what it sees
    CHECK(d.reason != Reason::VisionUnknown);
    if (d.reason == Reason::BlindScan && !d.continuing) {
      if (scans++ == 0) first_scan_x = drv.s.x_m;
    }
  }
  CHECK(scans >= 3);
  CHECK(first_scan_x == Approx(0.3).margin(0.02));

  // A smooth wall met at a glancing angle: heard once during the drive (two readings of the
  // centre sonar at 0.6 m), then silent. Weak vision: the corridor check stops the approach.
  p.weak_leg_m = 0.0;
  BlindDriver weak = glancing_wall(p, {0.5, 0.25}, {0.5, 0.25});
  Decision d;
  for (int i = 0; i < 100; ++i) {
    d = weak.move();
    if (d.action != Action::Forward) break;
  }
  CHECK(d.reason == Reason::MemoryBlocked);
  CHECK(weak.s.x_m < 0.35);

  // With weak_confident_fraction 0 (the rule off) the same drive goes on into the wall, and so
  // does a fully confident view: vision is trusted there.
  for (double weak_fraction : {0.0, 0.4}) {
    NavigationParams q = p;
    q.weak_confident_fraction = weak_fraction;
    const ViewCoverage view =
        weak_fraction == 0.0 ? ViewCoverage{0.5, 0.25} : ViewCoverage{0.6, 0.6};
    BlindDriver off = glancing_wall(q, view, view);
    for (int i = 0; i < 100; ++i) REQUIRE(off.move().action == Action::Forward);
    CHECK(off.s.x_m > 0.9);
  }
}

TEST_CASE("navigation: weak vision is held for weak_hold_ms after the last weak frame",
          "[navigation][weak]") {
  NavigationParams p = blind_params();
  p.weak_leg_m = 0.3;
  p.weak_hold_ms = 2000;
  BlindDriver drv(p);
  drv.speed_mps = 0.2;
  // Coverage wavering around the threshold: weak on every fifth frame only. The look turns
  // still come every weak_leg_m (the safeguards stay on between weak frames).
  int scans = 0;
  for (int i = 0; i < 200; ++i) {
    drv.view = i % 5 == 0 ? ViewCoverage{0.25, 0.5} : ViewCoverage{0.5, 0.5};
    const Decision d = drv.move();
    if (d.reason == Reason::BlindScan && !d.continuing) ++scans;
  }
  CHECK(scans >= 3);
  // Without the hold the legs restart at every strong frame: no look turn at all.
  p.weak_hold_ms = 0;
  BlindDriver unheld(p);
  unheld.speed_mps = 0.2;
  for (int i = 0; i < 200; ++i) {
    unheld.view = i % 5 == 0 ? ViewCoverage{0.25, 0.5} : ViewCoverage{0.5, 0.5};
    REQUIRE(unheld.move().reason != Reason::BlindScan);
  }
}

TEST_CASE("navigation: weak vision remembers blobs that never persist for confirm_frames",
          "[navigation][weak]") {
  NavigationParams p;  // the defaults: confirm_frames 2
  p.stall_timeout_ms = 0;
  p.weak_leg_m = 0.0;
  // A dark box 0.45 m ahead of the origin, slightly right, shows up as a blob in every second
  // frame only (under dim light): never two frames in a row.
  Blob box = blob(ImageSide::Right, 1000, 0.29);
  box.position_robot_m = {0.45, -0.05, 0.1};
  const auto flicker_run = [&](const NavigationParams& q) {
    BlindDriver drv(q);
    drv.view = {0.25, 0.25};
    drv.speed_mps = 0.2;
    drv.start_forward();
    Decision d;
    for (int i = 0; i < 40; ++i) {
      // The box stays where it is in the odometry frame: its robot-frame x shrinks as the
      // robot drives on (it is seen on even frames only, while it is in the band).
      Blob b = box;
      b.position_robot_m.x() = 0.45 - drv.s.x_m;
      const bool seen = i % 2 == 0 && b.position_robot_m.x() > 0.2;
      d = drv.move(seen ? std::vector<Blob>{b} : kNone);
      if (d.action != Action::Forward) return std::make_pair(d, drv.s.x_m);
    }
    return std::make_pair(d, drv.s.x_m);
  };
  const auto [d, x] = flicker_run(p);
  CHECK(d.action != Action::Forward);
  CHECK(d.reason == Reason::MemoryBlocked);
  CHECK(x < 0.45 - 0.16);  // before the front edge reaches the box
  // Without the blob memory the flicker never confirms and the robot drives on.
  p.blob_memory_half_m = 0.0;
  const auto [d_off, x_off] = flicker_run(p);
  CHECK(d_off.action == Action::Forward);
  CHECK(x_off > 0.45 - 0.16);
}

TEST_CASE("navigation: weak vision does not remember a noise blob that moves with the robot",
          "[navigation][weak]") {
  NavigationParams p;
  p.stall_timeout_ms = 0;
  p.weak_leg_m = 0.0;
  BlindDriver drv(p);
  drv.view = {0.25, 0.25};
  drv.speed_mps = 0.2;
  drv.start_forward();
  // A noise blob in every second frame, always 0.30 m ahead of the robot (a fixed place in
  // the image): never confirmed from elsewhere, never remembered, never blocks.
  Blob noise = blob(ImageSide::Right, 1000, 0.26);
  noise.position_robot_m = {0.30, -0.05, 0.1};
  for (int i = 0; i < 100; ++i) {
    const Decision d = drv.move(i % 2 == 0 ? std::vector<Blob>{noise} : kNone);
    INFO("frame " << i << ": " << describe(d));
    REQUIRE(d.action == Action::Forward);
  }
  CHECK(drv.s.x_m > 0.9);
}

TEST_CASE("navigation: weak vision, a turn in place does not confirm a blob, driving does",
          "[navigation][weak]") {
  // Two sightings at the same place in the odometry frame: W, 0.30 m out at 7.5 degrees left.
  // Turned 15 degrees in place between them, they are two noise blobs at one depth, 7.5 degrees
  // either side of the image centre; driven 0.10 m between them, a real thing that stayed put.
  const auto memory_blocks = [](bool drive_between) {
    NavigationParams p;
    p.confirm_frames = 5;  // single blobs stay unconfirmed: only the memory can block
    p.stall_timeout_ms = 0;
    p.forward_blocked_ms = 0;
    p.weak_leg_m = 0.0;
    Driver drv(p);
    drv.view = {0.25, 0.25};  // weak
    REQUIRE(drv.start_forward() > 0);
    const Eigen::Vector2d w(0.30 * std::cos(deg(7.5)), 0.30 * std::sin(deg(7.5)));
    Blob a = blob(ImageSide::Left, 1000, 0.30);
    a.position_robot_m = {w.x(), w.y(), 0.1};
    drv.step({a});
    Blob b = a;
    if (drive_between) {
      drv.s.x_m = 0.10;
      b.position_robot_m = {w.x() - 0.10, w.y(), 0.1};
    } else {
      drv.s.heading_rad = deg(15.0);
      b.side = ImageSide::Right;
      b.position_robot_m = {w.x() * std::cos(deg(15.0)) + w.y() * std::sin(deg(15.0)),
                            -w.x() * std::sin(deg(15.0)) + w.y() * std::cos(deg(15.0)), 0.1};
    }
    drv.step({b});
    drv.s.heading_rad = 0.0;
    for (int i = 0; i < 20; ++i) {
      if (drv.step(kNone).reason == Reason::MemoryBlocked) return true;
    }
    return false;
  };
  CHECK_FALSE(memory_blocks(false));
  CHECK(memory_blocks(true));
}

TEST_CASE("navigation: weak vision, the memory's corridor check applies to weak frames only",
          "[navigation][weak]") {
  // The smooth wall of the first weak-vision case, heard twice at 0.6 m, then silent; the view
  // turns good (both halves 0.6) within weak_hold_ms of the last weak frame.
  const auto run = [](ViewCoverage after) {
    NavigationParams p = blind_params();
    p.weak_leg_m = 0.0;
    p.weak_hold_ms = 2000;
    BlindDriver drv = glancing_wall(p, {0.5, 0.25}, after);
    Decision d;
    for (int i = 0; i < 40; ++i) {
      d = drv.move();
      if (d.action != Action::Forward) break;
    }
    return std::make_pair(d, drv.s.x_m);
  };
  const auto [weak_d, weak_x] = run({0.5, 0.25});
  CHECK(weak_d.reason == Reason::MemoryBlocked);
  CHECK(weak_x < 0.35);
  // Seen well: vision decides (the hold keeps only the look-turn legs going).
  const auto [good_d, good_x] = run({0.6, 0.6});
  CHECK(good_d.action == Action::Forward);
  CHECK(good_x > 0.35);
}

TEST_CASE(
    "navigation: seeing well, a leg remembered beside a front corner blocks (out-of-view guard)",
    "[navigation][near]") {
  // A thin leg 0.45 m ahead and 0.16 m left of the start: beside the footprint (half width
  // 0.14 m), inside the corridor's margin. While it is in view (more than 0.25 m ahead) it shows
  // up as a blob in every second frame only, so vision never turns for it; then it leaves the
  // view at the front corner. The views are good all the time (no weak or unknown half).
  Blob leg = blob(ImageSide::Left, 900, 0.30);
  const auto run = [&](double near_guard_m) {
    NavigationParams p;
    p.stall_timeout_ms = 0;
    p.forward_blocked_ms = 0;
    p.near_guard_m = near_guard_m;
    BlindDriver drv(p);
    drv.view = {0.8, 0.8};
    drv.speed_mps = 0.2;
    REQUIRE(drv.start_forward() > 0);
    Decision d;
    for (int i = 0; i < 40; ++i) {
      Blob b = leg;
      b.position_robot_m = {0.45 - drv.s.x_m, 0.16, 0.1};
      const bool seen = i % 2 == 0 && b.position_robot_m.x() > 0.25;
      d = drv.move(seen ? std::vector<Blob>{b} : kNone);
      if (d.action != Action::Forward) break;
    }
    return std::make_pair(d, drv.s.x_m);
  };
  const auto [d, x] = run(0.10);
  CHECK(d.reason == Reason::MemoryBlocked);
  CHECK(d.action == Action::TurnRight);  // away from the leg
  CHECK(x < 0.45 - 0.16);                // before the front corner reaches it
  const auto [d_off, x_off] = run(0.0);  // without the guard vision's "clear" drives into it
  CHECK(d_off.action == Action::Forward);
  CHECK(x_off > 0.45 - 0.16);
}

TEST_CASE("navigation: seeing well, a near side echo the sonar then loses still blocks",
          "[navigation][near]") {
  // The left sonar hears a leg at 120 mm (a sonar stop), then misses it (off the cone's axis):
  // the leg is 0.25 m ahead of the origin, 0.13 m left, in front of the left corner.
  const auto run = [](double near_guard_m) {
    NavigationParams p;
    p.stall_timeout_ms = 0;
    p.near_guard_m = near_guard_m;
    Driver drv(p);
    drv.view = {0.8, 0.8};
    REQUIRE(drv.start_forward() > 0);
    drv.s.sonar_mm = {120, kSonarNoEcho, kSonarNoEcho};
    drv.step(kNone);
    const Decision stop = drv.step(kNone);
    REQUIRE(stop.action == Action::Stop);
    drv.s.sonar_mm = {kSonarNoEcho, kSonarNoEcho, kSonarNoEcho};
    Decision d;
    for (int i = 0; i < 20; ++i) {
      d = drv.step(kNone);
      if (d.action != Action::Stop) break;
    }
    return d;
  };
  const Decision d = run(0.10);
  CHECK(d.reason == Reason::MemoryBlocked);
  CHECK(d.action == Action::TurnRight);
  const Decision d_off = run(0.0);
  CHECK(d_off.action == Action::Forward);
  CHECK(d_off.reason == Reason::PathClear);
}
