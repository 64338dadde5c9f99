// Umbrella header: every public module of the core library.
#pragma once

#include "svnav/calibration.hpp"
#include "svnav/camera.hpp"
#include "svnav/error.hpp"
#include "svnav/geometry.hpp"
#include "svnav/link.hpp"
#include "svnav/map2d.hpp"
#include "svnav/matcher.hpp"
#include "svnav/navigation.hpp"
#include "svnav/odometry.hpp"
#include "svnav/protocol.h"
#include "svnav/rectify.hpp"
#include "svnav/runlog.hpp"
#include "svnav/segmenter.hpp"
#include "svnav/stereo_rig.hpp"
#include "svnav/triangulation.hpp"
#include "svnav/version.hpp"
