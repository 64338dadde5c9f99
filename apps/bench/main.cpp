// svnav-bench: developer benchmarks. Every subcommand prints one JSON line on stdout.
#include <iostream>
#include <utility>
#include <vector>

#include "app.hpp"
#include "bench.hpp"

int main(int argc, char** argv) {
  CLI::App cli{"svnav developer benchmarks (one JSON line per run)", "svnav-bench"};
  cli.require_subcommand(1);
  using namespace svnav::bench;
  std::vector<std::pair<CLI::App*, Runner>> commands;
  for (auto add : {add_stereo, add_reproject, add_render, add_pipeline, add_map, add_worlds,
                   add_closed_loop}) {
    const std::size_t before = cli.get_subcommands({}).size();
    Runner runner = add(cli);
    commands.emplace_back(cli.get_subcommands({}).at(before), std::move(runner));
  }
  return svnav::app::run(cli, argc, argv, [&] {
    for (auto& [sub, runner] : commands) {
      if (sub->parsed()) return runner();
    }
    std::cerr << cli.help();
    return 2;
  });
}
