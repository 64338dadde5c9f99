// svnav-drive's stderr lines: the status line and the decision histogram of the last line.
#include <cstdio>
#include <iostream>
#include <string>

#include "drive_app.hpp"

namespace svnav::drive_app {

std::string decision_counts_line(const DriveStats& s) {
  std::string out;
  for (int a = 0; a < 6; ++a) {
    if (s.decisions[a] == 0) continue;
    if (!out.empty()) out += ' ';
    out += std::string(to_string(static_cast<Action>(a))) + "=" + std::to_string(s.decisions[a]);
  }
  return out;
}

void print_status(const Run& run, const DriveStatus& s) {
  const FrameResult& r = *s.frame;
  char line[512];
  if (run.sim) {
    std::snprintf(line, sizeof line,
                  "svnav-drive: t=%.1fs frames=%lld fps=%.1f (%.1fx real time) latency=%.1fms "
                  "decision=%s/%s link=%s dist=%.2fm collisions=%d falls=%d",
                  s.t_s, static_cast<long long>(s.frames), s.fps, s.clock_rate, r.timings.total_ms,
                  to_string(r.decision.action), to_string(r.decision.reason), s.link.c_str(),
                  run.sim->distance_travelled_m(), run.sim->collisions(), run.sim->falls());
  } else {
    std::snprintf(line, sizeof line,
                  "svnav-drive: t=%.1fs frames=%lld fps=%.1f latency=%.1fms decision=%s/%s "
                  "link=%s odom_dist=%.2fm",
                  s.t_s, static_cast<long long>(s.frames), s.fps, r.timings.total_ms,
                  to_string(r.decision.action), to_string(r.decision.reason), s.link.c_str(),
                  s.odometry_distance_m);
  }
  std::cerr << line << std::endl;
}

}  // namespace svnav::drive_app
