// disparity_from_two_images: the disparity map of one stereo pair, as a colour PNG, and the
// median depth of everything the matcher found.
//
//   disparity_from_two_images LEFT RIGHT OUT.png [--rig RIG.yaml] [--disparities N]
//                             [--texture T] [--speckle PX] [--focal PX] [--baseline M]
//
// With --rig (a file written by svnav-calibrate) the raw pair is rectified first and depth uses
// the rig's focal length and baseline. Without it the pair must already be rectified (rows
// aligned), and depth uses --focal / --baseline (default: the paper's rig, 550 px and 63 mm).
// --disparities is the number of disparities searched (default 64), --texture the matcher's
// texture threshold (MatcherParams::texture_threshold, default 10; 0 matches even blank walls,
// wrongly), --speckle the speckle filter's region size (MatcherParams::speckle_window, default
// 0 = off; 100 removes isolated false matches). Near is red, far is blue, no match is black.
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include <svnav/svnav.hpp>

namespace {

int usage() {
  std::cerr << "usage: disparity_from_two_images LEFT RIGHT OUT.png [--rig RIG.yaml]"
               " [--disparities N] [--texture T] [--speckle PX] [--focal PX] [--baseline M]\n";
  return 2;
}

cv::Mat read_image(const std::string& path) {
  cv::Mat image = cv::imread(path, cv::IMREAD_COLOR);
  if (image.empty()) throw svnav::Error("'" + path + "': cannot read the image");
  return image;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4) return usage();
  const std::string left_path = argv[1], right_path = argv[2], out_path = argv[3];
  std::string rig_path;
  svnav::MatcherParams matcher_params;  // svnav's SAD matcher, 9x9 windows, x-Sobel prefilter
  double focal_px = 550.0, baseline_m = 0.063;
  for (int i = 4; i < argc; ++i) {
    const std::string option = argv[i];
    if (i + 1 >= argc) return usage();
    const char* value = argv[++i];
    if (option == "--rig") {
      rig_path = value;
    } else if (option == "--disparities") {
      matcher_params.num_disparities = std::atoi(value);
    } else if (option == "--texture") {
      matcher_params.texture_threshold = std::atoi(value);
    } else if (option == "--speckle") {
      matcher_params.speckle_window = std::atoi(value);
    } else if (option == "--focal") {
      focal_px = std::atof(value);
    } else if (option == "--baseline") {
      baseline_m = std::atof(value);
    } else {
      return usage();
    }
  }

  try {
    cv::Mat left = read_image(left_path), right = read_image(right_path);
    if (!rig_path.empty()) {
      // Undistort and rectify with the calibration; a rig that skips rectification
      // (rectify: 0 in the file) passes the images through unchanged.
      const svnav::StereoRig rig = svnav::load_stereo_rig(rig_path);
      svnav::Rectifier rectifier(rig);  // throws when the images' size differs from the rig's
      cv::Mat left_rect, right_rect;
      rectifier.rectify(left, right, left_rect, right_rect);
      left = left_rect;
      right = right_rect;
      focal_px = rig.focal_px();
      baseline_m = rig.baseline_m;
    }

    svnav::BlockMatcher matcher(matcher_params);  // validates the parameters (throws)
    cv::Mat disparity_px16;                       // CV_16S, 1/16 px, kInvalidDisparity16 = none
    matcher.compute(left, right, disparity_px16);

    // Valid disparities in px; the median depth is the depth of the median disparity.
    std::vector<float> valid_px;
    for (int y = 0; y < disparity_px16.rows; ++y)
      for (int x = 0; x < disparity_px16.cols; ++x) {
        const int16_t d = disparity_px16.at<int16_t>(y, x);
        if (d != svnav::kInvalidDisparity16 && d > 0)
          valid_px.push_back(float(d) / svnav::kDisparityScale);
      }
    if (valid_px.empty()) throw svnav::Error("no pixel matched: are the images a stereo pair?");
    std::nth_element(valid_px.begin(), valid_px.begin() + valid_px.size() / 2, valid_px.end());
    const double median_px = valid_px[valid_px.size() / 2];

    // Colourise: disparity range -> 0..255 -> JET (large disparity = near = red); black = none.
    const double lo = matcher_params.min_disparity * svnav::kDisparityScale;
    const double hi = lo + matcher_params.num_disparities * svnav::kDisparityScale;
    cv::Mat grey, colour;
    disparity_px16.convertTo(grey, CV_8U, 255.0 / (hi - lo), -lo * 255.0 / (hi - lo));
    cv::applyColorMap(grey, colour, cv::COLORMAP_JET);
    colour.setTo(cv::Scalar::all(0), disparity_px16 == svnav::kInvalidDisparity16);
    if (!cv::imwrite(out_path, colour)) throw svnav::Error("'" + out_path + "': cannot write");

    std::cout << "matched " << valid_px.size() << " of " << disparity_px16.total() << " px ("
              << 100.0 * double(valid_px.size()) / double(disparity_px16.total()) << " %)\n"
              << "median disparity " << median_px << " px\n"
              << "median depth " << svnav::depth_from_disparity(focal_px, baseline_m, median_px)
              << " m (focal " << focal_px << " px, baseline " << baseline_m << " m)\n"
              << "wrote " << out_path << '\n';
  } catch (const svnav::Error& e) {  // bad files, sizes or parameters: the message says which
    std::cerr << "disparity_from_two_images: " << e.what() << '\n';
    return 1;
  } catch (const std::exception& e) {  // e.g. cv::Exception from OpenCV itself
    std::cerr << "disparity_from_two_images: " << e.what() << '\n';
    return 1;
  }
  return 0;
}
