// The robot side of a simulated run: the rover's two boards wired to a Simulator's sensors and
// motors, reachable through the same serial-port interface (svnav::PortSpec) the real boards
// are, so svnav::RobotLink -- and everything above it -- runs unchanged against them.
//
// Two implementations:
//  - SimulatedBoards (this header, svnav::sim): host-side model of both boards running the
//    boards' own portable logic (firmware/common/fwlogic) on the simulator's readings; bytes
//    flow through in-memory pipes. Fully deterministic for a seed, fast.
//  - avrsim::FirmwareInTheLoop (src/avrsim/firmware_in_loop.hpp, target svnav_avrsim, built
//    when simavr is installed): the real firmware ELFs on simulated ATmega328Ps, their pins
//    driven by the simulator's physics; the ports are pseudo-terminals opened like
//    /dev/ttyUSB0.
//
// Time: the backend advances the simulator and the boards together in 1 ms lockstep steps
// (kBoardStepNs). Advance time only through advance_to(); the simulator's own step()/advance*
// would leave the boards behind (advance_to() throws when it finds the simulator ahead of it).
// The simulator's step hook is left to the caller.
//
// Typical loop (svnav-drive --sim):
//   sim::Simulator sim(sim::resolve_world(world_file), sim_params);
//   sim::SimulatedBoards robot(sim);
//   RobotLink link(robot.ports());
//   sim::SimStereoSource camera(sim, {10.0, true, /*advance_time=*/false});
//   for (int64_t t = 0; t <= duration_ns; t += sim::kBoardStepNs) {
//     robot.advance_to(t);          // physics + boards up to t
//     link.poll(t);                 // host I/O at the same simulated instant
//     ...pop() messages; at each frame time: camera.read(frame), decide, link.set_command()
//   }
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "svnav/link.hpp"
#include "svnav/sim/simulator.hpp"

namespace svnav::sim {

/// Lockstep period of the simulator and the boards: 1 ms of simulated time.
inline constexpr int64_t kBoardStepNs = 1'000'000;

/// The rover's encoder board and motion board attached to a Simulator. Not thread-safe: call
/// everything from one thread (the control loop that also polls the RobotLink).
class RobotBackend {
 public:
  virtual ~RobotBackend() = default;

  /// One PortSpec per board, to construct a RobotLink with (which identifies the boards by
  /// their HELLO, not by order). Each open() connects a fresh stream to the board (as plugging
  /// the USB cable back in would); the board itself keeps running. May be called again (e.g.
  /// for a new RobotLink); specs reference this backend, which must outlive them.
  virtual std::vector<PortSpec> ports() = 0;

  /// Advances the simulator and both boards together, in kBoardStepNs steps, until time_ns()
  /// >= t_ns (rounded up to a whole step; no-op when already there). Per step: the boards
  /// read the sensors at the step's start and process the bytes the host sent, their motor
  /// outputs are applied, then the physics steps. Throws svnav::Error when the simulator was
  /// stepped behind the backend's back or (firmware in the loop) a firmware crashed.
  virtual void advance_to(int64_t t_ns) = 0;

  /// Simulated time now, ns (equals simulator().time_ns()).
  virtual int64_t time_ns() const = 0;

  /// The simulator the boards are wired to: true pose, collisions, falls, distance travelled,
  /// the camera (SimStereoSource with advance_time = false renders at time_ns()).
  virtual Simulator& simulator() = 0;
  virtual const Simulator& simulator() const = 0;

  /// One line for logs, e.g. "host-side board model (fwlogic) on memory pipes".
  virtual std::string describe() const = 0;
};

/// Parameters of the host-side board model.
struct SimulatedBoardsParams {
  /// Serial line rate modelled in both directions, baud (8N1: baud / 10 bytes per second;
  /// 115200 gives 11.52 bytes per ms, as the boards' UARTs); 0 = unlimited. Default 115200.
  int baud = 115200;
  /// Buffer of each pipe direction, bytes (the USB-serial driver's buffer), >= 256.
  /// Default 4096.
  std::size_t pipe_capacity_bytes = 4096;
  /// AVR MCUSR reported in the boards' first HELLO (bit 0 = power-on). Default 1.
  uint8_t reset_flags = 1;

  /// Throws svnav::Error naming the field and the rule.
  void validate() const;
};

/// Counters of the host-side board model (for tests and run summaries).
struct SimulatedBoardsStats {
  uint64_t bytes_to_host = 0;    ///< bytes both boards put on their TX lines
  uint64_t bytes_from_host = 0;  ///< bytes both boards received
  uint64_t sonar_triggers = 0;   ///< HC-SR04 measurements started (all three sensors)
  uint64_t compass_reads = 0;    ///< compass readings taken (every 20 ms)
  int64_t motion_board_ms = 0;   ///< motion board clock (ms since its reset)
  uint8_t motion_state = 0;      ///< proto::MotionState of the motion board now
  uint32_t estops = 0;           ///< times the motion board entered kStateEStop
  uint32_t watchdog_stops = 0;   ///< times it entered kStateWatchdog
};

/// Host-side model of both boards: the motion board is fw::MotionController (the firmware's
/// own state machine, e-stop, watchdog, heading PID, turns and sonar round robin) fed with the
/// simulator's sonar echo times on the schedule it asks for, the cliff sensors' digital
/// outputs every ms and the compass registers every 20 ms (heading computed from them with the
/// firmware's own integer routine); its motor outputs drive Simulator::set_motor_inputs. The
/// encoder board is fw::EncoderReporter fed with the simulator's cumulative encoder ticks.
/// Bytes go through make_pipe_pair() at the modelled line rate, so RobotLink sees exactly the
/// frames the real boards send. Deterministic: the same simulator seed and the same host
/// bytes give the same run. Both boards boot (and queue their HELLO) at construction.
class SimulatedBoards final : public RobotBackend {
 public:
  /// `sim` must outlive this object; the boards' clocks start at sim.time_ns(). Throws
  /// svnav::Error when `params` is invalid or the simulator has not 3 sonars and 2 cliff
  /// sensors.
  explicit SimulatedBoards(Simulator& sim, const SimulatedBoardsParams& params = {});
  ~SimulatedBoards() override;
  SimulatedBoards(const SimulatedBoards&) = delete;
  SimulatedBoards& operator=(const SimulatedBoards&) = delete;

  /// {encoder board port "sim:encoder", motion board port "sim:motion"}.
  std::vector<PortSpec> ports() override;
  void advance_to(int64_t t_ns) override;
  int64_t time_ns() const override;
  Simulator& simulator() override;
  const Simulator& simulator() const override;
  std::string describe() const override;

  /// Counters so far.
  SimulatedBoardsStats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace svnav::sim
