// Procedural, seamlessly tiling grey-level textures with mip-maps (private).
#pragma once

#include <opencv2/core.hpp>

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "svnav/sim/world.hpp"

namespace svnav::sim::detail {

/// Texel size of a surface at scale 1, metres. A texture tiles every kTextureSize texels
/// (2.048 m at scale 1), far beyond a block matcher's disparity search range.
inline constexpr double kTexelM = 0.002;
inline constexpr int kTextureLog2 = 10;
inline constexpr int kTextureSize = 1 << kTextureLog2;
inline constexpr int kMipLevels = 8;  ///< levels 0 (1024^2) .. 7 (8^2)

/// Raw access to one mip level (row r starts at data + (r << shift)).
struct TextureLevel {
  const uchar* data = nullptr;
  int shift = 0;    ///< log2 of the side length
  int mask = 0;     ///< side length - 1
  float scale = 1;  ///< level-0 texels to this level's texels: 2^-level
};

/// A square power-of-two CV_8U texture and its mip chain (each level half the previous, area
/// averaged, still tiling), all levels in one buffer (so a vectorised fetch can address any
/// level from one base pointer; 4 bytes of padding allow 32-bit reads at the last texel).
struct Texture {
  std::vector<uchar> storage;                 ///< every level, level 0 first
  std::array<int32_t, kMipLevels> offset{};   ///< start of each level in `storage`
  std::array<cv::Mat, kMipLevels> levels;     ///< headers over `storage`
  std::array<TextureLevel, kMipLevels> fast;  ///< the same for the inner loops

  Texture() = default;
  Texture(const Texture&) = delete;  // levels point into storage
  Texture& operator=(const Texture&) = delete;
};

/// Generates the texture of `kind` (deterministic for a seed). kPlain gives all zeros.
std::unique_ptr<Texture> make_texture(TextureKind kind, uint64_t seed);

/// Paint: large-scale gradients only (features of 0.25-1 m at scale 1: uneven coats and
/// light), no fine detail; same value range as the other textures (mean 128, std 50).
std::unique_ptr<Texture> make_paint_texture(uint64_t seed);

/// How a surface looks under SimCameraParams::real_materials: the measured material class it
/// belongs to, whether it is painted (the paint texture replaces its own) and, if not, the
/// relative contrast of its own texture. docs/simulation.md ("Real
/// materials") gives the measurements behind each factor.
struct RealLook {
  const char* material_class = "paint";  ///< paint, wood, fabric, carpet, cardboard, brick, porous
  bool paint = true;                     ///< render with make_paint_texture()
  double contrast = 0.0;                 ///< textured: half the grey-level spread of the
                                         ///< colour pair relative to its mean grey level (the
                                         ///< texture's std is 0.39 of that spread)
};

/// Colour spread of painted surfaces under real_materials: the paint texture mixes the surface's
/// mean colour times 1 -+ kPaintSpread (gradients of about +-1.6 % brightness, one std).
inline constexpr double kPaintSpread = 0.04;

/// The real look of `surface` (by Surface::material, else by its texture family).
RealLook real_look(const Surface& surface);

/// floor() for floats well inside the int range (std::floor is a library call without SSE4.1).
inline int fast_floor(float x) {
  const int i = static_cast<int>(x);
  return i - (x < static_cast<float>(i));
}

/// Bilinear sample of mip level `level` at texel coordinates (s, t) of level 0, wrapping.
inline int sample_bilinear(const Texture& tex, int level, float s, float t) {
  const TextureLevel& L = tex.fast[static_cast<std::size_t>(level)];
  const float x = s * L.scale - 0.5f, y = t * L.scale - 0.5f;
  const int ix = fast_floor(x), iy = fast_floor(y);
  const int wx = static_cast<int>((x - static_cast<float>(ix)) * 256.0f);
  const int wy = static_cast<int>((y - static_cast<float>(iy)) * 256.0f);
  const int x0 = ix & L.mask, x1 = (ix + 1) & L.mask;
  const uchar* r0 = L.data + ((iy & L.mask) << L.shift);
  const uchar* r1 = L.data + (((iy + 1) & L.mask) << L.shift);
  const int a = r0[x0] * 256 + (r0[x1] - r0[x0]) * wx;
  const int b = r1[x0] * 256 + (r1[x1] - r1[x0]) * wx;
  return (a * 256 + (b - a) * wy + (1 << 15)) >> 16;
}

}  // namespace svnav::sim::detail
