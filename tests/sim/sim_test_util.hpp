// Small worlds and helpers shared by the simulator tests.
#pragma once

#include <cmath>
#include <string>

#include "svnav/sim/sim.hpp"

namespace svnav::sim::test {

/// A square room of side `side_m` (corner at the origin), plain floor and textured walls, with
/// extra YAML lines appended at the top level (boxes, ledges, ...).
inline World square_room(double side_m, const std::string& extra = "",
                         const std::string& start = "{x_m: 1.0, y_m: 1.0, yaw_deg: 0}") {
  const std::string s = std::to_string(side_m);
  return parse_world("name: test\nroom:\n  polygon_m: [[0, 0], [" + s + ", 0], [" + s + ", " + s +
                         "], [0, " + s + "]]\n  height_m: 2.5\n  wall: brick\n  floor: carpet\n" +
                         extra + "start: " + start + "\n",
                     "test world");
}

/// Simulator parameters without any noise or motor mismatch (exact expectations).
inline SimParams noiseless() {
  SimParams p;
  p.realism = Realism::kIdeal;  // exact expectations: none of the real profile's effects
  p.camera.noise_sigma = 0.0;
  p.rover.right_gain = 1.0;
  p.rover.speed_noise = 0.0;
  p.encoders.slip_sigma = 0.0;
  p.sonar.noise_m = 0.0;
  p.cliff.noise_m = 0.0;
  p.compass.noise_deg = 0.0;
  return p;
}

/// Centre sonar (index 1, at x = 0.16 on the robot) looking at the wall x = 0 (of a room whose
/// y = 10 line is clear) from distance
/// `distance` (sensor to wall, along the sensor axis), the axis turned `angle_deg` off the normal.
inline SonarReading centre_sonar_at(Simulator& sim, double distance, double angle_deg) {
  const double a = deg_to_rad(angle_deg);
  const SonarMount& m = sim.params().sonar.mounts[1];
  // Sensor at (distance * cos(a), 10 + distance * sin(a)) looking along 180 deg + a... place
  // the robot so the sensor ends up there.
  const double heading = kPi + a;
  const double sx = distance * std::cos(a), sy = 10.0 + distance * std::sin(a);
  sim.teleport({sx - m.x_m * std::cos(heading), sy - m.x_m * std::sin(heading), heading});
  return sim.sonar(1);
}

}  // namespace svnav::sim::test
