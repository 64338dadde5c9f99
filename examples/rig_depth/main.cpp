// rig_depth: the disparity the paper's rig (f = 550 px, 63 mm baseline) sees at a given depth,
// and the 3D point the rig's Q matrix reprojects it to.
//   rig_depth DEPTH_M
#include <cstdlib>
#include <iostream>

#include <svnav/svnav.hpp>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: rig_depth DEPTH_M\n";
    return 2;
  }
  const double depth_m = std::atof(argv[1]);
  try {
    const auto rig = svnav::StereoRig::ideal({640, 480}, 550.0, 0.063);
    const double d_px = svnav::disparity_from_depth(rig.focal_px(), rig.baseline_m, depth_m);
    const cv::Point2d c = rig.principal_point_px();
    const cv::Mat h = rig.Q * (cv::Mat_<double>(4, 1) << c.x, c.y, d_px, 1.0);
    std::cout << "svnav " << svnav::kVersion << ": depth " << depth_m << " m -> disparity " << d_px
              << " px -> Z " << h.at<double>(2) / h.at<double>(3) << " m\n";
  } catch (const svnav::Error& e) {
    std::cerr << "rig_depth: " << e.what() << '\n';
    return 1;
  }
  return 0;
}
