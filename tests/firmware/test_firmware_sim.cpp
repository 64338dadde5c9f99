// The real firmware ELFs on simulated ATmega328Ps (src/avrsim on libsimavr), in simulated time:
// every scenario of the firmware specification, each asserting measured values.
#include <catch2/catch.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <thread>

#include "avrsim.hpp"
#include "firmware_bench.hpp"
#include "fwlogic_test_util.hpp"
#include "svnav/error.hpp"
#include "svnav/link.hpp"

using namespace svnav;
using avrsim::Side;
using namespace svnav::test;

TEST_CASE("both boards say HELLO at reset and on request", "[firmware]") {
  MotionBench m("motion_board");
  EncoderBench e("encoder_board");
  m.run_until(50 * kMs);
  e.run_until(50 * kMs);
  const auto hm = m.received<proto::Hello>();
  const auto he = e.received<proto::Hello>();
  REQUIRE(hm.size() == 1);
  REQUIRE(he.size() == 1);
  CHECK(hm[0].board_id == proto::kBoardMotion);
  CHECK(he[0].board_id == proto::kBoardEncoder);
  for (const proto::Hello& h : {hm[0], he[0]}) {
    CHECK(h.protocol_version == proto::kVersion);
    CHECK(h.schema_hash == proto::kSchemaHash);
    CHECK((h.reset_flags & 1) == 1);  // power-on reset
  }
  m.send(proto::HelloRequest());
  e.send(proto::HelloRequest());
  const std::int64_t asked = m.now();
  const std::int64_t answered = wait_for(
      m, [&] { return m.received<proto::Hello>().size() == 2; }, asked + 20 * kMs);
  e.run_for(10 * kMs);
  CHECK(answered > 0);
  CHECK(answered - asked < 5 * kMs);  // 6 + 23 bytes on the 115200 line: 2.5 ms
  CHECK(e.received<proto::Hello>().size() == 2);
}

TEST_CASE("encoder board counts exact ticks at top speed, 5x and 50x", "[firmware]") {
  // Top speed ~20 cm/s on ~8.5 cm wheels is ~0.75 rev/s: ~300 pulses/s at 400 pulses/rev.
  for (double rate : {300.0, 1500.0, 15000.0}) {
    INFO("pulse rate " << rate << " Hz");
    EncoderBench e("encoder_board");
    e.run_until(10 * kMs);
    const std::int64_t n_left = 1234, n_right = -987;
    e.board.emit_pulses(Side::kLeft, n_left, rate);
    e.board.emit_pulses(Side::kRight, n_right, rate * 0.83);  // both wheels at once, unequal
    const double seconds = n_left / rate * 1.3 + 0.1;
    e.run_for(static_cast<std::int64_t>(seconds * 1e9));
    REQUIRE_FALSE(e.board.busy(Side::kLeft));
    REQUIRE_FALSE(e.board.busy(Side::kRight));
    CHECK(e.board.pulses_emitted(Side::kLeft) == n_left);
    const auto odo = e.received<proto::Odometry>();
    REQUIRE(!odo.empty());
    CHECK(odo.back().left_ticks == n_left);
    CHECK(odo.back().right_ticks == n_right);
  }
}

TEST_CASE("encoder board sends ODOMETRY at 50 Hz with the board clock", "[firmware]") {
  EncoderBench e("encoder_board");
  e.board.set_wheel_rate(Side::kLeft, 400.0);  // one revolution per second
  e.run_until(2 * avrsim::kSecondNs + kMs);
  const auto odo = e.received<proto::Odometry>(avrsim::kSecondNs);
  CHECK(odo.size() == 50);
  REQUIRE(odo.size() >= 2);
  CHECK(odo[1].board_ms - odo[0].board_ms == 20);
  const double ticks_per_s = (odo.back().left_ticks - odo.front().left_ticks) /
                             ((odo.back().board_ms - odo.front().board_ms) / 1000.0);
  CHECK(ticks_per_s == Approx(400.0).epsilon(0.01));
}

TEST_CASE("DRIVE forward sets PWM on both motors and the heading PID steers the right way",
          "[firmware]") {
  MotionBench b("motion_board");
  start_forward(b, 1);
  const avrsim::MotorReadback l = b.board.motor(Side::kLeft), r = b.board.motor(Side::kRight);
  CHECK(l.pwm == 150);
  CHECK(r.pwm == 150);
  CHECK(l.duty == Approx(151.0 / 256.0));
  CHECK(l.direction == 1);
  CHECK(r.direction == 1);
  // The robot now points 10 deg counter-clockwise of its target: it must turn clockwise, so
  // the left side runs faster.
  b.board.set_heading_deg(80.0);
  b.run_for(200 * kMs);
  const int left_fast = b.board.motor(Side::kLeft).pwm,
            right_slow = b.board.motor(Side::kRight).pwm;
  CHECK(left_fast > 150);
  CHECK(right_slow < 150);
  CHECK(left_fast - 150 == 150 - right_slow);  // symmetric correction
  // 10 deg clockwise of the target: the right side runs faster.
  b.board.set_heading_deg(100.0);
  b.run_for(300 * kMs);
  CHECK(b.board.motor(Side::kRight).pwm > 150);
  CHECK(b.board.motor(Side::kLeft).pwm < 150);
  // STATUS reports what the pins show.
  const proto::Status st = b.received<proto::Status>().back();
  CHECK(st.pwm_left == b.board.motor(Side::kLeft).signed_pwm());
  CHECK(st.pwm_right == b.board.motor(Side::kRight).signed_pwm());
  CHECK(st.heading_cdeg == Approx(10000).margin(30));  // 240-count field: +-0.2 deg
  CHECK(st.compass_field == Approx(240).margin(1));    // its strength, from the same registers
  CHECK(st.state == proto::kStateForward);
}

TEST_CASE("obstacle at 15 cm on the centre sonar stops the motors within two sonar cycles",
          "[firmware]") {
  MotionBench b("motion_board");
  const std::int64_t cycle = 3 * 25 * kMs;  // default slot 25 ms, three sensors
  std::vector<double> latency_ms;
  std::uint16_t id = 1;
  // Obstacle appearing at 8 phases across the sonar cycle, from just after a centre trigger
  // (the worst case: that ping already left) on.
  for (int phase = 0; phase < 8; ++phase) {
    start_forward(b, id++);
    const std::int64_t previous = b.board.sonar(1).last_trigger_ns;
    REQUIRE(wait_for(
                b, [&] { return b.board.sonar(1).last_trigger_ns != previous; },
                b.now() + 2 * cycle, 20 * kUs) > 0);
    b.run_until(b.board.sonar(1).last_trigger_ns + phase * cycle / 8 + 200 * kUs);
    const std::int64_t t0 = b.now();
    b.board.set_sonar_range_mm(1, 150.0);
    const std::int64_t stopped = wait_for(
        b, [&] { return motors_off(b.board); }, t0 + 3 * cycle);
    REQUIRE(stopped > 0);
    latency_ms.push_back((stopped - t0) / 1e6);
    // Two readings (fw::MotionController::kStopReadings): up to one cycle until the first
    // ping that sees it, one more for the confirming ping, + echo (0.9 ms) + trigger delay.
    CHECK(stopped - t0 <= 2 * cycle + 2 * kMs);
    CHECK(stopped - t0 >= cycle - 2 * kMs);  // never on the first short reading
    b.run_for(5 * kMs);
    const auto estops = b.events(proto::kEventEStopSonar);
    REQUIRE(estops.size() == static_cast<std::size_t>(phase + 1));
    CHECK(estops.back().detail == proto::kSonarCentre);
    CHECK(estops.back().value >= 148);
    CHECK(estops.back().value <= 151);
    CHECK(estops.back().state == proto::kStateEStop);
    b.board.set_sonar_range_mm(1, 1000.0);
    b.run_for(cycle + 5 * kMs);  // the centre sonar measures the clear path again
  }
  const double worst = *std::max_element(latency_ms.begin(), latency_ms.end());
  const double best = *std::min_element(latency_ms.begin(), latency_ms.end());
  WARN("e-stop latency, obstacle appearing to both PWM 0, simulated ms: best "
       << best << ", worst " << worst << " (sonar cycle " << cycle / 1e6 << " ms)");
  CHECK(worst <= 2 * cycle / 1e6 + 2.0);
}

TEST_CASE("a single false short sonar reading does not e-stop, two in a row do", "[firmware]") {
  MotionBench b("motion_board");
  const std::int64_t cycle = 3 * 25 * kMs;
  start_forward(b, 1);
  // The centre sonar answers 150 mm to the pings listed in `short_pings` (counted from 0 after
  // the script starts), 1 m to every other one; pings in `missed` get no echo at all.
  std::vector<int> short_pings, missed;
  int centre_pings = 0;
  b.board.set_echo_source([&](int index, std::int64_t) {
    if (index != 1) return 1000 * 5.8;
    const int k = centre_pings++;
    if (std::find(missed.begin(), missed.end(), k) != missed.end()) return 38000.0;
    const bool short_one =
        std::find(short_pings.begin(), short_pings.end(), k) != short_pings.end();
    return (short_one ? 150.0 : 1000.0) * 5.8;
  });
  const auto drive_for = [&](int pings) {
    const int until = centre_pings + pings;
    wait_for(
        b, [&] { return centre_pings >= until; }, b.now() + (pings + 1) * cycle, 20 * kUs);
    b.run_for(5 * kMs);  // the last echo ends and is evaluated
  };
  // One false short reading, then clear readings: the rover keeps driving.
  short_pings = {centre_pings + 1};
  drive_for(4);
  CHECK_FALSE(motors_off(b.board));
  CHECK(b.events(proto::kEventEStopSonar).empty());
  // Short, far, short: each one alone, still driving.
  short_pings = {centre_pings + 1, centre_pings + 3};
  drive_for(5);
  CHECK_FALSE(motors_off(b.board));
  CHECK(b.events(proto::kEventEStopSonar).empty());
  // Short, a missed ping (no echo), short: a missed ping does not clear a short reading.
  short_pings = {centre_pings + 1, centre_pings + 3};
  missed = {centre_pings + 2};
  drive_for(5);
  CHECK(motors_off(b.board));
  REQUIRE(b.events(proto::kEventEStopSonar).size() == 1);
  CHECK(b.events(proto::kEventEStopSonar)[0].detail == proto::kSonarCentre);
  // A new command with a clear path; then two short readings in a row stop it.
  missed.clear();
  b.send(drive(proto::kActionForward, 150, 2, 9000));
  b.run_for(30 * kMs);
  REQUIRE_FALSE(motors_off(b.board));
  short_pings = {centre_pings + 1, centre_pings + 2};
  drive_for(4);
  CHECK(motors_off(b.board));
  CHECK(b.events(proto::kEventEStopSonar).size() == 2);
  b.board.set_echo_source({});
}

TEST_CASE("after an e-stop forward is refused until a new command and a clear path", "[firmware]") {
  MotionBench b("motion_board");
  start_forward(b, 5);
  b.board.set_sonar_range_mm(0, 120.0);  // left sonar
  REQUIRE(wait_for(
              b, [&] { return motors_off(b.board); }, b.now() + 100 * kMs) > 0);
  // The host repeats its old command while the obstacle goes away: still stopped.
  b.board.set_sonar_range_mm(0, 1000.0);
  for (int i = 0; i < 6; ++i) {
    b.send(drive(proto::kActionForward, 150, 5, 9000));
    b.run_for(50 * kMs);
    CHECK(motors_off(b.board));
  }
  // A new command while blocked: refused with an EVENT.
  b.board.set_sonar_range_mm(0, 100.0);
  b.run_for(100 * kMs);
  b.send(drive(proto::kActionForward, 150, 6, 9000));
  b.run_for(20 * kMs);
  CHECK(motors_off(b.board));
  REQUIRE(b.events(proto::kEventCommandRefused).size() == 1);
  CHECK(b.events(proto::kEventCommandRefused)[0].value == proto::kRefusePathBlocked);
  // Clear path and a new command: it drives again.
  b.board.set_sonar_range_mm(0, 1000.0);
  b.run_for(100 * kMs);
  b.send(drive(proto::kActionForward, 150, 7, 9000));
  b.run_for(20 * kMs);
  CHECK(b.board.motor(Side::kLeft).pwm == 150);
  CHECK(b.events(proto::kEventEStopCleared).size() == 1);
}

TEST_CASE("a cliff under a front sensor stops the motors and sends an EVENT", "[firmware]") {
  MotionBench b("motion_board");
  start_forward(b, 1);
  const std::int64_t t0 = b.now();
  b.board.set_cliff(Side::kRight, true);
  const std::int64_t stopped = wait_for(
      b, [&] { return motors_off(b.board); }, t0 + 50 * kMs, 10 * kUs);
  REQUIRE(stopped > 0);
  WARN("cliff stop latency " << (stopped - t0) / 1e6 << " simulated ms");
  CHECK(stopped - t0 <= 1100 * kUs);  // the main loop runs at least every millisecond
  b.run_for(60 * kMs);                // one STATUS period
  const auto ev = b.events(proto::kEventEStopCliff);
  REQUIRE(ev.size() == 1);
  CHECK(ev[0].detail == proto::kCliffRight);
  const proto::Status st = b.received<proto::Status>().back();
  CHECK((st.flags & proto::kFlagCliff) != 0);
  CHECK((st.flags & proto::kFlagEStop) != 0);
  CHECK(st.cliff == proto::kCliffRight);
}

TEST_CASE("host silent: motors stop within the watchdog time plus one control period",
          "[firmware]") {
  MotionBench b("motion_board");
  start_forward(b, 1);
  const double after_ms = ms_from_silence_to_motors_off(b, 1);
  WARN("watchdog stop " << after_ms << " ms after the last host byte (watchdog 500 ms)");
  CHECK(after_ms >= 499.0);
  CHECK(after_ms <= 500.0 + 20.0);
  b.run_for(60 * kMs);  // one STATUS period
  REQUIRE(b.events(proto::kEventWatchdogStop).size() == 1);
  CHECK((b.received<proto::Status>().back().flags & proto::kFlagWatchdog) != 0);
}

TEST_CASE(
    "garbage and corrupted frames: the firmware keeps working and answers the next "
    "valid frame",
    "[firmware]") {
  MotionBench b("motion_board");
  b.host_alive = true;
  b.run_until(100 * kMs);
  std::mt19937 rng(3);
  int corrupted = 0;
  for (int round = 0; round < 40; ++round) {
    std::vector<std::uint8_t> junk(20 + rng() % 60);
    for (auto& x : junk) x = static_cast<std::uint8_t>(rng());
    b.board.mcu().uart_send(junk);
    // A DRIVE forward with one damaged byte must never be acted on.
    std::vector<std::uint8_t> bad = encode_frame(b.seq++, drive(proto::kActionForward, 200, 99));
    const std::size_t at = 1 + rng() % (bad.size() - 2);
    bad[at] = static_cast<std::uint8_t>(bad[at] ^ (1u << (rng() % 8)));
    if (bad[at] == 0) bad[at] = 0x5A;
    b.board.mcu().uart_send(bad);
    ++corrupted;
    b.run_for(20 * kMs);
    REQUIRE(motors_off(b.board));
  }
  const auto st_before = b.received<proto::Status>();
  REQUIRE(!st_before.empty());
  CHECK(st_before.back().rx_errors >= corrupted);
  CHECK(b.received<proto::Hello>().size() == 1);  // no reset happened
  // The next valid frames are answered.
  b.send(proto::HelloRequest());
  REQUIRE(wait_for(
              b, [&] { return b.received<proto::Hello>().size() == 2; }, b.now() + 10 * kMs) > 0);
  b.send(drive(proto::kActionForward, 120, 100));
  b.run_for(10 * kMs);
  CHECK(b.board.motor(Side::kLeft).pwm == 120);
  // STATUS never stopped: 20 Hz throughout the 0.8 s of noise.
  CHECK(b.received<proto::Status>(100 * kMs).size() >= 16);
}

TEST_CASE("90 degree turn by the compass, closed loop on the simulated board", "[firmware]") {
  MotionBench b("motion_board");
  double heading = 10.0;
  b.board.set_heading_deg(heading);
  b.host_alive = true;
  b.run_until(100 * kMs);
  b.send(drive(proto::kActionTurn90Left, 180, 1));
  // Plant: rotation rate proportional to the PWM difference, ~45 deg/s at 180.
  const std::int64_t t_end = b.now() + 6 * avrsim::kSecondNs;
  while (b.now() < t_end && b.events(proto::kEventTurnDone).empty()) {
    const int diff =
        b.board.motor(Side::kLeft).signed_pwm() - b.board.motor(Side::kRight).signed_pwm();
    heading += diff / 360.0 * 45.0 * 0.001;
    b.board.set_heading_deg(heading);
    b.run_for(kMs);
  }
  const auto done = b.events(proto::kEventTurnDone);
  REQUIRE(done.size() == 1);
  const double target = 280.0;  // 10 deg - 90 deg
  const double final = std::fmod(heading + 360.0, 360.0);
  CHECK(std::fabs(final - target) <= 3.0);  // turn_tolerance 3 deg
  CHECK(done[0].detail == proto::kActionTurn90Left);
  CHECK(motors_off(b.board));
  CHECK(b.board.compass().config_a == 0x78);  // firmware configured 75 Hz, 8 samples
  CHECK(b.board.compass().mode == 0x00);      // continuous
  CHECK(b.board.compass().reads > 100);
}

TEST_CASE("missing compass or sonar sets fault flags and heading turns are refused", "[firmware]") {
  MotionBench b("motion_board");
  b.board.set_compass_present(false);
  b.board.set_sonar_present(2, false);
  b.host_alive = true;
  b.run_until(300 * kMs);
  const proto::Status st = b.received<proto::Status>().back();
  CHECK(st.heading_cdeg == proto::kHeadingInvalid);
  CHECK(st.compass_field == 0);  // no strength without a heading
  CHECK((st.flags & proto::kFlagCompassFault) != 0);
  CHECK((st.flags & proto::kFlagSonarFault) != 0);
  CHECK(st.sonar_mm[2] == proto::kRangeNone);
  CHECK(st.sonar_mm[1] == proto::kRangeNoEcho);  // present, nothing in range
  b.send(drive(proto::kActionTurn90Right, 150, 1));
  b.run_for(10 * kMs);
  CHECK(motors_off(b.board));
  REQUIRE(b.events(proto::kEventCommandRefused).size() == 1);
  CHECK(b.events(proto::kEventCommandRefused)[0].value == proto::kRefuseNoCompass);
  // The compass comes back (re-initialised within a second).
  b.board.set_compass_present(true);
  b.board.set_heading_deg(45.0);
  b.run_for(1200 * kMs);
  CHECK(b.received<proto::Status>().back().heading_cdeg == Approx(4500).margin(30));
  CHECK(b.received<proto::Status>().back().compass_field == Approx(240).margin(1));
  CHECK(b.events(proto::kEventCompassOk).size() == 1);
}

TEST_CASE("both firmwares keep at least 25 percent of RAM free including the peak stack",
          "[firmware]") {
  MotionBench m("motion_board");
  EncoderBench e("encoder_board");
  start_forward(m, 1);
  m.board.set_sonar_range_mm(1, 150.0);  // e-stop path
  m.run_for(200 * kMs);
  m.send(proto::Config(proto::Config{400, 50, 20, 200, 500, 25, 50, 300, 80, 90}));
  m.send(drive(proto::kActionTurn90Right, 150, 2));
  m.run_for(300 * kMs);
  e.board.set_wheel_rate(Side::kLeft, 15000);
  e.board.set_wheel_rate(Side::kRight, -15000);
  e.send(proto::HelloRequest());
  e.run_until(300 * kMs);
  for (auto* mcu : {&m.board.mcu(), &e.board.mcu()}) {
    const std::size_t used = mcu->static_ram_bytes() + mcu->peak_stack_bytes();
    WARN("RAM: static " << mcu->static_ram_bytes() << " B + peak stack " << mcu->peak_stack_bytes()
                        << " B = " << used << " B of 2048 (" << 100.0 * (2048 - used) / 2048
                        << " % free)");
    CHECK(used <= 1536);
    CHECK(mcu->peak_stack_bytes() > 20);  // the measurement saw the stack at all
  }
}

TEST_CASE("RobotLink talks to both simulated boards through pseudo-terminals", "[firmware]") {
  avrsim::EncoderBoardSim enc(elf("encoder_board"));
  avrsim::MotionBoardSim mot(elf("motion_board"));
  const std::string link_path = std::string(SVNAV_BINARY_DIR) + "/tests/firmware/ttySIM_motion";
  auto pty_enc = std::make_unique<avrsim::PtyBridge>();
  auto pty_mot = std::make_unique<avrsim::PtyBridge>(link_path);
  enc.mcu().attach_uart(pty_enc.get());
  mot.mcu().attach_uart(pty_mot.get());
  mot.set_heading_deg(90.0);
  for (int i = 0; i < 3; ++i) mot.set_sonar_range_mm(i, 2000);
  enc.set_wheel_rate(Side::kLeft, 300);
  // Motion board listed first on purpose: the link must sort them out by HELLO.
  RobotLinkParams params;
  params.reopen_period_ns = 200 * kMs;
  RobotLink link({serial_port_spec(link_path), serial_port_spec(pty_enc->path())}, params);
  std::int64_t t = 0;
  // Lockstep in simulated time. The kernel hands pty bytes over asynchronously (microseconds of
  // real time), so every simulated millisecond also gets a little real time.
  const auto step_until = [&](auto done, std::int64_t limit) {
    while (t < limit && !done()) {
      t += kMs;
      enc.run_until(t);
      mot.run_until(t);
      link.poll(t);
      std::this_thread::sleep_for(std::chrono::microseconds(20));
    }
    return done();
  };
  REQUIRE(step_until(
      [&] { return link.board_up(proto::kBoardMotion) && link.board_up(proto::kBoardEncoder); },
      3 * avrsim::kSecondNs));
  CHECK(link.port_of(proto::kBoardMotion) == std::optional<std::size_t>(0));
  CHECK(link.port_of(proto::kBoardEncoder) == std::optional<std::size_t>(1));
  DriveCommand fwd;
  fwd.action = proto::kActionForward;
  fwd.speed = 130;
  fwd.target_heading_cdeg = 9000;
  link.set_command(fwd);
  REQUIRE(step_until([&] { return mot.motor(Side::kLeft).pwm == 130; }, t + avrsim::kSecondNs));
  REQUIRE(
      step_until([&] { return link.last_status() && link.last_status()->value.pwm_left == 130; },
                 t + avrsim::kSecondNs));
  REQUIRE(link.last_odometry());
  CHECK(link.last_odometry()->value.left_ticks > 0);

  // Unplug the motion board's adapter and plug it back at the same path.
  pty_mot.reset();
  mot.mcu().attach_uart(nullptr);
  REQUIRE(step_until([&] { return link.port_info(0).state == PortState::kClosed; },
                     t + avrsim::kSecondNs));
  CHECK(motors_off(mot) == false);  // still driving: it has not yet noticed the silence
  REQUIRE(step_until([&] { return motors_off(mot); }, t + avrsim::kSecondNs));  // watchdog
  pty_mot = std::make_unique<avrsim::PtyBridge>(link_path);
  mot.mcu().attach_uart(pty_mot.get());
  REQUIRE(
      step_until([&] { return link.board_up(proto::kBoardMotion); }, t + 3 * avrsim::kSecondNs));
  CHECK(link.port_info(0).stats.opens == 2);
  // The repeated command resumes the drive after the watchdog stop.
  CHECK(step_until([&] { return mot.motor(Side::kLeft).pwm == 130; }, t + avrsim::kSecondNs));
}

TEST_CASE("the harness rejects missing and non-AVR firmware files", "[firmware]") {
  CHECK_THROWS_WITH(avrsim::Mcu("/nonexistent/board.elf"),
                    Catch::Contains("/nonexistent/board.elf"));
  const std::string text = std::string(SVNAV_BINARY_DIR) + "/tests/firmware/not_an_elf.txt";
  if (FILE* f = std::fopen(text.c_str(), "w")) {
    std::fputs("not an ELF\n", f);
    std::fclose(f);
  }
  CHECK_THROWS_AS(avrsim::Mcu(text), Error);
  std::remove(text.c_str());
  CHECK_THROWS_AS(avrsim::Mcu(elf("motion_board"), 100), Error);
}
