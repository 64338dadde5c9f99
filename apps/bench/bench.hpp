// svnav-bench subcommands. Each file registers its subcommand on the root app and returns the
// function that runs it once parsing succeeded.
#pragma once

#include <CLI/CLI.hpp>

#include <functional>

namespace svnav::bench {

using Runner = std::function<int()>;

Runner add_stereo(CLI::App& root);     // stereo: matcher speed/accuracy vs OpenCV BM (stereo.cpp)
Runner add_reproject(CLI::App& root);  // reproject: Q reprojection vs cv::reprojectImageTo3D
Runner add_render(CLI::App& root);     // render: simulator stereo rendering speed (render.cpp)
Runner add_pipeline(CLI::App& root);   // pipeline: rectify+match+segment+decide latency
Runner add_map(CLI::App& root);        // map: score a reconstruction against sim ground truth

// worlds: write generated world YAMLs (worlds.cpp); closed-loop: simulated drives scored by truth
Runner add_worlds(CLI::App& root);
Runner add_closed_loop(CLI::App& root);

}  // namespace svnav::bench
