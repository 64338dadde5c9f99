#include "texture.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cassert>
#include <cmath>

#include "svnav/geometry.hpp"
#include "util.hpp"

namespace svnav::sim::detail {
namespace {

constexpr int N = kTextureSize;

/// Uniform random values on a cells_x x cells_y grid, interpolated (bicubic) to N x N; tiles
/// seamlessly because the grid is padded by wrapping before interpolation.
cv::Mat tileable_noise(int cells_x, int cells_y, cv::RNG& rng) {
  cv::Mat grid(cells_y, cells_x, CV_32F);
  rng.fill(grid, cv::RNG::UNIFORM, 0.0, 1.0);
  if (cells_x == N && cells_y == N) return grid;
  const int pad = 2;
  cv::Mat padded;
  cv::copyMakeBorder(grid, padded, pad, pad, pad, pad, cv::BORDER_WRAP);
  const int kx = N / cells_x, ky = N / cells_y;
  cv::Mat big;
  cv::resize(padded, big, cv::Size((cells_x + 2 * pad) * kx, (cells_y + 2 * pad) * ky), 0, 0,
             cv::INTER_CUBIC);
  return big(cv::Rect(pad * kx, pad * ky, N, N)).clone();
}

/// Fractal sum of tileable noise from min_cells to max_cells cells per side (doubling), each
/// octave `persistence` times the amplitude of the previous.
cv::Mat fbm(int min_cells, int max_cells, double persistence, cv::RNG& rng) {
  cv::Mat sum = cv::Mat::zeros(N, N, CV_32F);
  double amplitude = 1.0;
  for (int cells = min_cells; cells <= max_cells; cells *= 2) {
    sum += tileable_noise(cells, cells, rng) * amplitude;
    amplitude *= persistence;
  }
  return sum;
}

/// Gaussian blur that keeps the texture tiling.
cv::Mat blur_wrap(const cv::Mat& m, double sigma) {
  const int pad = static_cast<int>(std::ceil(3 * sigma)) + 1;
  cv::Mat padded, blurred;
  cv::copyMakeBorder(m, padded, pad, pad, pad, pad, cv::BORDER_WRAP);
  cv::GaussianBlur(padded, blurred, cv::Size(), sigma);
  return blurred(cv::Rect(pad, pad, m.cols, m.rows)).clone();
}

/// To 8 bits with mean 128 and standard deviation `sigma` grey levels.
cv::Mat normalise(const cv::Mat& f, double sigma) {
  cv::Scalar mean, stddev;
  cv::meanStdDev(f, mean, stddev);
  cv::Mat out;
  const double k = stddev[0] > 0 ? sigma / stddev[0] : 0.0;
  f.convertTo(out, CV_8U, k, 128.0 - k * mean[0]);
  return out;
}

/// Per-cell random value in [0, 1) for integer cell coordinates (bricks, tiles).
double cell_random(uint64_t seed, int i, int j) {
  const uint64_t h = mix64(seed ^ mix64((static_cast<uint64_t>(static_cast<uint32_t>(i)) << 32) |
                                        static_cast<uint32_t>(j)));
  return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0);
}

/// Zero mean, unit standard deviation (so components mix with explicit weights).
cv::Mat unit(const cv::Mat& m) {
  cv::Scalar mean, sd;
  cv::meanStdDev(m, mean, sd);
  return (m - mean[0]) / std::max(sd[0], 1e-9);
}

// Every texture carries detail at all scales from a few texels up, so a block matcher finds
// something in its window at any distance, and the periodic ones (brick, tiles, weave) vary
// enough from cell to cell that their period is not mistaken for a match. That is the ideal
// look, kinder than real rooms: under SimCameraParams::real_materials painted surfaces use the
// paint texture instead and the others are drawn at the contrast measured on real photographs
// (real_look() in surfaces.cpp).

cv::Mat noise_texture(cv::RNG& rng) {
  return normalise(fbm(8, N, 0.88, rng), 50.0);
}

cv::Mat speckle_texture(cv::RNG& rng) {
  const cv::Mat fibres = unit(blur_wrap(tileable_noise(N, N, rng), 0.7));
  const cv::Mat tufts = unit(fbm(64, 512, 0.8, rng));
  const cv::Mat mottle = unit(fbm(8, 64, 0.6, rng));
  return normalise(fibres + 0.7 * tufts + 0.35 * mottle, 52.0);
}

cv::Mat wood_texture(cv::RNG& rng) {
  // Grain lines run along the texture's t axis (vertical on walls and box sides): rings of a
  // warped sine across s, streaks stretched along t, and fine pores.
  const cv::Mat warp = fbm(4, 16, 0.5, rng);
  const cv::Mat streaks = unit(tileable_noise(256, 16, rng));
  const cv::Mat pores = unit(fbm(128, N, 0.85, rng));
  cv::Mat f(N, N, CV_32F);
  for (int y = 0; y < N; ++y) {
    const float* w = warp.ptr<float>(y);
    const float* s = streaks.ptr<float>(y);
    const float* p = pores.ptr<float>(y);
    float* o = f.ptr<float>(y);
    for (int x = 0; x < N; ++x) {
      const double ring = std::sin(2.0 * kPi * (x + 48.0 * w[x]) / 64.0);
      o[x] = static_cast<float>(0.8 * ring + 0.8 * s[x] + 0.9 * p[x]);
    }
  }
  return normalise(f, 46.0);
}

cv::Mat brick_texture(cv::RNG& rng, uint64_t seed) {
  // Running bond: bricks 128 x 32 texels (256 x 64 mm with joints at scale 1), 4-texel joints,
  // each brick its own shade, rough surfaces.
  const cv::Mat rough = unit(fbm(32, N, 0.85, rng));
  cv::Mat f(N, N, CV_32F);
  for (int y = 0; y < N; ++y) {
    const int row = y / 32, ly = y % 32;
    const int offset = (row & 1) ? 64 : 0;
    const float* g = rough.ptr<float>(y);
    float* o = f.ptr<float>(y);
    for (int x = 0; x < N; ++x) {
      const int xs = (x + offset) % N;
      const int col = xs / 128, lx = xs % 128;
      const bool joint = lx < 4 || ly < 4;
      const double base = joint ? 2.0 : 1.4 * (cell_random(seed, row, col) - 0.5);
      o[x] = static_cast<float>(base + (joint ? 0.4 : 1.0) * g[x]);
    }
  }
  return normalise(f, 50.0);
}

cv::Mat tiles_texture(cv::RNG& rng, uint64_t seed) {
  // Square tiles of 128 texels (256 mm at scale 1) with 3-texel grout; marbled, speckled
  // surfaces.
  const cv::Mat marble = unit(fbm(16, N, 0.85, rng));
  const cv::Mat veins = unit(fbm(4, 32, 0.6, rng));
  cv::Mat f(N, N, CV_32F);
  for (int y = 0; y < N; ++y) {
    const float* g = marble.ptr<float>(y);
    const float* v = veins.ptr<float>(y);
    float* o = f.ptr<float>(y);
    for (int x = 0; x < N; ++x) {
      const bool grout = (x % 128) < 3 || (y % 128) < 3;
      const double base = grout ? -2.2 : 0.8 * (cell_random(seed, y / 128, x / 128) - 0.5);
      o[x] = static_cast<float>(base + (grout ? 0.3 : 1.0) * g[x] + 0.4 * v[x]);
    }
  }
  return normalise(f, 46.0);
}

cv::Mat fabric_texture(cv::RNG& rng, uint64_t seed) {
  // Plain weave of 4-texel threads: over/under in a checker of thread crossings, each thread
  // with its own shade, plus fuzz and dye variation.
  const cv::Mat fuzz = unit(blur_wrap(tileable_noise(N, N, rng), 0.8));
  const cv::Mat dye = unit(fbm(16, 256, 0.8, rng));
  cv::Mat f(N, N, CV_32F);
  for (int y = 0; y < N; ++y) {
    const float* z = fuzz.ptr<float>(y);
    const float* m = dye.ptr<float>(y);
    float* o = f.ptr<float>(y);
    for (int x = 0; x < N; ++x) {
      const bool warp_over = (((x / 4) + (y / 4)) & 1) == 0;
      const int along = warp_over ? y % 4 : x % 4;  // position across the visible thread
      const double profile = std::sin(kPi * (along + 0.5) / 4.0);
      const double shade = warp_over ? cell_random(seed, 0, x / 4) : cell_random(seed, 1, y / 4);
      o[x] = static_cast<float>(2.0 * profile * (0.7 + 0.6 * shade) + 0.5 * z[x] + 0.8 * m[x]);
    }
  }
  return normalise(f, 50.0);
}

/// The texture with `base` as level 0 and its mip chain.
std::unique_ptr<Texture> with_mips(const cv::Mat& base) {
  auto tex = std::make_unique<Texture>();
  std::array<cv::Mat, kMipLevels> chain;
  chain[0] = base;
  std::size_t total = 0;
  for (int l = 0; l < kMipLevels; ++l) {
    const std::size_t i = static_cast<std::size_t>(l);
    if (l > 0)
      cv::resize(chain[i - 1], chain[i], cv::Size(chain[i - 1].cols / 2, chain[i - 1].rows / 2), 0,
                 0, cv::INTER_AREA);
    tex->offset[i] = static_cast<int32_t>(total);
    total += chain[i].total();
  }
  tex->storage.assign(total + 4, 0);
  for (int l = 0; l < kMipLevels; ++l) {
    const std::size_t i = static_cast<std::size_t>(l);
    cv::Mat& m = tex->levels[i];
    m = cv::Mat(chain[i].size(), CV_8U, tex->storage.data() + tex->offset[i]);
    chain[i].copyTo(m);
    TextureLevel& f = tex->fast[i];
    assert(m.isContinuous() && m.cols == m.rows && (m.cols & (m.cols - 1)) == 0);
    f.data = m.data;
    f.shift = kTextureLog2 - l;
    f.mask = m.cols - 1;
    f.scale = 1.0f / static_cast<float>(1 << l);
  }
  return tex;
}

}  // namespace

std::unique_ptr<Texture> make_texture(TextureKind kind, uint64_t seed) {
  cv::RNG rng(stream_seed(seed, 100 + static_cast<uint64_t>(kind)));
  const uint64_t cells = stream_seed(seed, 200 + static_cast<uint64_t>(kind));
  cv::Mat base;
  switch (kind) {
    case TextureKind::kPlain:
      base = cv::Mat::zeros(N, N, CV_8U);
      break;
    case TextureKind::kNoise:
      base = noise_texture(rng);
      break;
    case TextureKind::kSpeckle:
      base = speckle_texture(rng);
      break;
    case TextureKind::kWood:
      base = wood_texture(rng);
      break;
    case TextureKind::kBrick:
      base = brick_texture(rng, cells);
      break;
    case TextureKind::kTiles:
      base = tiles_texture(rng, cells);
      break;
    case TextureKind::kFabric:
      base = fabric_texture(rng, cells);
      break;
  }
  return with_mips(base);
}

std::unique_ptr<Texture> make_paint_texture(uint64_t seed) {
  cv::RNG rng(stream_seed(seed, 150));
  return with_mips(normalise(fbm(2, 8, 0.5, rng), 50.0));
}

}  // namespace svnav::sim::detail
