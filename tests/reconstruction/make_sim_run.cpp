// make_sim_run RUN_DIR [FRAMES] [WORLD] [FORWARD_FRAMES]: writes a short simulated run directory
// (sim_run.hpp) for the command-line tests and for measuring svnav-reconstruct by hand.
#include <cstdlib>
#include <exception>
#include <iostream>
#include <string>

#include "sim_run.hpp"

int main(int argc, char** argv) {
  if (argc < 2 || argc > 5) {
    std::cerr << "usage: make_sim_run RUN_DIR [FRAMES=60] [WORLD=office] [FORWARD_FRAMES=25]\n";
    return 2;
  }
  svnav::test::SimRunOptions options;
  if (argc > 2) options.frames = std::atoi(argv[2]);
  if (argc > 3) options.world = argv[3];
  if (argc > 4) options.forward_frames = std::atoi(argv[4]);
  try {
    const auto info = svnav::test::write_sim_run(argv[1], options);
    std::cout << argv[1] << ": " << info.truth.size() << " frames\n";
  } catch (const std::exception& e) {
    std::cerr << "make_sim_run: " << e.what() << '\n';
    return 1;
  }
  return 0;
}
