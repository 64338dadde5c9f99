// Host unit tests of the firmware logic (firmware/common/fwlogic): the exact sources the boards
// run, compiled for the host.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <random>

#include "fwlogic/encoder_reporter.hpp"
#include "fwlogic/heading.hpp"
#include "fwlogic/heading_pid.hpp"
#include "fwlogic/motion_controller.hpp"
#include "fwlogic_test_util.hpp"

using namespace svnav;
using svnav::test::deliver;
using svnav::test::drain;
using svnav::test::drive;
using svnav::test::messages;

namespace {

// Runs the controller with 1 ms steps from `from` to `to` (exclusive), feeding the sonar
// results the schedule asks for from `range_mm` (echo time = 5.8 us per mm) and a fixed heading.
struct Bench {
  fw::MotionController c;
  FrameStreamDecoder decoder;
  std::vector<proto::Frame> frames;
  std::uint16_t range_mm[3] = {1000, 1000, 1000};
  std::uint16_t heading = 9000;
  std::uint32_t now = 0;
  std::uint32_t last_heartbeat = 0;
  std::vector<int> triggered;

  // Board clock starting at `start_ms` (the controller only takes differences, so it may wrap).
  explicit Bench(std::uint32_t start_ms = 0) : now(start_ms) {
    c.begin(now, 1);
    c.set_heading(heading, now);
  }
  void run_to(std::uint32_t t, bool feed_host = true) { run_for(t > now ? t - now : 0, feed_host); }
  void run_for(std::uint32_t ms, bool feed_host = true) {
    for (std::uint32_t end = now + ms; now != end; ++now) {
      if (feed_host && now % 50 == 0) {
        proto::Heartbeat hb;
        hb.host_ms = now;
        deliver(c, hb, now);
        last_heartbeat = now;
      }
      c.set_heading(heading, now);
      c.update(now);
      const int s = c.take_sonar_trigger();
      if (s >= 0) {
        triggered.push_back(s);
        c.sonar_echo(static_cast<std::uint8_t>(s),
                     static_cast<std::uint16_t>(range_mm[s] * 58 / 10), now);
      }
      for (const proto::Frame& f : drain(c.link(), decoder)) frames.push_back(f);
    }
  }
  template <class M>
  void send(const M& m) {
    deliver(c, m, now);
    for (const proto::Frame& f : drain(c.link(), decoder)) frames.push_back(f);
  }
  std::vector<proto::Event> events(std::uint8_t kind) const {
    std::vector<proto::Event> out;
    for (const proto::Event& e : messages<proto::Event>(frames)) {
      if (e.kind == kind) out.push_back(e);
    }
    return out;
  }
};

}  // namespace

// ---- heading arithmetic --------------------------------------------------------------------

TEST_CASE("heading_from_field matches atan2 within 0.02 deg over the full circle", "[fwlogic]") {
  double worst = 0.0;
  for (int tenth = 0; tenth < 3600; ++tenth) {
    for (double mag : {100.0, 500.0, 2000.0, 30000.0}) {
      const double a = tenth * 0.1 * M_PI / 180.0;
      const auto x = static_cast<std::int16_t>(std::lround(mag * std::cos(a)));
      const auto y = static_cast<std::int16_t>(std::lround(mag * std::sin(a)));
      double expect = std::atan2(static_cast<double>(y), static_cast<double>(x)) * 180 / M_PI;
      if (expect < 0) expect += 360.0;
      const double got = fw::heading_from_field(x, y) / 100.0;
      double err = std::fabs(got - expect);
      if (err > 180.0) err = 360.0 - err;
      worst = std::max(worst, err);
    }
  }
  CHECK(worst <= 0.02);
  CHECK(fw::heading_from_field(0, 0) == proto::kHeadingInvalid);
  CHECK(fw::heading_from_field(100, 0) == 0);
  CHECK(fw::heading_from_field(0, 100) == 9000);  // field to the left: facing east
  CHECK(fw::heading_from_field(-100, 0) == 18000);
  CHECK(fw::heading_from_field(0, -100) == 27000);
}

TEST_CASE("field_strength is the rounded-down length of (x, y) over the whole register range",
          "[fwlogic]") {
  for (int x = -2048; x <= 2047; x += 7) {
    for (int y = -2048; y <= 2047; y += 13) {
      const double length = std::sqrt(static_cast<double>(x) * x + static_cast<double>(y) * y);
      const auto got =
          fw::field_strength(static_cast<std::int16_t>(x), static_cast<std::int16_t>(y));
      REQUIRE(got == static_cast<std::uint16_t>(std::floor(length)));
    }
  }
  CHECK(fw::field_strength(0, 0) == 0);
  CHECK(fw::field_strength(3, 4) == 5);
  CHECK(fw::field_strength(-2048, -2048) == 2896);
  CHECK(fw::field_strength(-4096, -4096) == 5792);  // overflow values: still exact
}

TEST_CASE("heading_error_cdeg takes the short way round and heading_add_cdeg wraps", "[fwlogic]") {
  CHECK(fw::heading_error_cdeg(1000, 35000) == 2000);
  CHECK(fw::heading_error_cdeg(35000, 1000) == -2000);
  CHECK(fw::heading_error_cdeg(18000, 0) == -18000);
  CHECK(fw::heading_error_cdeg(0, 0) == 0);
  CHECK(fw::heading_add_cdeg(35000, 2000) == 1000);
  CHECK(fw::heading_add_cdeg(500, -9000) == 27500);
  CHECK(fw::heading_add_cdeg(0, -36000 * 3) == 0);
}

// ---- PID -----------------------------------------------------------------------------------

TEST_CASE("HeadingPid: proportional sign, saturation, integral windup limit, derivative damping",
          "[fwlogic]") {
  fw::HeadingPid pid;
  pid.configure(400, 0, 0, 80);        // 4 counts per degree
  CHECK(pid.step(1000, 0, 20) == 40);  // 10 deg clockwise of us -> +40 (left faster)
  CHECK(pid.step(-500, 0, 20) == -20);
  CHECK(pid.step(9000, 0, 20) == 80);  // saturates
  CHECK(pid.step(-9000, 0, 20) == -80);

  pid.configure(0, 100, 0, 50);  // 1 count per degree-second
  int u = 0;
  for (int i = 0; i < 50; ++i) u = pid.step(1000, 0, 20);  // 10 deg for 1 s -> 10 counts
  CHECK(u == Approx(10).margin(1));
  for (int i = 0; i < 1000; ++i) u = pid.step(1000, 0, 20);
  CHECK(u == 50);  // integral clamped at the limit
  CHECK(pid.integral_pwm() == 50);
  pid.reset();
  CHECK(pid.integral_pwm() == 0);

  pid.configure(0, 0, 100, 80);  // 1 count per degree/s
  pid.step(0, 0, 20);
  // Heading moved 1 deg clockwise in 20 ms = 50 deg/s -> -50 counts.
  CHECK(pid.step(0, 100, 20) == -50);
}

// ---- motion controller ---------------------------------------------------------------------

TEST_CASE("MotionController: validate names the first field out of range", "[fwlogic]") {
  proto::Config c = fw::MotionController::default_config();
  CHECK(fw::MotionController::validate(c) == 0);
  proto::Config bad = c;
  bad.stop_distance_mm = 20;
  CHECK(fw::MotionController::validate(bad) == 4);
  bad = c;
  bad.watchdog_ms = 50;
  CHECK(fw::MotionController::validate(bad) == 5);
  bad = c;
  bad.sonar_slot_ms = 200;
  CHECK(fw::MotionController::validate(bad) == 6);
  bad = c;
  bad.status_period_ms = 101;  // STATUS must stay >= 10 Hz
  CHECK(fw::MotionController::validate(bad) == 7);
  bad = c;
  bad.turn_tolerance_cdeg = 10;
  CHECK(fw::MotionController::validate(bad) == 8);
}

TEST_CASE("MotionController: HELLO at start, STATUS at 20 Hz, sonar round robin per slot",
          "[fwlogic]") {
  Bench b;
  b.run_to(1000);
  const auto hellos = messages<proto::Hello>(b.frames);
  REQUIRE(hellos.size() == 1);
  CHECK(hellos[0].board_id == proto::kBoardMotion);
  CHECK(hellos[0].schema_hash == proto::kSchemaHash);
  CHECK(hellos[0].reset_flags == 1);
  CHECK(messages<proto::Status>(b.frames).size() == 19);  // at 50, 100, ..., 950 ms
  // One trigger every 25 ms, cycling left, centre, right.
  REQUIRE(b.triggered.size() == 40);
  for (std::size_t i = 0; i < b.triggered.size(); ++i) {
    CHECK(b.triggered[i] == static_cast<int>(i % 3));
  }
  const proto::Status last = messages<proto::Status>(b.frames).back();
  CHECK(last.sonar_mm[1] == 1000);
  CHECK(last.heading_cdeg == 9000);
  CHECK(last.state == proto::kStateIdle);
}

TEST_CASE("MotionController: forward drive sets both motors and the PID steers back", "[fwlogic]") {
  Bench b;
  b.run_to(100);
  b.send(drive(proto::kActionForward, 150, 1, 9000));
  CHECK(b.c.state() == proto::kStateForward);
  CHECK(b.c.outputs().left.pwm == 150);
  CHECK(b.c.outputs().right.pwm == 150);
  CHECK(b.c.outputs().left.dir == 1);
  // Robot points 10 deg counter-clockwise of the target: turn clockwise, left side faster.
  b.heading = 8000;
  b.run_to(200);
  CHECK(b.c.outputs().left.pwm > 150);
  CHECK(b.c.outputs().right.pwm < 150);
  // And the other way round.
  b.heading = 10000;
  b.run_to(400);
  CHECK(b.c.outputs().left.pwm < 150);
  CHECK(b.c.outputs().right.pwm > 150);
  // Hold-current-heading: the target latches the heading at command start.
  b.heading = 4500;
  b.run_to(420);
  b.send(drive(proto::kActionForward, 120, 2));
  CHECK(b.c.target_heading() == 4500);
}

TEST_CASE("MotionController: sonar e-stop, EVENT, refused until a new command and a clear path",
          "[fwlogic]") {
  Bench b;
  b.run_to(100);
  b.send(drive(proto::kActionForward, 150, 7, 9000));
  b.run_to(150);
  REQUIRE(b.c.state() == proto::kStateForward);
  b.range_mm[1] = 150;  // obstacle at 15 cm in front
  std::uint32_t stopped = 0;
  while (b.now < 400 && b.c.outputs().left.pwm != 0) b.run_to(b.now + 1);
  stopped = b.now;
  CHECK(b.c.state() == proto::kStateEStop);
  // Two readings in a row (kStopReadings): within two sonar cycles, never on the first.
  CHECK(stopped - 150 <= 2 * 3 * 25 + 1);
  CHECK(stopped - 150 > 25);
  const auto estops = b.events(proto::kEventEStopSonar);
  REQUIRE(estops.size() == 1);
  CHECK(estops[0].detail == proto::kSonarCentre);
  CHECK(estops[0].value == 150);
  CHECK(estops[0].state == proto::kStateEStop);

  // The host keeps repeating the old command: nothing moves, even after the path clears.
  b.range_mm[1] = 1000;
  for (int i = 0; i < 5; ++i) {
    b.send(drive(proto::kActionForward, 150, 7, 9000));
    b.run_to(b.now + 40);
  }
  CHECK(b.c.outputs().left.pwm == 0);
  CHECK(b.c.state() == proto::kStateEStop);

  // A new command while blocked is refused (once), and accepted when the path is clear.
  b.range_mm[1] = 120;
  b.run_to(b.now + 100);
  b.send(drive(proto::kActionForward, 150, 8, 9000));
  b.send(drive(proto::kActionForward, 150, 8, 9000));
  CHECK(b.c.outputs().left.pwm == 0);
  CHECK(b.events(proto::kEventCommandRefused).size() == 1);
  CHECK(b.events(proto::kEventCommandRefused)[0].value == proto::kRefusePathBlocked);
  b.range_mm[1] = 1000;
  b.run_to(b.now + 100);
  b.send(drive(proto::kActionForward, 150, 8, 9000));
  CHECK(b.c.state() == proto::kStateForward);
  CHECK(b.c.outputs().left.pwm == 150);
  CHECK(b.events(proto::kEventEStopCleared).size() == 1);
}

TEST_CASE("MotionController: one short sonar reading does not e-stop; two in a row do",
          "[fwlogic]") {
  Bench b;
  b.run_to(100);
  b.send(drive(proto::kActionForward, 150, 7, 9000));
  b.run_to(120);
  REQUIRE(b.c.state() == proto::kStateForward);
  const auto echo = [&](std::uint8_t i, std::uint16_t mm) {
    b.c.sonar_echo(i, static_cast<std::uint16_t>(mm * 58 / 10), b.now);
  };
  echo(1, 150);  // a false short reading
  CHECK(b.c.state() == proto::kStateForward);
  CHECK(b.c.outputs().left.pwm == 150);
  CHECK(b.c.sonar_mm(1) == 150);  // still reported as measured
  echo(1, 1000);                  // the next reading of that sensor is far: cleared
  echo(1, 150);
  CHECK(b.c.state() == proto::kStateForward);
  echo(0, 150);  // short readings of different sensors do not add up
  CHECK(b.c.state() == proto::kStateForward);
  echo(0, 1000);
  echo(1, 1000);
  // Short, no echo (a missed ping), short: stops.
  echo(2, 150);
  b.c.sonar_echo(2, fw::MotionController::kEchoNone, b.now);
  CHECK(b.c.state() == proto::kStateForward);
  echo(2, 160);
  CHECK(b.c.state() == proto::kStateEStop);
  CHECK(b.c.outputs().left.pwm == 0);
  b.run_for(1);  // collects the EVENT frame
  REQUIRE(b.events(proto::kEventEStopSonar).size() == 1);
  CHECK(b.events(proto::kEventEStopSonar)[0].detail == proto::kSonarRight);
  CHECK(b.events(proto::kEventEStopSonar)[0].value == 160);
  // Short, two missed pings, short: the misses clear it (nothing confirmed the first reading).
  echo(2, 1000);
  b.send(drive(proto::kActionForward, 150, 8, 9000));
  REQUIRE(b.c.state() == proto::kStateForward);
  echo(1, 150);
  b.c.sonar_echo(1, fw::MotionController::kEchoNone, b.now);
  b.c.sonar_echo(1, fw::MotionController::kEchoNone, b.now);
  echo(1, 150);
  CHECK(b.c.state() == proto::kStateForward);
  echo(1, 150);  // confirmed
  CHECK(b.c.state() == proto::kStateEStop);
  // A new FORWARD is refused while the latest reading of a sensor is short (starting is not
  // debounced), and accepted on the repeat after a far reading.
  b.send(drive(proto::kActionForward, 150, 9, 9000));
  CHECK(b.c.outputs().left.pwm == 0);
  echo(1, 1000);
  echo(0, 150);
  b.send(drive(proto::kActionForward, 150, 9, 9000));
  CHECK(b.c.outputs().left.pwm == 0);
  echo(0, 1000);
  b.send(drive(proto::kActionForward, 150, 9, 9000));
  CHECK(b.c.outputs().left.pwm == 150);
}

TEST_CASE("MotionController: turning in place is allowed next to an obstacle", "[fwlogic]") {
  Bench b;
  b.range_mm[0] = 100;
  b.run_to(100);
  b.send(drive(proto::kActionTurnRight, 120, 1));
  b.run_to(300);
  CHECK(b.c.state() == proto::kStateTurnRight);
  CHECK(b.c.outputs().left.dir == 1);
  CHECK(b.c.outputs().right.dir == -1);
  CHECK(b.c.outputs().left.pwm == 120);
}

TEST_CASE("MotionController: cliff stops forward motion and latches the e-stop", "[fwlogic]") {
  Bench b;
  b.run_to(100);
  b.send(drive(proto::kActionForward, 150, 1, 9000));
  b.c.set_cliff(proto::kCliffLeft, b.now);
  CHECK(b.c.outputs().left.pwm == 0);
  CHECK(b.c.outputs().right.pwm == 0);
  CHECK(b.c.state() == proto::kStateEStop);
  b.run_to(b.now + 1);
  REQUIRE(b.events(proto::kEventEStopCliff).size() == 1);
  CHECK(b.events(proto::kEventCliffOn).size() == 1);
  CHECK((b.c.flags() & proto::kFlagCliff) != 0);
  // The flag clears 50 ms after the floor is back; a new command may then drive.
  for (std::uint32_t end = b.now + 60; b.now < end;) {
    b.c.set_cliff(0, b.now);
    b.run_to(b.now + 1);
  }
  CHECK((b.c.flags() & proto::kFlagCliff) == 0);
  CHECK(b.events(proto::kEventCliffOff).size() == 1);
  b.send(drive(proto::kActionForward, 150, 2, 9000));
  CHECK(b.c.state() == proto::kStateForward);
}

TEST_CASE("MotionController: watchdog stops at exactly watchdog_ms and resumes on the repeat",
          "[fwlogic]") {
  Bench b;
  b.run_to(100);
  b.send(drive(proto::kActionForward, 150, 3, 9000));
  const std::uint32_t last_frame = b.now;
  b.run_to(last_frame + 499, false);
  CHECK(b.c.outputs().left.pwm == 150);
  b.run_to(last_frame + 501, false);
  CHECK(b.c.outputs().left.pwm == 0);
  CHECK(b.c.state() == proto::kStateWatchdog);
  const auto trips = b.events(proto::kEventWatchdogStop);
  REQUIRE(trips.size() == 1);
  CHECK(trips[0].board_ms == last_frame + 500);
  // The host comes back repeating the same command: it resumes.
  b.send(drive(proto::kActionForward, 150, 3, 9000));
  CHECK(b.c.state() == proto::kStateForward);
  CHECK(b.events(proto::kEventWatchdogCleared).size() == 1);
}

TEST_CASE("MotionController: sonar slots, STATUS and the watchdog keep time across the clock wrap",
          "[fwlogic]") {
  Bench b(std::numeric_limits<std::uint32_t>::max() - 999);  // wraps 1 s in
  b.run_for(100);
  b.send(drive(proto::kActionForward, 150, 1, 9000));
  const std::size_t triggers0 = b.triggered.size();
  const std::uint32_t t0 = b.now;
  const std::size_t status0 = messages<proto::Status>(b.frames).size();
  b.run_for(650);
  CHECK(b.triggered.size() - triggers0 == 26);  // 650 ms / 25 ms slots
  for (std::size_t i = 1; i < b.triggered.size(); ++i) {
    CHECK(b.triggered[i] == (b.triggered[i - 1] + 1) % 3);
  }
  CHECK(messages<proto::Status>(b.frames).size() - status0 == 13);  // 650 ms / 50 ms
  CHECK(b.c.outputs().left.pwm > 0);
  // The host falls silent 250 ms before the wrap; the watchdog counts 500 ms across it.
  const std::uint32_t last_frame = b.last_heartbeat;
  b.run_for(last_frame + 499 - b.now, false);
  CHECK(b.c.state() == proto::kStateForward);
  b.run_for(2, false);
  CHECK(b.c.state() == proto::kStateWatchdog);
  const auto trips = b.events(proto::kEventWatchdogStop);
  REQUIRE(trips.size() == 1);
  CHECK(trips[0].board_ms == last_frame + 500u);
  CHECK(trips[0].board_ms < 1000u);  // after the wrap
  CHECK(trips[0].value == 500);
  b.run_for(200);
  const std::uint32_t elapsed = b.now - t0;  // across the wrap
  CHECK(elapsed > 1300u);
  CHECK(b.triggered.size() - triggers0 == Approx(elapsed / 25.0).margin(1.0));
}

TEST_CASE("MotionController: 90 degree turn by the compass ends within tolerance", "[fwlogic]") {
  Bench b;
  b.heading = 35000;  // turning right from 350 deg crosses north
  b.run_to(100);
  b.send(drive(proto::kActionTurn90Right, 160, 1));
  CHECK(b.c.target_heading() == 8000);
  // Simple plant: heading rate proportional to the differential PWM.
  while (b.now < 5000 && b.c.state() == proto::kStateTurnRight) {
    const int diff = b.c.outputs().left.dir * b.c.outputs().left.pwm -
                     b.c.outputs().right.dir * b.c.outputs().right.pwm;
    b.heading = fw::heading_add_cdeg(b.heading, diff / 8);  // ~40 deg/s at full speed
    b.run_to(b.now + 1);
  }
  CHECK(b.c.state() == proto::kStateIdle);
  const auto done = b.events(proto::kEventTurnDone);
  REQUIRE(done.size() == 1);
  CHECK(std::abs(fw::heading_error_cdeg(8000, done[0].value)) <= 300);
  // Repeats of the finished command do not start another turn.
  b.send(drive(proto::kActionTurn90Right, 160, 1));
  CHECK(b.c.state() == proto::kStateIdle);
}

TEST_CASE("MotionController: heading turns are refused without a compass", "[fwlogic]") {
  Bench b;
  b.run_to(50);
  b.c.set_heading(proto::kHeadingInvalid, b.now);
  b.send(drive(proto::kActionTurn90Left, 150, 1));
  CHECK(b.c.state() == proto::kStateIdle);
  REQUIRE(b.events(proto::kEventCommandRefused).size() == 1);
  CHECK(b.events(proto::kEventCommandRefused)[0].value == proto::kRefuseNoCompass);
  CHECK((b.c.flags() & proto::kFlagCompassFault) != 0);
  // Forward still works, open loop.
  b.send(drive(proto::kActionForward, 100, 2));
  CHECK(b.c.state() == proto::kStateForward);
  CHECK(b.c.outputs().left.pwm == 100);
}

TEST_CASE("MotionController: CONFIG is validated and acknowledged with the active values",
          "[fwlogic]") {
  Bench b;
  proto::Config c = fw::MotionController::default_config();
  c.stop_distance_mm = 300;
  c.status_period_ms = 20;
  b.send(c);
  auto acks = messages<proto::ConfigAck>(b.frames);
  REQUIRE(acks.size() == 1);
  CHECK(acks[0].result == 0);
  CHECK(acks[0].config.stop_distance_mm == 300);
  CHECK(b.c.config().status_period_ms == 20);
  c.watchdog_ms = 10;
  b.send(c);
  acks = messages<proto::ConfigAck>(b.frames);
  REQUIRE(acks.size() == 2);
  CHECK(acks[1].result == 5);
  CHECK(acks[1].config.watchdog_ms == 500);  // unchanged
  b.run_to(1000);
  CHECK(messages<proto::Status>(b.frames).size() >= 49);  // 50 Hz now
}

TEST_CASE("MotionController: survives garbage and answers the next valid frame", "[fwlogic]") {
  Bench b;
  std::mt19937 rng(5);
  for (int i = 0; i < 5000; ++i) b.c.receive(static_cast<std::uint8_t>(rng()), 0);
  b.send(proto::HelloRequest());
  CHECK(messages<proto::Hello>(b.frames).size() == 2);  // boot + answer
  b.run_to(60);
  const auto st = messages<proto::Status>(b.frames);
  REQUIRE(!st.empty());
  CHECK(st.back().rx_errors > 0);
  CHECK(st.back().rx_frames >= 1);
}

TEST_CASE("FrameLink: answers HELLO_REQUEST of any version and drops frames that do not fit",
          "[fwlogic]") {
  fw::FrameLink link(proto::kBoardEncoder);
  link.begin(0, 0);
  FrameStreamDecoder dec;
  CHECK(messages<proto::Hello>(drain(link, dec)).size() == 1);
  // A HELLO_REQUEST of protocol version 9.
  std::uint8_t raw[proto::kHeaderSize + proto::kCrcSize] = {9, 0, proto::kMsgHelloRequest, 0};
  proto::put_u16(raw + 4, proto::crc16_mcrf4xx(raw, 4));
  std::uint8_t wire[16] = {0};
  const std::size_t n = proto::cobs_encode(raw, sizeof raw, wire + 1) + 2;
  const proto::Frame* returned = nullptr;
  for (std::size_t i = 0; i < n; ++i) {
    const proto::Frame* f = link.receive(wire[i], 5);
    if (f) returned = f;
  }
  CHECK(returned == nullptr);  // not our version: not handed to the board logic
  CHECK(messages<proto::Hello>(drain(link, dec)).size() == 1);
  proto::Odometry o{};
  int sent = 0;
  while (link.send(o)) ++sent;
  const int frame_bytes = static_cast<int>(encode_frame(0, o).size());
  CHECK(sent == static_cast<int>(fw::FrameLink::kTxCapacity - 1) / frame_bytes);  // whole frames
  CHECK(static_cast<int>(link.tx().size()) == sent * frame_bytes);
  CHECK(link.tx_dropped() == 1);
}

// ---- encoder reporter ----------------------------------------------------------------------

TEST_CASE("EncoderReporter: ODOMETRY every 20 ms with the given counters, quadrature rule",
          "[fwlogic]") {
  fw::EncoderReporter r;
  r.begin(1000, 0);
  FrameStreamDecoder dec;
  std::vector<proto::Odometry> odo;
  for (std::uint32_t t = 1000; t < 2000; ++t) {
    r.update(t, static_cast<std::int32_t>(t) * 3, -static_cast<std::int32_t>(t));
    for (const auto& m : messages<proto::Odometry>(drain(r.link(), dec))) odo.push_back(m);
  }
  REQUIRE(odo.size() == 50);
  for (std::size_t i = 0; i < odo.size(); ++i) {
    CHECK(odo[i].board_ms == 1000 + 20 * i);
    CHECK(odo[i].left_ticks == static_cast<std::int32_t>(odo[i].board_ms) * 3);
    CHECK(odo[i].right_ticks == -static_cast<std::int32_t>(odo[i].board_ms));
  }
  CHECK(fw::quadrature_step(false) == 1);
  CHECK(fw::quadrature_step(true) == -1);
  // Counters wrap as int32; the host takes int32 differences.
  const std::int32_t before = INT32_MAX - 1;
  const std::int32_t after = static_cast<std::int32_t>(static_cast<std::uint32_t>(before) + 5u);
  CHECK(static_cast<std::int32_t>(static_cast<std::uint32_t>(after) -
                                  static_cast<std::uint32_t>(before)) == 5);
}
