// Umbrella header: every public module of the core library.
#pragma once

#include "svnav/camera.hpp"
#include "svnav/error.hpp"
#include "svnav/geometry.hpp"
#include "svnav/matcher.hpp"
#include "svnav/stereo_rig.hpp"
#include "svnav/triangulation.hpp"
#include "svnav/version.hpp"
