// Test bench of the simulated boards (src/avrsim): a board plus the host end of its UART,
// shared by the firmware-on-simavr tests.
#pragma once

#include <catch2/catch.hpp>

#include <algorithm>
#include <string>
#include <vector>

#include "avrsim.hpp"
#include "fwlogic_test_util.hpp"
#include "svnav/link.hpp"

namespace svnav::test {

using avrsim::Side;

inline constexpr std::int64_t kUs = 1'000;
inline constexpr std::int64_t kMs = 1'000'000;

inline std::string elf(const char* board) {
  return std::string(SVNAV_FIRMWARE_DIR) + "/" + board + ".elf";
}

struct Stamped {
  std::int64_t t_ns;
  proto::Frame frame;
};

// A board plus the host end of its UART in the test: decodes what it sends, sends frames.
template <class Board>
struct Bench {
  Board board;
  FrameStreamDecoder decoder;
  std::vector<Stamped> rx;
  std::uint8_t seq = 0;
  std::int64_t next_heartbeat_ns = 0;
  bool host_alive = false;  // send a HEARTBEAT every 100 ms

  explicit Bench(const char* name) : board(elf(name)) {}
  std::int64_t now() { return board.mcu().now_ns(); }
  void run_until(std::int64_t t) {
    while (now() < t) {
      const std::int64_t step = std::min(t, now() + kMs);
      if (host_alive && now() >= next_heartbeat_ns) {
        proto::Heartbeat hb;
        hb.host_ms = static_cast<std::uint32_t>(now() / kMs);
        send(hb);
        next_heartbeat_ns = now() + 100 * kMs;
      }
      board.run_until(step);
      collect();
    }
  }
  void run_for(std::int64_t dt) { run_until(now() + dt); }
  void collect() {
    const std::vector<std::uint8_t> bytes = board.mcu().uart_take();
    std::vector<proto::Frame> frames;
    decoder.feed(bytes.data(), bytes.size(), frames);
    for (const proto::Frame& f : frames) rx.push_back({now(), f});
  }
  template <class M>
  void send(const M& m) {
    board.mcu().uart_send(encode_frame(seq++, m));
  }
  template <class M>
  std::vector<M> received(std::int64_t since = 0) const {
    std::vector<M> out;
    for (const Stamped& s : rx) {
      M m;
      if (s.t_ns >= since && s.frame.as(m)) out.push_back(m);
    }
    return out;
  }
  std::vector<proto::Event> events(std::uint8_t kind) const {
    std::vector<proto::Event> out;
    for (const proto::Event& e : received<proto::Event>()) {
      if (e.kind == kind) out.push_back(e);
    }
    return out;
  }
};

using MotionBench = Bench<avrsim::MotionBoardSim>;
using EncoderBench = Bench<avrsim::EncoderBoardSim>;

// Steps `b` in `step` increments until `done()` or `limit`; returns the time it became true,
// or -1.
template <class B, class F>
std::int64_t wait_for(B& b, F done, std::int64_t limit, std::int64_t step = 100 * kUs) {
  while (b.now() < limit) {
    if (done()) return b.now();
    b.run_for(step);
  }
  return done() ? b.now() : -1;
}

inline bool motors_off(avrsim::MotionBoardSim& m) {
  return m.motor(Side::kLeft).pwm == 0 && m.motor(Side::kRight).pwm == 0;
}

// A motion board driving forward at 150 on heading 90 deg, sonars at 1 m.
inline void start_forward(MotionBench& b, std::uint16_t id) {
  for (int i = 0; i < 3; ++i) b.board.set_sonar_range_mm(i, 1000);
  b.board.set_heading_deg(90.0);
  b.host_alive = true;
  b.run_until(std::max<std::int64_t>(b.now(), 100 * kMs));
  b.send(drive(proto::kActionForward, 150, id, 9000));
  b.run_for(30 * kMs);
  REQUIRE(b.board.motor(Side::kLeft).pwm > 0);
}

// The host sends one last HEARTBEAT and falls silent; returns how long after that frame's last
// byte both motors were off (ms), waiting at most 2 s.
inline double ms_from_silence_to_motors_off(MotionBench& b, std::uint32_t host_ms) {
  b.host_alive = false;
  b.send(proto::Heartbeat{host_ms});  // delivered once the harness queue is empty
  while (b.board.mcu().uart_pending() > 0) b.run_for(10 * kUs);
  const std::int64_t last_frame = b.now();
  const std::int64_t stopped = wait_for(
      b, [&] { return motors_off(b.board); }, last_frame + 2 * avrsim::kSecondNs);
  REQUIRE(stopped > 0);
  return (stopped - last_frame) / 1e6;
}

}  // namespace svnav::test
