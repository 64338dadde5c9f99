// Synthetic calibration data: chessboard views rendered through the simulated rig (with its
// distortion and misalignment), whose true calibration is known exactly.
#pragma once

#include <opencv2/core.hpp>

#include <Eigen/Geometry>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "svnav/sim/camera_model.hpp"
#include "svnav/stereo_rig.hpp"

namespace svnav::sim {

/// A printed chessboard on a white card.
struct ChessboardParams {
  int inner_corners_x = 9;      ///< inner corners along the board's x axis (columns), 2..40
  int inner_corners_y = 6;      ///< inner corners along y (rows), 2..40
  double square_m = 0.025;      ///< square size, 0.002..0.5
  double margin_squares = 1.0;  ///< white border around the squares, in squares, 0.25..5
  int supersample = 4;          ///< anti-aliasing: supersample x supersample rays per pixel, 1..8

  void validate() const;
};

/// Board frame: origin at the first inner corner, x along the rows of corners, y down the
/// columns, z into the board (so a board facing the camera has z along the optical axis).
/// The inner corner (i, j) is at (i * square_m, j * square_m, 0), i < inner_corners_x.
std::vector<cv::Point3f> chessboard_corners(const ChessboardParams& board);

/// Renders chessboard pairs through the raw cameras of a rig: exact ray casting through the
/// lens distortion (computed once per renderer) with supersampled anti-aliasing, in front of a
/// textured grey background, with the rig's misalignment and sensor noise.
class ChessboardRenderer {
 public:
  /// Throws Error when the parameters are invalid.
  ChessboardRenderer(const SimCameraParams& camera, const ChessboardParams& board);
  ~ChessboardRenderer();
  ChessboardRenderer(const ChessboardRenderer&) = delete;
  ChessboardRenderer& operator=(const ChessboardRenderer&) = delete;

  /// Renders the board at pose T_leftcam_board (board frame -> raw left camera); `seed` selects
  /// the noise. Outputs are CV_8UC1 of the rig's image size.
  void render(const Eigen::Isometry3d& T_leftcam_board, uint64_t seed, cv::Mat& left,
              cv::Mat& right) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// One pair with a temporary ChessboardRenderer (see there).
void render_chessboard_pair(const SimCameraParams& camera, const ChessboardParams& board,
                            const Eigen::Isometry3d& T_leftcam_board, uint64_t seed, cv::Mat& left,
                            cv::Mat& right);

/// `count` varied board poses (0.35..0.9 m away, tilted up to about 35 degrees) with every
/// corner at least 20 px inside both images. Deterministic for a seed.
std::vector<Eigen::Isometry3d> chessboard_poses(const SimCameraParams& camera,
                                                const ChessboardParams& board, int count,
                                                uint64_t seed);

/// Writes `count` rendered pairs to `folder` as left01.png/right01.png ... (numbered from 1, the
/// OpenCV sample convention) and the true calibration as true_rig.yaml (save_stereo_rig);
/// returns the true rig. Files are written under temporary names and renamed. Creates the
/// folder; throws Error when it cannot write.
StereoRig write_chessboard_set(const std::string& folder, const SimCameraParams& camera,
                               const ChessboardParams& board, int count, uint64_t seed);

}  // namespace svnav::sim
