// svnav-drive: closed-loop stereo navigation of the rover (real, simulated or replayed).
#include <string>

#include "app.hpp"

int main(int argc, char** argv) {
  CLI::App cli{"Drive the rover with stereo obstacle avoidance", "svnav-drive"};
  std::string world;
  double duration_s = 240.0;
  std::string log_dir;
  auto* sim =
      cli.add_option("--sim", world, "Drive in the simulated world WORLD (YAML)")->expected(0, 1);
  cli.add_option("--duration", duration_s, "Run length, seconds")->capture_default_str();
  cli.add_option("--log", log_dir, "Run log directory to write");
  return svnav::app::run(cli, argc, argv, [&] {
    (void)sim;
    return svnav::app::not_implemented("svnav-drive", "driving");
  });
}
