// svnav-reconstruct built without PCL (svnav::reconstruction was not configured).
#include <string>

#include "app.hpp"

int main(int argc, char** argv) {
  CLI::App cli{"Rebuild a 3D cloud and a 2D occupancy map from a run log", "svnav-reconstruct"};
  std::string run_dir, out_dir;
  cli.add_option("RUN_DIR", run_dir, "Run log directory written by svnav-drive --log")->required();
  cli.add_option("-o,--output", out_dir, "Output directory")->required();
  return svnav::app::run(cli, argc, argv, [&] {
    return svnav::app::not_implemented("svnav-reconstruct",
                                       "reconstruction in a build without PCL");
  });
}
