// The realism profile: names and the validation of its magnitudes.
#include "svnav/sim/realism.hpp"

#include "svnav/sim/simulator.hpp"

#include <cmath>

#include "svnav/error.hpp"
#include "util.hpp"

namespace svnav::sim {

using detail::fmt;

const char* to_string(Realism realism) {
  switch (realism) {
    case Realism::kIdeal:
      return "ideal";
    case Realism::kReal:
      return "real";
  }
  return "unknown";
}

Realism parse_realism(const std::string& name) {
  if (name == "real") return Realism::kReal;
  if (name == "ideal") return Realism::kIdeal;
  throw Error("unknown realism profile '" + name + "' (expected 'real' or 'ideal')");
}

namespace {

void in_range(double v, double lo, double hi, const char* field) {
  detail::in_range(v, lo, hi, std::string("RealismParams.") + field);
}

}  // namespace

void RealismParams::validate() const {
  in_range(wheel_diameter_error, 0.0, 0.1, "wheel_diameter_error");
  in_range(track_error, 0.0, 0.1, "track_error");
  in_range(turn_slip, 0.0, 0.3, "turn_slip");
  in_range(turn_slip_sigma, 0.0, 0.1, "turn_slip_sigma");
  in_range(sonar_smooth_glancing_deg, 1.0, 89.0, "sonar_smooth_glancing_deg");
  in_range(sonar_dropout_probability, 0.0, 1.0, "sonar_dropout_probability");
  in_range(sonar_false_short_probability, 0.0, 1.0, "sonar_false_short_probability");
  in_range(sonar_crosstalk_probability, 0.0, 1.0, "sonar_crosstalk_probability");
}

SimCameraParams effective_camera(const SimParams& params) {
  if (params.realism == Realism::kReal && params.real.camera)
    return real_camera(params.camera, detail::stream_seed(params.seed, 30));
  return params.camera;
}

}  // namespace svnav::sim
