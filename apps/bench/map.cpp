#include "app.hpp"
#include "bench.hpp"

namespace svnav::bench {

Runner add_map(CLI::App& root) {
  root.add_subcommand("map", "Score a reconstruction against the simulated world's ground truth");
  return [] { return app::not_implemented("svnav-bench map", "the map scorer"); };
}

}  // namespace svnav::bench
