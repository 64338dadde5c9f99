// Stereo calibration from chessboard pairs: detection, coverage, mono + stereo calibration,
// rectification decision, quality report, ROS camera_info export and live capture.
//
// Pixel coordinates are OpenCV's (origin at the centre of the top-left pixel, x right, y down).
// The measured choices behind the defaults (detector, refinement window, thresholds) are in
// docs/calibration.md.
#pragma once

#include <opencv2/core.hpp>

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "svnav/camera.hpp"
#include "svnav/rectify.hpp"
#include "svnav/stereo_rig.hpp"

namespace svnav {

// ---------------------------------------------------------------------------------------------
// Chessboard detection

/// Which OpenCV detector finds the board.
enum class CornerDetector {
  /// cv::findChessboardCorners + cv::cornerSubPix with a window sized from the board: the
  /// default (lower RMS and about 10x faster than kSectorBased on the OpenCV pairs).
  kClassic,
  /// cv::findChessboardCornersSB (sector-based, sub-pixel by itself; no cornerSubPix).
  kSectorBased,
};

/// The calibration board and how it is detected.
struct ChessboardParams {
  /// Inner corners per row x per column (a board of 10x7 squares has 9x6); each >= 3.
  cv::Size inner_corners{9, 6};
  /// Side of one square, metres; > 0. Sets the scale of T and baseline_m.
  double square_m = 0.025;
  /// Detector; kClassic by default (see CornerDetector).
  CornerDetector detector = CornerDetector::kClassic;
  /// cornerSubPix half-window as a fraction of the smallest distance between neighbouring
  /// corners in the image, in 0.05..0.5. Larger windows reach the board's outer edges and
  /// bias the corners (0.3 measured best on the OpenCV pairs; ROS uses 0.5).
  double refine_window_fraction = 0.3;
  /// Images with more pixels than this are downscaled to about this area for the coarse
  /// detection; corners are then refined at full resolution (as ROS does). >= 10000.
  int detection_area_px = 640 * 480;
  /// Detections with a corner closer than this to the image edge are rejected (partial
  /// squares refine badly; ROS uses 8), pixels; >= 0.
  int min_border_px = 8;
  /// Adds CALIB_CB_FAST_CHECK: rejects images without a board quickly (live capture) but makes
  /// images with a board slower to detect. Off for files.
  bool fast_check = false;

  /// Throws Error naming the first field that breaks its rule.
  void validate() const;
  /// Board corners in the board frame (x along a row, y down the columns, z = 0), metres,
  /// in the order the detector returns them.
  std::vector<cv::Point3f> object_points() const;
};

/// A printable board: `inner_corners` + 1 squares per side of `square_px` pixels each, black
/// first (top-left), inside a white margin of `margin_px` (CV_8UC1). Throws Error for fewer
/// than 3x3 inner corners, square_px < 4 or margin_px < 0.
cv::Mat render_chessboard(cv::Size inner_corners, int square_px, int margin_px);

/// Finds the inner corners of a chessboard in an image. Keeps its scratch buffers (grey and
/// downscaled images), so detect() does not allocate after the first image of a given size.
class ChessboardDetector {
 public:
  /// Throws Error when `params` is invalid.
  explicit ChessboardDetector(const ChessboardParams& params = {});

  /// Looks for the board in `image` (CV_8UC1, CV_8UC3 BGR or CV_8UC4 BGRA). On success writes its
  /// inner_corners.area() corners to `corners_px` (pixels, row-major, rows of
  /// inner_corners.width, first corner the upper end of the board's diagonal) and returns true;
  /// returns false (corners_px cleared) when no complete board is found. Throws Error for an
  /// empty image or another type.
  bool detect(const cv::Mat& image, std::vector<cv::Point2f>& corners_px);

  const ChessboardParams& params() const { return params_; }

 private:
  ChessboardParams params_;
  cv::Mat gray_;
  cv::Mat small_;
};

/// Reorders `corners_px` (a detection of the same board) so that it matches `reference_px`
/// corner for corner: among the orderings the board's symmetry allows (reversal; quarter turns
/// for square boards) picks the one closest to the reference's layout. Used to pair the right
/// image's corners with the left's. Throws Error unless both hold inner_corners.area() corners.
void align_corner_order(const std::vector<cv::Point2f>& reference_px, cv::Size inner_corners,
                        std::vector<cv::Point2f>& corners_px);

// ---------------------------------------------------------------------------------------------
// Coverage (as ROS camera_calibration computes it)

/// ROS camera_calibration's description of one view, each in 0..1: board centre x and y
/// (in an image shrunk by half the board size), board size (sqrt of area fraction) and skew
/// (twice the deviation of the top-right outer angle from 90 degrees, radians, capped at 1).
struct ViewParams {
  double x = 0.0;
  double y = 0.0;
  double size = 0.0;
  double skew = 0.0;
};

/// ViewParams of one detection (`corners_px` as ChessboardDetector returns them). Throws Error
/// unless corners_px holds inner_corners.area() corners (at least 2 x 2).
ViewParams view_params(const std::vector<cv::Point2f>& corners_px, cv::Size inner_corners,
                       cv::Size image_size);

/// L1 distance between two views' parameters (ROS accepts a new view when it is > 0.2 from
/// every accepted one).
double view_distance(const ViewParams& a, const ViewParams& b);

/// Spreads that count as full coverage, ROS's defaults for a stereo pair (x is 0.4, not 0.7,
/// because the left camera of a horizontal rig cannot see the board at both edges).
struct CoverageRanges {
  double x = 0.4;     ///< spread of board centre x; in (0, 1]
  double y = 0.7;     ///< spread of board centre y; in (0, 1]
  double size = 0.4;  ///< largest size (small boards are not rewarded); in (0, 1]
  double skew = 0.5;  ///< largest skew (straight-on views are not rewarded); in (0, 1]
  void validate() const;
};

/// How far a set of views covers each ROS parameter, each in 0..1 (1 = enough): spread of x
/// and y (max - min), largest size and largest skew, each divided by its range and capped.
struct Coverage {
  double x = 0.0;
  double y = 0.0;
  double size = 0.0;
  double skew = 0.0;
  /// True when every parameter reached 1.
  bool complete() const { return x >= 1.0 && y >= 1.0 && size >= 1.0 && skew >= 1.0; }
};

/// Coverage of `views` (all zero when empty).
Coverage coverage(const std::vector<ViewParams>& views, const CoverageRanges& ranges = {});

// ---------------------------------------------------------------------------------------------
// Stereo views

/// The board as seen in one stereo pair.
struct StereoView {
  std::string name;                   ///< label for messages and reports (file names, frame)
  std::vector<cv::Point2f> left_px;   ///< corners in the left image, px; empty: not found
  std::vector<cv::Point2f> right_px;  ///< same corners in the right image, px; empty: not found
  /// True when the board was found in both images.
  bool found() const { return !left_px.empty() && !right_px.empty(); }
};

/// Detects the board in both images of a pair into `view` (corners of the right image in the
/// left's order). Returns view.found(). Throws Error when the images differ in size.
bool detect_stereo_view(ChessboardDetector& detector, const cv::Mat& left, const cv::Mat& right,
                        StereoView& view);

/// Views of a set of image pairs and the common image size.
struct DetectedViews {
  cv::Size image_size;
  std::vector<StereoView> views;  ///< one per pair, in input order, named "<left> | <right>"
};

/// Loads pair i from left_paths[i] / right_paths[i] and detects the board in both, on all
/// OpenCV worker threads. Throws Error when the lists are empty or differ in length, an image
/// cannot be read, or an image's size differs from the first left image's (naming the files).
DetectedViews detect_stereo_views(const std::vector<std::string>& left_paths,
                                  const std::vector<std::string>& right_paths,
                                  const ChessboardParams& board);

// ---------------------------------------------------------------------------------------------
// Calibration

/// What the calibration stores in StereoRig::rectify.
enum class RectifyPolicy {
  kAuto,    ///< rectify unless the unrectified pair is already aligned within the threshold
  kAlways,  ///< always rectify
  kNever,   ///< never rectify (pass-through), whatever the measured misalignment
};

/// Options of calibrate_stereo.
struct CalibrationParams {
  /// Radial distortion coefficients estimated: 1 (k1), 2 (k1 k2; k3 = 0, ROS's default),
  /// 3 (k1 k2 k3) or 6 (rational model k1..k6).
  int radial_coefficients = 2;
  /// Estimate the tangential coefficients p1, p2 (false: fixed at 0).
  bool tangential = true;
  /// stereoRectify free scaling: 0 keeps only valid pixels (zoomed in), 1 keeps every source
  /// pixel (black borders); -1 is OpenCV's automatic choice. -1 or 0..1.
  double alpha = 0.0;
  /// How StereoRig::rectify is decided.
  RectifyPolicy rectify = RectifyPolicy::kAuto;
  /// kAuto skips rectification when the RMS vertical misalignment of the unrectified corners
  /// is below this, pixels (block matching with 9x9 windows tolerates half a pixel); >= 0.
  double skip_rectify_below_px = 0.5;
  /// Fewest pairs (board found in both images) that are calibrated; >= 3.
  int min_pairs = 3;
  /// Pairs whose stereo RMS exceeds outlier_factor x the median and outlier_min_px are dropped
  /// once and the rest recalibrated (when min_pairs remain). 0 disables; else >= 1.
  double outlier_factor = 3.0;
  /// Floor of the outlier threshold, pixels; >= 0.
  double outlier_min_px = 1.0;
  /// Spreads that count as full coverage (for the report and the advice).
  CoverageRanges coverage_ranges;

  /// Throws Error naming the first field that breaks its rule.
  void validate() const;
};

/// Quality of one camera after the joint stereo refinement.
struct CameraQuality {
  double fx = 0.0;                      ///< focal length along x (K(0,0)), px
  double fy = 0.0;                      ///< focal length along y (K(1,1)), px
  double cx = 0.0;                      ///< principal point x (K(0,2)), px
  double cy = 0.0;                      ///< principal point y (K(1,2)), px
  double rms_px = 0.0;                  ///< reprojection RMS over the used pairs, px
  double mono_rms_px = 0.0;             ///< reprojection RMS of the camera calibrated alone, px
  std::vector<double> per_view_rms_px;  ///< per used pair (CalibrationReport::used_pairs), px
  Coverage coverage;                    ///< coverage of the used views in this camera
};

/// A pair that was not used, and why.
struct RejectedPair {
  std::string name;    ///< StereoView::name
  std::string reason;  ///< "board not found in the left image", "outlier: RMS 2.10 px", ...
};

/// The quality report of a calibration (report.json; docs/calibration.md explains each field).
struct CalibrationReport {
  cv::Size image_size;                       ///< px
  cv::Size inner_corners;                    ///< board used
  int pairs_total = 0;                       ///< pairs offered
  int pairs_detected = 0;                    ///< pairs with the board in both images
  int pairs_used = 0;                        ///< pairs in the final calibration
  std::vector<std::string> used_pairs;       ///< names of the used pairs, in order
  std::vector<RejectedPair> rejected_pairs;  ///< every pair not used, with the reason
  double rms_px = 0.0;                       ///< stereo reprojection RMS over both cameras, px
  std::vector<double> per_view_rms_px;       ///< stereo RMS per used pair, px
  double epipolar_rms_px = 0.0;              ///< RMS of y(left) - y(right) of rectified corners, px
  double baseline_m = 0.0;                   ///< |T|, metres
  CameraQuality left;
  CameraQuality right;
  Coverage coverage;  ///< coverage of the left views (what ROS shows for a stereo pair)
  /// y(left) - y(right) of the raw detected corners: what the matcher would see without
  /// rectification.
  VerticalMisalignment vertical_misalignment;
  double skip_rectify_below_px = 0.0;  ///< threshold of the decision, px
  bool rectify_recommended = true;     ///< misalignment >= threshold
  bool rectify = true;                 ///< what was stored in the rig (policy applied)
  double alpha = 0.0;                  ///< stereoRectify alpha used
  double seconds = 0.0;                ///< wall time of the whole run, s (filled by the caller)
};

/// A calibrated rig and its report.
struct StereoCalibration {
  StereoRig rig;
  CalibrationReport report;
};

/// Calibrates each camera, then the pair (intrinsics refined jointly), drops outlier pairs,
/// rectifies with params.alpha and decides StereoRig::rectify. When the rig is not rectified,
/// R1 = R2 = I and P1, P2, Q describe the raw images (focal = mean of the four focal lengths,
/// each camera's principal point), so disparities measured on raw images convert to depth
/// with the rig as usual. T_robot_cam keeps its default. Throws Error when fewer than
/// params.min_pairs views have the board in both images (naming the pairs that failed), on
/// invalid parameters, or when OpenCV's solver fails.
StereoCalibration calibrate_stereo(const std::vector<StereoView>& views, cv::Size image_size,
                                   const ChessboardParams& board,
                                   const CalibrationParams& params = {});

/// Evaluation of an existing rig on new pairs (svnav-calibrate --check).
struct RigCheck {
  int pairs_total = 0;                    ///< pairs offered
  int pairs_detected = 0;                 ///< pairs with the board in both images
  std::vector<std::string> failed_pairs;  ///< names of pairs without the board in both images
  /// y-difference RMS of corners mapped as the rig's Rectifier maps them (identity when the rig
  /// passes through), px.
  double epipolar_rms_px = 0.0;
  std::vector<double> per_pair_epipolar_rms_px;  ///< per detected pair, px
  /// RMS y-difference of corners rectified with the rig's R1/P1 and R2/P2, px (equals
  /// epipolar_rms_px for a rectifying rig).
  double rectified_epipolar_rms_px = 0.0;
  VerticalMisalignment vertical_misalignment;  ///< raw corners, px
  bool rig_rectifies = true;                   ///< StereoRig::rectify of the checked rig
  double skip_rectify_below_px = 0.0;          ///< threshold used for the recommendation, px
  bool rectify_recommended = true;             ///< misalignment >= threshold
  double seconds = 0.0;  ///< wall time of the whole run, s (filled by the caller)
};

/// Evaluates `rig` on `views` taken at `image_size` without recalibrating. Throws Error when
/// the rig is invalid, image_size differs from the rig's, or no view has the board in both
/// images.
RigCheck check_stereo_rig(const StereoRig& rig, const std::vector<StereoView>& views,
                          cv::Size image_size, double skip_rectify_below_px = 0.5);

/// Advice for the user, most important first ("tilt the board more: skew coverage 0.30").
std::vector<std::string> calibration_advice(const CalibrationReport& report);

/// Multi-line human-readable summary: what was found, what is good or poor, and the advice.
std::string calibration_summary(const CalibrationReport& report);
/// Multi-line human-readable summary of a rig check.
std::string rig_check_summary(const RigCheck& check);

/// report.json: pairs_detected, pairs_used, rms_px, epipolar_rms_px, baseline_m, left/right
/// {fx, fy, cx, cy, rms_px, mono_rms_px, per_view_rms_px, coverage {x, y, size, skew}},
/// coverage, vertical_misalignment_px (RMS) and its details, rectify, seconds, and more
/// (docs/calibration.md lists every key).
std::string calibration_report_json(const CalibrationReport& report);
/// JSON of a rig check (same key names where they mean the same).
std::string rig_check_json(const RigCheck& check);

// ---------------------------------------------------------------------------------------------
// Export and preview

/// One camera of the rig as a ROS camera_info YAML document (camera_calibration_parsers
/// format): K, D ("plumb_bob" for up to 5 coefficients, "rational_polynomial" for 8), R1/R2 as
/// rectification_matrix and P1/P2 as projection_matrix (the right one with Tx = -fx * baseline).
/// Throws Error for distortion vectors ROS cannot represent.
std::string ros_camera_info_yaml(const StereoRig& rig, bool right_camera,
                                 const std::string& camera_name);

/// The pair as the rig's Rectifier outputs it, side by side (BGR, 2*width x height), with
/// horizontal guide lines every `line_spacing_px` (>= 2) and, when `view` is given, its corners
/// mapped the same way (drawn as a board when `inner_corners` matches them). A misaligned rig
/// shows matching corners on different rows. Throws Error when an image's size differs from
/// the rig's.
cv::Mat render_rectified_pair(const StereoRig& rig, const cv::Mat& left, const cv::Mat& right,
                              const StereoView* view = nullptr, cv::Size inner_corners = {},
                              int line_spacing_px = 32);

// ---------------------------------------------------------------------------------------------
// Live capture

/// Which pairs the live capture accepts and when it has enough.
struct CaptureParams {
  /// Board and detector; CalibrationCapture turns fast_check on.
  ChessboardParams board;
  /// A pair is accepted only when its left ViewParams are farther than this (L1) from every
  /// accepted pair's (ROS: 0.2); > 0.
  double min_view_distance = 0.2;
  /// A pair is rejected while the board moves: mean left-corner motion since the previous
  /// frame above this, pixels (moving boards blur and the two cameras are not exposed at the
  /// same instant). <= 0 disables the check.
  double max_board_motion_px = 2.0;
  /// Capture is done when coverage is complete and at least this many pairs are accepted; >= 3.
  int min_pairs = 15;
  /// ... or as soon as this many pairs are accepted (ROS: 40); >= min_pairs.
  int max_pairs = 40;
  /// Spreads that count as full coverage.
  CoverageRanges coverage_ranges;

  void validate() const;
};

/// Outcome of offering one frame to the capture.
enum class CaptureVerdict {
  kAccepted,       ///< board in both images, new coverage: kept (and saved)
  kNoBoard,        ///< board in neither image
  kNoBoardLeft,    ///< board only in the right image
  kNoBoardRight,   ///< board only in the left image
  kBoardMoving,    ///< board found but moving (see max_board_motion_px)
  kNoNewCoverage,  ///< board found but too close to an accepted view
  kWrongSize,      ///< images differ in size from each other or from the first frame
};

/// Short lower-case description of a verdict ("accepted", "no board in the left image", ...).
const char* to_string(CaptureVerdict verdict);

/// What happened to one frame.
struct CaptureEvent {
  int64_t sequence = 0;  ///< StereoFrame::sequence
  int64_t stamp_ns = 0;  ///< StereoFrame::stamp_ns
  CaptureVerdict verdict = CaptureVerdict::kNoBoard;
  ViewParams params;        ///< of the left view, when the board was found in both images
  Coverage coverage;        ///< coverage after this frame
  int accepted = 0;         ///< pairs accepted so far
  std::string saved_left;   ///< file the accepted left image was written to ("" if none)
  std::string saved_right;  ///< file the accepted right image was written to ("" if none)
};

/// Live capture logic: detects the board in each offered pair, accepts pairs that are still
/// and add coverage (like ROS camera_calibration), optionally writes the accepted pairs to a
/// folder as left_NNN.png / right_NNN.png (so the calibration can be rerun from files), and
/// calibrates the accepted pairs.
class CalibrationCapture {
 public:
  /// `save_dir` empty: accepted pairs are kept in memory only; otherwise the folder is created
  /// if needed. Throws Error for invalid params or a folder that cannot be created.
  explicit CalibrationCapture(const CaptureParams& params, std::string save_dir = "");

  /// Detects, decides and (when accepted) saves one frame. Throws Error when an accepted pair
  /// cannot be written.
  CaptureEvent offer(const StereoFrame& frame);

  /// Coverage complete with at least min_pairs pairs, or max_pairs pairs accepted.
  bool done() const;
  /// Coverage of the accepted pairs.
  Coverage coverage() const;
  /// Accepted pairs.
  const std::vector<StereoView>& views() const { return views_; }
  /// Size of the frames (empty before the first frame).
  cv::Size image_size() const { return image_size_; }
  /// Detection in the last offered frame (for display).
  const StereoView& last_detection() const { return current_; }
  /// Calibrates the accepted pairs (calibrate_stereo).
  StereoCalibration calibrate(const CalibrationParams& params = {}) const;

 private:
  CaptureParams params_;
  std::string save_dir_;
  ChessboardDetector detector_;
  StereoView current_;
  std::vector<cv::Point2f> previous_left_px_;
  std::vector<StereoView> views_;
  std::vector<ViewParams> view_params_;
  cv::Size image_size_;
};

/// Why run_capture returned.
enum class CaptureEnd {
  kDone,           ///< CalibrationCapture::done()
  kStopRequested,  ///< `stop` became true (SIGINT, Enter)
  kSourceEnded,    ///< the source has no more frames
};

/// Called after every frame with the frame and what happened to it.
using CaptureCallback = std::function<void(const StereoFrame& frame, const CaptureEvent& event)>;

/// Reads frames from `source` and offers them to `capture` until it is done, `stop` is set, or
/// the source ends; calls `on_event` (may be empty) after every frame, so it may set `stop`.
/// Source errors propagate.
CaptureEnd run_capture(StereoSource& source, CalibrationCapture& capture,
                       const std::atomic<bool>& stop, const CaptureCallback& on_event = {});

}  // namespace svnav
