// Helpers shared by the calibration module's sources (not part of the public API).
#pragma once

#include "svnav/stereo_rig.hpp"

namespace svnav {

/// Sets R1 = R2 = I and P1, P2, Q for the raw (unrectified) images of the rig's cameras, and
/// rectify = false. Needs K1, K2 and baseline_m.
void set_pass_through_rectification(StereoRig& rig);

}  // namespace svnav
