// svnav-drive's one-line decision histogram of the final stderr line.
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

}  // namespace svnav::drive_app
