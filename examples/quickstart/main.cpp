// quickstart: the README's example. One stereo pair and a rig file from svnav-calibrate in, the
// near obstacles (20-40 cm) and the paper's decision out, through svnav::Perception (rectify ->
// block matching -> depth-band blobs), the same pipeline svnav-drive runs every frame.
//   quickstart LEFT RIGHT RIG.yaml
#include <opencv2/imgcodecs.hpp>

#include <iostream>

#include <svnav/svnav.hpp>

int main(int argc, char** argv) try {
  if (argc != 4) return std::cerr << "usage: quickstart LEFT RIGHT RIG.yaml\n", 2;
  const svnav::StereoRig rig = svnav::load_stereo_rig(argv[3]);  // from svnav-calibrate
  svnav::Perception perception(rig, svnav::PerceptionParams{});  // svnav-drive's defaults
  const svnav::StereoFrame frame{cv::imread(argv[1]), cv::imread(argv[2])};
  if (frame.left.empty() || frame.right.empty()) throw svnav::Error("cannot read the images");
  for (const svnav::Blob& b : perception.perceive(frame))
    std::cout << "obstacle at " << b.median_depth_m << " m, centre x " << b.centre_px.x << " px\n";
  std::cout << svnav::to_string(svnav::NavigationPolicy::vision_rule(perception.blobs()).action)
            << " in " << perception.timings().total_ms << " ms\n";
} catch (const std::exception& e) {  // svnav::Error: bad rig file, size mismatch, ...
  std::cerr << "quickstart: " << e.what() << '\n';
  return 1;
}
