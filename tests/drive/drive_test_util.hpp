// A complete simulated robot for the drive tests: simulator, robot backend, RobotLink, the
// simulated camera, a DriveSession and a DriveLoop in simulated time (what svnav-drive --sim
// assembles).
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "svnav/drive.hpp"
#include "svnav/sim/sim.hpp"

namespace svnav::test {

using BackendFactory = std::function<std::unique_ptr<sim::RobotBackend>(sim::Simulator&)>;

inline BackendFactory simulated_boards() {
  return [](sim::Simulator& s) { return std::make_unique<sim::SimulatedBoards>(s); };
}

struct SimRobot {
  sim::Simulator sim;
  std::unique_ptr<sim::RobotBackend> robot;
  RobotLink link;
  sim::SimStereoSource camera;
  SimulatedDriveClock clock;
  DriveSession session;

  SimRobot(const std::string& world, const BackendFactory& make, RunLogWriter* log = nullptr,
           const DriveSessionParams& params = {}, uint64_t seed = 1,
           sim::Realism realism = sim::Realism::kReal)
      : sim(sim::resolve_world(world),
            [seed, realism] {
              sim::SimParams p;
              p.seed = seed;
              p.realism = realism;
              return p;
            }()),
        robot(make(sim)),
        link(robot->ports()),
        camera(sim,
               [] {
                 sim::SimStereoSourceParams p;
                 p.advance_time = false;
                 return p;
               }()),
        clock([this] { return robot->time_ns(); }, [this](int64_t t) { robot->advance_to(t); }),
        session(sim.rig(), &link, log, with_start(params, sim)) {}

  static DriveSessionParams with_start(DriveSessionParams p, const sim::Simulator& s) {
    p.initial_pose = s.true_pose();
    return p;
  }

  /// Runs the loop for `seconds` of simulated time.
  LoopEnd drive(double seconds, const DriveLoop::FrameCallback& on_frame = {}) {
    DriveLoopParams lp;
    lp.duration_ns = static_cast<int64_t>(seconds * 1e9);
    DriveLoop loop(session, camera, clock, &link, lp);
    return loop.run(nullptr, on_frame);
  }
};

}  // namespace svnav::test
