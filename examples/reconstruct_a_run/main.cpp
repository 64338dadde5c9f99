// reconstruct_a_run: the offline reconstruction of a logged run as one library call, the way a
// robot project rebuilds its maps from a log (svnav-reconstruct is this call with options).
//   reconstruct_a_run RUN_DIR OUT_DIR [--no-cloud]
// Prints progress on stderr, stops cleanly on Ctrl-C (exit 130), writes svnav-reconstruct's
// files into OUT_DIR and then uses the result in code: the fused map's cell in front of the
// robot's final pose.
#include <atomic>
#include <cmath>
#include <csignal>
#include <cstring>
#include <iostream>

#include <svnav/reconstruction.hpp>

namespace {
std::atomic<bool> g_stop{false};  // set on Ctrl-C; reconstruct_run polls it between frames
}

int main(int argc, char** argv) try {
  if (argc < 3 || argc > 4 || (argc == 4 && std::strcmp(argv[3], "--no-cloud") != 0))
    return std::cerr << "usage: reconstruct_a_run RUN_DIR OUT_DIR [--no-cloud]\n", 2;
  std::signal(SIGINT, [](int) { g_stop = true; });

  svnav::RunReconstructionParams params;  // svnav-reconstruct's defaults
  params.build_cloud = argc == 3;         // --no-cloud: the sonar map alone
  const auto progress = [](svnav::ReconstructionStage stage, int64_t done, int64_t total) {
    if (stage == svnav::ReconstructionStage::kCloud && (done % 10 == 0 || done == total))
      std::cerr << "frame " << done << " of " << total << '\n';
  };
  const svnav::ReconstructionResult r = svnav::reconstruct_run(argv[1], params, progress, &g_stop);
  for (const std::string& w : r.warnings) std::cerr << "warning: " << w << '\n';
  if (r.cancelled) return std::cerr << "interrupted\n", 130;

  const svnav::ReconstructionFiles files = svnav::save_reconstruction(r, argv[2], &g_stop);
  if (!files.complete) return std::cerr << "interrupted\n", 130;
  std::cout << r.frames_read << " frames, " << r.cloud.size() << " cloud points, "
            << r.grid.readings() << " sonar readings, grid " << r.grid.rows() << "x"
            << r.grid.cols() << " cells\n";
  for (const auto& [what, path] : files.paths) std::cout << what << ": " << path << '\n';

  // The map in code: the sonar layer's occupancy 0.3 m ahead of where the robot stopped.
  if (!r.poses.empty() && !r.grid.empty()) {
    const svnav::Pose2D& end = r.poses.back();
    const Eigen::Vector2d ahead(end.x_m + 0.3 * std::cos(end.theta_rad),
                                end.y_m + 0.3 * std::sin(end.theta_rad));
    if (const auto cell = r.grid.cell_at(ahead))
      std::cout << "0.3 m ahead of the final pose: p(occupied) = "
                << r.grid.probability(cell->y, cell->x) << '\n';
  }
} catch (const std::exception& e) {  // svnav::Error: not a run directory, bad params, ...
  std::cerr << "reconstruct_a_run: " << e.what() << '\n';
  return 1;
}
