// The host-side board model (SimulatedBoards): RobotLink talks to the boards' own logic over
// memory pipes while the simulator's physics runs in lockstep.
#include <catch2/catch.hpp>

#include "robot_scenarios.hpp"
#include "svnav/error.hpp"

using namespace svnav;
using namespace svnav::sim;
using namespace svnav::sim::test;

namespace {

std::unique_ptr<RobotBackend> host_model(Simulator& sim) {
  return std::make_unique<SimulatedBoards>(sim);
}

}  // namespace

TEST_CASE("simulated boards: HELLO from both boards, STATUS at 20 Hz, ODOMETRY at 50 Hz",
          "[robot_backend]") {
  scenario_hello(host_model);
}

TEST_CASE("simulated boards: DRIVE forward moves at 0.2 m/s and ODOMETRY ticks match the distance",
          "[robot_backend]") {
  scenario_forward(host_model);
}

TEST_CASE("simulated boards: the motion board's e-stop stops the rover short of a wall",
          "[robot_backend]") {
  scenario_estop_wall(host_model);
}

TEST_CASE("simulated boards: the cliff sensors stop the rover at a ledge", "[robot_backend]") {
  scenario_cliff(host_model);
}

TEST_CASE("simulated boards: a silent host trips the watchdog, its return resumes the drive",
          "[robot_backend]") {
  scenario_watchdog(host_model);
}

TEST_CASE("simulated boards: TURN_90 turns 90 degrees by the compass", "[robot_backend]") {
  scenario_turn90(host_model);
}

TEST_CASE("simulated boards: compass heading is clockwise from the world's magnetic north",
          "[robot_backend]") {
  SimParams params;
  params.compass.noise_deg = 0.0;
  // North along world +y (magnetic_north_deg 90, CCW from x): facing +x (yaw 0) is east, 90 deg.
  Rover r(open_room(), params, host_model);
  r.connect();
  for (const double yaw_deg : {0.0, 90.0, 200.0, -45.0}) {
    r.sim.teleport({2.5, 5.0, deg_to_rad(yaw_deg)});
    r.run_for(100 * kMs);  // a compass read (20 ms) and a STATUS (50 ms)
    const double expected = std::fmod(90.0 - yaw_deg + 720.0, 360.0);
    INFO("yaw " << yaw_deg << " deg");
    // 0.2 G horizontal field at 1090 counts/G: 218 counts, 0.26 deg per count.
    CHECK(r.status().heading_cdeg / 100.0 == Approx(expected).margin(0.3));
  }
}

TEST_CASE("simulated boards: the same seed gives the same frames and the same run",
          "[robot_backend][determinism]") {
  const auto run = [](uint64_t seed) {
    SimParams params;
    params.seed = seed;
    Rover r(wall_ahead(), params, host_model);
    r.connect();
    r.command(proto::kActionForward, 230);
    r.run_for(3 * kS);
    r.command(proto::kActionTurn90Left, 200);
    r.run_for(3 * kS);
    std::vector<std::vector<uint8_t>> frames;
    for (const auto& s : r.received<proto::Status>()) frames.push_back(encode_frame(0, s.value));
    for (const auto& o : r.received<proto::Odometry>()) frames.push_back(encode_frame(0, o.value));
    return std::make_pair(r.sim.true_pose(), frames);
  };
  const auto a = run(7), b = run(7), c = run(8);
  CHECK(a.first.x_m == b.first.x_m);
  CHECK(a.first.y_m == b.first.y_m);
  CHECK(a.first.theta_rad == b.first.theta_rad);
  CHECK(a.second.size() > 400);
  CHECK(a.second == b.second);
  CHECK(a.second != c.second);
  CHECK(a.first.x_m != c.first.x_m);
}

TEST_CASE("simulated boards: a reopened port gets a fresh stream, the boards keep running",
          "[robot_backend]") {
  Rover r(open_room(), SimParams{}, host_model);
  r.connect();
  r.command(proto::kActionForward, 200);
  r.run_for(kS);
  // A second host takes over the ports (as after a restart of svnav-drive).
  r.link = std::make_unique<RobotLink>(r.robot->ports());
  r.connect();
  const auto odom = r.link->last_odometry();
  REQUIRE(odom);
  // 1 s at 0.15 m/s is ~225 ticks, counted since the boards booted (the new link stops the
  // rover at once).
  CHECK(odom->value.left_ticks > 200);
  auto& stats = dynamic_cast<SimulatedBoards&>(*r.robot);
  CHECK(stats.stats().bytes_to_host > 0);
  CHECK(stats.stats().sonar_triggers >= 3 * 20);  // one every 25 ms
}

TEST_CASE("simulated boards: bad parameters and out-of-band stepping are errors",
          "[robot_backend][errors]") {
  Simulator sim(open_room());
  SimulatedBoardsParams p;
  p.baud = 300;
  CHECK_THROWS_WITH(SimulatedBoards(sim, p),
                    Catch::Contains("SimulatedBoardsParams.baud must be 0 (unlimited) or in "
                                    "1200..2000000, got 300"));
  p = {};
  p.pipe_capacity_bytes = 16;
  CHECK_THROWS_WITH(SimulatedBoards(sim, p),
                    Catch::Contains("SimulatedBoardsParams.pipe_capacity_bytes must be >= 256"));

  SimParams two_sonars;
  two_sonars.sonar.mounts.pop_back();
  Simulator sim2(open_room(), two_sonars);
  CHECK_THROWS_WITH(SimulatedBoards(sim2), Catch::Contains("3 sonars"));

  SimParams coarse;
  coarse.physics_step_ns = 2'000'000;
  Simulator sim3(open_room(), coarse);
  CHECK_THROWS_WITH(SimulatedBoards(sim3), Catch::Contains("must divide the 1 ms board step"));

  SimulatedBoards boards(sim);
  boards.advance_to(10 * kMs);
  CHECK(boards.time_ns() == 10 * kMs);
  CHECK(sim.time_ns() == 10 * kMs);
  sim.step();
  CHECK_THROWS_WITH(boards.advance_to(20 * kMs), Catch::Contains("stepped outside advance_to()"));
  CHECK_THAT(boards.describe(), Catch::Contains("115200 baud"));
}

TEST_CASE("simulated boards: a finer physics step runs several steps per board step",
          "[robot_backend]") {
  SimParams fine;
  fine.physics_step_ns = 500'000;
  Rover r(open_room(), fine, host_model);
  r.connect();
  r.command(proto::kActionForward, 255);
  r.run_for(2 * kS);
  CHECK(r.sim.time_ns() == r.robot->time_ns());
  CHECK(r.sim.distance_travelled_m() > 0.25);
}
