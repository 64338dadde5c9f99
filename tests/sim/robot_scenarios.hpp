// Closed-loop scenarios shared by the robot backends' tests: a RobotLink on the backend's ports
// and a tiny control loop, stepped in lockstep simulated time. Used with SimulatedBoards
// (tests/sim, label sim) and FirmwareInTheLoop (tests/firmware, label firmware), so the host
// model and the real firmware are held to the same measured behaviour.
#pragma once

#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include "sim_test_util.hpp"
#include "svnav/link.hpp"
#include "svnav/sim/robot_backend.hpp"

namespace svnav::sim::test {

constexpr int64_t kMs = 1'000'000;
constexpr int64_t kS = 1'000'000'000;

/// Makes the backend under test for a simulator.
using BackendFactory = std::function<std::unique_ptr<RobotBackend>(Simulator&)>;

/// Encoder wheel travel per tick (400 pulses per revolution of the 85 mm free wheel), m.
inline double metres_per_tick(const Simulator& sim) {
  // The true encoder wheels (under the real profile they differ from EncoderParams by 1-2 %).
  const EncoderTruth& t = sim.encoder_truth();
  return kPi * 0.5 * (t.wheel_diameter_m[0] + t.wheel_diameter_m[1]) /
         sim.params().encoders.pulses_per_rev;
}

/// Smallest signed difference a - b of two angles, degrees.
inline double angle_diff_deg(double a_rad, double b_rad) {
  return rad_to_deg(std::remainder(a_rad - b_rad, 2.0 * kPi));
}

/// A simulator, the backend on it, a RobotLink on the backend's ports and everything the link
/// received, stepped 1 ms at a time.
struct Rover {
  Simulator sim;
  std::unique_ptr<RobotBackend> robot;
  std::unique_ptr<RobotLink> link;
  std::vector<BoardMessage> msgs;
  bool host_alive = true;        ///< false: the host neither polls nor sends (crashed)
  int64_t last_host_tx_ns = -1;  ///< last poll that put a frame on the motion board's line
  int64_t motors_off_ns = -1;    ///< first step with both motor inputs at 0 after motors_on()
  bool watch_motors = false;

  Rover(World world, const SimParams& params, const BackendFactory& make)
      : sim(std::move(world), params), robot(make(sim)) {
    link = std::make_unique<RobotLink>(robot->ports());
  }

  int64_t now() const { return robot->time_ns(); }

  void step() {
    const int64_t t = now() + kBoardStepNs;
    robot->advance_to(t);
    REQUIRE(sim.time_ns() == t);
    const auto [l, r] = sim.motor_inputs();
    if (watch_motors && motors_off_ns < 0 && l.pwm == 0 && r.pwm == 0) motors_off_ns = t;
    if (!host_alive) return;
    const auto port = link->port_of(proto::kBoardMotion);
    const uint64_t tx_before = port ? link->port_info(*port).stats.tx_frames : 0;
    link->poll(t);
    if (port && link->port_info(*port).stats.tx_frames != tx_before) last_host_tx_ns = t;
    BoardMessage m;
    while (link->pop(m)) msgs.push_back(m);
  }
  void run_for(int64_t dt_ns) {
    const int64_t end = now() + dt_ns;
    while (now() < end) step();
  }
  /// Steps until `done()` or `limit_ns` of simulated time; returns the time it held, or -1.
  template <class F>
  int64_t run_until(F done, int64_t limit_ns) {
    const int64_t end = now() + limit_ns;
    while (now() < end) {
      step();
      if (done()) return now();
    }
    return -1;
  }
  /// Starts recording when the motors are next seen off.
  void watch_for_motors_off() {
    watch_motors = true;
    motors_off_ns = -1;
  }
  void command(uint8_t action, uint8_t speed, uint16_t heading = proto::kHeadingInvalid) {
    DriveCommand c;
    c.action = action;
    c.speed = speed;
    c.target_heading_cdeg = heading;
    link->set_command(c, true);
  }
  bool both_up() const {
    return link->board_up(proto::kBoardMotion) && link->board_up(proto::kBoardEncoder);
  }
  /// Waits (up to 2 s) for both boards, then 0.3 s more so a heading is known.
  void connect() {
    REQUIRE(run_until([&] { return both_up(); }, 2 * kS) > 0);
    run_for(300 * kMs);
    REQUIRE(link->last_status());
  }
  std::vector<proto::Event> events(uint8_t kind) const {
    std::vector<proto::Event> out;
    for (const BoardMessage& m : msgs) {
      if (const auto* e = std::get_if<proto::Event>(&m.msg); e && e->kind == kind) {
        out.push_back(*e);
      }
    }
    return out;
  }
  template <class T>
  std::vector<Stamped<T>> received(int64_t since_ns = 0) const {
    std::vector<Stamped<T>> out;
    for (const BoardMessage& m : msgs) {
      if (const auto* v = std::get_if<T>(&m.msg); v && m.host_stamp_ns >= since_ns) {
        out.push_back({m.host_stamp_ns, *v});
      }
    }
    return out;
  }
  /// Every STATUS and ODOMETRY received, re-encoded (board id 0), for bit-exact comparisons.
  std::vector<std::vector<uint8_t>> periodic_frames() const {
    std::vector<std::vector<uint8_t>> frames;
    for (const auto& s : received<proto::Status>()) frames.push_back(encode_frame(0, s.value));
    for (const auto& o : received<proto::Odometry>()) frames.push_back(encode_frame(0, o.value));
    return frames;
  }
  const proto::Status& status() const {
    REQUIRE(link->last_status());
    return link->last_status()->value;
  }
};

// ---- worlds -----------------------------------------------------------------------------------

/// 10 x 10 m, nothing in it; the rover in the middle of the west half facing east (+x).
inline World open_room() {
  return square_room(10.0, "", "{x_m: 2.5, y_m: 5.0, yaw_deg: 0}");
}
/// 4 x 4 m; the rover faces the east wall (x = 4) with its bumper 1.04 m from it.
inline World wall_ahead() {
  return square_room(4.0, "", "{x_m: 2.8, y_m: 2.0, yaw_deg: 0}");
}
/// The floor drops 0.5 m beyond x = 3; the rover faces the edge 0.84 m from its cliff sensors.
inline World ledge_ahead() {
  return square_room(6.0,
                     "ledges:\n  - {polygon_m: [[3, 0], [6, 0], [6, 6], [3, 6]], drop_m: 0.5}\n",
                     "{x_m: 2.0, y_m: 3.0, yaw_deg: 0}");
}

// ---- scenarios --------------------------------------------------------------------------------

/// Both boards announce themselves; RobotLink identifies them by HELLO.
inline void scenario_hello(const BackendFactory& make) {
  Rover r(open_room(), SimParams{}, make);
  const int64_t up = r.run_until([&] { return r.both_up(); }, 2 * kS);
  INFO("both boards up after " << up / kMs << " ms");
  REQUIRE(up > 0);
  CHECK(up <= 300 * kMs);
  for (uint8_t board : {proto::kBoardEncoder, proto::kBoardMotion}) {
    const auto hello = r.link->hello(board);
    REQUIRE(hello);
    CHECK(hello->board_id == board);
    CHECK(hello->protocol_version == proto::kVersion);
    CHECK(hello->schema_hash == proto::kSchemaHash);
    const auto port = r.link->port_of(board);
    REQUIRE(port);
    CHECK_FALSE(r.link->port_info(*port).schema_mismatch);
  }
  // The backend's port order: encoder, motion.
  CHECK(r.link->port_of(proto::kBoardEncoder) == std::optional<std::size_t>(0));
  CHECK(r.link->port_of(proto::kBoardMotion) == std::optional<std::size_t>(1));
  // Periodic frames at their documented rates over one second, none damaged. (Bytes the boards
  // sent before the host opened the ports are lost, as on a real line: a resync at the start.)
  const uint64_t resyncs0 = r.link->port_info(0).stats.rx.resyncs();
  const uint64_t resyncs1 = r.link->port_info(1).stats.rx.resyncs();
  const int64_t t0 = r.now();
  r.run_for(kS);
  const auto status = r.received<proto::Status>(t0);
  const auto odom = r.received<proto::Odometry>(t0);
  INFO("STATUS " << status.size() << "/s, ODOMETRY " << odom.size() << "/s");
  CHECK(status.size() >= 19);  // 20 Hz
  CHECK(status.size() <= 21);
  CHECK(odom.size() >= 49);  // 50 Hz
  CHECK(odom.size() <= 51);
  CHECK(r.link->port_info(0).stats.rx.resyncs() == resyncs0);
  CHECK(r.link->port_info(1).stats.rx.resyncs() == resyncs1);
  CHECK(resyncs0 <= 1);
  CHECK(resyncs1 <= 1);
}

/// Result of scenario_forward.
struct ForwardResult {
  double speed_mps = 0;       ///< true speed over the last 3 s
  double distance_m = 0;      ///< true path length
  double odometry_m = 0;      ///< mean of both wheels' ODOMETRY ticks, as distance
  double yaw_change_deg = 0;  ///< true heading change (the heading PID holds it)
  Pose2D final_pose;
};

/// DRIVE forward at full speed for `seconds` in the open room: the rover moves at ~0.2 m/s in
/// a straight line and the ODOMETRY ticks match the distance (400 ticks per revolution).
/// The real profile without false short sonar readings: the firmware e-stops on a single
/// reading below its stop distance, and such a spurious stop would end the drive measured here.
inline SimParams real_without_false_shorts() {
  SimParams p;
  p.real.sonar_false_short_probability = 0.0;
  return p;
}

inline ForwardResult scenario_forward(const BackendFactory& make, double seconds = 6.0,
                                      const SimParams& params = real_without_false_shorts()) {
  Rover r(open_room(), params, make);
  r.connect();
  const auto odom0 = r.link->last_odometry();
  REQUIRE(odom0);
  const Pose2D start = r.sim.true_pose();
  const double dist0 = r.sim.distance_travelled_m();
  r.command(proto::kActionForward, 255);
  const int64_t run_ns = static_cast<int64_t>(seconds * 1e9);
  r.run_for(run_ns - 3 * kS);
  const Pose2D mid = r.sim.true_pose();
  r.run_for(3 * kS);
  const Pose2D end = r.sim.true_pose();
  r.command(proto::kActionStop, 0);
  r.run_for(500 * kMs);  // stopped; the last ODOMETRY carries the final ticks
  ForwardResult out;
  out.speed_mps = std::hypot(end.x_m - mid.x_m, end.y_m - mid.y_m) / 3.0;
  out.distance_m = r.sim.distance_travelled_m() - dist0;
  const auto odom1 = r.link->last_odometry();
  REQUIRE(odom1);
  const double ticks = 0.5 * ((odom1->value.left_ticks - odom0->value.left_ticks) +
                              (odom1->value.right_ticks - odom0->value.right_ticks));
  out.odometry_m = ticks * metres_per_tick(r.sim);
  out.yaw_change_deg = angle_diff_deg(r.sim.true_pose().theta_rad, start.theta_rad);
  out.final_pose = r.sim.true_pose();
  INFO("speed " << out.speed_mps << " m/s, distance " << out.distance_m << " m, odometry "
                << out.odometry_m << " m (" << ticks << " ticks), yaw change " << out.yaw_change_deg
                << " deg");
  CHECK(out.speed_mps == Approx(0.2).epsilon(0.04));
  CHECK(out.distance_m == Approx(0.2 * seconds).epsilon(0.06));
  CHECK(out.odometry_m == Approx(out.distance_m).epsilon(0.015));
  CHECK(std::abs(out.yaw_change_deg) < 2.0);
  CHECK(end.x_m - start.x_m > 0.9 * out.distance_m);  // forward, i.e. +x
  CHECK(r.sim.collisions() == 0);
  return out;
}

/// Result of scenario_estop_wall.
struct EStopResult {
  double gap_at_stop_m = 0;  ///< bumper (centre sonar) to wall when the firmware cut the motors
  double final_gap_m = 0;    ///< at rest
  double latency_ms = 0;     ///< motors off after the true gap fell below the stop distance
};

/// DRIVE forward at a wall, the host repeating the command and doing nothing else: the
/// firmware's own e-stop stops the rover short of the wall.
inline EStopResult scenario_estop_wall(const BackendFactory& make) {
  Rover r(wall_ahead(), SimParams{}, make);
  r.connect();
  const double wall_x = 4.0;
  const double sonar_x = r.sim.params().sonar.mounts[1].x_m;
  const auto gap = [&] { return wall_x - r.sim.true_pose().x_m - sonar_x; };
  r.command(proto::kActionForward, 255);
  r.run_for(200 * kMs);
  r.watch_for_motors_off();
  int64_t crossed_ns = -1;
  const int64_t off = r.run_until(
      [&] {
        if (crossed_ns < 0 && gap() < 0.200) crossed_ns = r.now();
        return r.motors_off_ns >= 0;
      },
      15 * kS);
  REQUIRE(off > 0);
  EStopResult out;
  out.gap_at_stop_m = gap();
  out.latency_ms = static_cast<double>(off - crossed_ns) / kMs;
  r.run_for(2 * kS);  // the host keeps sending FORWARD with the same command id
  out.final_gap_m = gap();
  INFO("gap at e-stop " << out.gap_at_stop_m << " m, at rest " << out.final_gap_m
                        << " m, motors off " << out.latency_ms
                        << " ms after the true gap fell below 0.2 m");
  CHECK(r.sim.collisions() == 0);
  CHECK(out.gap_at_stop_m <= 0.203);  // stop distance 200 mm, 3 mm sonar noise
  // The firmware e-stops on the second consecutive short reading (docs/firmware.md): within two
  // sonar cycles (150 ms = 30 mm at 0.2 m/s) of the true crossing.
  CHECK(out.gap_at_stop_m >= 0.170);
  CHECK(out.final_gap_m >= 0.14);  // coasting ~2 cm (motor time constant 0.1 s)
  CHECK(out.final_gap_m < out.gap_at_stop_m);
  CHECK(out.latency_ms <= 155.0);  // two sonar cycles plus the echo
  CHECK(r.sim.rover().v_mps == Approx(0.0).margin(1e-4));
  const auto estops = r.events(proto::kEventEStopSonar);
  REQUIRE(estops.size() == 1);
  CHECK(estops[0].detail == proto::kSonarCentre);
  CHECK(estops[0].value < 200);
  CHECK(r.status().state == proto::kStateEStop);
  CHECK((r.status().flags & proto::kFlagEStop) != 0);
  CHECK(r.link->command().action == proto::kActionForward);  // the host never intervened
  return out;
}

/// DRIVE forward towards a ledge: the cliff sensors stop the rover before a wheel goes over.
inline double scenario_cliff(const BackendFactory& make) {
  Rover r(ledge_ahead(), SimParams{}, make);
  r.connect();
  r.command(proto::kActionForward, 255);
  r.run_for(200 * kMs);
  r.watch_for_motors_off();
  REQUIRE(r.run_until([&] { return r.motors_off_ns >= 0; }, 15 * kS) > 0);
  r.run_for(2 * kS);
  const double edge_x = 3.0;
  const double sensor_x = r.sim.true_pose().x_m + r.sim.params().cliff.mounts[0].x_m;
  const double front_wheel_x = r.sim.true_pose().x_m + r.sim.params().rover.wheelbase_m / 2;
  INFO("at rest: cliff sensors " << (sensor_x - edge_x) * 100 << " cm past the edge, front wheels "
                                 << (edge_x - front_wheel_x) * 100 << " cm before it");
  CHECK(r.sim.falls() == 0);
  CHECK(r.sim.wheel_drops() == 0);
  CHECK(sensor_x > edge_x);
  CHECK(front_wheel_x < edge_x);
  CHECK(r.sim.rover().v_mps == Approx(0.0).margin(1e-4));
  CHECK(r.events(proto::kEventEStopCliff).size() == 1);
  CHECK(r.status().state == proto::kStateEStop);
  CHECK((r.status().cliff & (proto::kCliffLeft | proto::kCliffRight)) != 0);
  return edge_x - front_wheel_x;
}

/// Drives forward, then the host goes silent: the firmware's watchdog stops the rover; when
/// the host comes back repeating its command, the rover drives on.
inline double scenario_watchdog(const BackendFactory& make) {
  Rover r(open_room(), SimParams{}, make);
  r.connect();
  r.command(proto::kActionForward, 200);
  r.run_for(2 * kS);
  REQUIRE(r.sim.rover().v_mps > 0.1);
  r.host_alive = false;
  const int64_t last_tx = r.last_host_tx_ns;
  r.watch_for_motors_off();
  REQUIRE(r.run_until([&] { return r.motors_off_ns >= 0; }, 2 * kS) > 0);
  const double stop_ms = static_cast<double>(r.motors_off_ns - last_tx) / kMs;
  r.run_for(kS);
  INFO("motors off " << stop_ms << " ms after the host's last frame");
  CHECK(stop_ms >= 500.0);         // watchdog 500 ms
  CHECK(stop_ms <= 500.0 + 50.0);  // + one command period
  CHECK(r.sim.rover().v_mps == Approx(0.0).margin(1e-4));
  r.host_alive = true;
  r.run_for(kS);
  const auto stops = r.events(proto::kEventWatchdogStop);
  REQUIRE(stops.size() == 1);
  CHECK(stops[0].value >= 500);
  CHECK(r.events(proto::kEventWatchdogCleared).size() == 1);
  CHECK(r.sim.rover().v_mps > 0.1);  // the repeated command resumes
  return stop_ms;
}

/// TURN_90 left and right by the compass: the rover turns by ~90 degrees.
inline void scenario_turn90(const BackendFactory& make) {
  Rover r(open_room(), SimParams{}, make);
  r.connect();
  for (const uint8_t action : {proto::kActionTurn90Right, proto::kActionTurn90Left}) {
    const bool right = action == proto::kActionTurn90Right;
    const double yaw0 = r.sim.true_pose().theta_rad;
    const uint16_t heading0 = r.status().heading_cdeg;
    const std::size_t done_before = r.events(proto::kEventTurnDone).size();
    r.command(action, 200);
    const int64_t t0 = r.now();
    const int64_t done =
        r.run_until([&] { return r.events(proto::kEventTurnDone).size() > done_before; }, 10 * kS);
    REQUIRE(done > 0);
    r.run_for(kS);  // coast to rest, new STATUS
    const double turned_deg = angle_diff_deg(r.sim.true_pose().theta_rad, yaw0);
    const double compass_deg =
        std::remainder(r.status().heading_cdeg - static_cast<double>(heading0), 36000.0) / 100.0;
    INFO((right ? "TURN_90_RIGHT" : "TURN_90_LEFT")
         << ": done after " << (done - t0) / kMs << " ms; true yaw change " << turned_deg
         << " deg (CCW), compass change " << compass_deg << " deg (CW)");
    CHECK(turned_deg == Approx(right ? -90.0 : 90.0).margin(6.0));
    CHECK(compass_deg == Approx(right ? 90.0 : -90.0).margin(6.0));
    CHECK(r.status().state == proto::kStateIdle);
    CHECK(r.sim.rover().omega_radps == Approx(0.0).margin(1e-3));
  }
}

}  // namespace svnav::sim::test
