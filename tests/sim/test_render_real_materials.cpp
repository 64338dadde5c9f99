// Real materials: every surface of the built-in presets and the shipped worlds, rendered by
// real_camera() at the pixel size of the real photographs of its class, has the 9x9-patch
// contrast measured on those photographs (opencv-doc images, real_texture_stats.hpp).
#include <catch2/catch.hpp>

#include "real_texture_stats.hpp"
#include "sim_test_util.hpp"

using namespace svnav;
using namespace svnav::sim;
using namespace svnav::sim::test;

namespace {

const std::string kData = SVNAV_OPENCV_DATA_DIR;

}  // namespace

TEST_CASE("real materials: every class has real measurements", "[render][real]") {
  for (const char* cls : {"paint", "wood", "fabric", "carpet", "cardboard", "brick", "porous"}) {
    const RealRange r = real_range(kData, cls);
    INFO(cls);
    CHECK(r.regions >= 1);
    CHECK(r.sobel_max >= r.sobel_min);
  }
  // Painted walls are much flatter than textiles and brick in real photographs.
  CHECK(real_range(kData, "paint").sobel_min < 0.5 * real_range(kData, "fabric").sobel_min);
}

TEST_CASE("real materials: rendered surfaces have the contrast of real photographs",
          "[render][real][slow]") {
  const SimCameraParams camera = real_camera(SimCameraParams{}, 1);
  for (const Surface& s : shipped_surfaces()) {
    const std::string cls = real_material_class(s);
    const RealRange real = real_range(kData, cls);
    REQUIRE(real.regions > 0);
    const PatchStats r = rendered_stats(s, real.mm_per_px, camera);
    INFO(s.name << " (" << cls << "): x-Sobel " << r.sobel_median << " raw " << r.raw_median
                << "; real x-Sobel " << real.sobel_min << ".." << real.sobel_max << ", raw "
                << real.raw_min << ".." << real.raw_max);
    if (cls == "paint") {
      // Plain: no more contrast than the real painted walls (mostly the sensor's own noise).
      CHECK(r.sobel_median <= real.sobel_max);
      CHECK(r.raw_median <= real.raw_max);
    } else {
      CHECK(r.sobel_median >= 0.7 * real.sobel_min);
      CHECK(r.sobel_median <= 1.3 * real.sobel_max);
      CHECK(r.raw_median >= 0.6 * real.raw_min);
      CHECK(r.raw_median <= 1.4 * real.raw_max);
    }
  }
}

TEST_CASE("real materials: plain surfaces stay below the real-wall level for every rig",
          "[render][real]") {
  const RealRange wall = real_range(kData, "paint");
  for (uint64_t rig = 2; rig <= 4; ++rig) {
    const SimCameraParams camera = real_camera(SimCameraParams{}, rig);
    for (const char* name : {"plain_white", "plain_blue"}) {
      const PatchStats r = rendered_stats(surface_preset(name), wall.mm_per_px, camera);
      INFO("rig " << rig << " " << name << ": " << r.sobel_median);
      CHECK(r.sobel_median <= wall.sobel_max);
      // ... and the noise is there: a real camera never shows a perfectly flat wall.
      CHECK(r.sobel_median >= 2.0);
    }
  }
}

TEST_CASE("real materials: painted surfaces lose their texture, textured ones keep it",
          "[render][real]") {
  // The ideal look of plaster is the fractal noise; under real_materials it is paint.
  SimCameraParams ideal;
  ideal.noise_sigma = 0.0;
  SimCameraParams real = ideal;
  real.real_materials = true;
  const Surface plaster = surface_preset("plaster"), wood = surface_preset("wood");
  CHECK(rendered_stats(plaster, 1.8, ideal).sobel_median > 10.0);
  CHECK(rendered_stats(plaster, 1.8, real).sobel_median < 1.0);
  CHECK(rendered_stats(wood, 0.55, real).sobel_median > 2.0);
  // Textured mask: painted walls are not "textured" under real_materials.
  const World w = test::square_room(6.0);  // brick walls, carpet floor, plaster-free
  StereoRenderer renderer(w, real, 1);
  StereoRender r;
  renderer.render({1.0, 1.0, 0.5}, {}, 0, r);
  cv::Mat textured;
  renderer.textured_mask(r, textured);
  CHECK(cv::countNonZero(textured) > 0.5 * static_cast<double>(textured.total()));
  World painted = w;
  painted.room.wall = surface_preset("plaster");
  painted.room.floor = surface_preset("plain_grey");
  StereoRenderer plain_renderer(painted, real, 1);
  plain_renderer.render({1.0, 1.0, 0.5}, {}, 0, r);
  plain_renderer.textured_mask(r, textured);
  CHECK(cv::countNonZero(textured) == 0);
}

TEST_CASE("real materials: user surfaces keep their preset's class through base", "[render]") {
  const World w = parse_world(
      "name: t\nsurfaces:\n  desk: {base: wood, color: [150, 110, 70]}\n"
      "  wall2: {texture: plain, color: [200, 30, 30]}\n  rough: {texture: noise}\n"
      "room:\n  polygon_m: [[0, 0], [4, 0], [4, 4], [0, 4]]\n  walls: [desk, wall2, rough, "
      "plaster]\nstart: {x_m: 1, y_m: 1}\n",
      "t");
  CHECK(w.room.walls[0].material == "wood");
  CHECK(real_material_class(w.room.walls[0]) == "wood");
  CHECK(real_material_class(w.room.walls[1]) == "paint");
  CHECK(real_material_class(w.room.walls[2]) == "porous");
  CHECK(real_material_class(w.room.walls[3]) == "paint");
}
