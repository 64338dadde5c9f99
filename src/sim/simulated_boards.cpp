// Host-side model of the rover's two boards (svnav::sim::SimulatedBoards): the boards' own
// portable logic (firmware/common/fwlogic) fed by the simulator, talking through in-memory
// pipes at the serial line rate. Each 1 ms step does what one pass of the firmware's main loop
// does (firmware/motion_board/main.cpp, firmware/encoder_board/main.cpp), in the same order.
#include <algorithm>
#include <array>
#include <cmath>

#include "fwlogic/encoder_reporter.hpp"
#include "fwlogic/heading.hpp"
#include "fwlogic/motion_controller.hpp"
#include "fwlogic/version.hpp"
#include "svnav/error.hpp"
#include "svnav/sim/robot_backend.hpp"

namespace svnav::sim {

namespace {

constexpr int kEncoder = 0;
constexpr int kMotion = 1;
/// The firmware polls the compass every 20 ms (firmware/motion_board/main.cpp).
constexpr int64_t kCompassPeriodNs = 20'000'000;
/// HC-SR04: trigger pulse (the firmware's 12 us) plus the 8-cycle 40 kHz burst before the
/// echo pin rises (the avrsim sonar model's 450 us).
constexpr int64_t kEchoStartNs = 12'000 + 450'000;

/// One board's serial line: the device end of its pipe and the UART's byte budget.
struct Line {
  std::unique_ptr<ByteStream> dev;  ///< nullptr until the host opens the port
  double rx_credit = 0.0;           ///< bytes the UART may still receive this step
  double tx_credit = 0.0;           ///< bytes it may still send
};

/// A sonar measurement in flight.
struct Echo {
  int sonar = -1;         ///< sensor being measured, -1 = none
  int64_t done_ns = 0;    ///< when its echo pin falls
  uint16_t pulse_us = 0;  ///< echo pin high time
  bool done = false;      ///< reported to the controller
};

uint16_t heading_from_registers(const std::array<int16_t, 3>& raw) {
  // As firmware/motion_board/main.cpp: an axis at the overflow value gives no heading.
  if (raw[0] == fw::hmc5883l::kOverflow || raw[1] == fw::hmc5883l::kOverflow) {
    return proto::kHeadingInvalid;
  }
  return fw::heading_from_field(raw[0], raw[1]);
}

}  // namespace

void SimulatedBoardsParams::validate() const {
  require(baud == 0 || (baud >= 1200 && baud <= 2'000'000),
          "SimulatedBoardsParams.baud must be 0 (unlimited) or in 1200..2000000, got " +
              std::to_string(baud));
  require(pipe_capacity_bytes >= 256,
          "SimulatedBoardsParams.pipe_capacity_bytes must be >= 256, got " +
              std::to_string(pipe_capacity_bytes));
}

struct SimulatedBoards::Impl {
  Simulator& sim;
  SimulatedBoardsParams params;
  int64_t reset_ns;  ///< simulator time of the boards' reset (their clock's zero)
  int64_t time_ns;   ///< where the boards are; the simulator must be here too
  double bytes_per_step;
  fw::MotionController motion;
  fw::EncoderReporter encoder;
  std::array<Line, 2> lines;
  Echo echo;
  int64_t next_compass_ns;
  SimulatedBoardsStats stats;
  uint8_t last_state = proto::kStateIdle;
  std::array<uint8_t, 256> buf{};

  Impl(Simulator& s, const SimulatedBoardsParams& p)
      : sim(s),
        params(p),
        reset_ns(s.time_ns()),
        time_ns(s.time_ns()),
        bytes_per_step(p.baud > 0 ? p.baud / 10.0 * static_cast<double>(kBoardStepNs) * 1e-9 : 1e9),
        next_compass_ns(s.time_ns()) {
    motion.begin(0, p.reset_flags);
    encoder.begin(0, p.reset_flags);
  }

  uint32_t board_ms(int64_t t_ns) const {
    return static_cast<uint32_t>((t_ns - reset_ns) / kBoardStepNs);
  }

  void receive(int board, uint32_t now_ms) {
    Line& line = lines[static_cast<std::size_t>(board)];
    if (!line.dev) return;
    line.rx_credit = std::min(line.rx_credit + bytes_per_step, bytes_per_step + 1.0);
    const auto n = static_cast<std::size_t>(std::min(line.rx_credit, 256.0));
    if (n == 0) return;
    const IoResult r = line.dev->read(buf.data(), n, 0);
    line.rx_credit -= static_cast<double>(r.bytes);
    stats.bytes_from_host += r.bytes;
    for (std::size_t i = 0; i < r.bytes; ++i) {
      if (board == kMotion) {
        motion.receive(buf[i], now_ms);
      } else {
        encoder.receive(buf[i], now_ms);
      }
    }
  }

  void transmit(int board) {
    Line& line = lines[static_cast<std::size_t>(board)];
    fw::FrameLink::TxRing& tx = board == kMotion ? motion.link().tx() : encoder.link().tx();
    line.tx_credit = std::min(line.tx_credit + bytes_per_step, bytes_per_step + 1.0);
    std::size_t n = 0;
    uint8_t b;
    while (n < buf.size() && line.tx_credit >= 1.0 && tx.pop(b)) {
      buf[n++] = b;
      line.tx_credit -= 1.0;
    }
    if (n == 0) return;
    stats.bytes_to_host += n;
    // Nobody listening (port not open): the bytes leave the UART all the same and are lost.
    if (line.dev) line.dev->write(buf.data(), n);
  }

  // Sonar: report a finished measurement (at the first step after its echo fell), and at the
  // next trigger the one that did not finish (echo still high: nothing in range).
  void sonar_poll(int64_t t, uint32_t now_ms, bool slot_over) {
    if (echo.sonar < 0 || echo.done) return;
    if (t >= echo.done_ns) {
      motion.sonar_echo(static_cast<uint8_t>(echo.sonar), echo.pulse_us, now_ms);
    } else if (slot_over) {
      motion.sonar_echo(static_cast<uint8_t>(echo.sonar), fw::MotionController::kEchoNone, now_ms);
    } else {
      return;
    }
    echo.done = true;
  }

  void sonar_trigger(int s, int64_t t) {
    const SonarReading r = sim.sonar(s);
    const double pulse_us = std::clamp(r.echo_pulse_us, 1.0, 65534.0);
    echo.sonar = s;
    echo.pulse_us = static_cast<uint16_t>(std::lround(pulse_us));
    echo.done_ns = t + kEchoStartNs + static_cast<int64_t>(std::llround(pulse_us * 1e3));
    echo.done = false;
    ++stats.sonar_triggers;
  }

  void count_state() {
    const uint8_t s = motion.state();
    if (s != last_state) {
      if (s == proto::kStateEStop) ++stats.estops;
      if (s == proto::kStateWatchdog) ++stats.watchdog_stops;
      last_state = s;
    }
  }

  // One pass of both boards' main loops at time t, then one physics step.
  void step() {
    const int64_t t = time_ns;
    const uint32_t now_ms = board_ms(t);

    // Motion board.
    receive(kMotion, now_ms);
    sonar_poll(t, now_ms, false);
    const uint8_t cliff = static_cast<uint8_t>((sim.cliff(0).cliff ? proto::kCliffLeft : 0) |
                                               (sim.cliff(1).cliff ? proto::kCliffRight : 0));
    motion.set_cliff(cliff, now_ms);
    if (t >= next_compass_ns) {
      next_compass_ns += kCompassPeriodNs;
      const std::array<int16_t, 3> raw = sim.compass().raw;
      motion.set_heading(heading_from_registers(raw), now_ms, fw::field_strength(raw[0], raw[1]));
      ++stats.compass_reads;
    }
    motion.update(now_ms);
    const int8_t s = motion.take_sonar_trigger();
    if (s >= 0) {
      sonar_poll(t, now_ms, true);
      sonar_trigger(s, t);
    }
    count_state();  // a new command is taken first, so a stop in this pass is the last change
    const fw::MotionOutputs& o = motion.outputs();
    const auto input = [](const fw::MotorOutput& m) {
      MotorDriverInput in;
      in.pwm = m.dir == 0 ? uint8_t{0} : m.pwm;
      in.reverse = m.dir < 0;
      return in;
    };
    sim.set_motor_inputs(input(o.left), input(o.right));
    transmit(kMotion);

    // Encoder board: the counters as the interrupt handlers have them now (int32, wrapping).
    receive(kEncoder, now_ms);
    const EncoderState& e = sim.encoders();
    encoder.update(now_ms, static_cast<int32_t>(static_cast<uint32_t>(e.ticks[0])),
                   static_cast<int32_t>(static_cast<uint32_t>(e.ticks[1])));
    transmit(kEncoder);

    stats.motion_board_ms = now_ms;
    stats.motion_state = motion.state();

    time_ns = t + kBoardStepNs;
    sim.advance_to(time_ns);
  }

  PortSpec port(int board) {
    PortSpec spec;
    spec.name = board == kMotion ? "sim:motion" : "sim:encoder";
    spec.open = [this, board, name = spec.name]() -> std::unique_ptr<ByteStream> {
      StreamPair p = make_pipe_pair(params.pipe_capacity_bytes, name);
      Line& line = lines[static_cast<std::size_t>(board)];
      line.dev = std::move(p.b);  // a previous host end now reads `closed`
      line.rx_credit = line.tx_credit = 0.0;
      return std::move(p.a);
    };
    return spec;
  }
};

SimulatedBoards::SimulatedBoards(Simulator& sim, const SimulatedBoardsParams& params) {
  params.validate();
  const SimParams& sp = sim.params();
  require(sp.sonar.mounts.size() == proto::kSonarCount,
          "SimulatedBoards: the motion board has 3 sonars, the simulator " +
              std::to_string(sp.sonar.mounts.size()));
  require(sp.cliff.mounts.size() == 2,
          "SimulatedBoards: the motion board has 2 cliff sensors, "
          "the simulator " +
              std::to_string(sp.cliff.mounts.size()));
  require(kBoardStepNs % sp.physics_step_ns == 0,
          "SimulatedBoards: SimParams.physics_step_ns must divide the 1 ms board step, got " +
              std::to_string(sp.physics_step_ns) + " ns");
  impl_ = std::make_unique<Impl>(sim, params);
}

SimulatedBoards::~SimulatedBoards() = default;

std::vector<PortSpec> SimulatedBoards::ports() {
  return {impl_->port(kEncoder), impl_->port(kMotion)};
}

void SimulatedBoards::advance_to(int64_t t_ns) {
  Impl& m = *impl_;
  require(m.sim.time_ns() == m.time_ns,
          "SimulatedBoards: the simulator was stepped outside advance_to() (simulator at " +
              std::to_string(m.sim.time_ns()) + " ns, boards at " + std::to_string(m.time_ns) +
              " ns)");
  while (m.time_ns < t_ns) m.step();
}

int64_t SimulatedBoards::time_ns() const {
  return impl_->time_ns;
}

Simulator& SimulatedBoards::simulator() {
  return impl_->sim;
}

const Simulator& SimulatedBoards::simulator() const {
  return impl_->sim;
}

std::string SimulatedBoards::describe() const {
  const int baud = impl_->params.baud;
  return "host-side board model (firmware logic " + std::to_string(fw::kFirmwareMajor) + "." +
         std::to_string(fw::kFirmwareMinor) + ") on memory pipes, " +
         (baud > 0 ? std::to_string(baud) + " baud" : std::string("unlimited line rate"));
}

SimulatedBoardsStats SimulatedBoards::stats() const {
  return impl_->stats;
}

}  // namespace svnav::sim
