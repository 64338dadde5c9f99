// Umbrella header of the simulator (target svnav::sim): worlds, renderer, sensors, rover,
// simulator, ground truth, the simulated StereoSource, synthetic chessboards and the host-side
// board model (robot_backend.hpp).
#pragma once

#include "svnav/sim/calibrated_rig.hpp"
#include "svnav/sim/camera_model.hpp"
#include "svnav/sim/chessboard.hpp"
#include "svnav/sim/ground_truth.hpp"
#include "svnav/sim/realism.hpp"
#include "svnav/sim/renderer.hpp"
#include "svnav/sim/robot_backend.hpp"
#include "svnav/sim/rover.hpp"
#include "svnav/sim/sensors.hpp"
#include "svnav/sim/simulator.hpp"
#include "svnav/sim/stereo_source.hpp"
#include "svnav/sim/world.hpp"
