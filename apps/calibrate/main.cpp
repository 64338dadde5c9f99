// svnav-calibrate: stereo calibration of a two-webcam rig from chessboard pairs (files or live
// cameras), and checks of an existing calibration. The library does the work; this tool parses
// flags, prints and writes files (atomically).
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "app.hpp"
#include "calibrate_app.hpp"
#include "calibrate_io.hpp"
#include "svnav/calibration.hpp"
#include "svnav/error.hpp"
#include "svnav/geometry.hpp"

namespace svnav::calibrate_app {

double elapsed_s(const Options& o) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - o.start).count();
}

namespace {

cv::Mat read_colour(const std::string& path) {
  cv::Mat m = cv::imread(path, cv::IMREAD_COLOR);
  if (m.empty()) throw Error("'" + path + "': cannot read the image");
  return m;
}

void write_preview(const Options& o, const StereoRig& rig, const std::string& left,
                   const std::string& right, const StereoView* view) {
  if (o.preview.empty()) return;
  const cv::Mat canvas = render_rectified_pair(rig, read_colour(left), read_colour(right), view,
                                               o.board.inner_corners);
  write_png_atomically(o.preview, canvas);
  std::cout << "Wrote " << o.preview << " (" << (view ? view->name : left) << ")\n";
}

// Index of the first pair with the board in both images (for the preview).
size_t first_found(const std::vector<StereoView>& views) {
  for (size_t i = 0; i < views.size(); ++i)
    if (views[i].found()) return i;
  return 0;
}

// Image paths of both sides (checked pair for pair) and their detections.
struct FilePairs {
  std::vector<std::string> left, right;
  DetectedViews detected;
};

FilePairs detect_files(const Options& o) {
  FilePairs f;
  f.left = expand_all(o.left, "--left");
  f.right = expand_all(o.right, "--right");
  if (f.left.size() != f.right.size())
    throw Error(std::to_string(f.left.size()) + " left images but " +
                std::to_string(f.right.size()) +
                " right images: --left and --right must match pair for pair");
  f.detected = detect_stereo_views(f.left, f.right, o.board);
  return f;
}

int run_files(const Options& o) {
  const FilePairs f = detect_files(o);
  StereoCalibration calib =
      calibrate_stereo(f.detected.views, f.detected.image_size, o.board, o.calib);
  const size_t k = first_found(f.detected.views);
  finish_calibration(o, calib, f.left[k], f.right[k], &f.detected.views[k]);
  return 0;
}

int run_check(const Options& o) {
  const StereoRig rig = load_stereo_rig(o.check);
  const FilePairs f = detect_files(o);
  RigCheck check =
      check_stereo_rig(rig, f.detected.views, f.detected.image_size, o.calib.skip_rectify_below_px);
  std::cout << rig_check_summary(check);
  const size_t k = first_found(f.detected.views);
  write_preview(o, rig, f.left[k], f.right[k], &f.detected.views[k]);
  check.seconds = elapsed_s(o);
  if (!o.report.empty()) {
    write_file_atomically(o.report, rig_check_json(check));
    std::cout << "Wrote " << o.report << "\n";
  }
  return 0;
}

}  // namespace

int write_board(const Options& o, const std::string& path, double dpi) {
  if (!(dpi >= 50.0 && dpi <= 2400.0))
    throw Error("--dpi must be in 50..2400, got " + std::to_string(dpi));
  const double px_per_m = dpi / 0.0254;
  const int square_px = static_cast<int>(std::lround(o.board.square_m * px_per_m));
  const cv::Mat board = render_chessboard(o.board.inner_corners, square_px, square_px / 2);
  write_png_atomically(path, board);
  std::printf(
      "Wrote %s: %dx%d inner corners, squares of %d px = %.2f mm at %.0f dpi (%.0f x %.0f "
      "mm with the margin).\nPrint it at 100 %% (no scaling), measure a square and pass "
      "it as --square in metres.\n",
      path.c_str(), o.board.inner_corners.width, o.board.inner_corners.height, square_px,
      square_px / px_per_m * 1000.0, dpi, board.cols / px_per_m * 1000.0,
      board.rows / px_per_m * 1000.0);
  return 0;
}

void finish_calibration(const Options& o, StereoCalibration& calib, const std::string& preview_left,
                        const std::string& preview_right, const StereoView* view) {
  calib.rig.T_robot_cam = camera_mount(o.mount_height_m, deg_to_rad(o.mount_tilt_deg),
                                       o.mount_forward_m, o.mount_left_m);
  std::cout << calibration_summary(calib.report);
  write_file_atomically(o.output, stereo_rig_to_yaml(calib.rig));
  std::cout << "Wrote " << o.output << "\n";
  if (!o.ros_dir.empty()) {
    const std::string l = o.ros_dir + "/left.yaml", r = o.ros_dir + "/right.yaml";
    write_file_atomically(l, ros_camera_info_yaml(calib.rig, false, o.ros_name + "/left"));
    write_file_atomically(r, ros_camera_info_yaml(calib.rig, true, o.ros_name + "/right"));
    std::cout << "Wrote " << l << " and " << r << " (ROS camera_info)\n";
  }
  write_preview(o, calib.rig, preview_left, preview_right, view);
  calib.report.seconds = elapsed_s(o);
  if (!o.report.empty()) {
    write_file_atomically(o.report, calibration_report_json(calib.report));
    std::cout << "Wrote " << o.report << "\n";
  }
  std::cout << "Done in " << std::round(calib.report.seconds * 100.0) / 100.0 << " s\n";
}

}  // namespace svnav::calibrate_app

int main(int argc, char** argv) {
  using namespace svnav::calibrate_app;
  Options o;
  CLI::App cli{
      "Calibrate a stereo rig from chessboard image pairs (files or two live webcams), "
      "or check an existing calibration.",
      "svnav-calibrate"};
  std::string board = "9x6", size = "640x480", detector = "classic", rectify = "auto";
  bool no_tangential = false;
  std::string make_board;
  double dpi = 300.0;

  cli.add_option("--left", o.left,
                 "Left images: glob ('dir/left*.jpg', quoted), printf pattern ('left%02d.jpg'), "
                 "directory or list file; several allowed (none by default)");
  cli.add_option("--right", o.right,
                 "Right images, same forms, pair for pair with --left (none by default)");
  cli.add_option("--camera", o.camera,
                 "Live mode: two UVC webcams 'LEFT,RIGHT' by index or device path, e.g. 0,1 "
                 "(none by default)");
  cli.add_option(
      "--video", o.video,
      "Live mode from two recorded videos 'LEFT,RIGHT' instead of cameras (none by default)");
  cli.add_option("--check", o.check,
                 "Evaluate this rig file on --left/--right pairs without recalibrating (none by "
                 "default)");
  cli.add_option("--board", board, "Chessboard inner corners, COLUMNSxROWS")->capture_default_str();
  cli.add_option("--square", o.board.square_m, "Chessboard square side, metres")
      ->capture_default_str();
  cli.add_option("--detector", detector,
                 "Corner detector: classic (findChessboardCorners + "
                 "cornerSubPix) or sb (findChessboardCornersSB)")
      ->check(CLI::IsMember({"classic", "sb"}))
      ->capture_default_str();
  cli.add_option("--refine-window", o.board.refine_window_fraction,
                 "Classic detector: cornerSubPix half-window as a fraction of the corner spacing "
                 "(0.05..0.5; ROS uses 0.5)")
      ->capture_default_str();
  cli.add_option("--output", o.output, "Rig calibration YAML to write")->capture_default_str();
  cli.add_option("--report", o.report, "Quality report JSON to write (none by default)");
  cli.add_option("--ros-dir", o.ros_dir,
                 "Also write ROS camera_info left.yaml/right.yaml here (none by default)");
  cli.add_option("--ros-name", o.ros_name, "ROS camera_name prefix (NAME/left, NAME/right)")
      ->capture_default_str();
  cli.add_option("--alpha", o.calib.alpha,
                 "Rectification scaling, 0..1 or -1: 0 keeps only valid pixels, 1 keeps all source "
                 "pixels, -1 OpenCV's choice")
      ->capture_default_str();
  cli.add_option("--rectify", rectify,
                 "Rectification decision: auto (skip when aligned), always, never")
      ->check(CLI::IsMember({"auto", "always", "never"}))
      ->capture_default_str();
  cli.add_option("--skip-below", o.calib.skip_rectify_below_px,
                 "auto skips rectification below this RMS vertical misalignment, px")
      ->capture_default_str();
  cli.add_option("--radial", o.calib.radial_coefficients,
                 "Number of radial distortion coefficients: 1, 2, 3 or 6 (rational model)")
      ->capture_default_str();
  cli.add_flag("--no-tangential", no_tangential,
               "Fix the tangential distortion p1, p2 at 0 (off by default: estimated)");
  cli.add_option("--preview", o.preview,
                 "Write the rectified first pair side by side with guide lines and corners (PNG; "
                 "none by default)");
  cli.add_option("--save-dir", o.save_dir, "Live mode: folder for the accepted pairs")
      ->capture_default_str();
  cli.add_option("--size", size, "Live mode: requested camera frame size, px")
      ->capture_default_str();
  cli.add_option("--fps", o.webcam.fps, "Live mode: requested frame rate, Hz")
      ->capture_default_str();
  cli.add_option("--min-pairs", o.capture.min_pairs,
                 "Live mode: calibrate once coverage is complete with at least this many pairs")
      ->capture_default_str();
  cli.add_option("--max-pairs", o.capture.max_pairs,
                 "Live mode: calibrate as soon as this many pairs are accepted")
      ->capture_default_str();
  cli.add_option("--max-motion", o.capture.max_board_motion_px,
                 "Live mode: reject pairs while the board moves more than this per frame "
                 "(mean corner motion), px; 0 disables")
      ->capture_default_str();
  cli.add_flag("--show", o.show,
               "Live mode: show the cameras and detections in a window (off by default)");
  cli.add_option("--make-board", make_board,
                 "Only write a printable PNG of the --board with --square squares at --dpi, "
                 "then exit (none by default)");
  cli.add_option("--dpi", dpi, "Resolution of the --make-board image, dots per inch")
      ->capture_default_str();
  cli.add_option("--mount-height", o.mount_height_m,
                 "Stored camera pose: height of the left camera above the floor, metres")
      ->capture_default_str();
  cli.add_option("--mount-tilt-deg", o.mount_tilt_deg,
                 "Stored camera pose: downward pitch of the cameras, degrees")
      ->capture_default_str();
  cli.add_option("--mount-forward", o.mount_forward_m,
                 "Stored camera pose: left camera ahead of the robot origin, metres")
      ->capture_default_str();
  cli.add_option("--mount-left", o.mount_left_m,
                 "Stored camera pose: left camera left of the robot origin, metres")
      ->capture_default_str();

  return svnav::app::run(cli, argc, argv, [&]() -> int {
    o.board.inner_corners = parse_size(board, "--board");
    o.board.detector =
        detector == "sb" ? svnav::CornerDetector::kSectorBased : svnav::CornerDetector::kClassic;
    o.board.validate();
    if (!make_board.empty()) return write_board(o, make_board, dpi);
    o.calib.tangential = !no_tangential;
    o.calib.rectify = rectify == "always"  ? svnav::RectifyPolicy::kAlways
                      : rectify == "never" ? svnav::RectifyPolicy::kNever
                                           : svnav::RectifyPolicy::kAuto;
    o.calib.validate();
    const bool files = !o.left.empty() || !o.right.empty();
    if (!o.camera.empty() && !o.video.empty())
      throw svnav::Error("--camera and --video cannot be combined");
    if (!o.camera.empty() || !o.video.empty()) {
      if (files || !o.check.empty())
        throw svnav::Error(std::string(o.camera.empty() ? "--video" : "--camera") +
                           " (live) cannot be combined with --left/--right or --check");
      if (o.save_dir.empty())
        throw svnav::Error("--save-dir must name a folder: the accepted pairs are saved there");
      o.webcam.size = parse_size(size, "--size");
      o.webcam.validate();
      o.capture.board = o.board;
      o.capture.validate();
      return run_live(o);
    }
    if (o.left.empty() || o.right.empty())
      throw svnav::Error(
          "give both --left and --right image sets (or --camera LEFT,RIGHT for "
          "live capture); see --help");
    return o.check.empty() ? run_files(o) : run_check(o);
  });
}
