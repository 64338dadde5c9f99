#include "app.hpp"
#include "bench.hpp"

namespace svnav::bench {

Runner add_stereo(CLI::App& root) {
  root.add_subcommand("stereo", "Block matcher speed and accuracy against OpenCV StereoBM");
  return [] { return app::not_implemented("svnav-bench stereo", "the stereo benchmark"); };
}

Runner add_reproject(CLI::App& root) {
  root.add_subcommand("reproject", "Q reprojection speed against cv::reprojectImageTo3D");
  return [] { return app::not_implemented("svnav-bench reproject", "the reprojection benchmark"); };
}

}  // namespace svnav::bench
