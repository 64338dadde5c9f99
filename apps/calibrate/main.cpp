// svnav-calibrate: stereo calibration of a two-webcam rig from chessboard pairs.
#include <string>

#include "app.hpp"

int main(int argc, char** argv) {
  CLI::App cli{"Calibrate a stereo rig from chessboard image pairs", "svnav-calibrate"};
  std::string left, right, output = "rig.yaml";
  cli.add_option("--left", left, "Left images: glob, directory or list file");
  cli.add_option("--right", right, "Right images: glob, directory or list file");
  cli.add_option("--output", output, "Rig calibration YAML to write")->capture_default_str();
  return svnav::app::run(cli, argc, argv, [&] {
    return svnav::app::not_implemented("svnav-calibrate", "calibration");
  });
}
