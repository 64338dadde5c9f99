// Chessboard views rendered by exact ray casting through the raw (distorted, misaligned)
// cameras with supersampling, so detected corners are sub-pixel accurate.
#include "svnav/sim/chessboard.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "lens.hpp"
#include "svnav/error.hpp"
#include "texture.hpp"
#include "util.hpp"

namespace svnav::sim {

namespace {

/// Renders one camera's view of the board (T_cam_board) into `out` (CV_8UC1).
void render_view(const cv::Mat& rays, const ChessboardParams& b,
                 const Eigen::Isometry3d& T_cam_board, const detail::Texture& background,
                 double noise_sigma, uint64_t seed, cv::Mat& out) {
  const cv::Size size = rays.size();
  out.create(size, CV_8UC1);
  // Board plane n . X = n . t in the camera; board coordinates of a point X on it:
  // (R^T (X - t)).xy = (c0 . X - c0 . t, c1 . X - c1 . t) with c0, c1 the board axes.
  const Eigen::Matrix3d R = T_cam_board.linear();
  const Eigen::Vector3d t = T_cam_board.translation();
  const Eigen::Vector3d n = R.col(2), c0 = R.col(0), c1 = R.col(1);
  const double nt = n.dot(t), c0t = c0.dot(t), c1t = c1.dot(t);
  const double sq = b.square_m, margin = b.margin_squares * sq;
  const double bx0 = -sq - margin, by0 = -sq - margin;
  const double bx1 = b.inner_corners_x * sq + margin, by1 = b.inner_corners_y * sq + margin;
  const double sx1 = b.inner_corners_x * sq, sy1 = b.inner_corners_y * sq;
  const double inv_sq = 1.0 / sq;
  const int ss = b.supersample;
  const double bg_scale = 2.0 / detail::kTexelM;  // background wall 2 m away, 4 texels per mm
  cv::RNG rng(detail::stream_seed(seed, 11));
  auto sample = [&](double qx, double qy) {
    const double nr = n.x() * qx + n.y() * qy + n.z();
    if (std::abs(nr) > 1e-12) {
      const double lambda = nt / nr;
      if (lambda > 0.0) {
        const double px = lambda * (c0.x() * qx + c0.y() * qy + c0.z()) - c0t;
        const double py = lambda * (c1.x() * qx + c1.y() * qy + c1.z()) - c1t;
        if (px >= bx0 && px <= bx1 && py >= by0 && py <= by1) {
          const bool in_squares = px >= -sq && px < sx1 && py >= -sq && py < sy1;
          const long ix = static_cast<long>(std::floor(px * inv_sq));
          const long iy = static_cast<long>(std::floor(py * inv_sq));
          return in_squares && ((ix + iy) & 1) == 0 ? 28.0 : 222.0;
        }
      }
    }
    return 70.0 + 0.45 * detail::sample_bilinear(background, 2, static_cast<float>(qx * bg_scale),
                                                 static_cast<float>(qy * bg_scale));
  };
  for (int y = 0; y < size.height; ++y) {
    const auto* r = rays.ptr<cv::Vec2d>(y);
    const auto* ru = rays.ptr<cv::Vec2d>(std::max(0, y - 1));
    const auto* rd = rays.ptr<cv::Vec2d>(std::min(size.height - 1, y + 1));
    const double ky = (y > 0 && y + 1 < size.height) ? 0.5 : 1.0;
    uchar* o = out.ptr<uchar>(y);
    for (int x = 0; x < size.width; ++x) {
      // Ray derivatives per pixel from the neighbours (the distortion is smooth).
      const int xl = std::max(0, x - 1), xr = std::min(size.width - 1, x + 1);
      const cv::Vec2d dx = (r[xr] - r[xl]) * (1.0 / (xr - xl));
      const cv::Vec2d dy = (rd[x] - ru[x]) * ky;
      double sum = 0.0;
      for (int j = 0; j < ss; ++j) {
        const double oy = (j + 0.5) / ss - 0.5;
        for (int i = 0; i < ss; ++i) {
          const double ox = (i + 0.5) / ss - 0.5;
          sum += sample(r[x][0] + dx[0] * ox + dy[0] * oy, r[x][1] + dx[1] * ox + dy[1] * oy);
        }
      }
      const double noise = noise_sigma > 0 ? rng.gaussian(noise_sigma) : 0.0;
      o[x] = cv::saturate_cast<uchar>(sum / (ss * ss) + noise);
    }
  }
}

}  // namespace

void ChessboardParams::validate() const {
  require(
      inner_corners_x >= 2 && inner_corners_x <= 40,
      "ChessboardParams.inner_corners_x must be in 2..40, got " + std::to_string(inner_corners_x));
  require(
      inner_corners_y >= 2 && inner_corners_y <= 40,
      "ChessboardParams.inner_corners_y must be in 2..40, got " + std::to_string(inner_corners_y));
  require(std::isfinite(square_m) && square_m >= 0.002 && square_m <= 0.5,
          "ChessboardParams.square_m must be in 0.002..0.5, got " + detail::fmt(square_m));
  require(std::isfinite(margin_squares) && margin_squares >= 0.25 && margin_squares <= 5.0,
          "ChessboardParams.margin_squares must be in 0.25..5, got " + detail::fmt(margin_squares));
  require(supersample >= 1 && supersample <= 8,
          "ChessboardParams.supersample must be in 1..8, got " + std::to_string(supersample));
}

std::vector<cv::Point3f> chessboard_corners(const ChessboardParams& board) {
  board.validate();
  std::vector<cv::Point3f> out;
  for (int j = 0; j < board.inner_corners_y; ++j)
    for (int i = 0; i < board.inner_corners_x; ++i)
      out.emplace_back(static_cast<float>(i * board.square_m),
                       static_cast<float>(j * board.square_m), 0.0f);
  return out;
}

struct ChessboardRenderer::Impl {
  SimCameraParams camera;
  ChessboardParams board;
  cv::Mat rays_left, rays_right;
  std::unique_ptr<detail::Texture> background;
  Eigen::Isometry3d T_right_left;
};

ChessboardRenderer::ChessboardRenderer(const SimCameraParams& camera, const ChessboardParams& board)
    : impl_(std::make_unique<Impl>()) {
  board.validate();
  const StereoRig rig = true_rig(camera);
  impl_->camera = camera;
  impl_->board = board;
  impl_->rays_left = detail::undistorted_rays(rig.K1, rig.D1, rig.image_size);
  impl_->rays_right = detail::undistorted_rays(rig.K2, rig.D2, rig.image_size);
  impl_->background = detail::make_texture(TextureKind::kNoise, 77);
  impl_->T_right_left = right_in_left(camera).inverse();
}

ChessboardRenderer::~ChessboardRenderer() = default;

void ChessboardRenderer::render(const Eigen::Isometry3d& T_leftcam_board, uint64_t seed,
                                cv::Mat& left, cv::Mat& right) const {
  const Impl& m = *impl_;
  render_view(m.rays_left, m.board, T_leftcam_board, *m.background, m.camera.noise_sigma, seed,
              left);
  render_view(m.rays_right, m.board, m.T_right_left * T_leftcam_board, *m.background,
              m.camera.noise_sigma, detail::mix64(seed), right);
}

void render_chessboard_pair(const SimCameraParams& camera, const ChessboardParams& board,
                            const Eigen::Isometry3d& T_leftcam_board, uint64_t seed, cv::Mat& left,
                            cv::Mat& right) {
  ChessboardRenderer(camera, board).render(T_leftcam_board, seed, left, right);
}

std::vector<Eigen::Isometry3d> chessboard_poses(const SimCameraParams& camera,
                                                const ChessboardParams& board, int count,
                                                uint64_t seed) {
  board.validate();
  require(count >= 1 && count <= 500, "chessboard_poses: count must be in 1..500");
  const StereoRig rig = true_rig(camera);
  const auto corners = chessboard_corners(board);
  const Eigen::Vector3d centre((board.inner_corners_x - 1) * 0.5 * board.square_m,
                               (board.inner_corners_y - 1) * 0.5 * board.square_m, 0.0);
  const Eigen::Isometry3d T_right_left = right_in_left(camera).inverse();
  cv::RNG rng(detail::stream_seed(seed, 12));
  std::vector<Eigen::Isometry3d> poses;
  const double margin = 20.0;
  auto inside = [&](const Eigen::Isometry3d& T, const cv::Mat& K, const cv::Mat& D) {
    cv::Mat R, rvec, tvec;
    cv::eigen2cv(Eigen::Matrix3d(T.linear()), R);
    cv::Rodrigues(R, rvec);
    cv::eigen2cv(Eigen::Vector3d(T.translation()), tvec);
    for (const auto& c : corners) {
      const Eigen::Vector3d p = T * Eigen::Vector3d(c.x, c.y, c.z);
      if (p.z() < 0.1) return false;
    }
    std::vector<cv::Point2f> px;
    cv::projectPoints(corners, rvec, tvec, K, D, px);
    for (const auto& p : px) {
      if (p.x < margin || p.y < margin || p.x > rig.image_size.width - 1 - margin ||
          p.y > rig.image_size.height - 1 - margin)
        return false;
    }
    return true;
  };
  for (int attempt = 0; attempt < 20000 && static_cast<int>(poses.size()) < count; ++attempt) {
    const double dist = rng.uniform(0.35, 0.9);
    const double ax = deg_to_rad(rng.uniform(-35.0, 35.0));
    const double ay = deg_to_rad(rng.uniform(-35.0, 35.0));
    const double az = deg_to_rad(rng.uniform(-20.0, 20.0));
    const double half_w = 0.5 * rig.image_size.width / rig.K1.at<double>(0, 0) * dist;
    const double half_h = 0.5 * rig.image_size.height / rig.K1.at<double>(1, 1) * dist;
    const Eigen::Vector3d target(rng.uniform(-0.6, 0.6) * half_w + 0.5 * camera.baseline_m,
                                 rng.uniform(-0.6, 0.6) * half_h, dist);
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = (Eigen::AngleAxisd(ax, Eigen::Vector3d::UnitX()) *
                  Eigen::AngleAxisd(ay, Eigen::Vector3d::UnitY()) *
                  Eigen::AngleAxisd(az, Eigen::Vector3d::UnitZ()))
                     .toRotationMatrix();
    T.translation() = target - T.linear() * centre;
    if (inside(T, rig.K1, rig.D1) && inside(T_right_left * T, rig.K2, rig.D2)) poses.push_back(T);
  }
  require(static_cast<int>(poses.size()) == count,
          "chessboard_poses: the board does not fit the images at 0.35..0.9 m; use a smaller "
          "board");
  return poses;
}

StereoRig write_chessboard_set(const std::string& folder, const SimCameraParams& camera,
                               const ChessboardParams& board, int count, uint64_t seed) {
  require(count >= 1 && count <= 99, "write_chessboard_set: count must be in 1..99");
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(folder, ec);
  require(!ec && fs::is_directory(folder),
          "write_chessboard_set: cannot create folder '" + folder + "'");
  const StereoRig rig = true_rig(camera);
  const auto poses = chessboard_poses(camera, board, count, seed);
  const ChessboardRenderer renderer(camera, board);
  cv::Mat left, right;
  auto write = [&](const cv::Mat& img, const std::string& name) {
    const fs::path final_path = fs::path(folder) / name;
    const fs::path tmp = fs::path(folder) / (".tmp." + name);
    require(cv::imwrite(tmp.string(), img), "write_chessboard_set: cannot write " + tmp.string());
    fs::rename(tmp, final_path, ec);
    require(!ec, "write_chessboard_set: cannot rename to " + final_path.string());
  };
  for (int i = 0; i < count; ++i) {
    renderer.render(poses[static_cast<std::size_t>(i)],
                    detail::stream_seed(seed, 100 + static_cast<uint64_t>(i)), left, right);
    char name[32];
    std::snprintf(name, sizeof name, "%02d.png", i + 1);
    write(left, std::string("left") + name);
    write(right, std::string("right") + name);
  }
  const fs::path tmp = fs::path(folder) / ".tmp.true_rig.yaml";
  save_stereo_rig(rig, tmp.string());
  fs::rename(tmp, fs::path(folder) / "true_rig.yaml", ec);
  require(!ec, "write_chessboard_set: cannot write true_rig.yaml in " + folder);
  return rig;
}

}  // namespace svnav::sim
