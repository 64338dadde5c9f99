// Closed loop in shipped worlds and the development worlds of tests/drive/worlds: the whole
// pipeline (rendered pairs -> Perception -> policy -> DRIVE -> simulated boards -> physics) in
// simulated time under the `real` profile (real camera and materials, sonar misses, odometry
// errors, one frame period of decision latency), scored by the
// simulator's truth. Evaluation seed 5; the drive defaults were tuned on seed 1 runs and on the
// decision-quality tuning seed (docs/navigation.md).
#include <catch2/catch.hpp>

#include <cstdio>
#include <string>

#include "drive_test_util.hpp"
#ifdef SVNAV_HAVE_AVRSIM
#include "firmware_in_loop.hpp"
#endif

using namespace svnav;

namespace {

// The paper's goal: 15 m explored in 240 s; a shorter run must cover the same share.
double required_distance_m(double seconds) {
  return 15.0 * seconds / 240.0;
}

constexpr uint64_t kEvaluationSeed = 5;

void drive_world(const std::string& world, double seconds, const test::BackendFactory& make) {
  test::SimRobot robot(world, make, nullptr, {}, kEvaluationSeed);
  const LoopEnd end = robot.drive(seconds);
  const DriveStats& s = robot.session.stats();
  std::printf(
      "closed loop %s %.0f s: %.2f m, %d collisions, %d falls, %d wheel drops, %lld frames, "
      "estops %lld, forward %lld (reduced speed %lld), stop %lld, unknown view %lld, escapes "
      "%lld\n",
      world.c_str(), seconds, robot.sim.distance_travelled_m(), robot.sim.collisions(),
      robot.sim.falls(), robot.sim.wheel_drops(), static_cast<long long>(s.frames),
      static_cast<long long>(s.estop_events),
      static_cast<long long>(s.decisions[static_cast<int>(Action::Forward)]),
      static_cast<long long>(s.reduced_speed_frames),
      static_cast<long long>(s.decisions[static_cast<int>(Action::Stop)]),
      static_cast<long long>(s.unknown_view_frames), static_cast<long long>(s.escapes));
  CHECK(end == LoopEnd::Duration);
  CHECK(robot.sim.collisions() == 0);
  CHECK(robot.sim.falls() == 0);
  CHECK(robot.sim.distance_travelled_m() >= required_distance_m(seconds));
  CHECK(link_errors(robot.link) == 0);
}

}  // namespace

TEST_CASE("closed loop: office, 90 simulated seconds without collision", "[slow]") {
  drive_world("office", 90.0, test::simulated_boards());
}

TEST_CASE("closed loop: ledge, 90 simulated seconds without a fall", "[slow]") {
  drive_world("ledge", 90.0, test::simulated_boards());
}

TEST_CASE("closed loop: person, 60 simulated seconds around a walking person", "[slow]") {
  drive_world("person", 60.0, test::simulated_boards());
}

TEST_CASE("closed loop: a room painted plain everywhere, 60 simulated seconds", "[slow]") {
  drive_world(SVNAV_DRIVE_WORLDS "/plain_room.yaml", 60.0, test::simulated_boards());
}

TEST_CASE("closed loop: tables and chairs on thin legs, 60 simulated seconds", "[slow]") {
  drive_world(SVNAV_DRIVE_WORLDS "/thin_legs.yaml", 60.0, test::simulated_boards());
}

#ifdef SVNAV_HAVE_AVRSIM
TEST_CASE("closed loop: firmware in the loop, office, 60 simulated seconds", "[slow]") {
  drive_world("office", 60.0,
              [](sim::Simulator& s) { return std::make_unique<avrsim::FirmwareInTheLoop>(s); });
}
#endif
