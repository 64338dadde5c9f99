// Built-in surfaces (presets) a world file can name.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "svnav/error.hpp"
#include "svnav/sim/world.hpp"
#include "texture.hpp"
#include "util.hpp"

namespace svnav::sim {
namespace {

struct Preset {
  const char* name;
  TextureKind texture;
  std::array<uint8_t, 3> color;
  std::array<uint8_t, 3> color2;
  double scale;
  double gloss;
  detail::RealLook real;  // under SimCameraParams::real_materials
};

// Real looks (docs/simulation.md, "Real materials"): painted and smooth surfaces get the paint
// texture (faint large-scale gradients) with a colour spread of a few per cent; textured ones
// keep their pattern with the contrast scaled so that the 9x9-patch x-Sobel standard deviation
// of a face 1 m from real_camera() falls in the range measured on real photographs of that
// material class (sim_texture_stats).
constexpr detail::RealLook kPaint{"paint", true, 0.0};
constexpr detail::RealLook real(const char* cls, double contrast) {
  return {cls, false, contrast};
}

// Colours are RGB. Scales were chosen so each surface shows detail at the 20-40 cm obstacle band
// (about 0.5 mm per pixel) and at room distances (a few mm per pixel).
constexpr std::array<Preset, 20> kPresets{{
    {"brick", TextureKind::kBrick, {120, 58, 42}, {196, 112, 80}, 1.0, 0.0, real("brick", 0.55)},
    {"cardboard",
     TextureKind::kNoise,
     {138, 104, 62},
     {206, 166, 112},
     1.0,
     0.0,
     real("cardboard", 0.40)},
    {"carpet",
     TextureKind::kSpeckle,
     {62, 66, 84},
     {150, 154, 172},
     1.0,
     0.0,
     real("carpet", 0.30)},
    {"ceiling", TextureKind::kNoise, {196, 196, 190}, {244, 244, 238}, 3.0, 0.0, kPaint},
    {"concrete",
     TextureKind::kNoise,
     {100, 100, 98},
     {176, 176, 170},
     1.0,
     0.0,
     real("porous", 0.23)},
    {"dark", TextureKind::kNoise, {18, 18, 22}, {62, 62, 70}, 1.0, 0.0, kPaint},
    {"fabric", TextureKind::kFabric, {52, 62, 104}, {118, 128, 180}, 1.0, 0.0, real("fabric", 0.5)},
    {"glossy_tiles",
     TextureKind::kTiles,
     {150, 150, 146},
     {216, 214, 206},
     1.0,
     0.4,
     real("paint", 0.084)},
    {"metal", TextureKind::kNoise, {112, 118, 124}, {178, 184, 190}, 1.0, 0.5, kPaint},
    {"plain_blue", TextureKind::kPlain, {96, 128, 176}, {96, 128, 176}, 1.0, 0.0, kPaint},
    {"plain_grey", TextureKind::kPlain, {150, 150, 150}, {150, 150, 150}, 1.0, 0.0, kPaint},
    {"plain_white", TextureKind::kPlain, {232, 232, 226}, {232, 232, 226}, 1.0, 0.0, kPaint},
    {"plaster", TextureKind::kNoise, {176, 168, 156}, {236, 230, 218}, 1.0, 0.0, kPaint},
    {"plastic", TextureKind::kSpeckle, {46, 52, 60}, {120, 128, 140}, 0.5, 0.2, kPaint},
    {"shirt", TextureKind::kFabric, {140, 36, 36}, {214, 86, 72}, 1.0, 0.0, real("fabric", 0.5)},
    {"skin", TextureKind::kNoise, {164, 116, 92}, {222, 172, 142}, 0.5, 0.0, kPaint},
    {"tiles",
     TextureKind::kTiles,
     {160, 160, 156},
     {226, 224, 216},
     1.0,
     0.0,
     real("paint", 0.084)},
    {"trousers", TextureKind::kFabric, {28, 34, 58}, {78, 88, 130}, 1.0, 0.0, real("fabric", 0.5)},
    {"wallpaper",
     TextureKind::kSpeckle,
     {170, 156, 120},
     {228, 214, 176},
     1.0,
     0.0,
     real("paint", 0.044)},
    {"wood", TextureKind::kWood, {112, 70, 38}, {196, 146, 94}, 1.0, 0.0, real("wood", 0.1)},
}};

}  // namespace

const char* texture_kind_name(TextureKind kind) {
  switch (kind) {
    case TextureKind::kPlain:
      return "plain";
    case TextureKind::kNoise:
      return "noise";
    case TextureKind::kSpeckle:
      return "speckle";
    case TextureKind::kWood:
      return "wood";
    case TextureKind::kBrick:
      return "brick";
    case TextureKind::kTiles:
      return "tiles";
    case TextureKind::kFabric:
      return "fabric";
  }
  return "?";
}

Surface surface_preset(const std::string& name) {
  for (const Preset& p : kPresets) {
    if (name == p.name) {
      Surface s;
      s.name = p.name;
      s.texture = p.texture;
      s.color_rgb = cv::Vec3b(p.color[0], p.color[1], p.color[2]);
      s.color2_rgb = cv::Vec3b(p.color2[0], p.color2[1], p.color2[2]);
      s.scale = p.scale;
      s.gloss = p.gloss;
      s.material = p.name;
      return s;
    }
  }
  std::string known;
  for (const std::string& n : surface_preset_names()) known += (known.empty() ? "" : ", ") + n;
  throw Error("unknown surface '" + name + "' (built-in surfaces: " + known + ")");
}

std::vector<std::string> surface_preset_names() {
  std::vector<std::string> names;
  for (const Preset& p : kPresets) names.emplace_back(p.name);
  std::sort(names.begin(), names.end());
  return names;
}

detail::RealLook detail::real_look(const Surface& surface) {
  for (const Preset& p : kPresets)
    if (surface.material == p.name) return p.real;
  // A surface defined from a texture family alone: the preset of that family.
  switch (surface.texture) {
    case TextureKind::kPlain:
      return kPaint;
    case TextureKind::kNoise:
      return real_look(surface_preset("concrete"));
    case TextureKind::kSpeckle:
      return real_look(surface_preset("carpet"));
    case TextureKind::kWood:
      return real_look(surface_preset("wood"));
    case TextureKind::kBrick:
      return real_look(surface_preset("brick"));
    case TextureKind::kTiles:
      return real_look(surface_preset("tiles"));
    case TextureKind::kFabric:
      return real_look(surface_preset("fabric"));
  }
  return kPaint;
}

void Surface::validate(const std::string& where) const {
  require(std::isfinite(scale) && scale >= 0.25 && scale <= 8.0,
          where + ".scale must be in 0.25..8, got " + detail::fmt(scale));
  require(std::isfinite(gloss) && gloss >= 0.0 && gloss <= 1.0,
          where + ".gloss must be in 0..1, got " + detail::fmt(gloss));
}

}  // namespace svnav::sim
