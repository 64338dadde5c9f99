// Contrast statistics of real surfaces, measured on photographs Debian's opencv-doc ships, and of
// the simulator's rendered materials: the standard deviation of 9x9 patches of the grey image,
// raw and after the x-Sobel prefilter the block matcher uses (3x3 Sobel, clamped to +-31).
// Shared by test_render_real_materials.cpp (assertions) and sim_texture_stats (the table in
// docs/simulation.md).
#pragma once

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "svnav/error.hpp"
#include "svnav/sim/sim.hpp"

namespace svnav::sim::test {

/// Median and spread of the 9x9-patch standard deviations of one image region.
struct PatchStats {
  int patches = 0;          ///< non-overlapping 9x9 patches in the region
  double sobel_median = 0;  ///< x-Sobel (clamped +-31) patch std, median over patches
  double sobel_p10 = 0;     ///< ... 10th percentile
  double sobel_p90 = 0;     ///< ... 90th percentile
  double raw_median = 0;    ///< grey-level patch std, median over patches
  double mean_grey = 0;     ///< mean grey level of the region
};

inline double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t i =
      static_cast<std::size_t>(std::lround(q * static_cast<double>(v.size() - 1)));
  return v[i];
}

/// Statistics of `region` of the grey (CV_8U) image: the prefilter runs on the whole image, so
/// the region's border pixels see their real neighbours; patches tile the region from its
/// top-left corner.
inline PatchStats patch_stats(const cv::Mat& grey, const cv::Rect& region) {
  constexpr int kPatch = 9, kCap = 31;
  cv::Mat sobel;
  cv::Sobel(grey, sobel, CV_32F, 1, 0, 3, 1.0, 0.0, cv::BORDER_REFLECT_101);
  sobel = cv::min(cv::max(sobel, -kCap), kCap);
  cv::Mat raw;
  grey.convertTo(raw, CV_32F);
  std::vector<double> s, r;
  for (int y = region.y; y + kPatch <= region.br().y; y += kPatch) {
    for (int x = region.x; x + kPatch <= region.br().x; x += kPatch) {
      const cv::Rect p(x, y, kPatch, kPatch);
      cv::Scalar m, sd;
      cv::meanStdDev(sobel(p), m, sd);
      s.push_back(sd[0]);
      cv::meanStdDev(raw(p), m, sd);
      r.push_back(sd[0]);
    }
  }
  PatchStats out;
  out.patches = static_cast<int>(s.size());
  out.sobel_median = percentile(s, 0.5);
  out.sobel_p10 = percentile(s, 0.1);
  out.sobel_p90 = percentile(s, 0.9);
  out.raw_median = percentile(r, 0.5);
  out.mean_grey = cv::mean(grey(region))[0];
  return out;
}

/// A region of a real photograph showing one kind of surface.
struct RealRegion {
  const char* material;  ///< class: "paint", "wood", "fabric", "carpet", "cardboard", "brick",
                         ///< "porous" (RealLook::material_class)
  const char* image;     ///< file in opencv-doc's examples/data
  cv::Rect rect;         ///< region, pixels of the image
  double mm_per_px;      ///< estimated size of a pixel on the surface (from an object of known
                         ///< size next to it, see docs/simulation.md)
  const char* what;      ///< what the region shows
};

/// The measured regions (chosen by looking at the images; each lies on one surface only).
inline const std::vector<RealRegion>& real_regions() {
  static const std::vector<RealRegion> regions{
      {"paint", "box_in_scene.png", {460, 20, 45, 200}, 2.0, "painted wall behind the chair"},
      {"paint", "left01.jpg", {150, 10, 55, 120}, 2.0, "office partition wall (webcam)"},
      {"paint", "left01.jpg", {560, 10, 70, 100}, 2.0, "office wall, top right (webcam)"},
      {"paint", "left01.jpg", {45, 10, 95, 90}, 2.0, "painted overhead cabinet (webcam)"},
      {"paint", "rubberwhale1.png", {397, 300, 28, 85}, 1.0, "painted yellow box face"},
      {"wood", "stuff.jpg", {420, 280, 200, 180}, 0.55, "laminate wood table top (webcam)"},
      {"wood", "stuff.jpg", {20, 380, 260, 90}, 0.55, "the same table, dim corner (webcam)"},
      {"fabric", "rubberwhale1.png", {20, 190, 150, 40}, 1.0, "striped cotton cloth"},
      {"fabric", "rubberwhale1.png", {420, 30, 120, 200}, 1.0, "orange knitted cloth"},
      {"fabric", "aloeL.jpg", {10, 10, 450, 400}, 0.57, "printed cloth backdrop (Aloe)"},
      {"carpet", "box_in_scene.png", {440, 350, 70, 34}, 1.0, "speckled upholstery / carpet"},
      {"cardboard", "rubberwhale1.png", {195, 325, 80, 60}, 1.0, "corrugated cardboard"},
      {"brick", "leuvenA.jpg", {60, 230, 55, 50}, 25.0, "brick wall, left house"},
      {"brick", "leuvenA.jpg", {390, 354, 66, 25}, 23.0, "brick garden wall"},
      {"porous", "aloeL.jpg", {760, 900, 200, 120}, 0.57, "terracotta flower pot (Aloe)"},
  };
  return regions;
}

/// Grey image of a real photograph; throws Error when it cannot be read.
inline cv::Mat real_grey(const std::string& dir, const std::string& image) {
  const cv::Mat bgr = cv::imread(dir + "/" + image, cv::IMREAD_COLOR);
  if (bgr.empty()) throw Error("cannot read " + dir + "/" + image + " (install opencv-doc)");
  cv::Mat grey;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  return grey;
}

/// Range of the real statistics of one material class.
struct RealRange {
  double sobel_min = 1e9, sobel_max = 0;  ///< lowest / highest region median (x-Sobel)
  double raw_min = 1e9, raw_max = 0;      ///< lowest / highest region median (raw)
  double mm_per_px = 0;                   ///< mean pixel size of the regions on the surface
  int regions = 0;
};

inline RealRange real_range(const std::string& dir, const std::string& material) {
  RealRange out;
  for (const RealRegion& r : real_regions()) {
    if (material != r.material) continue;
    const PatchStats s = patch_stats(real_grey(dir, r.image), r.rect);
    out.sobel_min = std::min(out.sobel_min, s.sobel_median);
    out.sobel_max = std::max(out.sobel_max, s.sobel_median);
    out.raw_min = std::min(out.raw_min, s.raw_median);
    out.raw_max = std::max(out.raw_max, s.raw_median);
    out.mm_per_px += r.mm_per_px;
    ++out.regions;
  }
  if (out.regions > 0) out.mm_per_px /= out.regions;
  return out;
}

/// A world whose only visible surface is a box face filling the view `distance_m` in front of
/// the cameras, lit nearly head-on (its surface: boxes[0].surface).
inline World material_world(double distance_m) {
  const double face_x = 1.10 + distance_m;  // cameras are 0.10 m ahead of the robot at x = 1
  const double half = 0.5 * 3.0 * distance_m + 0.5;
  return parse_world(
      "name: material\nroom:\n  polygon_m: [[0, -10], [20, -10], [20, 10], [0, 10]]\n"
      "  height_m: 3\n  wall: plain_grey\n  floor: plain_grey\n  ceiling: plain_white\n"
      "light_direction: [-1, 0, 0.3]\nboxes:\n  - {name: face, center_m: [" +
          std::to_string(face_x + 0.05) + ", 0], size_m: [0.1, " + std::to_string(2 * half) +
          ", 3]}\nstart: {x_m: 1.0, y_m: 0.0, yaw_deg: 0}\n",
      "material world");
}

/// Statistics of the rendered left grey image of `surface` seen with `camera` (its mount
/// raised to 1.5 m so the face fills the view) at `mm_per_px` on the surface: the face at the
/// distance that gives it, or, beyond 2 m, at 2 m with the texture scale shrunk to match (the
/// look depends on texels per pixel only). Central 320 x 240 pixels, pair at stamp 1000.
inline PatchStats rendered_stats(Surface surface, double mm_per_px, SimCameraParams camera,
                                 uint64_t seed = 1) {
  camera.height_m = 1.5;
  double distance_m = mm_per_px * 1e-3 * camera.focal_px;
  if (distance_m > 2.0) {
    surface.scale = std::max(0.25, surface.scale * 2.0 / distance_m);
    distance_m = 2.0;
  }
  World world = material_world(distance_m);
  world.boxes[0].surface = surface;
  StereoRenderer renderer(world, camera, seed);
  StereoRender r;
  RenderRequest req;
  req.ground_truth = false;
  renderer.render({1.0, 0.0, 0.0}, {}, 1000, r, req);
  return patch_stats(r.left_grey, cv::Rect(160, 120, 320, 240));
}

/// Every distinct surface of the shipped worlds and every built-in preset, by name.
inline std::vector<Surface> shipped_surfaces() {
  std::vector<Surface> out;
  auto add = [&out](const Surface& s) {
    for (const Surface& o : out)
      if (o.name == s.name) return;
    out.push_back(s);
  };
  for (const std::string& n : surface_preset_names()) add(surface_preset(n));
  for (const std::string& w : builtin_world_names()) {
    const World world = builtin_world(w);
    add(world.room.wall);
    for (const Surface& s : world.room.walls) add(s);
    add(world.room.floor);
    add(world.room.ceiling);
    for (const Box& b : world.boxes) add(b.surface);
    for (const Cylinder& c : world.cylinders) add(c.surface);
    for (const Ledge& l : world.ledges) add(l.surface);
    for (const Person& p : world.people) {
      add(p.shirt);
      add(p.trousers);
    }
  }
  return out;
}

}  // namespace svnav::sim::test
