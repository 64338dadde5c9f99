// Stereo renderer of a simulated world with per-pixel ground truth.
//
// A z-buffer rasterizer for the 2.5D scene (planar faces, exact ray-cylinder intersection for
// round objects), deferred shading with mip-mapped procedural textures, Lambertian lighting,
// optional view-dependent gloss, sensor noise, lens distortion and rig misalignment. The ground
// truth (depth, disparity, object ids) is rendered in the *rectified* left camera of true_rig(),
// which equals the raw left camera when SimCameraParams::ideal().
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "svnav/geometry.hpp"
#include "svnav/sim/camera_model.hpp"
#include "svnav/sim/world.hpp"
#include "svnav/stereo_rig.hpp"

namespace svnav::sim {

/// What StereoRenderer::render produces. Buffers are reused between calls.
struct StereoRender {
  cv::Mat left_bgr;        ///< raw left image, CV_8UC3 (BGR)
  cv::Mat right_bgr;       ///< raw right image, CV_8UC3
  cv::Mat left_grey;       ///< left image, CV_8UC1 (cv::COLOR_BGR2GRAY of left_bgr)
  cv::Mat right_grey;      ///< right image, CV_8UC1
  cv::Mat depth_m;         ///< rectified left camera: depth Z along the optical axis, CV_32F,
                           ///< metres; +infinity where nothing is hit
  cv::Mat disparity_px16;  ///< rectified left: f * B / Z in 1/16 px, CV_16S;
                           ///< kInvalidDisparity16 where nothing is hit
  cv::Mat object_id;       ///< rectified left: index into objects() of what each pixel sees,
                           ///< CV_16U (0 = nothing)
  Pose2D T_world_robot;    ///< robot pose the pair was rendered at
  int64_t stamp_ns = 0;    ///< simulated time of the pair
};

/// Which parts of StereoRender to fill (everything by default).
struct RenderRequest {
  bool colour = true;        ///< left_bgr, right_bgr
  bool grey = true;          ///< left_grey, right_grey
  bool ground_truth = true;  ///< depth_m, disparity_px16, object_id
};

/// The measured material class a surface is drawn as under SimCameraParams::real_materials:
/// "paint" (painted and smooth surfaces: nearly uniform), "wood", "fabric", "carpet",
/// "cardboard", "brick" or "porous" (concrete, terracotta). Chosen by Surface::material, else by
/// the texture family. docs/simulation.md ("Real materials") lists the measurements.
std::string real_material_class(const Surface& surface);

/// Renders stereo pairs of one world. Textures are generated once at construction (about 0.1 s
/// per texture family used); render() allocates nothing after the first call. Not thread-safe;
/// render() itself runs on OpenCV's thread pool (cv::parallel_for_).
class StereoRenderer {
 public:
  /// `seed` selects the sensor noise sequence (a pair depends only on seed, pose, people and
  /// stamp). Throws Error when the world or the camera parameters are invalid.
  StereoRenderer(const World& world, const SimCameraParams& camera, uint64_t seed = 1);
  ~StereoRenderer();
  StereoRenderer(const StereoRenderer&) = delete;
  StereoRenderer& operator=(const StereoRenderer&) = delete;

  /// Renders the pair seen from robot pose `T_world_robot` with the people at `people` (one
  /// entry per World::people, or empty to leave them out) at time `stamp_ns` (seeds the noise).
  void render(const Pose2D& T_world_robot, const std::vector<PersonPose>& people, int64_t stamp_ns,
              StereoRender& out, const RenderRequest& request = {});

  /// The true calibration (see true_rig()).
  const StereoRig& rig() const;
  /// The camera parameters.
  const SimCameraParams& camera() const;
  /// The object table indexed by StereoRender::object_id (see world_objects()).
  const std::vector<ObjectInfo>& objects() const;
  /// Mask (CV_8U, 255 = yes) of pixels of `render` whose surface carries a texture (not
  /// TextureKind::kPlain; under real_materials not a "paint" class surface either): where a
  /// block matcher is expected to work.
  void textured_mask(const StereoRender& render, cv::Mat& mask) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace svnav::sim
