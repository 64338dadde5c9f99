// Preview of a point cloud drawn with OpenCV: an orthographic top view and a perspective view,
// both z-buffered, side by side. Hand-written because PCL's and Open3D's viewers need a display
// (VTK / OpenGL); a PNG lets a user look at a reconstruction over ssh.
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <vector>

#include "publish_file.hpp"
#include "svnav/error.hpp"
#include "svnav/reconstruction.hpp"

namespace svnav {
namespace {

void check(bool ok, const char* field, const char* rule, double value) {
  if (!ok) {
    std::ostringstream msg;
    msg << "CloudRenderParams." << field << " must be " << rule << ", got " << value;
    throw Error(msg.str());
  }
}

// Splats a point into image + depth buffer (smaller depth wins).
void splat(cv::Mat& image, cv::Mat& depth, int u, int v, float d, const cv::Vec3b& bgr, int r) {
  for (int y = std::max(0, v - r); y <= std::min(image.rows - 1, v + r); ++y) {
    float* dz = depth.ptr<float>(y);
    cv::Vec3b* px = image.ptr<cv::Vec3b>(y);
    for (int x = std::max(0, u - r); x <= std::min(image.cols - 1, u + r); ++x) {
      if (d < dz[x]) {
        dz[x] = d;
        px[x] = bgr;
      }
    }
  }
}

void label(cv::Mat& view, const std::string& text) {
  cv::putText(view, text, {8, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(230, 230, 230), 1,
              cv::LINE_AA);
}

cv::Mat top_view(const ColouredCloud& cloud, const std::vector<Pose2D>& trajectory,
                 const CloudRenderParams& p) {
  cv::Mat view(p.view_height_px, p.view_width_px, CV_8UC3, cv::Scalar(p.background));
  Eigen::Vector2f lo(std::numeric_limits<float>::max(), std::numeric_limits<float>::max());
  Eigen::Vector2f hi = -lo;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (cloud.xyz_m[i].z() > p.top_view_max_height_m) continue;
    lo = lo.cwiseMin(cloud.xyz_m[i].head<2>());
    hi = hi.cwiseMax(cloud.xyz_m[i].head<2>());
  }
  for (const Pose2D& pose : trajectory) {
    const Eigen::Vector2f q(static_cast<float>(pose.x_m), static_cast<float>(pose.y_m));
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  if (!(lo.x() <= hi.x())) {
    label(view, "top view: no points");
    return view;
  }
  const float margin = 0.2f;
  lo.array() -= margin;
  hi.array() += margin;
  const float scale =
      std::min(p.view_width_px / (hi.x() - lo.x()), (p.view_height_px - 30) / (hi.y() - lo.y()));
  auto to_px = [&](float x, float y) {
    return cv::Point(static_cast<int>(std::lround((x - lo.x()) * scale)),
                     static_cast<int>(std::lround(p.view_height_px - (y - lo.y()) * scale)));
  };
  // 1 m grid.
  for (float gx = std::ceil(lo.x()); gx <= hi.x(); gx += 1.0f) {
    cv::line(view, to_px(gx, lo.y()), to_px(gx, hi.y()), cv::Scalar(70, 70, 70), 1);
  }
  for (float gy = std::ceil(lo.y()); gy <= hi.y(); gy += 1.0f) {
    cv::line(view, to_px(lo.x(), gy), to_px(hi.x(), gy), cv::Scalar(70, 70, 70), 1);
  }
  cv::Mat depth(view.size(), CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()));
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f& q = cloud.xyz_m[i];
    if (q.z() > p.top_view_max_height_m) continue;
    const cv::Point px = to_px(q.x(), q.y());
    splat(view, depth, px.x, px.y, -q.z(), cloud.bgr[i], p.point_radius_px);  // highest on top
  }
  for (std::size_t i = 1; i < trajectory.size(); ++i) {
    cv::line(
        view,
        to_px(static_cast<float>(trajectory[i - 1].x_m), static_cast<float>(trajectory[i - 1].y_m)),
        to_px(static_cast<float>(trajectory[i].x_m), static_cast<float>(trajectory[i].y_m)),
        cv::Scalar(40, 40, 230), 2, cv::LINE_AA);
  }
  if (!trajectory.empty()) {
    cv::circle(view,
               to_px(static_cast<float>(trajectory[0].x_m), static_cast<float>(trajectory[0].y_m)),
               4, cv::Scalar(40, 200, 40), cv::FILLED, cv::LINE_AA);
  }
  label(view, "top view (grid 1 m, x right, y up)");
  return view;
}

cv::Mat perspective_view(const ColouredCloud& cloud, const CloudRenderParams& p) {
  cv::Mat view(p.view_height_px, p.view_width_px, CV_8UC3, cv::Scalar(p.background));
  if (cloud.empty()) {
    label(view, "perspective view: no points");
    return view;
  }
  // Centre and radius from robust bounds (2nd..98th percentile per axis).
  Eigen::Vector3f lo, hi;
  std::vector<float> axis(cloud.size());
  for (int a = 0; a < 3; ++a) {
    for (std::size_t i = 0; i < cloud.size(); ++i) axis[i] = cloud.xyz_m[i][a];
    const std::size_t k_lo = cloud.size() / 50, k_hi = cloud.size() - 1 - cloud.size() / 50;
    std::nth_element(axis.begin(), axis.begin() + static_cast<std::ptrdiff_t>(k_lo), axis.end());
    lo[a] = axis[k_lo];
    std::nth_element(axis.begin(), axis.begin() + static_cast<std::ptrdiff_t>(k_hi), axis.end());
    hi[a] = axis[k_hi];
  }
  const Eigen::Vector3f centre = 0.5f * (lo + hi);
  const float radius = std::max(0.25f, 0.5f * (hi - lo).norm());
  const float el = static_cast<float>(p.perspective_elevation_deg * kPi / 180.0);
  const float az = static_cast<float>(p.perspective_azimuth_deg * kPi / 180.0);
  const float f = static_cast<float>(0.5 * p.view_width_px /
                                     std::tan(0.5 * p.perspective_fov_deg * kPi / 180.0));
  const float fov_half = std::atan(0.5f * std::min(p.view_width_px, p.view_height_px) / f);
  const float distance = radius / std::sin(fov_half);
  // View direction (from the eye towards the centre) and the camera axes.
  const Eigen::Vector3f forward(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az),
                                -std::sin(el));
  const Eigen::Vector3f eye = centre - distance * forward;
  const Eigen::Vector3f right = forward.cross(Eigen::Vector3f::UnitZ()).normalized();
  const Eigen::Vector3f down = forward.cross(right);
  cv::Mat depth(view.size(), CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()));
  const float cx = 0.5f * p.view_width_px, cy = 0.5f * p.view_height_px;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f d = cloud.xyz_m[i] - eye;
    const float z = d.dot(forward);
    if (z < 0.05f) continue;
    const int u = static_cast<int>(std::lround(cx + f * d.dot(right) / z));
    const int v = static_cast<int>(std::lround(cy + f * d.dot(down) / z));
    if (u < 0 || v < 0 || u >= view.cols || v >= view.rows) continue;
    splat(view, depth, u, v, z, cloud.bgr[i], p.point_radius_px);
  }
  std::ostringstream text;
  text << "perspective view, " << cloud.size() << " points";
  label(view, text.str());
  return view;
}

}  // namespace

void CloudRenderParams::validate() const {
  check(view_width_px >= 64 && view_width_px <= 4096, "view_width_px", "in 64..4096",
        view_width_px);
  check(view_height_px >= 64 && view_height_px <= 4096, "view_height_px", "in 64..4096",
        view_height_px);
  check(top_view_max_height_m > 0.0, "top_view_max_height_m", "> 0 m", top_view_max_height_m);
  check(perspective_elevation_deg >= -89.0 && perspective_elevation_deg <= 89.0,
        "perspective_elevation_deg", "in [-89, 89] deg", perspective_elevation_deg);
  check(std::isfinite(perspective_azimuth_deg), "perspective_azimuth_deg", "finite",
        perspective_azimuth_deg);
  check(perspective_fov_deg > 10.0 && perspective_fov_deg < 150.0, "perspective_fov_deg",
        "in (10, 150) deg", perspective_fov_deg);
  check(point_radius_px >= 0 && point_radius_px <= 5, "point_radius_px", "in 0..5",
        point_radius_px);
}

cv::Mat render_cloud_views(const ColouredCloud& cloud, const std::vector<Pose2D>& trajectory,
                           const CloudRenderParams& params) {
  params.validate();
  require(cloud.bgr.size() == cloud.xyz_m.size(),
          "ColouredCloud: bgr must have one entry per point");
  cv::Mat out;
  cv::hconcat(top_view(cloud, trajectory, params), perspective_view(cloud, params), out);
  cv::line(out, {params.view_width_px, 0}, {params.view_width_px, out.rows - 1},
           cv::Scalar(120, 120, 120), 1);
  return out;
}

void save_cloud_png(const ColouredCloud& cloud, const std::vector<Pose2D>& trajectory,
                    const std::string& path, const CloudRenderParams& params) {
  const cv::Mat image = render_cloud_views(cloud, trajectory, params);
  publish_file(path, [&](const std::string& tmp) {
    // imwrite picks the encoder by extension; the temporary name ends in ".tmp".
    std::vector<uint8_t> png;
    if (!cv::imencode(".png", image, png)) return false;
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    if (!f) return false;
    const bool ok = std::fwrite(png.data(), 1, png.size(), f) == png.size();
    return std::fclose(f) == 0 && ok;
  });
}

}  // namespace svnav
