// 2D occupancy grid from the three front ultrasound sensors and the robot's poses, with a second
// obstacle layer (e.g. stereo-cloud obstacles projected to the floor), ROS map_server output, a
// PNG render, and a tolerant IoU of two rasters (svnav-bench map scores against the simulated
// world with svnav/sim/map_score.hpp instead).
//
// Grid layout (OccupancyGrid and OccupancyRaster): cells are squares of resolution_m in the
// world x-y plane on a lattice anchored at the world origin. Cell (row, col) covers
//   x in [origin_m.x() + col * resolution_m, origin_m.x() + (col + 1) * resolution_m)
//   y in [origin_m.y() + row * resolution_m, origin_m.y() + (row + 1) * resolution_m)
// so row 0 is the lowest y (world-aligned, not image order). origin_m is always a multiple of
// resolution_m, so any two grids of the same resolution share cell boundaries.
//
// Bounds grow: the grid starts empty and reallocates (copying, by whole cells) whenever a reading
// or an overlay point falls outside, adding growth_margin_m on the side that grows. Growth is rare
// after the first metres of a run; between growths an update allocates nothing.
#pragma once

#include <opencv2/core.hpp>

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "svnav/geometry.hpp"

namespace svnav {

/// Where an ultrasound sensor sits on the robot (robot frame: x forward, y left).
struct SonarMount {
  double x_m = 0.0;      ///< position ahead of the robot origin, metres
  double y_m = 0.0;      ///< position left of the robot origin, metres
  double yaw_rad = 0.0;  ///< beam axis, counter-clockwise from the robot's x axis, radians
};

/// The three front sonars in svnav's order (left, centre, right), as in FrameRecord::sonar_mm:
/// 15 cm ahead of the robot origin, 5 cm apart, pointing +30, 0 and -30 degrees.
inline std::vector<SonarMount> default_sonar_mounts() {
  return {{0.15, 0.05, deg_to_rad(30.0)}, {0.15, 0.0, 0.0}, {0.15, -0.05, deg_to_rad(-30.0)}};
}

/// Inverse sensor model of one ultrasound reading: a cone (circular sector) from the sensor.
/// A reading with an echo at range r lowers the log-odds of the cells inside the cone closer
/// than r - hit_thickness_m / 2 (free) and raises those within hit_thickness_m / 2 of r (the
/// occupied arc). A reading without an echo (<= 0, NaN, or >= max_range_m) only lowers the cells
/// closer than no_echo_clear_range_m. A cell is inside the cone when the bearing of its centre
/// from the sensor is within beam_width_rad / 2 of the beam axis.
struct SonarModelParams {
  double beam_width_rad = deg_to_rad(15.0);  ///< full opening angle, radians, in (0, 90 deg)
  double min_range_m = 0.02;                 ///< closer echoes count as echoes at this range
  double max_range_m = 4.0;                  ///< readings at or beyond this are "no echo"
  /// How far a no-echo reading clears, metres, in (0, max_range_m]. An HC-SR04 also reports no
  /// echo when the surface in the beam is glancing (beyond ~40 deg the sound is reflected
  /// away: specular), so a no-echo reading says little about what lies ahead; clearing the
  /// whole 4 m (or even 1 m) erases the walls a rover drives along. 0.3 m keeps the bumper zone
  /// clear (measured best on simulated office runs, docs/reconstruction.md).
  double no_echo_clear_range_m = 0.3;
  /// Depth of the occupied arc, metres (> 0); at least one cell is used (resolution_m).
  double hit_thickness_m = 0.05;
  double log_odds_hit = 0.85;  ///< added to arc cells on the beam axis (> 0; 0.85 = p 0.70)
  /// Fraction of log_odds_hit an arc cell at the beam's edge gets, in [0, 1]; the weight falls
  /// off quadratically with the bearing off the axis (echoes come mostly from near the axis).
  double hit_edge_weight = 0.5;
  /// Echoes up to this range get the full hit, metres (> 0); farther ones get
  /// log_odds_hit * hit_full_range_m / range: one echo comes from one point of the arc, and the
  /// arc's cells grow with range, so the evidence per cell shrinks with it (Moravec/Elfes).
  double hit_full_range_m = 1.5;
  /// The echo came from one point of the arc, not from a cell already confidently free
  /// (log-odds below log_odds_min / 2): the arc's hits are multiplied by
  /// min(this, arc cells / other cells) on the other cells and divided by this on the free
  /// ones (Elfes' normalisation over the arc). In [1, 100]; 1 = off.
  double hit_concentration_max = 3.0;
  double log_odds_miss = -0.4;  ///< added to free cells (< 0; -0.4 = p 0.40)
  /// Point-layer (stereo) log-odds from which a cell blocks the cone, in [0, 30]; 0 = off. The
  /// cone neither clears such a cell nor anything behind it as seen from the sensor, and puts no
  /// arc there: sound does not pass through a surface the camera saw, so an echo from beyond it
  /// means that surface reflected its part of the beam away (a glancing face). Without it the
  /// cone of a reading past a box's glancing face clears the inside of the box. Integrate the
  /// point layer first (svnav-reconstruct does) to use it fully.
  double occluder_log_odds = 2.0;
  double log_odds_min = -2.0;  ///< lower clamp (< 0), keeps cells able to change again
  double log_odds_max = 3.5;   ///< upper clamp (> 0)

  /// Throws Error naming the first field out of range.
  void validate() const;
};

/// Inverse model of the point layer (OccupancyGrid::integrate_points): one frame of 3D points
/// (e.g. a stereo frame's filtered cloud, world frame) is binned into cells. A cell with at
/// least min_points points between obstacle_min_height_m and obstacle_max_height_m gets
/// log_odds_hit; a cell without any of those but with at least min_points floor points
/// (|z| <= floor_max_height_m: the camera saw the floor there, so nothing in the robot's height
/// band stood in front of it) gets log_odds_miss. Each cell is updated at most once per frame,
/// so a mismatch in one frame is outvoted by the frames that see the floor there.
struct PointLayerParams {
  double obstacle_min_height_m = 0.03;  ///< lowest obstacle point, m above the floor (> floor)
  double obstacle_max_height_m = 0.35;  ///< highest obstacle point (robot height), m
  double floor_max_height_m = 0.02;     ///< |z| up to this is floor, m, in (0, obstacle_min]
  int min_points = 3;                   ///< points a cell needs in one frame, >= 1
  double log_odds_hit = 1.0;            ///< added to obstacle cells (> 0)
  /// Added to floor cells (< 0). Weaker than the hit: a cell half floor, half wall face (the
  /// wall's points missing in one frame) must not lose the wall.
  double log_odds_miss = -0.25;
  double log_odds_min = -3.0;  ///< lower clamp of the layer (< 0)
  double log_odds_max = 4.0;   ///< upper clamp of the layer (> 0)

  /// Throws Error naming the first field out of range.
  void validate() const;
};

/// Parameters of OccupancyGrid.
struct OccupancyGridParams {
  double resolution_m = 0.05;  ///< cell size, metres, in [0.005, 1]
  SonarModelParams sonar;      ///< the cone model
  PointLayerParams points;     ///< the point (stereo) layer's model
  /// Sensor mounts; readings are passed in this order. 1..16 sensors.
  std::vector<SonarMount> mounts = default_sonar_mounts();
  double growth_margin_m = 2.0;  ///< extra space added when the grid grows, metres (>= 0)
  /// Largest width or height the grid may grow to, metres; an update beyond it throws Error
  /// (it means a broken pose, not a big building). In (0, 10000].
  double max_extent_m = 500.0;

  /// Throws Error naming the first field out of range (including sonar.*).
  void validate() const;
};

/// A binary occupancy raster with the grid layout described at the top of this header.
struct OccupancyRaster {
  cv::Mat cells;               ///< CV_8UC1, nonzero = occupied; row = y index, col = x index
  double resolution_m = 0.05;  ///< cell size, metres
  Eigen::Vector2d origin_m = Eigen::Vector2d::Zero();  ///< corner (min x, min y) of cell (0, 0)

  /// An empty (all zero) raster covering [min_m, max_m] on the lattice of `resolution_m`.
  /// Throws Error for a non-positive resolution or an empty/non-finite box.
  static OccupancyRaster covering(const Eigen::Vector2d& min_m, const Eigen::Vector2d& max_m,
                                  double resolution_m);
  /// Marks every cell the segment a-b passes through (sampled every 1/8 cell, both ends
  /// included). Parts outside the raster are ignored.
  void mark_segment(const Eigen::Vector2d& a_m, const Eigen::Vector2d& b_m);
  /// Marks the cell that contains `p_m` (ignored outside the raster).
  void mark_point(const Eigen::Vector2d& p_m);
  /// Marks the cells whose centres lie inside the polygon (vertices in order, metres) and the
  /// cells its edges pass through, e.g. a room's floor plan as the region to score in.
  void mark_polygon(const std::vector<Eigen::Vector2d>& vertices_m);
  /// Throws Error unless cells is CV_8UC1, resolution is positive and origin_m lies on the
  /// lattice of resolution_m.
  void validate() const;
};

/// Occupied-cell agreement of a map with the truth, with a tolerance of t cells.
///   TP = true cells with a predicted cell within t cells (Chebyshev distance, i.e. in the
///        (2t+1) x (2t+1) square around them)
///   FN = true cells without one                     (|truth| - TP)
///   FP = predicted cells with no true cell within t cells
///   IoU = TP / (TP + FP + FN);  0 when both sets are empty (an empty map never scores 1).
/// With t = 0 this is the ordinary intersection over union of the two cell sets.
struct IoUScore {
  double iou = 0.0;
  int64_t true_positive = 0;
  int64_t false_positive = 0;
  int64_t false_negative = 0;
  int64_t predicted_cells = 0;  ///< nonzero cells of the prediction (inside the region)
  int64_t true_cells = 0;       ///< nonzero cells of the truth (inside the region)
};

/// Scores `predicted` against `truth` (see IoUScore). Both must have the same resolution (to
/// 1e-9 relative) and origins on a common lattice; their extents may differ (cells outside a
/// raster are empty). When `region` is given, only cells where it is nonzero are counted: for a
/// world enclosed by walls pass its floor plan (walls included, OccupancyRaster::mark_polygon),
/// since no sensor observes the space behind the outer walls and phantom sonar arcs there
/// (sound reflected around corners) are not map errors anyone can see or correct.
/// Throws Error on mismatched rasters or t < 0.
IoUScore occupied_iou(const OccupancyRaster& predicted, const OccupancyRaster& truth,
                      int tolerance_cells = 1, const OccupancyRaster* region = nullptr);

/// When a sonar reading is new evidence for an OccupancyGrid: readings repeated from (almost) the
/// same pose are not independent, and integrating each of them would make one echo's whole arc
/// look certain. A reading counts when the robot moved `distance_m` (m) or turned `angle_rad`
/// (rad) since the last integrated reading of that sensor, or its range changed by more than
/// `range_step_mm` (mm; one grid cell). svnav-reconstruct and the drive's online map share it.
struct SonarUpdateRule {
  double distance_m = 0.05;            ///< motion that makes a repeated reading new, m; >= 0
  double angle_rad = deg_to_rad(5.0);  ///< rotation that makes it new, rad; >= 0
  double range_step_mm = 50.0;         ///< range change that makes it new, mm; >= 0

  /// true when a reading of `range_mm` at `pose` is new against the last integrated one.
  bool is_new(const Pose2D& pose, double range_mm, const Pose2D& last_pose,
              double last_range_mm) const;
};

/// Log-odds occupancy grid updated from sonar readings.
class OccupancyGrid {
 public:
  /// Fixed-point scale of the stored log-odds: stored value = log-odds * kLogOddsScale.
  static constexpr int kLogOddsScale = 1000;

  /// Throws Error when params are invalid.
  explicit OccupancyGrid(const OccupancyGridParams& params = {});

  /// Integrates one reading of sensor `sonar_index` (0-based, in params().mounts order) taken
  /// with the robot at T_world_robot. range_m <= 0, NaN or >= max_range_m means no echo (clear
  /// only). Cells the point layer already holds as surfaces (SonarModelParams::
  /// occluder_log_odds) block the cone: neither they nor their shadow are updated. Throws Error
  /// for a bad index, a non-finite pose or growth beyond max_extent_m.
  void integrate(const Pose2D& T_world_robot, std::size_t sonar_index, double range_m);
  /// Integrates one reading per sensor (ranges_m[i] for mount i). Requires exactly three mounts.
  void integrate(const Pose2D& T_world_robot, const std::array<double, 3>& ranges_m);

  /// Adds points of the second obstacle layer (world frame, metres), e.g. stereo-cloud points
  /// between floor and robot height: counts points per cell. Independent of the sonar log-odds.
  /// Non-finite points are ignored; the grid grows to contain the others.
  void add_overlay_points(const std::vector<Eigen::Vector2d>& points_world_m);
  /// Adds `count` points to the overlay cell containing p_world_m.
  void add_overlay_point(const Eigen::Vector2d& p_world_m, int count = 1);

  /// Integrates one frame of 3D points (world frame, metres; z up from the floor) into the
  /// point layer, a second log-odds layer next to the sonar's (model: PointLayerParams).
  /// Non-finite points are ignored; the grid grows to contain the others. Allocation-free
  /// after warm-up.
  void integrate_points(const std::vector<Eigen::Vector3f>& points_world_m);
  /// The cells (x = col, y = row) the last integrate_points call counted as obstacle hits
  /// (>= PointLayerParams::min_points points in the obstacle height band), in the grid's
  /// layout after that call.
  const std::vector<cv::Point>& last_point_hits() const { return point_hits_; }

  const OccupancyGridParams& params() const { return params_; }
  double resolution_m() const { return params_.resolution_m; }
  /// Corner (min x, min y) of cell (0, 0), metres; a multiple of resolution_m.
  const Eigen::Vector2d& origin_m() const { return origin_m_; }
  int rows() const { return log_odds_.rows; }
  int cols() const { return log_odds_.cols; }
  bool empty() const { return log_odds_.empty(); }
  /// Log-odds * kLogOddsScale per cell, CV_16SC1 (0 = unknown or balanced).
  const cv::Mat& log_odds() const { return log_odds_; }
  /// 1 where at least one reading touched the cell, CV_8UC1.
  const cv::Mat& observed() const { return observed_; }
  /// Overlay point counts per cell, CV_16UC1 (saturating).
  const cv::Mat& overlay_counts() const { return overlay_; }
  /// Point-layer log-odds * kLogOddsScale per cell, CV_16SC1 (0 = no evidence).
  const cv::Mat& point_log_odds() const { return point_log_odds_; }
  /// 1 where a point frame updated the cell, CV_8UC1.
  const cv::Mat& point_observed() const { return point_observed_; }
  /// Fused log-odds * kLogOddsScale: sonar + point layer (the sensors' evidence is independent,
  /// so log-odds add), CV_32SC1, written into `out`.
  void fused_log_odds(cv::Mat& out) const;
  /// Occupancy probability of a cell, 1 - 1 / (1 + exp(log-odds)). 0.5 when never observed.
  /// Throws Error for a cell outside the grid (0 <= row < rows(), 0 <= col < cols()).
  double probability(int row, int col) const;
  /// The cell containing a world point, as (x = col, y = row), or nullopt outside the grid.
  std::optional<cv::Point> cell_at(const Eigen::Vector2d& p_world_m) const;
  /// World position of a cell's centre, metres.
  Eigen::Vector2d cell_center(int row, int col) const;
  /// Bounding box (x = col, y = row) of the observed and overlay cells; empty when none.
  cv::Rect observed_bounds() const;
  /// Number of readings integrated so far.
  int64_t readings() const { return readings_; }

  /// Cells with probability > occupied_thresh as a raster (the grid's full extent).
  OccupancyRaster occupied_raster(double occupied_thresh = 0.65) const;
  /// Cells with at least `min_points` overlay points.
  OccupancyRaster overlay_raster(int min_points = 1) const;
  /// Cells any reading touched.
  OccupancyRaster observed_raster() const;

 private:
  void ensure_contains(double min_x, double min_y, double max_x, double max_y);
  OccupancyRaster raster_of(const cv::Mat& mask) const;

  OccupancyGridParams params_;
  Eigen::Vector2d origin_m_ = Eigen::Vector2d::Zero();
  cv::Mat log_odds_;                               // CV_16SC1
  cv::Mat observed_;                               // CV_8UC1
  cv::Mat overlay_;                                // CV_16UC1
  cv::Mat point_log_odds_;                         // CV_16SC1
  cv::Mat point_observed_;                         // CV_8UC1
  cv::Mat point_counts_;                           // CV_16UC2 scratch: obstacle, floor points
  std::vector<cv::Point> point_touched_;           // scratch: cells with counts this frame
  std::vector<cv::Point> point_hits_;              // cells with an obstacle hit this frame
  std::vector<std::pair<int16_t*, int32_t>> arc_;  // scratch: arc cells of a reading, hits
  struct ConeCell {
    int row, col;
    double along, across;  // cell centre along and across the beam axis from the sensor, m
    double d2;             // squared distance from the sensor, m^2
    bool free;             // closer than the echo (else on the arc)
  };
  static constexpr int kShadowBins = 256;           // bearing bins across the beam
  std::vector<ConeCell> cone_;                      // scratch: the sector's cells of a reading
  std::vector<float> shadow_;                       // scratch: nearest blocking distance per bin
  int16_t hit_ = 0, miss_ = 0, min_ = 0, max_ = 0;  // scaled log-odds
  int64_t readings_ = 0;
};

/// How save_map_server thresholds and crops the grid.
struct MapServerParams {
  double occupied_thresh = 0.65;  ///< p above this -> occupied (0, black), in (free_thresh, 1)
  double free_thresh = 0.196;     ///< p below this -> free (254, white), in (0, occupied_thresh)
  /// Cells kept around the observed area; -1 keeps the whole grid. >= -1.
  int margin_cells = 10;
  /// 0: the sonar log-odds alone. > 0: cells with at least this many overlay points are
  /// written occupied too. >= 0.
  int overlay_min_points = 0;
  /// true: the fused map, sonar + point-layer log-odds (OccupancyGrid::fused_log_odds), known
  /// where either layer observed the cell. false: the sonar layer alone.
  bool fuse_point_layer = false;

  /// Throws Error naming the first field out of range.
  void validate() const;
};

/// Paths written by save_map_server.
struct MapServerFiles {
  std::string yaml_path;
  std::string pgm_path;
};

/// The cell classes save_map_server writes, for the grid's full extent in grid layout (row 0 =
/// lowest y; CV_8UC1): 0 occupied, 254 free, 205 unknown. Throws Error for an empty grid.
cv::Mat map_server_cells(const OccupancyGrid& grid, const MapServerParams& params = {});

/// Writes the grid in ROS map_server format: an 8-bit binary PGM (P5, trinary like map_saver:
/// 0 occupied, 254 free, 205 unknown; top image row = highest y) next to `yaml_path` with the
/// same stem, and the YAML with the keys image (relative), resolution, origin [x, y, yaw] (the
/// lower-left pixel's corner), negate 0, occupied_thresh, free_thresh and mode trinary. Each file
/// is written to a temporary name and renamed. Throws Error for an empty grid, invalid params or
/// unwritable files.
MapServerFiles save_map_server(const OccupancyGrid& grid, const std::string& yaml_path,
                               const MapServerParams& params = {});

/// Colours and scale of render_map (BGR).
struct MapRenderParams {
  int pixels_per_cell = 4;     ///< image pixels per grid cell, 1..32
  int margin_cells = 10;       ///< cells kept around the observed area; -1 = whole grid
  int overlay_min_points = 1;  ///< overlay cells drawn from this count (>= 1)
  cv::Vec3b unknown_colour{200, 190, 180};   ///< never observed
  cv::Vec3b overlay_colour{0, 140, 255};     ///< second obstacle layer (orange)
  cv::Vec3b trajectory_colour{40, 40, 220};  ///< robot path (red)
  cv::Vec3b start_colour{40, 170, 40};       ///< start marker (green)
  bool draw_scale_bar = true;                ///< a 1 m bar in the lower-left corner
  /// true: grey levels from the fused log-odds (sonar + point layer, as the fused map_server
  /// output) and overlay_colour on the point layer's occupied cells (p > 0.65); false: the
  /// sonar layer alone and overlay_colour on cells with overlay_min_points overlay points.
  bool fuse_point_layer = false;

  /// Throws Error naming the first field out of range.
  void validate() const;
};

/// Where render_map draws the world: u = (x - top_left_m.x) * pixels_per_m to the right,
/// v = (top_left_m.y - y) * pixels_per_m down (pixel centres at +0.5).
struct MapImageFrame {
  Eigen::Vector2d top_left_m = Eigen::Vector2d::Zero();  ///< world point at the image's corner, m
  double pixels_per_m = 1.0;                             ///< image pixels per metre
  /// Image position of a world point (x, y), pixels.
  cv::Point2d pixel(const Eigen::Vector2d& p_m) const {
    return {(p_m.x() - top_left_m.x()) * pixels_per_m, (top_left_m.y() - p_m.y()) * pixels_per_m};
  }
};

/// The frame of render_map's image for the same arguments. Throws Error as render_map does.
MapImageFrame render_map_frame(const OccupancyGrid& grid, const std::vector<Pose2D>& trajectory,
                               const MapRenderParams& params = {});

/// Renders the grid as a BGR image: observed cells in grey by occupancy probability (white free,
/// black occupied), unknown cells in unknown_colour, overlay cells in overlay_colour, the
/// trajectory (world poses) as a polyline with a start dot and a heading arrow at the end.
/// Image rows run from high y (top) to low y, like the PGM. Throws Error for an empty grid.
cv::Mat render_map(const OccupancyGrid& grid, const std::vector<Pose2D>& trajectory,
                   const MapRenderParams& params = {});

/// render_map written as PNG to `png_path` (temporary name, then rename). Throws Error.
void save_map_png(const OccupancyGrid& grid, const std::vector<Pose2D>& trajectory,
                  const std::string& png_path, const MapRenderParams& params = {});

}  // namespace svnav
