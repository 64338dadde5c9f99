#include "app.hpp"
#include "bench.hpp"

namespace svnav::bench {

Runner add_render(CLI::App& root) {
  root.add_subcommand("render", "Simulator stereo rendering speed");
  return [] { return app::not_implemented("svnav-bench render", "the render benchmark"); };
}

}  // namespace svnav::bench
