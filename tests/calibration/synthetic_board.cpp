#include "synthetic_board.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <random>

namespace svnav::test {
namespace {

constexpr int kSuper = 3;  // supersampling factor
constexpr int kTexturePxPerSquare = 48;

std::vector<cv::Point3f> object_points(cv::Size inner, double square_m) {
  std::vector<cv::Point3f> pts;
  for (int r = 0; r < inner.height; ++r)
    for (int c = 0; c < inner.width; ++c)
      pts.emplace_back(static_cast<float>(c * square_m), static_cast<float>(r * square_m), 0.0f);
  return pts;
}

void project(const cv::Mat& K, cv::Size inner, double square_m, const BoardPose& pose,
             std::vector<cv::Point2f>& px) {
  cv::projectPoints(object_points(inner, square_m), pose.rvec, pose.tvec, K, cv::noArray(), px);
}

}  // namespace

cv::Mat render_board(const cv::Mat& K, cv::Size image_size, cv::Size inner, double square_m,
                     const BoardPose& pose, std::vector<cv::Point2f>& corners_px, double blur_px,
                     double noise, unsigned seed) {
  // Texture: (inner + 1) squares per side plus one white square of margin all round.
  const int sq = kTexturePxPerSquare;
  const int nx = inner.width + 3, ny = inner.height + 3;
  cv::Mat texture(ny * sq, nx * sq, CV_8UC1, cv::Scalar(235));
  for (int j = 1; j < ny - 1; ++j)
    for (int i = 1; i < nx - 1; ++i)
      if ((i + j) % 2 == 0) texture(cv::Rect(i * sq, j * sq, sq, sq)).setTo(25);

  // Texture pixel (u, v) -> board metres: the first inner corner sits at texture (2sq, 2sq).
  const double m_per_px = square_m / sq;
  const cv::Matx33d A(m_per_px, 0, (0.5 - 2.0 * sq) * m_per_px,  //
                      0, m_per_px, (0.5 - 2.0 * sq) * m_per_px,  //
                      0, 0, 1);
  cv::Matx33d R;
  cv::Rodrigues(pose.rvec, R);
  const cv::Matx33d Rt(R(0, 0), R(0, 1), pose.tvec[0], R(1, 0), R(1, 1), pose.tvec[1], R(2, 0),
                       R(2, 1), pose.tvec[2]);
  // Camera at kSuper x resolution: pixel centres map as x_s = s (x + 0.5) - 0.5.
  cv::Matx33d Ks(K.ptr<double>());
  Ks(0, 0) *= kSuper;
  Ks(1, 1) *= kSuper;
  Ks(0, 2) = kSuper * (Ks(0, 2) + 0.5) - 0.5;
  Ks(1, 2) = kSuper * (Ks(1, 2) + 0.5) - 0.5;
  const cv::Matx33d H = Ks * Rt * A;

  cv::Mat big;
  cv::warpPerspective(texture, big, cv::Mat(H), image_size * kSuper, cv::INTER_LINEAR,
                      cv::BORDER_CONSTANT, cv::Scalar(120));
  cv::Mat img;
  cv::resize(big, img, image_size, 0, 0, cv::INTER_AREA);
  if (blur_px > 0) cv::GaussianBlur(img, img, cv::Size(0, 0), blur_px);
  if (noise > 0) {
    cv::Mat n(img.size(), CV_32F);
    cv::RNG rng(seed);
    rng.fill(n, cv::RNG::NORMAL, 0.0, noise);
    cv::Mat f;
    img.convertTo(f, CV_32F);
    f += n;
    f.convertTo(img, CV_8U);
  }
  project(K, inner, square_m, pose, corners_px);
  return img;
}

BoardPose to_right_camera(const StereoRig& rig, const BoardPose& pose) {
  cv::Mat R_board;
  cv::Rodrigues(pose.rvec, R_board);
  const cv::Mat R = rig.R * R_board;
  const cv::Mat t = rig.R * cv::Mat(pose.tvec) + rig.T;
  BoardPose out;
  cv::Mat rv;
  cv::Rodrigues(R, rv);
  out.rvec = cv::Vec3d(rv.ptr<double>());
  out.tvec = cv::Vec3d(t.ptr<double>());
  return out;
}

std::vector<BoardPose> random_poses(const StereoRig& rig, cv::Size inner, double square_m, int n,
                                    double max_tilt_deg, unsigned seed) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double f = rig.K1.at<double>(0, 0);
  const double board_w = (inner.width - 1) * square_m, board_h = (inner.height - 1) * square_m;
  const double diag = std::hypot(board_w, board_h);
  const cv::Size s = rig.image_size;
  // Distances at which the board spans 30% .. 80% of the image width.
  const double z_near = f * board_w / (0.8 * s.width), z_far = f * board_w / (0.3 * s.width);
  std::vector<BoardPose> poses;
  const double margin = 12.0;
  for (int attempt = 0; attempt < 20000 && static_cast<int>(poses.size()) < n; ++attempt) {
    const double tilt = max_tilt_deg * kPi / 180.0;
    const cv::Vec3d angles(tilt * u(gen), tilt * u(gen), 0.5 * u(gen));
    cv::Mat R = cv::Mat::eye(3, 3, CV_64F);
    for (int axis = 0; axis < 3; ++axis) {
      cv::Vec3d r(0, 0, 0);
      r[axis] = angles[axis];
      cv::Mat Ra;
      cv::Rodrigues(r, Ra);
      R = Ra * R;
    }
    const double z = z_near + (z_far - z_near) * 0.5 * (u(gen) + 1.0);
    const double cx = 0.5 * u(gen) * s.width * z / f, cy = 0.5 * u(gen) * s.height * z / f;
    // Centre of the board at (cx, cy, z).
    const cv::Mat centre = (cv::Mat_<double>(3, 1) << board_w / 2, board_h / 2, 0);
    const cv::Mat t = (cv::Mat_<double>(3, 1) << cx, cy, z) - R * centre;
    BoardPose p;
    cv::Mat rv;
    cv::Rodrigues(R, rv);
    p.rvec = cv::Vec3d(rv.ptr<double>());
    p.tvec = cv::Vec3d(t.ptr<double>());
    if (R.at<double>(2, 2) < 0.3 || diag <= 0) continue;  // facing the camera
    bool inside = true;
    for (int cam = 0; cam < 2 && inside; ++cam) {
      std::vector<cv::Point2f> px;
      // Include the outer squares: the detector needs them in view.
      std::vector<cv::Point3f> outline = {
          {static_cast<float>(-square_m), static_cast<float>(-square_m), 0},
          {static_cast<float>(board_w + square_m), static_cast<float>(-square_m), 0},
          {static_cast<float>(board_w + square_m), static_cast<float>(board_h + square_m), 0},
          {static_cast<float>(-square_m), static_cast<float>(board_h + square_m), 0}};
      const BoardPose q = cam == 0 ? p : to_right_camera(rig, p);
      cv::projectPoints(outline, q.rvec, q.tvec, cam == 0 ? rig.K1 : rig.K2, cv::noArray(), px);
      for (const cv::Point2f& pt : px)
        inside = inside && pt.x > margin && pt.y > margin && pt.x < s.width - margin &&
                 pt.y < s.height - margin;
    }
    if (inside) poses.push_back(p);
  }
  return poses;
}

double mean_error_px(const std::vector<cv::Point2f>& a, const std::vector<cv::Point2f>& b) {
  double s = 0.0;
  for (size_t i = 0; i < a.size(); ++i) s += cv::norm(a[i] - b[i]);
  return a.empty() ? 0.0 : s / static_cast<double>(a.size());
}

}  // namespace svnav::test
