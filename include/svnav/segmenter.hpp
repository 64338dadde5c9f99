// Segmenter: near-obstacle blobs from a disparity map (paper section 3.3).
//
// Pipeline per frame: pixels whose disparity lies in the disparity band of a depth band (default
// 0.20-0.40 m, converted with the rig's focal length and baseline) -> optionally drop pixels
// whose 3D point lies on the floor (or above a height limit) -> square dilation of the mask to
// fill matching holes -> connected components -> blobs with at least `min_area_px` in-band
// pixels, each with its bounding box, centre, area, median depth, position on the robot and the
// half of the left image its centre is in. Each frame also measures the share of confident cells
// (enough pixels with a valid disparity) in each image half, optionally in the least confident of
// a few vertical strips of the half (ViewCoverage). See docs/navigation.md.
#pragma once

#include <opencv2/core.hpp>

#include <Eigen/Core>

#include <cstdint>
#include <limits>
#include <vector>

#include "svnav/stereo_rig.hpp"

namespace svnav {

/// Which half of the left image a blob belongs to.
enum class ImageSide : uint8_t {
  Left,   ///< centre left of the split (robot should turn right, paper 3.3)
  Right,  ///< centre at or right of the split (robot should turn left)
};

/// How a blob is assigned to an ImageSide.
enum class SideRule : uint8_t {
  /// The paper's rule: the blob centre's column against the split column (image middle by
  /// default).
  ImageHalf,
  /// The blob's lateral position on the robot: left of the robot's x axis (y_robot > 0) is Left.
  /// Differs from ImageHalf when the left camera is mounted off the robot's centreline.
  RobotCentreline,
};

/// Parameters of the Segmenter. Defaults follow the paper (20-40 cm band, 3x3 dilation).
struct SegmenterParams {
  double min_depth_m = 0.20;  ///< near edge of the obstacle band (depth along the optical axis), m
  double max_depth_m = 0.40;  ///< far edge of the obstacle band, m; > min_depth_m
  int dilation_size_px = 3;   ///< side of the square dilation kernel, odd 1..15 (1 = no dilation)
  int connectivity = 8;       ///< pixel connectivity of the components, 4 or 8
  /// Minimum number of in-band pixels (counted before dilation) of a blob; smaller components
  /// are matching noise. >= 1. At 0.40 m a 2 cm x 2 cm face covers about 27x27 px at f = 550.
  int min_area_px = 400;
  /// Drop pixels whose 3D point (through rig.T_robot_cam) is within floor_margin_m of the floor
  /// plane z_robot = 0, or below it. No effect while the floor is not visible inside the band
  /// (level camera); needed when the camera is tilted down (the floor then fills the band).
  bool reject_floor = true;
  double floor_margin_m = 0.03;  ///< height above the floor below which a point is floor, m; >= 0
  /// Drop pixels whose 3D point is higher than this above the floor (overhangs the robot passes
  /// under), m; 0 disables. Must exceed the camera height when enabled.
  double max_height_m = 0.0;
  /// Support rule against matching noise: before dilation, an in-band pixel is kept only when
  /// at least this share of the support_window_px square around it is in the band too. Noise
  /// matches on untextured surfaces are scattered (a few % of the pixels, random disparities)
  /// and would otherwise be dilated into one large blob; a surface in the band, even a 1 cm leg
  /// at 0.4 m (14 px wide), is dense. 0 disables. In [0, 1].
  double min_support = 0.0;
  int support_window_px = 9;  ///< side of the support square, px; odd, 3..31
  /// View coverage (Segmenter::coverage) counts square cells of this side, px, >= 2: a cell is
  /// confident when at least coverage_min_valid of its pixels hold a disparity. Scattered noise
  /// matches on an untextured surface (about 10 % of its pixels) do not make it confident.
  int coverage_cell_px = 8;
  double coverage_min_valid = 0.3;  ///< share of valid pixels of a confident cell, in (0, 1]
  /// Per-region coverage: each image half is cut into this many vertical strips of cells and
  /// the half's fraction (ViewCoverage) is that of its least confident strip, so an unseen plain
  /// surface in one part of a half is not hidden by the textured floor and walls beside it.
  /// 1 = the whole half. 1..16.
  int coverage_strips = 1;
  SideRule side_rule = SideRule::ImageHalf;  ///< how blobs are assigned to a side
  /// Column (px) that splits the left image into halves for SideRule::ImageHalf; a blob centre
  /// with x < split is Left. Negative: image_width / 2.
  double split_column_px = -1.0;

  /// Throws svnav::Error naming the first field that breaks its rule.
  void validate() const;
};

/// How much of each image half the matcher was confident about: the share of the half's cells
/// (SegmenterParams::coverage_cell_px squares) in which at least coverage_min_valid of the
/// pixels have a valid disparity (any depth, not only the band). A half with few confident
/// cells is one whose obstacles vision cannot see (untextured paint, darkness): neither free
/// nor blocked.
struct ViewCoverage {
  /// Confident cells / cells whose centre is left of the split (with coverage_strips > 1: in
  /// the least confident strip of the left half).
  double left_fraction = 1.0;
  double right_fraction = 1.0;  ///< the same for the cells at or right of the split
};

/// One near obstacle in the left image of the rectified pair.
struct Blob {
  int label = 0;                ///< its value in Segmenter::labels() (>= 1)
  cv::Rect bbox_px;             ///< bounding box of the (dilated) component, left image pixels
  cv::Point2d centre_px;        ///< centroid of its in-band pixels, left image pixels
  int area_px = 0;              ///< in-band pixels (before dilation); >= min_area_px
  int filled_area_px = 0;       ///< pixels of the dilated component (>= area_px)
  double median_depth_m = 0.0;  ///< median depth of its in-band pixels, m
  double min_depth_m = 0.0;     ///< depth of its nearest in-band pixel, m
  /// Centroid ray at the median depth, in the robot frame (x forward, y left, z up), m.
  Eigen::Vector3d position_robot_m = Eigen::Vector3d::Zero();
  ImageSide side = ImageSide::Left;  ///< half it belongs to (SegmenterParams::side_rule)
};

/// Turns disparity maps into near-obstacle blobs. Stateful: keeps its masks, labels, run list
/// and histograms between frames; after warm-up none of them is reallocated (OpenCV's dilate and
/// connected components still allocate small internal tables per call). Not thread-safe; use
/// one Segmenter per thread.
class Segmenter {
 public:
  /// Precomputes the disparity band and, with floor/height rejection, a per-pixel minimum
  /// disparity for rig.image_size. Throws svnav::Error for invalid params, a rig without a
  /// usable P1 or baseline, or a camera not above floor_margin_m (or not below max_height_m).
  explicit Segmenter(const StereoRig& rig, const SegmenterParams& params = {});

  /// Segments a CV_16S disparity map (1/16 px, kInvalidDisparity16 for no match) of the rig's
  /// image size. Returns the blobs, largest area first; the reference stays valid until the
  /// next call. Throws svnav::Error for a map of another type or size.
  const std::vector<Blob>& segment(const cv::Mat& disparity_px16);

  /// Blobs of the last segment() call.
  const std::vector<Blob>& blobs() const { return blobs_; }
  /// CV_8U mask of the last frame: 255 where the disparity is in the band and the pixel was not
  /// rejected as floor/overhead or by the support rule, before dilation.
  const cv::Mat& band_mask() const { return band_mask_; }
  /// CV_32S component labels of the last frame (of the dilated mask; 0 = background).
  /// Components smaller than min_area_px keep their label but produce no Blob.
  const cv::Mat& labels() const { return labels_; }
  /// Components of the last frame rejected for having fewer than min_area_px in-band pixels.
  int rejected_components() const { return rejected_components_; }
  /// Confident (valid-disparity) share of each image half in the last frame.
  const ViewCoverage& coverage() const { return coverage_; }

  /// Smallest disparity in the band (depth max_depth_m), 1/16 px, rounded inwards.
  int band_min_disparity_px16() const { return band_min_px16_; }
  /// Largest disparity in the band (depth min_depth_m), 1/16 px, rounded inwards.
  int band_max_disparity_px16() const { return band_max_px16_; }
  /// Column splitting the left image into halves (SideRule::ImageHalf), px.
  double split_column_px() const { return split_column_px_; }
  const SegmenterParams& params() const { return params_; }

 private:
  struct ComponentStats {
    int area = 0;     ///< pixels of the (dilated) component
    int support = 0;  ///< in-band pixels among them
    int x0 = std::numeric_limits<int>::max(), x1 = -1, y0 = -1, y1 = -1;  ///< inclusive bbox
    int64_t sum_u = 0, sum_v = 0;  ///< sums of the in-band pixel coordinates
    int slot = -1;                 ///< its histogram in histograms_; -1: too small for a blob
  };
  struct Run {  ///< foreground pixels [u0, u1) of row v, all in component `label`
    int v, u0, u1, label;
  };
  void gather_runs(const cv::Mat& components_of, int n);
  void collect_disparities(const cv::Mat& disparity_px16);
  void add_blob(int label);
  void measure_coverage(const cv::Mat& disparity_px16);

  SegmenterParams params_;
  cv::Size image_size_;
  double focal_px_ = 0.0;
  cv::Point2d principal_point_px_;
  double baseline_m_ = 0.0;
  Eigen::Isometry3d T_robot_cam_ = Eigen::Isometry3d::Identity();
  double split_column_px_ = 0.0;
  int band_min_px16_ = 0;
  int band_max_px16_ = 0;
  cv::Mat min_disparity_px16_;  ///< CV_16S per-pixel lower bound (floor/height rejection)
  cv::Mat dilation_kernel_;
  cv::Mat support_;              ///< CV_8U: mean of the band mask over the support window
  std::vector<int> cell_valid_;  ///< valid pixels per coverage cell of the current cell row
  std::vector<int> cell_strip_;  ///< per coverage cell column: side * coverage_strips + strip
  cv::Mat band_mask_;            ///< CV_8U
  cv::Mat dilated_mask_;         ///< CV_8U
  cv::Mat labels_;               ///< CV_32S
  std::vector<ComponentStats> components_;  ///< per label of the last frame
  std::vector<Run> runs_;                   ///< foreground runs with in-band pixels
  std::vector<int> histograms_;             ///< per blob: counts of each band disparity (1/16 px)
  std::vector<Blob> blobs_;
  int rejected_components_ = 0;
  ViewCoverage coverage_;
  bool labels_dirty_ = true;  ///< labels_ may hold non-zero labels from an earlier frame
};

}  // namespace svnav
