// Firmware in the loop: the simulator's physics on the pins of the two simulated ATmega328Ps
// running the real firmware ELFs, their motor outputs back into the simulator.
#include "firmware_in_loop.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "svnav/error.hpp"

namespace svnav::avrsim {

namespace {

constexpr int kEncoder = 0;
constexpr int kMotion = 1;

sim::MotorDriverInput driver_input(const MotorReadback& m) {
  sim::MotorDriverInput in;
  in.pwm = m.direction == 0 ? std::uint8_t{0} : static_cast<std::uint8_t>(m.pwm);
  in.reverse = m.direction < 0;
  return in;
}

}  // namespace

void FirmwareInTheLoopParams::validate() const {
  require(transport == Transport::kPty || link_prefix.empty(),
          "FirmwareInTheLoopParams.link_prefix needs transport kPty");
  serial.validate();
}

struct FirmwareInTheLoop::Impl {
  sim::Simulator& sim;
  FirmwareInTheLoopParams params;
  std::string dir;
  std::int64_t reset_ns;  ///< simulator time of the MCUs' reset (their time 0)
  std::int64_t time_ns;
  EncoderBoardSim encoder;
  MotionBoardSim motion;
  std::array<std::unique_ptr<PtyBridge>, 2> ptys;
  std::array<std::unique_ptr<ByteStream>, 2> pipe_ends;  ///< board ends (kPipe)
  std::vector<sim::EncoderEdge> edges;
  std::array<bool, 2> cliff{false, false};

  Impl(sim::Simulator& s, const FirmwareInTheLoopParams& p, const std::string& elf_dir)
      : sim(s),
        params(p),
        dir(elf_dir),
        reset_ns(s.time_ns()),
        time_ns(s.time_ns()),
        encoder(elf_dir + "/encoder_board.elf"),
        motion(elf_dir + "/motion_board.elf") {
    if (p.transport == Transport::kPty) {
      const auto link = [&](const char* board) {
        return p.link_prefix.empty() ? std::string() : p.link_prefix + board;
      };
      ptys[kEncoder] = std::make_unique<PtyBridge>(link("encoder"));
      ptys[kMotion] = std::make_unique<PtyBridge>(link("motion"));
      encoder.mcu().attach_uart(ptys[kEncoder].get());
      motion.mcu().attach_uart(ptys[kMotion].get());
    }
    // Encoder channels at the simulator's levels before the firmware enables its interrupts.
    const sim::EncoderState& e = sim.encoders();
    for (std::size_t w = 0; w < 2; ++w) encoder.set_levels(static_cast<Side>(w), e.a[w], e.b[w]);
    sim.set_record_encoder_edges(true);
    // HC-SR04: each trigger pulse reads the simulated sonar then (echo width 2 r / c, or the
    // module's 38 ms timeout pulse without an echo).
    motion.set_echo_source(
        [this](int index, std::int64_t) { return sim.sonar(index).echo_pulse_us; });
    sense();
  }

  // Sensor levels the motion board sees during the next step.
  void sense() {
    for (int i = 0; i < 2; ++i) {
      const bool c = sim.cliff(i).cliff;
      if (c != cliff[static_cast<std::size_t>(i)]) {
        cliff[static_cast<std::size_t>(i)] = c;
        motion.set_cliff(static_cast<Side>(i), c);
      }
    }
    const std::array<std::int16_t, 3> raw = sim.compass().raw;
    motion.set_field(raw[0], raw[1], raw[2]);
  }

  void step() {
    const std::int64_t t = time_ns + sim::kBoardStepNs;
    sim.set_motor_inputs(driver_input(motion.motor(Side::kLeft)),
                         driver_input(motion.motor(Side::kRight)));
    sim.advance_to(t);
    sim.take_encoder_edges(edges);
    for (const sim::EncoderEdge& e : edges) {
      encoder.schedule_edge(static_cast<Side>(e.wheel), e.channel, e.level, e.stamp_ns - reset_ns);
    }
    encoder.run_until(t - reset_ns);
    motion.run_until(t - reset_ns);
    time_ns = t;
    sense();
  }

  PortSpec port(int board) {
    if (params.transport == Transport::kPty) {
      return serial_port_spec(ptys[static_cast<std::size_t>(board)]->path(), params.serial);
    }
    PortSpec spec;
    spec.name = board == kMotion ? "fil:motion" : "fil:encoder";
    spec.open = [this, board, name = spec.name]() -> std::unique_ptr<ByteStream> {
      StreamPair p = make_pipe_pair(4096, name);
      auto& end = pipe_ends[static_cast<std::size_t>(board)];
      Mcu& mcu = board == kMotion ? motion.mcu() : encoder.mcu();
      mcu.attach_uart(p.b.get());
      end = std::move(p.b);
      return std::move(p.a);
    };
    return spec;
  }
};

FirmwareInTheLoop::FirmwareInTheLoop(sim::Simulator& sim, const FirmwareInTheLoopParams& params) {
  params.validate();
  const sim::SimParams& sp = sim.params();
  require(sp.sonar.mounts.size() == 3,
          "FirmwareInTheLoop: the motion board has 3 sonars, the simulator " +
              std::to_string(sp.sonar.mounts.size()));
  require(sp.cliff.mounts.size() == 2,
          "FirmwareInTheLoop: the motion board has 2 cliff sensors, the simulator " +
              std::to_string(sp.cliff.mounts.size()));
  require(sim::kBoardStepNs % sp.physics_step_ns == 0,
          "FirmwareInTheLoop: SimParams.physics_step_ns must divide the 1 ms board step, got " +
              std::to_string(sp.physics_step_ns) + " ns");
  const std::string dir = params.firmware_dir.empty() ? firmware_dir() : params.firmware_dir;
  impl_ = std::make_unique<Impl>(sim, params, dir);
}

FirmwareInTheLoop::~FirmwareInTheLoop() {
  if (impl_) {
    impl_->sim.set_record_encoder_edges(false);
    impl_->encoder.mcu().attach_uart(nullptr);
    impl_->motion.mcu().attach_uart(nullptr);
  }
}

std::vector<PortSpec> FirmwareInTheLoop::ports() {
  return {impl_->port(kEncoder), impl_->port(kMotion)};
}

void FirmwareInTheLoop::advance_to(std::int64_t t_ns) {
  Impl& m = *impl_;
  require(m.sim.time_ns() == m.time_ns,
          "FirmwareInTheLoop: the simulator was stepped outside advance_to() (simulator at " +
              std::to_string(m.sim.time_ns()) + " ns, boards at " + std::to_string(m.time_ns) +
              " ns)");
  while (m.time_ns < t_ns) m.step();
}

std::int64_t FirmwareInTheLoop::time_ns() const {
  return impl_->time_ns;
}

sim::Simulator& FirmwareInTheLoop::simulator() {
  return impl_->sim;
}

const sim::Simulator& FirmwareInTheLoop::simulator() const {
  return impl_->sim;
}

std::string FirmwareInTheLoop::describe() const {
  std::string s = "firmware in the loop: " + impl_->dir +
                  "/{encoder,motion}_board.elf on simulated ATmega328P (simavr), ";
  if (impl_->params.transport == Transport::kPty) {
    s += "ports " + impl_->ptys[kEncoder]->path() + " (encoder), " + impl_->ptys[kMotion]->path() +
         " (motion)";
  } else {
    s += "memory pipes";
  }
  return s;
}

std::vector<std::string> FirmwareInTheLoop::port_paths() const {
  if (impl_->params.transport != Transport::kPty) return {};
  return {impl_->ptys[kEncoder]->path(), impl_->ptys[kMotion]->path()};
}

EncoderBoardSim& FirmwareInTheLoop::encoder_board() {
  return impl_->encoder;
}

MotionBoardSim& FirmwareInTheLoop::motion_board() {
  return impl_->motion;
}

}  // namespace svnav::avrsim
