// Ground truth of a simulated world for scoring: occupancy grid, distance to the nearest true
// surface, surface samples, obstacles in the near band of a rendered frame, and a disparity
// scorer.
#pragma once

#include <opencv2/core.hpp>

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <vector>

#include "svnav/sim/renderer.hpp"
#include "svnav/sim/world.hpp"

namespace svnav::sim {

/// How the true occupancy grid is built.
struct OccupancyParams {
  double resolution_m = 0.05;  ///< cell size, 0.005..1
  double z_min_m = 0.02;       ///< only obstacles reaching into [z_min_m, z_max_m] occupy
  double z_max_m = 0.35;       ///< (default: the rover's body height range)
  double margin_m = 0.25;      ///< grid extends this far beyond the room's bounding box, >= 0

  void validate() const;
};

/// A 2D grid over the world's x-y plane. Cell (row r, col c) covers
/// x in [origin.x + c * res, origin.x + (c + 1) * res), y in [origin.y + r * res, ...): row 0 is
/// the lowest y (the layout of ROS nav_msgs/OccupancyGrid data; flip rows for an image whose top
/// row is the highest y, as map_server's PGM).
struct OccupancyGrid {
  static constexpr uint8_t kFree = 0;        ///< inside the room, nothing there
  static constexpr uint8_t kDrop = 50;       ///< over a ledge (lower floor), nothing there
  static constexpr uint8_t kOccupied = 100;  ///< a wall or obstacle intersects the cell
  static constexpr uint8_t kOutside = 255;   ///< outside the room

  cv::Mat cells;                   ///< CV_8U, one of the values above
  double resolution_m = 0.05;      ///< cell size, metres
  Eigen::Vector2d origin_m{0, 0};  ///< world position of the corner of cell (0, 0)

  /// Cell containing world point `p` (may be outside the grid).
  cv::Point cell_of(const Eigen::Vector2d& p_world) const;
  /// World position of the centre of `cell`.
  Eigen::Vector2d cell_center(const cv::Point& cell) const;
};

/// Geometric ground truth of the static world (people excluded).
class GroundTruth {
 public:
  /// Throws Error when the world is invalid.
  explicit GroundTruth(const World& world);
  ~GroundTruth();
  GroundTruth(GroundTruth&&) noexcept;
  GroundTruth& operator=(GroundTruth&&) noexcept;

  /// The true occupancy: walls and obstacles whose height range meets [z_min_m, z_max_m].
  /// Cells are marked occupied when the obstacle's footprint intersects them (exactly).
  OccupancyGrid occupancy(const OccupancyParams& params = {}) const;
  /// Distance from world point `p` to the nearest true surface (floor incl. ledges and their
  /// step faces, ceiling, walls, boxes, cylinders), metres. Exact for this geometry.
  double distance_to_surface(const Eigen::Vector3d& p_world) const;
  /// Points on every static surface on a grid of about `spacing_m` (floor, walls, ceiling
  /// included), world frame. Throws Error when spacing_m is not in 0.002..1.
  std::vector<Eigen::Vector3f> surface_samples(double spacing_m) const;
  /// Height of the floor at `p` (0, or -drop inside a ledge).
  double floor_height(const Eigen::Vector2d& p_world) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The near-obstacle band of the paper (20-40 cm) in depth along the rectified optical axis.
struct BandParams {
  double near_m = 0.20;  ///< > 0
  double far_m = 0.40;   ///< > near_m
  int min_pixels = 1;    ///< ignore objects with fewer band pixels, >= 1

  void validate() const;
};

/// Which half of the left image an obstacle's bounding-box centre falls in.
enum class ImageHalf { kLeft, kRight };

/// One obstacle with pixels inside the band in a rendered frame.
struct ObstacleInBand {
  int object_id = 0;  ///< index into the renderer's objects()
  ObjectKind kind = ObjectKind::kNone;
  std::string name;                   ///< the object's name
  int pixels = 0;                     ///< pixels of the object within the band
  cv::Rect bbox;                      ///< bounding box of those pixels (rectified left image)
  cv::Point2d center_px;              ///< centre of the bounding box
  ImageHalf half = ImageHalf::kLeft;  ///< half of the image center_px is in
  double min_depth_m = 0.0;           ///< nearest depth of the object's band pixels
};

/// The true obstacle set of a frame: every obstacle (ObjectInfo::obstacle) with at least
/// min_pixels pixels whose true depth is in [near_m, far_m], ordered by object id. Uses
/// render.depth_m and render.object_id.
std::vector<ObstacleInBand> obstacles_in_band(const StereoRender& render,
                                              const std::vector<ObjectInfo>& objects,
                                              const BandParams& band = {});

/// Accuracy of a disparity map against ground truth, over the pixels where the ground truth is
/// valid and the mask (if any) is set.
struct DisparityScore {
  int64_t evaluated_pixels = 0;    ///< ground-truth pixels considered
  int64_t matched_pixels = 0;      ///< of those, pixels with a valid estimate
  double density = 0.0;            ///< matched / evaluated
  double bad1 = 0.0;               ///< share of matched pixels with |error| > 1 px
  double bad2 = 0.0;               ///< share of matched pixels with |error| > 2 px
  double mean_abs_error_px = 0.0;  ///< over matched pixels
};

/// Scores `disparity_px16` (CV_16S, 1/16 px, kInvalidDisparity16 = no match) against
/// `gt_disparity_px16` (same layout). `mask` (CV_8U, non-zero = evaluate) is optional. Throws
/// Error when sizes or types differ.
DisparityScore score_disparity(const cv::Mat& disparity_px16, const cv::Mat& gt_disparity_px16,
                               const cv::Mat& mask = cv::Mat());

/// Mask (CV_8U, 255) of left pixels with a ground-truth disparity whose point is also visible in
/// the right image of a rectified pair (not occluded, not beyond the left border of the right
/// image): where a matcher can be right at all.
void visible_in_right_mask(const cv::Mat& gt_disparity_px16, cv::Mat& mask);

}  // namespace svnav::sim
