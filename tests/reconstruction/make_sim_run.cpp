// make_sim_run RUN_DIR [DURATION_S=6] [FRAME_HZ=10] [PATH=spin|wander] [WORLD=office]
// [REALISM=real]: writes a
// simulated run directory (sim_run.hpp) for the command-line tests and for measuring
// svnav-reconstruct by hand. STATUS records (sonar) at 20 Hz.
#include <cmath>
#include <cstdlib>
#include <exception>
#include <iostream>
#include <string>

#include "sim_run.hpp"

int main(int argc, char** argv) {
  if (argc < 2 || argc > 7) {
    std::cerr << "usage: make_sim_run RUN_DIR [DURATION_S=6] [FRAME_HZ=10] [spin|wander] "
                 "[WORLD=office] [real|ideal]\n";
    return 2;
  }
  svnav::test::SimRunOptions options;
  if (argc > 2) options.duration_s = std::atof(argv[2]);
  if (argc > 3) options.frame_rate_hz = std::atof(argv[3]);
  if (argc > 4) {
    const std::string path = argv[4];
    if (path != "spin" && path != "wander") {
      std::cerr << "make_sim_run: path must be spin or wander\n";
      return 2;
    }
    options.path =
        path == "wander" ? svnav::test::SimPath::kWander : svnav::test::SimPath::kForwardThenSpin;
  }
  if (argc > 5) options.world = argv[5];
  if (argc > 6) options.realism = argv[6];
  try {
    const auto info = svnav::test::write_sim_run(argv[1], options);
    const auto& a = info.odometry.back();
    const auto& b = info.truth.back();
    std::cout << argv[1] << ": " << info.truth.size() << " frames; final odometry error "
              << std::hypot(a.x_m - b.x_m, a.y_m - b.y_m) << " m\n";
  } catch (const std::exception& e) {
    std::cerr << "make_sim_run: " << e.what() << '\n';
    return 1;
  }
  return 0;
}
