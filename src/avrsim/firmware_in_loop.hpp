// Firmware in the loop: the simulator's physics drives the real firmware ELFs running on
// simulated ATmega328Ps (avrsim.hpp), and the firmware drives the simulated rover.
//
//   simulator                         encoder board (encoder_board.elf)
//     encoder edges (exact times) --> D2/D4, D3/D5 quadrature inputs
//                                     motion board (motion_board.elf)
//     sonar echo pulse width      --> A0..A2 echo, timed from each TRIG pulse on D10..D12
//     cliff sensors' outputs      --> D2, D3 (high = no floor)
//     compass field (raw counts)  --> HMC5883L I2C slave registers
//     set_motor_inputs()          <-- Timer0 PWM on D6/D5 + direction pins D7/D8, D4/D9
//
// The host reaches the boards through pseudo-terminals (PtyBridge), opened with
// serial_port_spec() exactly as /dev/ttyUSB0 would be, or (for bit-exact tests) through
// in-memory pipes. Target svnav_avrsim (built when simavr is installed); not installed.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "avrsim.hpp"
#include "svnav/sim/robot_backend.hpp"

namespace svnav::avrsim {

/// How the host reaches the simulated boards' UARTs.
enum class Transport {
  kPty,   ///< pseudo-terminals (/dev/pts/N): the real serial-port code path
  kPipe,  ///< in-memory pipes (make_pipe_pair): no kernel in between, bit-exact reruns
};

/// Parameters of the firmware-in-the-loop backend.
struct FirmwareInTheLoopParams {
  /// Directory with encoder_board.elf and motion_board.elf; empty = this build's
  /// (firmware_dir()). Default empty.
  std::string firmware_dir;
  /// Host side of the UARTs. Default kPty.
  Transport transport = Transport::kPty;
  /// kPty only: if not empty, symlinks to the two pty slaves are created as
  /// `<link_prefix>encoder` and `<link_prefix>motion` (e.g. "/tmp/svnav-" gives
  /// /tmp/svnav-encoder), stable names for other programs. Default empty.
  std::string link_prefix;
  /// kPty only: serial settings RobotLink opens the ptys with. Default {}.
  SerialParams serial;

  /// Throws svnav::Error naming the field and the rule.
  void validate() const;
};

/// Both firmware ELFs on simulated MCUs, wired to `sim`. Deterministic on the firmware side
/// (simavr runs in simulated time); with kPty the moment the kernel hands bytes across the pty
/// is not, so reruns may differ by a poll period in when a frame arrives; kPipe reruns are
/// identical.
class FirmwareInTheLoop final : public sim::RobotBackend {
 public:
  /// Loads the ELFs (throws svnav::Error when they are missing), creates the ptys, resets
  /// both MCUs at sim.time_ns() and enables the simulator's encoder-edge record. `sim` must
  /// outlive this object.
  explicit FirmwareInTheLoop(sim::Simulator& sim, const FirmwareInTheLoopParams& params = {});
  ~FirmwareInTheLoop() override;
  FirmwareInTheLoop(const FirmwareInTheLoop&) = delete;
  FirmwareInTheLoop& operator=(const FirmwareInTheLoop&) = delete;

  /// {encoder board, motion board}: serial_port_spec(pty path) with kPty, pipe ends with kPipe.
  std::vector<PortSpec> ports() override;
  void advance_to(std::int64_t t_ns) override;
  std::int64_t time_ns() const override;
  sim::Simulator& simulator() override;
  const sim::Simulator& simulator() const override;
  std::string describe() const override;

  /// Paths a host program opens (kPty; empty with kPipe): encoder board, motion board.
  std::vector<std::string> port_paths() const;
  /// The simulated boards (pin models, MCU introspection such as peak stack use).
  EncoderBoardSim& encoder_board();
  MotionBoardSim& motion_board();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace svnav::avrsim
