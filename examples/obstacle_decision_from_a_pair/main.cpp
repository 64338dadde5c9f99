// obstacle_decision_from_a_pair: what the rover would do in front of one stereo pair — the
// paper's pipeline from images to a motion decision, without a robot.
//
//   obstacle_decision_from_a_pair LEFT RIGHT RIG.yaml
//
// rectify (svnav::Rectifier) -> disparity (svnav::BlockMatcher over the disparities of 0.20 m
// and farther) -> near-obstacle blobs in the 0.20-0.40 m band (svnav::Segmenter) -> decision
// (svnav::NavigationPolicy). The policy debounces, so the pair is shown to it as a robot
// standing still would see it: the same frame for a few frames at 15 Hz, with no sonar echo.
#include <opencv2/imgcodecs.hpp>

#include <iostream>
#include <limits>
#include <string>

#include <svnav/svnav.hpp>

int main(int argc, char** argv) {
  if (argc != 4) {
    std::cerr << "usage: obstacle_decision_from_a_pair LEFT RIGHT RIG.yaml\n";
    return 2;
  }
  try {
    const cv::Mat left_raw = cv::imread(argv[1], cv::IMREAD_COLOR);
    const cv::Mat right_raw = cv::imread(argv[2], cv::IMREAD_COLOR);
    if (left_raw.empty() || right_raw.empty())
      throw svnav::Error(std::string("cannot read '") + (left_raw.empty() ? argv[1] : argv[2]) +
                         "'");
    const svnav::StereoRig rig = svnav::load_stereo_rig(argv[3]);  // svnav-calibrate's file

    svnav::Rectifier rectifier(rig);
    cv::Mat left, right;
    rectifier.rectify(left_raw, right_raw, left, right);

    // The paper's obstacle band; the matcher searches every disparity from infinity (0 px) to
    // the band's near edge, so far texture cannot alias into the band.
    const svnav::SegmenterParams segmenter_params;  // 0.20-0.40 m, 3x3 dilation, 400 px blobs
    const svnav::Horopter horopter = svnav::Horopter::for_depth_range(
        rig.focal_px(), rig.baseline_m, segmenter_params.min_depth_m,
        std::numeric_limits<double>::infinity());
    svnav::MatcherParams matcher_params;
    matcher_params.min_disparity = horopter.min_disparity;
    matcher_params.num_disparities = horopter.num_disparities;
    // A wide search finds more false matches; the speckle filter drops the small isolated
    // regions they form, which would otherwise pass for small near obstacles.
    matcher_params.speckle_window = 100;
    svnav::BlockMatcher matcher(matcher_params);
    cv::Mat disparity_px16;
    matcher.compute(left, right, disparity_px16);

    svnav::Segmenter segmenter(rig, segmenter_params);
    const std::vector<svnav::Blob>& blobs = segmenter.segment(disparity_px16);
    std::cout << "searched disparities " << horopter.min_disparity << ".."
              << horopter.max_disparity() << " px; band "
              << segmenter.band_min_disparity_px16() / 16.0 << ".."
              << segmenter.band_max_disparity_px16() / 16.0 << " px\n"
              << blobs.size() << " blob(s) in " << segmenter_params.min_depth_m << "-"
              << segmenter_params.max_depth_m << " m\n";
    for (const svnav::Blob& b : blobs)
      std::cout << "  " << (b.side == svnav::ImageSide::Left ? "left " : "right")
                << " half: " << b.area_px << " px at (" << b.centre_px.x << ", " << b.centre_px.y
                << "), median depth " << b.median_depth_m << " m\n";

    // The per-frame rule of the paper, then the stateful policy on the same frame.
    const svnav::VisionVerdict verdict = svnav::NavigationPolicy::vision_rule(blobs);
    std::cout << "vision rule: " << svnav::to_string(verdict.action) << '\n';

    svnav::NavigationPolicy policy;  // default NavigationParams (docs/navigation.md)
    svnav::SensorSnapshot sensors;   // no sonar echo, no cliff, link up, heading 0
    svnav::Decision decision;
    const int64_t frame_period_ns = 1'000'000'000 / 15;
    for (int i = 0; i < policy.params().clear_frames; ++i) {
      sensors.stamp_ns = i * frame_period_ns;
      decision = policy.decide(blobs, sensors);
    }
    std::cout << "decision: " << svnav::to_string(decision.action) << " ("
              << svnav::to_string(decision.reason) << ")\n"
              << "  " << svnav::describe(decision) << '\n';
  } catch (const svnav::Error& e) {  // unreadable image, bad rig file, size mismatch
    std::cerr << "obstacle_decision_from_a_pair: " << e.what() << '\n';
    return 1;
  } catch (const std::exception& e) {  // e.g. cv::Exception from OpenCV itself
    std::cerr << "obstacle_decision_from_a_pair: " << e.what() << '\n';
    return 1;
  }
  return 0;
}
