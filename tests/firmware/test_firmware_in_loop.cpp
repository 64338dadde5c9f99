// Firmware in the loop: the real firmware ELFs on simulated ATmega328Ps drive the simulated
// rover, the simulator's physics drives their pins, and RobotLink talks to them through
// pseudo-terminals as to /dev/ttyUSB0. The same closed-loop scenarios as the host-side board
// model (tests/sim/test_simulated_boards.cpp).
#include <catch2/catch.hpp>

#include "firmware_in_loop.hpp"
#include "robot_scenarios.hpp"
#include "svnav/error.hpp"

using namespace svnav;
using namespace svnav::sim;
using namespace svnav::sim::test;

namespace {

avrsim::FirmwareInTheLoopParams fil_params(avrsim::Transport transport) {
  avrsim::FirmwareInTheLoopParams p;
  p.firmware_dir = SVNAV_FIRMWARE_DIR;
  p.transport = transport;
  return p;
}

std::unique_ptr<RobotBackend> fil_pty(Simulator& sim) {
  return std::make_unique<avrsim::FirmwareInTheLoop>(sim, fil_params(avrsim::Transport::kPty));
}

std::unique_ptr<RobotBackend> fil_pipe(Simulator& sim) {
  return std::make_unique<avrsim::FirmwareInTheLoop>(sim, fil_params(avrsim::Transport::kPipe));
}

}  // namespace

TEST_CASE("firmware in the loop: HELLO from both boards over the ptys", "[firmware][fil]") {
  scenario_hello(fil_pty);
}

TEST_CASE("firmware in the loop: DRIVE forward moves at 0.2 m/s and ODOMETRY matches",
          "[firmware][fil]") {
  scenario_forward(fil_pty);
}

TEST_CASE("firmware in the loop: the firmware's e-stop stops the rover short of a wall",
          "[firmware][fil]") {
  scenario_estop_wall(fil_pty);
}

TEST_CASE("firmware in the loop: the cliff sensors stop the rover at a ledge", "[firmware][fil]") {
  scenario_cliff(fil_pty);
}

TEST_CASE("firmware in the loop: a silent host trips the firmware watchdog", "[firmware][fil]") {
  scenario_watchdog(fil_pty);
}

TEST_CASE("firmware in the loop: TURN_90 turns 90 degrees by the compass", "[firmware][fil]") {
  scenario_turn90(fil_pty);
}

TEST_CASE("firmware in the loop: over memory pipes two runs are identical",
          "[firmware][fil][determinism]") {
  const auto run = [] {
    Rover r(wall_ahead(), SimParams{}, fil_pipe);
    r.connect();
    r.command(proto::kActionForward, 230);
    r.run_for(2 * kS);
    return std::make_pair(r.sim.true_pose(), r.periodic_frames());
  };
  const auto a = run(), b = run();
  CHECK(a.second.size() > 100);
  CHECK(a.second == b.second);
  CHECK(a.first.x_m == b.first.x_m);
  CHECK(a.first.theta_rad == b.first.theta_rad);
  CHECK(a.first.x_m > 2.8 + 0.2);
}

TEST_CASE("firmware in the loop: ports are ptys with optional stable symlinks", "[firmware][fil]") {
  Simulator sim(open_room());
  auto p = fil_params(avrsim::Transport::kPty);
  p.link_prefix = "fil_test_";
  avrsim::FirmwareInTheLoop fil(sim, p);
  const auto paths = fil.port_paths();
  REQUIRE(paths.size() == 2);
  CHECK(paths[0] == "fil_test_encoder");
  CHECK(paths[1] == "fil_test_motion");
  CHECK_THAT(fil.describe(), Catch::Contains("fil_test_motion (motion)"));
  const auto ports = fil.ports();
  REQUIRE(ports.size() == 2);
  CHECK(ports[1].name == "fil_test_motion");
  // A host program opens the path as a serial port.
  SerialPort port(paths[1]);
  fil.advance_to(100 * kMs);
  std::uint8_t buf[256];
  FrameStreamDecoder decoder;
  std::vector<proto::Frame> frames;
  // Read until a STATUS (every 50 ms) has arrived. The pty hands the bytes to the reader
  // asynchronously (a kernel worker), so under load a read may return only the HELLO the board
  // sent at reset: the first frame decoded is not necessarily a STATUS.
  proto::Status status;
  bool got_status = false;
  for (int i = 0; i < 200 && !got_status; ++i) {
    fil.advance_to(fil.time_ns() + 10 * kMs);
    const IoResult r = port.read(buf, sizeof buf, 5);
    decoder.feed(buf, r.bytes, frames);
    for (const proto::Frame& f : frames) got_status = got_status || f.as(status);
  }
  REQUIRE_FALSE(frames.empty());
  CHECK(got_status);
  CHECK(status.state == proto::kStateIdle);
}

TEST_CASE("firmware in the loop: bad parameters and missing firmware are errors",
          "[firmware][fil][errors]") {
  Simulator sim(open_room());
  auto p = fil_params(avrsim::Transport::kPipe);
  p.link_prefix = "x";
  CHECK_THROWS_WITH(avrsim::FirmwareInTheLoop(sim, p),
                    Catch::Contains("FirmwareInTheLoopParams.link_prefix needs transport kPty"));
  p = fil_params(avrsim::Transport::kPipe);
  p.firmware_dir = "/nonexistent";
  CHECK_THROWS_WITH(avrsim::FirmwareInTheLoop(sim, p), Catch::Contains("/nonexistent"));
  p = fil_params(avrsim::Transport::kPipe);
  p.serial.baud = 12345;
  CHECK_THROWS_AS(avrsim::FirmwareInTheLoop(sim, p), Error);
  avrsim::FirmwareInTheLoop fil(sim, fil_params(avrsim::Transport::kPipe));
  fil.advance_to(5 * kMs);
  sim.step();
  CHECK_THROWS_WITH(fil.advance_to(10 * kMs), Catch::Contains("stepped outside advance_to()"));
}
