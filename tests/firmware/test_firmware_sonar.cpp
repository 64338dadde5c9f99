// The motion board's sonar echo timing on simavr at every sonar slot length: echoes longer than
// a timer period, sensors still busy with their previous ping.
#include <catch2/catch.hpp>

#include <array>
#include <cstdint>

#include "avrsim.hpp"
#include "firmware_bench.hpp"
#include "svnav/link.hpp"

using namespace svnav;
using namespace svnav::test;

namespace {

// The factory CONFIG (docs/protocol.md) with another sonar slot.
proto::Config config_with_slot(std::uint16_t slot_ms) {
  proto::Config c{400, 50, 20, 200, 500, 25, 50, 300, 80, 90};
  c.sonar_slot_ms = slot_ms;
  return c;
}

// Boots a motion board, sets CONFIG.sonar_slot_ms = slot_ms and returns every STATUS sent after
// two full round-robin cycles at that slot (so each reading comes from a measurement at that slot).
// `range_mm[i]` is what sonar i sees (< 0: no echo).
std::vector<proto::Status> statuses_at_slot(std::uint16_t slot_ms, std::array<double, 3> range_mm,
                                            MotionBench& b) {
  for (int i = 0; i < 3; ++i) b.board.set_sonar_range_mm(i, range_mm[i]);
  b.host_alive = true;
  b.run_until(50 * kMs);
  b.send(config_with_slot(slot_ms));
  b.run_for(10 * kMs);
  const auto acks = b.received<proto::ConfigAck>();
  REQUIRE(acks.size() == 1);
  REQUIRE(acks[0].result == 0);
  const std::int64_t since = b.now() + 2 * 3 * slot_ms * kMs;
  b.run_until(since + 300 * kMs);
  return b.received<proto::Status>(since);
}

}  // namespace

TEST_CASE("sonar echo timing at slots of 30, 60 and 100 ms: no echo, beyond 4 m, far and near",
          "[firmware]") {
  // No echo: the HC-SR04 holds its echo line high for 38 ms. Beyond 4 m: a 6 m echo (34.8 ms)
  // that big flat walls do return, out of the sensor's rated range. Far: 3.8 m (22 ms).
  // Near: 0.3 m (1.7 ms). Slots over ~39 ms let the 38 ms pulse end inside the slot, so they
  // exercise the timing of echoes longer than Timer1's old 32.77 ms wrap.
  struct Case {
    const char* name;
    double range_mm;
    std::uint16_t expect_mm;  // kRangeNoEcho, or the range within +-2 mm
  };
  const Case cases[] = {{"no echo", -1.0, proto::kRangeNoEcho},
                        {"echo from 6 m", 6000.0, proto::kRangeNoEcho},
                        {"far 3.8 m", 3800.0, 3800},
                        {"near 0.3 m", 300.0, 300}};
  for (std::uint16_t slot : {30, 60, 100}) {
    for (const Case& c : cases) {
      INFO("slot " << slot << " ms, " << c.name);
      MotionBench b("motion_board");
      const auto st = statuses_at_slot(slot, {c.range_mm, c.range_mm, c.range_mm}, b);
      REQUIRE(st.size() >= 5);
      WARN("slot " << slot << " ms, " << c.name << ": STATUS sonar_mm " << st.back().sonar_mm[0]
                   << ", " << st.back().sonar_mm[1] << ", " << st.back().sonar_mm[2]
                   << " (65535 = no echo)");
      for (const proto::Status& s : st) {
        for (int i = 0; i < 3; ++i) {
          if (c.expect_mm == proto::kRangeNoEcho) {
            CHECK(s.sonar_mm[i] == proto::kRangeNoEcho);
          } else {
            CHECK(s.sonar_mm[i] >= c.expect_mm - 2);
            CHECK(s.sonar_mm[i] <= c.expect_mm + 2);
          }
        }
        CHECK((s.flags & proto::kFlagSonarFault) == 0);
        CHECK(s.state == proto::kStateIdle);  // nothing made the board e-stop or reset
      }
      CHECK(b.received<proto::Hello>().size() == 1);
    }
  }
}

TEST_CASE("a sonar still busy with its last no-echo ping reads no echo, never a fault or a range",
          "[firmware]") {
  // Slot 10 ms: a cycle of 30 ms is shorter than the 38 ms no-echo pulse, so sonars 0 and 2 are
  // still timing out when their next trigger comes (the HC-SR04 ignores it). Sonar 1's 3.6 m
  // echo (21 ms) outlasts its own 10 ms slot (which reaches 1.6 m: no echo) and ends inside
  // sonar 0's next slot: a pin change the board must not take for sonar 0's echo starting.
  MotionBench b("motion_board");
  const auto st = statuses_at_slot(10, {-1.0, 3600.0, -1.0}, b);
  REQUIRE(st.size() >= 5);
  // The busy case happened: sonars 0 and 2 measured at only every other slot of theirs (the
  // board skipped the trigger or the sensor ignored it), sonar 1 at every one.
  const double own_slots = (b.now() - 60 * kMs) / (3 * 10.0 * kMs);
  const auto measured = [&](int i) {
    return b.board.sonar(i).triggers - b.board.sonar(i).ignored_triggers;
  };
  CHECK(measured(0) < 0.6 * own_slots + 3);
  CHECK(measured(2) < 0.6 * own_slots + 3);
  CHECK(measured(1) > own_slots - 3);
  for (const proto::Status& s : st) {
    CHECK(s.sonar_mm[0] == proto::kRangeNoEcho);
    CHECK(s.sonar_mm[1] == proto::kRangeNoEcho);
    CHECK(s.sonar_mm[2] == proto::kRangeNoEcho);
    CHECK((s.flags & proto::kFlagSonarFault) == 0);
  }
}

TEST_CASE("an echo line stuck high is a sonar fault, not a clear path", "[firmware]") {
  // A healthy HC-SR04 ends every pulse within 38 ms, so the line cannot be high at two
  // triggers of the same sensor in a row (>= 60 ms apart at the shortest slot).
  for (std::uint16_t slot : {10, 25}) {
    INFO("slot " << slot << " ms");
    MotionBench b("motion_board");
    b.board.set_sonar_present(1, false);
    b.board.mcu().set_input(avrsim::Pin{'C', 1}, true);  // fw::motion_pins::kSonarEcho[1]
    const auto st = statuses_at_slot(slot, {1000.0, 1000.0, 1000.0}, b);
    REQUIRE(st.size() >= 5);
    for (const proto::Status& s : st) {
      CHECK(s.sonar_mm[0] == 1000);
      CHECK(s.sonar_mm[1] == proto::kRangeNone);
      CHECK((s.flags & proto::kFlagSonarFault) != 0);
    }
  }
}
