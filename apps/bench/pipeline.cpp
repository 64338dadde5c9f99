#include "app.hpp"
#include "bench.hpp"

namespace svnav::bench {

Runner add_pipeline(CLI::App& root) {
  root.add_subcommand("pipeline", "Decision latency: rectify + match + segment + decide");
  return [] { return app::not_implemented("svnav-bench pipeline", "the pipeline benchmark"); };
}

}  // namespace svnav::bench
