// The real firmware ELFs on simavr at the edges of their timers and under faults: counters
// across their wrap and the hardware watchdog resetting a hung main loop.
#include <catch2/catch.hpp>

#include <cstdint>
#include <limits>

#include "avrsim.hpp"
#include "firmware_bench.hpp"
#include "fwlogic_test_util.hpp"
#include "svnav/link.hpp"

using namespace svnav;
using namespace svnav::test;

namespace {

const char* const kFeedWatchdog = "svnav::fw::hal::watchdog_feed()";
const char* const kMillis = "(anonymous namespace)::g_millis";

}  // namespace

TEST_CASE("a hung main loop: the hardware watchdog resets the motion board, motors off, HELLO",
          "[firmware]") {
  // The hang is injected by the harness (Mcu::hang_in): the first instruction of
  // hal::watchdog_feed() becomes a jump to itself in the simulated flash, so the production ELF
  // runs unchanged until the main loop calls it. With interrupts on, the timer and UART
  // handlers keep running, as in a main loop stuck in a bad wait; with interrupts off nothing
  // runs.
  for (bool interrupts : {true, false}) {
    INFO((interrupts ? "interrupts enabled" : "interrupts disabled"));
    MotionBench b("motion_board");
    start_forward(b, 1);
    b.run_for(50 * kMs);
    REQUIRE(b.board.motor(Side::kLeft).pwm == 150);
    const std::int64_t hung = b.now();
    b.board.mcu().hang_in(kFeedWatchdog, interrupts);
    // Nothing in a hung firmware stops the motors: they run until the reset.
    std::int64_t last_on = -1;
    const std::int64_t driven_off = wait_for(
        b,
        [&] {
          const avrsim::MotorReadback l = b.board.motor(Side::kLeft);
          const avrsim::MotorReadback r = b.board.motor(Side::kRight);
          if (l.pwm > 0 || r.pwm > 0) last_on = b.now();
          return b.board.mcu().resets() > 0 && l.driven && r.driven && l.pwm == 0 && r.pwm == 0;
        },
        hung + 600 * kMs, 10 * kUs);
    REQUIRE(driven_off > 0);
    REQUIRE(b.board.mcu().resets() == 1);
    const std::int64_t reset = b.board.mcu().last_reset_ns();
    const double reset_ms = (reset - hung) / 1e6;
    const double floating_ms = (driven_off - reset) / 1e6;
    WARN((interrupts ? "interrupts on" : "interrupts off")
         << ": watchdog reset " << reset_ms << " ms after the hang; motor pins floating for "
         << floating_ms << " ms, driven low " << (driven_off - hung) / 1e6
         << " ms after the hang; motors on until " << (last_on - hung) / 1e6 << " ms");
    // WDTO_250MS: 2^15 cycles of the 128 kHz watchdog oscillator = 256 ms after the last wdr,
    // which the main loop ran at most one pass (< 1.2 ms) before the hang.
    CHECK(reset_ms >= 254.5);
    CHECK(reset_ms <= 256.1);
    CHECK(last_on >= hung + 250 * kMs);  // the motors did run during the hang
    CHECK(last_on < reset);              // and stopped with the reset
    CHECK(floating_ms < 2.0);            // C runtime and stack paint, then io_init()
    // The board announces itself with the watchdog flag, at its clock's new start.
    const std::int64_t hello = wait_for(
        b, [&] { return b.received<proto::Hello>().size() == 2; }, reset + 20 * kMs);
    REQUIRE(hello > 0);
    const proto::Hello h = b.received<proto::Hello>().back();
    WARN("HELLO " << (hello - reset) / 1e6 << " ms after the reset, reset_flags 0x" << std::hex
                  << int(h.reset_flags));
    CHECK(h.reset_flags == 0x08);  // MCUSR.WDRF only
    CHECK(h.board_ms <= 1);
    CHECK(h.board_id == proto::kBoardMotion);
    // Back in service with the defaults: idle, stopped, and a new command drives again.
    b.run_for(200 * kMs);
    const auto st = b.received<proto::Status>(reset);
    REQUIRE(st.size() >= 2);
    CHECK(st.back().state == proto::kStateIdle);
    CHECK(st.back().pwm_left == 0);
    CHECK((st.back().flags & proto::kFlagConfigured) == 0);
    CHECK(motors_off(b.board));
    b.send(drive(proto::kActionForward, 120, 2, 9000));
    b.run_for(20 * kMs);
    CHECK(b.board.motor(Side::kLeft).pwm == 120);
    CHECK(b.board.mcu().resets() == 1);  // the patch was undone at the reset: no second one
  }
}

TEST_CASE("a hung encoder board resets through the watchdog and restarts its counters",
          "[firmware]") {
  EncoderBench e("encoder_board");
  e.board.set_wheel_rate(Side::kLeft, 300.0);
  e.run_until(200 * kMs);
  REQUIRE(e.received<proto::Odometry>().back().left_ticks > 30);
  const std::int64_t hung = e.now();
  e.board.mcu().hang_in(kFeedWatchdog);
  REQUIRE(wait_for(
              e, [&] { return e.received<proto::Hello>().size() == 2; }, hung + 600 * kMs) > 0);
  const double reset_ms = (e.board.mcu().last_reset_ns() - hung) / 1e6;
  CHECK(reset_ms >= 254.5);
  CHECK(reset_ms <= 256.1);
  CHECK(e.received<proto::Hello>().back().reset_flags == 0x08);
  // No ODOMETRY while hung (frames queued before the hang drain within 5 ms); afterwards the
  // counts start again from 0.
  const std::int64_t reset = e.board.mcu().last_reset_ns();
  e.run_for(100 * kMs);
  const auto since_hang = e.received<proto::Odometry>(hung + 5 * kMs);
  const auto after = e.received<proto::Odometry>(reset);
  CHECK(since_hang.size() == after.size());
  REQUIRE(after.size() >= 4);
  CHECK(after.front().left_ticks <= 1);
  CHECK(after.back().left_ticks > 20);
}

TEST_CASE("motion board clock across its 2^32 ms wrap: STATUS, sonar slots and watchdog on time",
          "[firmware]") {
  MotionBench b("motion_board");
  // Start the board clock 1.5 s before it wraps: set it after the C runtime zeroed it, before
  // main() reads it.
  REQUIRE(b.board.mcu().run_to_function("main", 5 * kMs));
  const std::uint32_t start = std::numeric_limits<std::uint32_t>::max() - 1499;
  b.board.mcu().write_u32(kMillis, start);
  start_forward(b, 1);
  REQUIRE(b.received<proto::Hello>().size() == 1);
  CHECK(b.received<proto::Hello>()[0].board_ms == start);
  const auto all_triggers = [&] {
    return b.board.sonar(0).triggers + b.board.sonar(1).triggers + b.board.sonar(2).triggers;
  };
  const std::int64_t triggers_before = all_triggers();
  const std::int64_t t_count = b.now();
  // The host falls silent 200 ms before the wrap: the watchdog must count 500 ms across it.
  b.run_until(1300 * kMs);
  const double after_ms = ms_from_silence_to_motors_off(b, 7);
  CHECK(after_ms >= 499.0);
  CHECK(after_ms <= 520.0);
  b.run_until(2500 * kMs);
  const auto stops = b.events(proto::kEventWatchdogStop);
  REQUIRE(stops.size() == 1);
  CHECK(stops[0].value >= 499);
  CHECK(stops[0].value <= 501);
  CHECK(stops[0].board_ms < 400);                 // after the wrap
  CHECK(b.board.mcu().read_u32(kMillis) < 1100);  // wrapped
  // Sonar slots and STATUS kept their period through the wrap.
  const double triggers = static_cast<double>(all_triggers() - triggers_before);
  CHECK(triggers == Approx((b.now() - t_count) / (25.0 * kMs)).margin(1.0));
  const auto st = b.received<proto::Status>();
  REQUIRE(st.size() >= 45);
  // On a fixed 50 ms grid: a frame may leave a millisecond late when a main-loop pass ran over a
  // tick (two host frames arriving at once), the next one is back on the grid.
  bool crossed = false;
  for (std::size_t i = 1; i < st.size(); ++i) {
    INFO("STATUS " << i << " board_ms " << st[i - 1].board_ms << " -> " << st[i].board_ms);
    const std::uint32_t d = st[i].board_ms - st[i - 1].board_ms;
    CHECK(d >= 49u);
    CHECK(d <= 51u);
    crossed = crossed || st[i].board_ms < st[i - 1].board_ms;
  }
  CHECK(crossed);
  CHECK(st.back().board_ms - st.front().board_ms == 50u * (st.size() - 1));
  CHECK(st.back().state == proto::kStateWatchdog);
}

TEST_CASE("encoder board across the wraps of its clock and of the int32 tick counters",
          "[firmware]") {
  EncoderBench e("encoder_board");
  REQUIRE(e.board.mcu().run_to_function("main", 5 * kMs));
  const std::uint32_t start = std::numeric_limits<std::uint32_t>::max() - 299;
  e.board.mcu().write_u32(kMillis, start);
  const std::uint32_t left0 = 0x7FFFFFF0u, right0 = 0x80000005u;  // INT32_MAX - 15, INT32_MIN + 5
  e.board.mcu().write_u32("(anonymous namespace)::g_left", left0);
  e.board.mcu().write_u32("(anonymous namespace)::g_right", right0);
  e.run_until(10 * kMs);
  e.board.emit_pulses(Side::kLeft, 100, 400.0);
  e.board.emit_pulses(Side::kRight, -100, 400.0);
  e.run_until(600 * kMs);
  REQUIRE_FALSE(e.board.busy(Side::kLeft));
  const auto odo = e.received<proto::Odometry>();
  REQUIRE(odo.size() >= 25);
  bool crossed = false;
  for (std::size_t i = 1; i < odo.size(); ++i) {
    CHECK(static_cast<std::uint32_t>(odo[i].board_ms - odo[i - 1].board_ms) == 20u);
    crossed = crossed || odo[i].board_ms < odo[i - 1].board_ms;
  }
  CHECK(crossed);
  // Ticks wrap as int32, so the host's int32 differences stay right (docs/protocol.md).
  CHECK(odo.back().left_ticks == static_cast<std::int32_t>(left0 + 100u));
  CHECK(odo.back().right_ticks == static_cast<std::int32_t>(right0 - 100u));
  CHECK(static_cast<std::int32_t>(static_cast<std::uint32_t>(odo.back().left_ticks) -
                                  static_cast<std::uint32_t>(odo.front().left_ticks)) == 100);
}
