// Stereo renderer. The scene is 2.5D, so a small purpose-built rasterizer beats a general 3D
// engine on this machine (no GPU): one geometry pass per camera fills an inverse-depth buffer
// and a primitive index (floor/ceiling analytically, convex planar faces by scan conversion,
// cylinders by exact per-pixel ray intersection), then one deferred shading pass evaluates the
// texture once per pixel. Both passes run in row stripes on OpenCV's thread pool.
#include "svnav/sim/renderer.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
#include <immintrin.h>
#endif

#include "lens.hpp"
#include "scene.hpp"
#include "sensor.hpp"
#include "svnav/error.hpp"
#include "svnav/triangulation.hpp"
#include "texture.hpp"
#include "util.hpp"

namespace svnav::sim {
namespace {

using detail::kMipLevels;
using detail::Texture;
using Vec3 = Eigen::Vector3d;

constexpr double kNearM = 0.005;  // near clipping distance of faces
constexpr int kStripeRows = 16;
constexpr int kNoisePad = 256;  // the noise field is this much larger than the image

/// A pinhole view: intrinsics and pose, plus the world ray of pixel (u, v) with camera z = 1:
/// d = D0 + u * Du + v * Dv (so the ray parameter is the camera depth Z).
struct View {
  int w = 0, h = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  Eigen::Matrix3d R_wc = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d R_cw = Eigen::Matrix3d::Identity();
  Vec3 C = Vec3::Zero();
  Vec3 D0, Du, Dv;

  void set(double fx_, double fy_, double cx_, double cy_, int w_, int h_,
           const Eigen::Isometry3d& T_world_cam) {
    fx = fx_;
    fy = fy_;
    cx = cx_;
    cy = cy_;
    w = w_;
    h = h_;
    R_wc = T_world_cam.linear();
    R_cw = R_wc.transpose();
    C = T_world_cam.translation();
    Du = R_wc.col(0) / fx;
    Dv = R_wc.col(1) / fy;
    D0 = R_wc.col(2) - cx * Du - cy * Dv;
  }
};

/// Appearance shared by all primitives with the same Surface.
struct SurfaceDef {
  const Texture* tex = nullptr;  // nullptr: plain
  bool textured = false;         // carries texture a matcher can use (not plain or paint)
  Vec3 c1_bgr{0, 0, 0}, c2_bgr{0, 0, 0};
  double gloss = 0.0;
  double texel_m = detail::kTexelM;
};

enum class PrimType : uint8_t { kNone, kPlane, kCylinderSide };

/// A primitive whose pixels the shading pass colours: a plane (floor, ceiling, ledge bottom,
/// face, cylinder cap) or a cylinder side.
struct PrimDef {
  PrimType type = PrimType::kNone;
  int surface = 0;
  int object_id = 0;
  // Planes: unit normal towards viewers, a point on the plane, texture axes (texels per metre).
  Vec3 n{0, 0, 1};
  Vec3 p0{0, 0, 0};
  Vec3 s_axis{0, 0, 0}, t_axis{0, 0, 0};
  double s0 = 0, t0 = 0;
  double brightness = 1.0;
  std::array<std::vector<uint8_t>, 2> lut;  // per camera (left, right): BGR for texture 0..255
  // Cylinder sides: axis, radius (taken from the cylinder entry at render time).
  int cylinder = -1;
};

/// A convex planar face of the static scene (wall, box face, ledge step).
struct FaceDef {
  std::array<Vec3, 4> v;
  int prim = 0;
};

/// A vertical cylinder: static (world cylinders) or a person's body part.
struct CylDef {
  Eigen::Vector2d c{0, 0};
  double r = 0.1, z0 = 0, z1 = 1;
  int side_prim = 0, top_prim = 0, bottom_prim = 0;
  int person = -1, part = 0;  // people: which person and body part
};

/// Per-render, per-view coefficients of one primitive.
struct PrimView {
  PrimType type = PrimType::kNone;
  const Texture* tex = nullptr;
  const uint8_t* lut = nullptr;
  float sk = 0, sa = 0, sb = 0, sc = 0, tk = 0, ta = 0, tb = 0, tc = 0;
  float mip_k = 0;  // planes: footprint^2 = Z^3 * mip_k; cylinders: footprint = Z * mip_k
  float gloss = 0;
  // cylinders
  float ccx = 0, ccy = 0, r = 0, inv_texel = 0, s0 = 0, t0 = 0;
  float c1[3] = {0, 0, 0}, c2[3] = {0, 0, 0};
  float nx = 0, ny = 0, nz = 0;  // plane normal (gloss)
};

/// Projected face for one view.
struct FaceView {
  int n = 0;
  std::array<cv::Point2d, 8> p;
  double A = 0, B = 0, Cc = 0;  // inverse depth = A u + B v + Cc
  int y0 = 0, y1 = -1;
  int prim = 0;
};

struct CylView {
  int u0 = 0, u1 = -1, y0 = 0, y1 = -1;
  double cx = 0, cy = 0, r = 0, z0 = 0, z1 = 0;
  int side = 0, top = 0, bottom = 0;
};

/// Geometry and shading buffers of one view.
struct ViewBuffers {
  cv::Mat inv_z;  // CV_32F
  cv::Mat prim;   // CV_16U
  void create(int w, int h) {
    inv_z.create(h, w, CV_32F);
    prim.create(h, w, CV_16U);
  }
};

/// Raw camera with lens distortion: rendered on an undistorted canvas, then remapped.
struct Distortion {
  bool on = false;
  int canvas_w = 0, canvas_h = 0;
  double canvas_cx = 0, canvas_cy = 0;
  cv::Mat map1, map2;  // fixed-point remap maps raw pixel -> canvas
};

/// The sensor and optics of one raw camera (SimSensorParams, MJPG): applied to its finished
/// image. Scratch buffers live here so a render allocates nothing after the first.
struct SensorStage {
  bool on = false;     // any effect below
  bool pixel = false;  // gain, vignetting or noise
  bool noise = false;  // read or shot noise
  double defocus_sigma_px = 0.0;
  int jpeg_quality = 0;
  double read_noise = 0.0, shot_noise = 0.0;
  cv::Mat gain_map;         // CV_32FC3, image size: gain * (1 - vignetting * rho^2) per channel
  cv::Mat blurred;          // scratch: the defocused image
  std::vector<uchar> jpeg;  // scratch: the compressed image
};

/// Mip level for a pixel footprint of `footprint` level-0 texels: ceil(log2(footprint)), so the
/// chosen level is never sampled more sparsely than one texel per pixel (no aliasing, which
/// would differ between the two views).
inline int mip_level(float footprint) {
  uint32_t bits;
  std::memcpy(&bits, &footprint, sizeof bits);
  int e = static_cast<int>((bits >> 23) & 255u) - 127;
  if (bits & 0x7FFFFFu) ++e;
  return std::clamp(e, 0, kMipLevels - 1);
}

/// The same from the squared footprint, without a square root: the smallest L with
/// footprint2 <= 4^L.
inline int mip_level_squared(float footprint2) {
  uint32_t bits;
  std::memcpy(&bits, &footprint2, sizeof bits);
  int e = static_cast<int>((bits >> 23) & 255u) - 127;
  if (bits & 0x7FFFFFu) ++e;
  return std::clamp((e + 1) >> 1, 0, kMipLevels - 1);
}

inline float pow16(float x) {
  x *= x;
  x *= x;
  x *= x;
  return x * x;
}

/// View-dependent highlight (Blinn-Phong, exponent 16) of the lamp on a glossy surface with unit
/// normal (nx, ny, nz) at world point p seen along the ray d from the camera: gloss * (n.h)^16.
inline float highlight(float gloss, float px, float py, float pz, float nx, float ny, float nz,
                       float dx, float dy, float dz, const float lamp[3]) {
  const float lx = lamp[0] - px, ly = lamp[1] - py, lz = lamp[2] - pz;
  const float il = 1.0f / std::sqrt(lx * lx + ly * ly + lz * lz);
  const float iv = 1.0f / std::sqrt(dx * dx + dy * dy + dz * dz);
  const float hx = lx * il - dx * iv, hy = ly * il - dy * iv, hz = lz * il - dz * iv;
  const float nh = (nx * hx + ny * hy + nz * hz) / std::sqrt(hx * hx + hy * hy + hz * hz);
  return nh > 0.0f ? gloss * pow16(nh) : 0.0f;
}

#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
#define SVNAV_SIM_HAVE_AVX2 1
/// plane_texture_run for CPUs with AVX2 (chosen at run time): eight pixels at a time, the four
/// texels of each fetched with two gathers (one 32-bit read covers two neighbours in a row).
/// Returns the first pixel it did not do (the caller finishes the run).
__attribute__((target("avx2"))) int plane_texture_run_avx2(const PrimView& q, const float* iz,
                                                           int x0, int x1, float fy, uint8_t* lum) {
  const detail::Texture& tex = *q.tex;
  const int* base = reinterpret_cast<const int*>(tex.storage.data());
  const float sbase = q.sb * fy + q.sc, tbase = q.tb * fy + q.tc;
  const __m256 one = _mm256_set1_ps(1.0f), half = _mm256_set1_ps(0.5f),
               k256f = _mm256_set1_ps(256.0f);
  const __m256 sa = _mm256_set1_ps(q.sa), ta = _mm256_set1_ps(q.ta);
  const __m256 sb = _mm256_set1_ps(sbase), tb = _mm256_set1_ps(tbase);
  const __m256 sk = _mm256_set1_ps(q.sk), tk = _mm256_set1_ps(q.tk), mk = _mm256_set1_ps(q.mip_k);
  const __m256i i1 = _mm256_set1_epi32(1), i127 = _mm256_set1_epi32(127),
                zero = _mm256_setzero_si256(), byte = _mm256_set1_epi32(0xFF);
  const __m256i mantissa = _mm256_set1_epi32(0x7FFFFF), lmax = _mm256_set1_epi32(kMipLevels - 1);
  const __m256i log2n = _mm256_set1_epi32(detail::kTextureLog2);
  static_assert(kMipLevels == 8, "one permute register holds the level offsets");
  const __m256i offsets = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(tex.offset.data()));
  const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  int x = x0;
  for (; x + 8 <= x1; x += 8) {
    const __m256 vx = _mm256_cvtepi32_ps(_mm256_add_epi32(_mm256_set1_epi32(x), lane));
    const __m256 Z = _mm256_div_ps(one, _mm256_loadu_ps(iz + x));
    const __m256 s = _mm256_add_ps(sk, _mm256_mul_ps(Z, _mm256_add_ps(_mm256_mul_ps(sa, vx), sb)));
    const __m256 t = _mm256_add_ps(tk, _mm256_mul_ps(Z, _mm256_add_ps(_mm256_mul_ps(ta, vx), tb)));
    const __m256i bits =
        _mm256_castps_si256(_mm256_mul_ps(_mm256_mul_ps(_mm256_mul_ps(Z, Z), Z), mk));
    __m256i e = _mm256_sub_epi32(_mm256_srli_epi32(bits, 23), i127);
    e = _mm256_add_epi32(
        e, _mm256_add_epi32(_mm256_cmpeq_epi32(_mm256_and_si256(bits, mantissa), zero), i1));
    const __m256i lv = _mm256_min_epi32(
        _mm256_max_epi32(_mm256_srai_epi32(_mm256_add_epi32(e, i1), 1), zero), lmax);
    const __m256 scale = _mm256_castsi256_ps(_mm256_slli_epi32(_mm256_sub_epi32(i127, lv), 23));
    const __m256i shift = _mm256_sub_epi32(log2n, lv);
    const __m256i mask = _mm256_sub_epi32(_mm256_sllv_epi32(i1, shift), i1);
    const __m256 xs = _mm256_sub_ps(_mm256_mul_ps(s, scale), half);
    const __m256 ys = _mm256_sub_ps(_mm256_mul_ps(t, scale), half);
    const __m256 fx0 = _mm256_floor_ps(xs), fy0 = _mm256_floor_ps(ys);
    const __m256i ix = _mm256_cvttps_epi32(fx0), iy = _mm256_cvttps_epi32(fy0);
    const __m256i wx = _mm256_cvttps_epi32(_mm256_mul_ps(_mm256_sub_ps(xs, fx0), k256f));
    const __m256i wy = _mm256_cvttps_epi32(_mm256_mul_ps(_mm256_sub_ps(ys, fy0), k256f));
    const __m256i xa = _mm256_and_si256(ix, mask);
    const __m256i level_base = _mm256_permutevar8x32_epi32(offsets, lv);
    const __m256i row0 =
        _mm256_add_epi32(level_base, _mm256_sllv_epi32(_mm256_and_si256(iy, mask), shift));
    const __m256i row1 = _mm256_add_epi32(
        level_base, _mm256_sllv_epi32(_mm256_and_si256(_mm256_add_epi32(iy, i1), mask), shift));
    const __m256i g0 = _mm256_i32gather_epi32(base, _mm256_add_epi32(row0, xa), 1);
    const __m256i g1 = _mm256_i32gather_epi32(base, _mm256_add_epi32(row1, xa), 1);
    const __m256i A = _mm256_and_si256(g0, byte), C = _mm256_and_si256(g1, byte);
    __m256i B = _mm256_and_si256(_mm256_srli_epi32(g0, 8), byte);
    __m256i D = _mm256_and_si256(_mm256_srli_epi32(g1, 8), byte);
    const __m256i wraps = _mm256_cmpeq_epi32(xa, mask);  // right neighbour is texel 0
    if (!_mm256_testz_si256(wraps, wraps)) {
      const __m256i b0 = _mm256_i32gather_epi32(base, row0, 1);
      const __m256i b1 = _mm256_i32gather_epi32(base, row1, 1);
      B = _mm256_blendv_epi8(B, _mm256_and_si256(b0, byte), wraps);
      D = _mm256_blendv_epi8(D, _mm256_and_si256(b1, byte), wraps);
    }
    // The same integer blend as sample_bilinear.
    const __m256i top =
        _mm256_add_epi32(_mm256_slli_epi32(A, 8), _mm256_mullo_epi32(_mm256_sub_epi32(B, A), wx));
    const __m256i bot =
        _mm256_add_epi32(_mm256_slli_epi32(C, 8), _mm256_mullo_epi32(_mm256_sub_epi32(D, C), wx));
    const __m256i v = _mm256_srai_epi32(
        _mm256_add_epi32(_mm256_add_epi32(_mm256_slli_epi32(top, 8),
                                          _mm256_mullo_epi32(_mm256_sub_epi32(bot, top), wy)),
                         _mm256_set1_epi32(1 << 15)),
        16);
    const __m128i p16 = _mm_packs_epi32(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
    _mm_storel_epi64(reinterpret_cast<__m128i*>(lum + x), _mm_packus_epi16(p16, p16));
  }
  return x;
}
#endif

/// Texture values (0..255) of a run of pixels [x0, x1) of row y that all show the same textured
/// plane: the hot loop of the renderer. Four pixels at a time with SSE2 (coordinates, mip
/// levels, bilinear weights), the texel fetches one by one.
inline void plane_texture_run(const PrimView& q, const float* iz, int x0, int x1, float fy,
                              uint8_t* lum, bool avx2) {
  const detail::Texture& tex = *q.tex;
  const float sbase = q.sb * fy + q.sc, tbase = q.tb * fy + q.tc;
  int x = x0;
#if defined(SVNAV_SIM_HAVE_AVX2)
  if (avx2) x = plane_texture_run_avx2(q, iz, x0, x1, fy, lum);
#else
  (void)avx2;
#endif
#if defined(__SSE2__)
  const __m128 one = _mm_set1_ps(1.0f), half = _mm_set1_ps(0.5f), k256 = _mm_set1_ps(256.0f);
  const __m128 sa = _mm_set1_ps(q.sa), ta = _mm_set1_ps(q.ta);
  const __m128 sb = _mm_set1_ps(sbase), tb = _mm_set1_ps(tbase);
  const __m128 sk = _mm_set1_ps(q.sk), tk = _mm_set1_ps(q.tk), mk = _mm_set1_ps(q.mip_k);
  const __m128i i1 = _mm_set1_epi32(1), i127 = _mm_set1_epi32(127), zero = _mm_setzero_si128();
  const __m128i mantissa = _mm_set1_epi32(0x7FFFFF), lmax = _mm_set1_epi32(kMipLevels - 1);
  const __m128i size_exp = _mm_set1_epi32(127 + detail::kTextureLog2);
  auto floor_ps = [](__m128 v) {
    const __m128i i = _mm_cvttps_epi32(v);
    return _mm_add_epi32(i, _mm_castps_si128(_mm_cmplt_ps(v, _mm_cvtepi32_ps(i))));
  };
  alignas(16) int32_t L[4], X0[4], X1[4], R0[4], R1[4];
  for (; x + 4 <= x1; x += 4) {
    const __m128 vx = _mm_add_ps(_mm_set1_ps(static_cast<float>(x)), _mm_setr_ps(0, 1, 2, 3));
    const __m128 Z = _mm_div_ps(one, _mm_loadu_ps(iz + x));
    const __m128 s = _mm_add_ps(sk, _mm_mul_ps(Z, _mm_add_ps(_mm_mul_ps(sa, vx), sb)));
    const __m128 t = _mm_add_ps(tk, _mm_mul_ps(Z, _mm_add_ps(_mm_mul_ps(ta, vx), tb)));
    // Mip level: the smallest L with footprint^2 <= 4^L (see mip_level_squared).
    const __m128i bits = _mm_castps_si128(_mm_mul_ps(_mm_mul_ps(_mm_mul_ps(Z, Z), Z), mk));
    __m128i e = _mm_sub_epi32(_mm_srli_epi32(bits, 23), i127);
    e = _mm_add_epi32(e, _mm_add_epi32(_mm_cmpeq_epi32(_mm_and_si128(bits, mantissa), zero), i1));
    __m128i lv = _mm_srai_epi32(_mm_add_epi32(e, i1), 1);
    lv = _mm_and_si128(lv, _mm_cmpgt_epi32(lv, _mm_set1_epi32(-1)));
    const __m128i over = _mm_cmpgt_epi32(lv, lmax);
    lv = _mm_or_si128(_mm_andnot_si128(over, lv), _mm_and_si128(over, lmax));
    // 2^-L and the level's side 2^(10-L) from exponent bits.
    const __m128 scale = _mm_castsi128_ps(_mm_slli_epi32(_mm_sub_epi32(i127, lv), 23));
    const __m128 side = _mm_castsi128_ps(_mm_slli_epi32(_mm_sub_epi32(size_exp, lv), 23));
    const __m128i mask = _mm_sub_epi32(_mm_cvttps_epi32(side), i1);
    const __m128 xs = _mm_sub_ps(_mm_mul_ps(s, scale), half);
    const __m128 ys = _mm_sub_ps(_mm_mul_ps(t, scale), half);
    const __m128i ix = floor_ps(xs), iy = floor_ps(ys);
    const __m128i wx = _mm_cvttps_epi32(_mm_mul_ps(_mm_sub_ps(xs, _mm_cvtepi32_ps(ix)), k256));
    const __m128i wy = _mm_cvttps_epi32(_mm_mul_ps(_mm_sub_ps(ys, _mm_cvtepi32_ps(iy)), k256));
    const __m128i y0 = _mm_and_si128(iy, mask), y1 = _mm_and_si128(_mm_add_epi32(iy, i1), mask);
    _mm_store_si128(reinterpret_cast<__m128i*>(L), lv);
    _mm_store_si128(reinterpret_cast<__m128i*>(X0), _mm_and_si128(ix, mask));
    _mm_store_si128(reinterpret_cast<__m128i*>(X1), _mm_and_si128(_mm_add_epi32(ix, i1), mask));
    _mm_store_si128(reinterpret_cast<__m128i*>(R0),
                    _mm_cvttps_epi32(_mm_mul_ps(_mm_cvtepi32_ps(y0), side)));
    _mm_store_si128(reinterpret_cast<__m128i*>(R1),
                    _mm_cvttps_epi32(_mm_mul_ps(_mm_cvtepi32_ps(y1), side)));
    // Fetch the four texels of each pixel, blend in SIMD (8-bit weights, as sample_bilinear).
    alignas(16) int32_t A[4], B[4], C[4], D[4];
    for (int k = 0; k < 4; ++k) {
      const uchar* d = tex.fast[static_cast<std::size_t>(L[k])].data;
      const uchar* r0 = d + R0[k];
      const uchar* r1 = d + R1[k];
      A[k] = r0[X0[k]];
      B[k] = r0[X1[k]];
      C[k] = r1[X0[k]];
      D[k] = r1[X1[k]];
    }
    // Along x: A * 256 + (B - A) * wx as a multiply-add of 16-bit pairs (A, B - A) . (256, wx).
    const __m128i k256 = _mm_set1_epi32(256);
    const __m128i va = _mm_load_si128(reinterpret_cast<const __m128i*>(A));
    const __m128i vb = _mm_load_si128(reinterpret_cast<const __m128i*>(B));
    const __m128i vc = _mm_load_si128(reinterpret_cast<const __m128i*>(C));
    const __m128i vd = _mm_load_si128(reinterpret_cast<const __m128i*>(D));
    const __m128i wx16 = _mm_or_si128(k256, _mm_slli_epi32(wx, 16));  // (256, wx) pairs
    const __m128i top =
        _mm_madd_epi16(_mm_or_si128(va, _mm_slli_epi32(_mm_sub_epi32(vb, va), 16)), wx16);
    const __m128i bot =
        _mm_madd_epi16(_mm_or_si128(vc, _mm_slli_epi32(_mm_sub_epi32(vd, vc), 16)), wx16);
    // result = (top * 256 + (bot - top) * wy + 2^15) >> 16, in 32 bits: top, bot < 2^16.
    const __m128i diff = _mm_sub_epi32(bot, top);
    // (bot - top) * wy: |diff| < 2^16, wy < 2^8: product < 2^24; SSE2 has no 32-bit mullo,
    // so multiply as floats (exact below 2^24).
    const __m128i prod = _mm_cvttps_epi32(_mm_mul_ps(_mm_cvtepi32_ps(diff), _mm_cvtepi32_ps(wy)));
    const __m128i sum =
        _mm_add_epi32(_mm_add_epi32(_mm_slli_epi32(top, 8), prod), _mm_set1_epi32(1 << 15));
    const __m128i v = _mm_srai_epi32(sum, 16);
    const __m128i packed = _mm_packus_epi16(_mm_packs_epi32(v, v), _mm_setzero_si128());
    const int32_t four = _mm_cvtsi128_si32(packed);
    std::memcpy(lum + x, &four, 4);
  }
#endif
  for (; x < x1; ++x) {
    const float fx = static_cast<float>(x);
    const float Z = 1.0f / iz[x];
    const float s = q.sk + Z * (q.sa * fx + sbase);
    const float t = q.tk + Z * (q.ta * fx + tbase);
    lum[x] = static_cast<uint8_t>(
        detail::sample_bilinear(tex, mip_level_squared(Z * Z * Z * q.mip_k), s, t));
  }
}

}  // namespace

struct StereoRenderer::Impl {
  detail::Scene scene;
  SimCameraParams cam;
  StereoRig rig;
  uint64_t seed;
  std::vector<ObjectInfo> objects;
  std::vector<bool> object_textured;
  bool avx2 = false;  // the CPU has AVX2: use the vectorised texture fetch

  // Textures by TextureKind value, and the paint texture of real_materials.
  static constexpr int kPaintKey = 100;
  std::map<int, std::unique_ptr<Texture>> textures;
  std::vector<SurfaceDef> surfaces;
  std::vector<PrimDef> prims;
  std::vector<FaceDef> faces;
  std::vector<CylDef> cyls;
  int floor_prim = 1, ceiling_prim = 2, first_ledge_prim = 3;

  Eigen::Isometry3d T_robot_left, T_left_right, T_left_rect;
  Vec3 light;  // unit, world: direction of the diffuse light
  Vec3 lamp;   // world: position of the lamp glossy surfaces reflect
  // Sensor noise: a Gaussian field larger than the image, split into its positive and negative
  // parts (saturating adds are SIMD-fast); each camera of each pair reads it at its own random
  // offset, so left and right noise are independent.
  cv::Mat noise_plus, noise_minus;
  // Unit Gaussian field (CV_32FC3, larger than the image) scaled per pixel by the sensor's
  // signal-dependent noise; read at a random offset per camera and pair, like the above.
  cv::Mat unit_noise;
  SensorStage sensors[2];
  std::vector<int> jpeg_params;

  Distortion dist[2];
  View views[3];  // left, right, ground truth (rectified left)
  ViewBuffers buffers[3];
  cv::Mat canvas[2];
  std::vector<PrimView> prim_views[3];
  std::vector<FaceView> face_views[3];
  std::vector<CylView> cyl_views[3];
  std::vector<detail::Solid> people_parts;  // per-render scratch (reused)

  Impl(const World& world, const SimCameraParams& camera, uint64_t seed_)
      : scene(world), cam(camera), rig(true_rig(camera)), seed(seed_) {
    objects = world_objects(scene.world());
#if defined(SVNAV_SIM_HAVE_AVX2)
    avx2 = __builtin_cpu_supports("avx2");
#endif
    build_surfaces_and_prims();
    T_robot_left = left_camera_mount(cam);
    T_left_right = right_in_left(cam);
    Eigen::Matrix3d R1;
    cv::cv2eigen(rig.R1, R1);
    T_left_rect = Eigen::Isometry3d::Identity();
    T_left_rect.linear() = R1.transpose();
    light = scene.world().light_direction.normalized();
    if (scene.world().lamp_m) {
      lamp = *scene.world().lamp_m;
    } else {
      const geom::Bounds b = geom::bounds(scene.world().room.polygon_m);
      lamp = Vec3(0.5 * (b.x0 + b.x1), 0.5 * (b.y0 + b.y1), scene.world().room.height_m - 0.1);
    }
    if (cam.noise_sigma > 0.0) {
      cv::RNG rng(detail::stream_seed(seed, 7));
      cv::Mat field(cam.height_px + kNoisePad, cam.width_px + kNoisePad, CV_32FC3);
      rng.fill(field, cv::RNG::NORMAL, 0.0, cam.noise_sigma);
      field.convertTo(noise_plus, CV_8UC3);  // saturates the negative part to 0
      cv::Mat negated = -field;
      negated.convertTo(noise_minus, CV_8UC3);
    }
    const std::array<double, 5>* d[2] = {&cam.distortion_left, &cam.distortion_right};
    for (int i = 0; i < 2; ++i) setup_distortion(*d[i], dist[i]);
    setup_sensor(cam.sensor_left, sensors[0]);
    setup_sensor(cam.sensor_right, sensors[1]);
    if (sensors[0].noise || sensors[1].noise) {
      cv::RNG rng(detail::stream_seed(seed, 8));
      unit_noise.create(cam.height_px + kNoisePad, cam.width_px + kNoisePad, CV_32FC3);
      rng.fill(unit_noise, cv::RNG::NORMAL, 0.0, 1.0);
    }
    jpeg_params = {cv::IMWRITE_JPEG_QUALITY, cam.jpeg_quality};
  }

  void setup_sensor(SimSensorParams p, SensorStage& s) const {
    if (cam.auto_exposure) {
      // Exposure time and analogue gain bring the scene to the brightness of lighting 1; above
      // unit gain the amplifier scales the sensor's noise (in grey levels) with the signal.
      const double g = std::clamp(1.0 / scene.world().lighting, 0.25, 4.0);
      const double analogue = std::max(1.0, g);
      p.gain *= g;
      p.read_noise *= analogue;
      p.shot_noise *= analogue;
    }
    s.noise = p.read_noise > 0.0 || p.shot_noise > 0.0;
    s.pixel = s.noise || p.gain != 1.0 || p.vignetting > 0.0;
    s.jpeg_quality = cam.jpeg_quality;
    s.defocus_sigma_px = p.defocus_sigma_px;
    if (s.defocus_sigma_px > 0.0) s.blurred.create(cam.height_px, cam.width_px, CV_8UC3);
    s.on = s.pixel || s.defocus_sigma_px > 0.0 || s.jpeg_quality > 0;
    if (!s.pixel) return;
    const int w = cam.width_px, h = cam.height_px;
    const double cx = (w - 1) * 0.5, cy = (h - 1) * 0.5;
    const double r2_corner = cx * cx + cy * cy;
    s.read_noise = p.read_noise;
    s.shot_noise = p.shot_noise;
    s.gain_map.create(h, w, CV_32FC3);
    for (int y = 0; y < h; ++y) {
      auto* g = s.gain_map.ptr<cv::Vec3f>(y);
      for (int x = 0; x < w; ++x) {
        const double rho2 = ((x - cx) * (x - cx) + (y - cy) * (y - cy)) / r2_corner;
        const float v = static_cast<float>(p.gain * (1.0 - p.vignetting * rho2));
        g[x] = cv::Vec3f(v, v, v);
      }
    }
  }

  /// Gain, vignetting and noise of camera `c` on image row `y`: `out` from `in` (may be the
  /// same row).
  void sensor_pixels(int c, const uchar* in, uchar* out, int64_t stamp_ns, int y) const {
    const SensorStage& s = sensors[c];
    const float* noise = nullptr;
    if (s.noise) {
      const uint64_t h = detail::stream_seed(seed ^ static_cast<uint64_t>(stamp_ns),
                                             static_cast<uint64_t>(30 + c));
      const int ox = static_cast<int>(h % kNoisePad), oy = static_cast<int>((h >> 20) % kNoisePad);
      noise = unit_noise.ptr<float>(oy + y) + 3 * ox;
    }
    detail::sensor_row(in, s.gain_map.ptr<float>(y), noise,
                       static_cast<float>(s.read_noise * s.read_noise),
                       static_cast<float>(s.shot_noise), 3 * cam.width_px, out);
  }

  /// Applies the sensor stages to the finished raw images (`targets`, camera c at index c):
  /// defocus, gain, vignetting and noise in row stripes on the thread pool, then MJPG per
  /// camera.
  void run_sensors(cv::Mat* targets[2], int64_t stamp_ns) {
    const int h = cam.height_px;
    const int stripes = (h + kStripeRows - 1) / kStripeRows;
    const bool blur = (sensors[0].on && sensors[0].defocus_sigma_px > 0.0) ||
                      (sensors[1].on && sensors[1].defocus_sigma_px > 0.0);
    auto each = [&](auto&& body) {
      cv::parallel_for_(cv::Range(0, 2 * stripes), [&](const cv::Range& range) {
        for (int task = range.start; task < range.end; ++task) {
          const int c = task / stripes;
          if (!sensors[c].on) continue;
          const int r0 = (task % stripes) * kStripeRows;
          body(c, r0, std::min(h, r0 + kStripeRows));
        }
      });
    };
    // Defocus first, into scratch: the filter reads rows of the neighbouring stripes.
    if (blur) {
      each([&](int c, int r0, int r1) {
        SensorStage& s = sensors[c];
        if (s.defocus_sigma_px <= 0.0) return;
        // A row range of the whole image: OpenCV's filters read the rows around it.
        cv::Mat dst = s.blurred.rowRange(r0, r1);
        cv::GaussianBlur(targets[c]->rowRange(r0, r1), dst, cv::Size(), s.defocus_sigma_px,
                         s.defocus_sigma_px, cv::BORDER_REPLICATE);
      });
    }
    each([&](int c, int r0, int r1) {
      const SensorStage& s = sensors[c];
      const bool blurred = s.defocus_sigma_px > 0.0;
      for (int y = r0; y < r1; ++y) {
        const uchar* in = blurred ? s.blurred.ptr<uchar>(y) : targets[c]->ptr<uchar>(y);
        uchar* out = targets[c]->ptr<uchar>(y);
        if (s.pixel)
          sensor_pixels(c, in, out, stamp_ns, y);
        else if (blurred)
          std::memcpy(out, in, static_cast<std::size_t>(3 * cam.width_px));
      }
    });
    if (cam.jpeg_quality > 0) {
      cv::parallel_for_(cv::Range(0, 2), [&](const cv::Range& range) {
        for (int c = range.start; c < range.end; ++c) {
          // libjpeg keeps its own working memory per call; the output buffers are reused.
          cv::imencode(".jpg", *targets[c], sensors[c].jpeg, jpeg_params);
          cv::imdecode(sensors[c].jpeg, cv::IMREAD_COLOR, targets[c]);
        }
      });
    }
  }

  const Texture* texture(int key) {
    auto& t = textures[key];
    if (!t) {
      t = key == kPaintKey ? detail::make_paint_texture(seed)
                           : detail::make_texture(static_cast<TextureKind>(key), seed);
    }
    return t.get();
  }

  int add_surface(const Surface& s) {
    SurfaceDef d;
    d.c1_bgr = Vec3(s.color_rgb[2], s.color_rgb[1], s.color_rgb[0]);
    d.c2_bgr = Vec3(s.color2_rgb[2], s.color2_rgb[1], s.color2_rgb[0]);
    if (s.texture == TextureKind::kPlain) d.c2_bgr = d.c1_bgr;
    if (cam.real_materials) {
      const detail::RealLook look = detail::real_look(s);
      const Vec3 mean = 0.5 * (d.c1_bgr + d.c2_bgr);
      if (look.paint) {
        d.tex = texture(kPaintKey);
        d.c1_bgr = mean * (1.0 - detail::kPaintSpread);
        d.c2_bgr = mean * (1.0 + detail::kPaintSpread);
      } else {
        // The material's albedo variation is relative (contrast * mean grey level, whatever the
        // surface's own colours); the colours keep their hue difference where they have one.
        d.tex = texture(static_cast<int>(s.texture));
        d.textured = true;
        auto grey = [](const Vec3& bgr) {
          return 0.114 * bgr[0] + 0.587 * bgr[1] + 0.299 * bgr[2];
        };
        const Vec3 diff = d.c2_bgr - d.c1_bgr;
        const double g = grey(diff);
        const Vec3 dir =
            std::abs(g) >= 1.0 ? Vec3(diff / std::abs(g)) : Vec3(mean / std::max(1.0, grey(mean)));
        const Vec3 half = dir * (look.contrast * grey(mean));
        d.c1_bgr = (mean - half).cwiseMax(0.0);
        d.c2_bgr = (mean + half).cwiseMin(255.0);
      }
    } else if (s.texture != TextureKind::kPlain) {
      d.tex = texture(static_cast<int>(s.texture));
      d.textured = true;
    }
    d.gloss = s.gloss;
    d.texel_m = detail::kTexelM * s.scale;
    surfaces.push_back(d);
    return static_cast<int>(surfaces.size()) - 1;
  }

  /// Random texture offset so that faces sharing a texture show different parts of it.
  double offset(uint64_t k) const {
    return static_cast<double>(detail::mix64(detail::stream_seed(seed, 1000 + k)) % 1024);
  }

  int add_plane(int surface, int object_id, const Vec3& n, const Vec3& p0, const Vec3& s_dir,
                const Vec3& t_dir) {
    PrimDef p;
    p.type = PrimType::kPlane;
    p.surface = surface;
    p.object_id = object_id;
    p.n = n.normalized();
    p.p0 = p0;
    const double k = 1.0 / surfaces[static_cast<std::size_t>(surface)].texel_m;
    p.s_axis = s_dir.normalized() * k;
    p.t_axis = t_dir.normalized() * k;
    p.s0 = offset(prims.size() * 2);
    p.t0 = offset(prims.size() * 2 + 1);
    p.brightness = brightness(p.n);
    prims.push_back(p);
    return static_cast<int>(prims.size()) - 1;
  }

  double brightness(const Vec3& n) const {
    const World& w = scene.world();
    const Vec3 l = w.light_direction.normalized();
    return w.lighting * (w.ambient + (1.0 - w.ambient) * std::max(0.0, n.dot(l)));
  }

  void add_quad(int prim, const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
    FaceDef f;
    f.v = {a, b, c, d};
    f.prim = prim;
    faces.push_back(f);
  }

  /// A vertical face over the 2D edge a->b between heights z0 and z1, visible from the side
  /// `normal` points to.
  void add_vertical_face(int surface, int object_id, const Eigen::Vector2d& a,
                         const Eigen::Vector2d& b, double z0, double z1,
                         const Eigen::Vector2d& normal) {
    const Vec3 n(normal.x(), normal.y(), 0.0);
    const Vec3 s_dir(b.x() - a.x(), b.y() - a.y(), 0.0);
    const int prim =
        add_plane(surface, object_id, n, Vec3(a.x(), a.y(), z0), s_dir, Vec3(0, 0, -1));
    add_quad(prim, Vec3(a.x(), a.y(), z0), Vec3(b.x(), b.y(), z0), Vec3(b.x(), b.y(), z1),
             Vec3(a.x(), a.y(), z1));
  }

  int add_cylinder(const Surface& s, int object_id, const Eigen::Vector2d& c, double r, double z0,
                   double z1, int person, int part) {
    const int surface = add_surface(s);
    CylDef cyl;
    cyl.c = c;
    cyl.r = r;
    cyl.z0 = z0;
    cyl.z1 = z1;
    cyl.person = person;
    cyl.part = part;
    PrimDef side;
    side.type = PrimType::kCylinderSide;
    side.surface = surface;
    side.object_id = object_id;
    side.cylinder = static_cast<int>(cyls.size());
    side.s0 = offset(prims.size() * 2);
    side.t0 = offset(prims.size() * 2 + 1);
    prims.push_back(side);
    cyl.side_prim = static_cast<int>(prims.size()) - 1;
    // Caps: their plane points are updated at render time for moving people.
    cyl.top_prim = add_plane(surface, object_id, Vec3(0, 0, 1), Vec3(c.x(), c.y(), z1),
                             Vec3(1, 0, 0), Vec3(0, 1, 0));
    cyl.bottom_prim = add_plane(surface, object_id, Vec3(0, 0, -1), Vec3(c.x(), c.y(), z0),
                                Vec3(1, 0, 0), Vec3(0, 1, 0));
    cyls.push_back(cyl);
    return static_cast<int>(cyls.size()) - 1;
  }

  void build_surfaces_and_prims() {
    const World& w = scene.world();
    const detail::ObjectIds& ids = scene.ids();
    prims.resize(1);  // 0: nothing
    const double h = w.room.height_m;
    floor_prim = add_plane(add_surface(w.room.floor), ids.floor, Vec3(0, 0, 1), Vec3::Zero(),
                           Vec3(1, 0, 0), Vec3(0, 1, 0));
    ceiling_prim = add_plane(add_surface(w.room.ceiling), ids.ceiling, Vec3(0, 0, -1),
                             Vec3(0, 0, h), Vec3(1, 0, 0), Vec3(0, -1, 0));
    first_ledge_prim = static_cast<int>(prims.size());
    std::vector<int> ledge_surfaces;
    for (std::size_t i = 0; i < w.ledges.size(); ++i) {
      const int s = add_surface(w.ledges[i].surface);
      ledge_surfaces.push_back(s);
      add_plane(s, ids.first_ledge + static_cast<int>(i), Vec3(0, 0, 1),
                Vec3(0, 0, -w.ledges[i].drop_m), Vec3(1, 0, 0), Vec3(0, 1, 0));
    }
    // Room walls face the inside of the room.
    const geom::Polygon& room = w.room.polygon_m;
    const double orient = geom::signed_area(room) > 0 ? 1.0 : -1.0;
    for (std::size_t i = 0; i < room.size(); ++i) {
      const Eigen::Vector2d a = room[i], b = room[(i + 1) % room.size()];
      const Eigen::Vector2d e = (b - a).normalized();
      const Eigen::Vector2d inward = orient * Eigen::Vector2d(-e.y(), e.x());
      const Surface& s = w.room.walls.empty() ? w.room.wall : w.room.walls[i];
      add_vertical_face(add_surface(s), ids.first_wall + static_cast<int>(i), a, b,
                        scene.min_floor_z(), h, inward);
    }
    // Ledge step faces face into the ledge (seen across the drop from the upper floor).
    for (std::size_t i = 0; i < w.ledges.size(); ++i) {
      const geom::Polygon& poly = w.ledges[i].polygon_m;
      const double o = geom::signed_area(poly) > 0 ? 1.0 : -1.0;
      for (std::size_t k = 0; k < poly.size(); ++k) {
        const Eigen::Vector2d a = poly[k], b = poly[(k + 1) % poly.size()];
        const Eigen::Vector2d e = (b - a).normalized();
        add_vertical_face(ledge_surfaces[i], ids.first_ledge + static_cast<int>(i), a, b,
                          -w.ledges[i].drop_m, 0.0, o * Eigen::Vector2d(-e.y(), e.x()));
      }
    }
    for (std::size_t i = 0; i < w.boxes.size(); ++i) {
      const Box& b = w.boxes[i];
      const int s = add_surface(b.surface);
      const int id = ids.first_box + static_cast<int>(i);
      const geom::Polygon r =
          geom::oriented_rect(b.center_m, b.yaw_rad, 0.5 * b.size_m.x(), 0.5 * b.size_m.y());
      const double z0 = b.z_min_m, z1 = b.z_min_m + b.size_m.z();
      for (int k = 0; k < 4; ++k) {
        const Eigen::Vector2d a = r[static_cast<std::size_t>(k)];
        const Eigen::Vector2d c = r[static_cast<std::size_t>((k + 1) % 4)];
        const Eigen::Vector2d e = (c - a).normalized();
        add_vertical_face(s, id, a, c, z0, z1, Eigen::Vector2d(e.y(), -e.x()));  // outward (CCW)
      }
      const Vec3 ax(std::cos(b.yaw_rad), std::sin(b.yaw_rad), 0.0);
      const Vec3 ay(-ax.y(), ax.x(), 0.0);
      auto corner = [&](int k, double z) {
        return Vec3(r[static_cast<std::size_t>(k)].x(), r[static_cast<std::size_t>(k)].y(), z);
      };
      const int top = add_plane(s, id, Vec3(0, 0, 1), corner(0, z1), ax, ay);
      add_quad(top, corner(0, z1), corner(1, z1), corner(2, z1), corner(3, z1));
      if (z0 > scene.min_floor_z() + 1e-6) {
        const int bottom = add_plane(s, id, Vec3(0, 0, -1), corner(0, z0), ax, ay);
        add_quad(bottom, corner(0, z0), corner(3, z0), corner(2, z0), corner(1, z0));
      }
    }
    for (std::size_t i = 0; i < w.cylinders.size(); ++i) {
      const Cylinder& c = w.cylinders[i];
      add_cylinder(c.surface, ids.first_cylinder + static_cast<int>(i), c.center_m, c.radius_m,
                   c.z_min_m, c.z_min_m + c.height_m, -1, 0);
    }
    for (std::size_t i = 0; i < w.people.size(); ++i) {
      const Person& q = w.people[i];
      const int id = ids.first_person + static_cast<int>(i);
      for (int part = 0; part < detail::kPersonParts; ++part) {
        const Surface& s = part < 2 ? q.trousers : part == 2 ? q.shirt : surface_preset("skin");
        add_cylinder(s, id, Eigen::Vector2d::Zero(), 0.1, 0.0, 1.0, static_cast<int>(i), part);
      }
    }
    require(prims.size() < 65535, "world '" + w.name + "' has too many surfaces to render");

    // Colour look-up tables of planar primitives (their shading is constant).
    const double gains[2] = {1.0, cam.right_gain};
    for (PrimDef& p : prims) {
      if (p.type != PrimType::kPlane) continue;
      const SurfaceDef& s = surfaces[static_cast<std::size_t>(p.surface)];
      for (int c = 0; c < 2; ++c) {
        p.lut[static_cast<std::size_t>(c)].resize(256 * 3);
        for (int t = 0; t < 256; ++t) {
          const Vec3 col =
              (s.c1_bgr + (s.c2_bgr - s.c1_bgr) * (t / 255.0)) * p.brightness * gains[c];
          for (int k = 0; k < 3; ++k)
            p.lut[static_cast<std::size_t>(c)][static_cast<std::size_t>(t * 3 + k)] =
                cv::saturate_cast<uchar>(col[k]);
        }
      }
    }
    object_textured.assign(objects.size(), false);
    for (const PrimDef& p : prims) {
      if (p.type == PrimType::kNone) continue;
      if (surfaces[static_cast<std::size_t>(p.surface)].textured)
        object_textured[static_cast<std::size_t>(p.object_id)] = true;
    }
  }

  void setup_distortion(const std::array<double, 5>& d, Distortion& out) {
    out.on = false;
    for (double k : d) out.on = out.on || k != 0.0;
    if (!out.on) return;
    const int w = cam.width_px, h = cam.height_px;
    const double cx = (w - 1) * 0.5, cy = (h - 1) * 0.5;
    const cv::Mat K = (cv::Mat_<double>(3, 3) << cam.focal_px, 0, cx, 0, cam.focal_px, cy, 0, 0, 1);
    const cv::Mat D(1, 5, CV_64F, const_cast<double*>(d.data()));
    // Where each raw (distorted) pixel looks, in the pixels of an ideal pinhole canvas with the
    // same focal length that covers the whole distorted field of view.
    const cv::Mat rays = detail::undistorted_rays(K, D, cv::Size(w, h));
    double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
    for (int y = 0; y < h; ++y) {
      const auto* r = rays.ptr<cv::Vec2d>(y);
      for (int x = 0; x < w; ++x) {
        const double u = cam.focal_px * r[x][0] + cx, v = cam.focal_px * r[x][1] + cy;
        x0 = std::min(x0, u);
        y0 = std::min(y0, v);
        x1 = std::max(x1, u);
        y1 = std::max(y1, v);
      }
    }
    x0 = std::floor(x0) - 2;
    y0 = std::floor(y0) - 2;
    out.canvas_w = static_cast<int>(std::ceil(x1 - x0)) + 3;
    out.canvas_h = static_cast<int>(std::ceil(y1 - y0)) + 3;
    require(out.canvas_w <= 4 * w && out.canvas_h <= 4 * h,
            "SimCameraParams: the lens distortion is too strong to render (field of view beyond "
            "4x the image)");
    out.canvas_cx = cx - x0;
    out.canvas_cy = cy - y0;
    cv::Mat map(h, w, CV_32FC2);
    for (int y = 0; y < h; ++y) {
      const auto* r = rays.ptr<cv::Vec2d>(y);
      auto* m = map.ptr<cv::Vec2f>(y);
      for (int x = 0; x < w; ++x)
        m[x] = cv::Vec2f(static_cast<float>(cam.focal_px * r[x][0] + cx - x0),
                         static_cast<float>(cam.focal_px * r[x][1] + cy - y0));
    }
    cv::convertMaps(map, cv::noArray(), out.map1, out.map2, CV_16SC2);
  }

  // ---- per-render setup ----

  void place_people(const std::vector<PersonPose>& people) {
    std::vector<detail::Solid>& parts = people_parts;
    parts.clear();
    scene.people_solids(people, parts);
    for (CylDef& c : cyls) {
      if (c.person < 0) continue;
      const std::size_t k = static_cast<std::size_t>(c.person * detail::kPersonParts + c.part);
      if (k < parts.size()) {
        c.c = parts[k].center;
        c.r = parts[k].radius;
        c.z0 = parts[k].z0;
        c.z1 = parts[k].z1;
      } else {
        c.r = 0.0;  // not placed: not drawn
      }
      prims[static_cast<std::size_t>(c.top_prim)].p0 = Vec3(c.c.x(), c.c.y(), c.z1);
      prims[static_cast<std::size_t>(c.bottom_prim)].p0 = Vec3(c.c.x(), c.c.y(), c.z0);
    }
  }

  void prepare_view(int vi, int cam_index) {
    const View& v = views[vi];
    auto& pv = prim_views[vi];
    pv.assign(prims.size(), PrimView{});
    const Vec3& C = v.C;
    for (std::size_t i = 1; i < prims.size(); ++i) {
      const PrimDef& p = prims[i];
      const SurfaceDef& s = surfaces[static_cast<std::size_t>(p.surface)];
      PrimView& q = pv[i];
      q.type = p.type;
      q.tex = s.tex;
      q.gloss = static_cast<float>(s.gloss * scene.world().lighting * 255.0);
      if (p.type == PrimType::kPlane) {
        q.lut = p.lut[static_cast<std::size_t>(cam_index)].data();
        const double sk = p.s_axis.dot(C) + p.s0, tk = p.t_axis.dot(C) + p.t0;
        q.sk = static_cast<float>(sk);
        q.sa = static_cast<float>(p.s_axis.dot(v.Du));
        q.sb = static_cast<float>(p.s_axis.dot(v.Dv));
        q.sc = static_cast<float>(p.s_axis.dot(v.D0));
        q.tk = static_cast<float>(tk);
        q.ta = static_cast<float>(p.t_axis.dot(v.Du));
        q.tb = static_cast<float>(p.t_axis.dot(v.Dv));
        q.tc = static_cast<float>(p.t_axis.dot(v.D0));
        const double dist = std::max(1e-3, std::abs(p.n.dot(C - p.p0)));
        const double texel = s.texel_m;
        q.mip_k = static_cast<float>(1.0 / (v.fx * v.fx * dist * texel * texel));
        q.nx = static_cast<float>(p.n.x());
        q.ny = static_cast<float>(p.n.y());
        q.nz = static_cast<float>(p.n.z());
      } else if (p.type == PrimType::kCylinderSide) {
        const CylDef& c = cyls[static_cast<std::size_t>(p.cylinder)];
        q.ccx = static_cast<float>(c.c.x());
        q.ccy = static_cast<float>(c.c.y());
        q.r = static_cast<float>(c.r);
        q.inv_texel = static_cast<float>(1.0 / s.texel_m);
        q.s0 = static_cast<float>(p.s0);
        q.t0 = static_cast<float>(p.t0);
        q.mip_k = static_cast<float>(1.0 / (v.fx * s.texel_m));
        const double gain = cam_index == 0 ? 1.0 : cam.right_gain;
        for (int k = 0; k < 3; ++k) {
          q.c1[k] = static_cast<float>(s.c1_bgr[k] * gain);
          q.c2[k] = static_cast<float>(s.c2_bgr[k] * gain);
        }
      }
    }

    // Faces: cull, clip at the near plane, project.
    auto& fv = face_views[vi];
    fv.clear();
    for (const FaceDef& f : faces) {
      const PrimDef& p = prims[static_cast<std::size_t>(f.prim)];
      if (p.n.dot(C - f.v[0]) <= 1e-9) continue;  // back face
      std::array<Vec3, 8> in, out;
      int n_in = 4;
      for (int k = 0; k < 4; ++k)
        in[static_cast<std::size_t>(k)] = v.R_cw * (f.v[static_cast<std::size_t>(k)] - C);
      int n_out = 0;
      for (int k = 0; k < n_in; ++k) {
        const Vec3& a = in[static_cast<std::size_t>(k)];
        const Vec3& b = in[static_cast<std::size_t>((k + 1) % n_in)];
        const bool ia = a.z() >= kNearM, ib = b.z() >= kNearM;
        if (ia) out[static_cast<std::size_t>(n_out++)] = a;
        if (ia != ib) {
          const double t = (kNearM - a.z()) / (b.z() - a.z());
          out[static_cast<std::size_t>(n_out++)] = a + t * (b - a);
        }
      }
      if (n_out < 3) continue;
      FaceView q;
      q.prim = f.prim;
      q.n = n_out;
      double ymin = 1e30, ymax = -1e30, xmin = 1e30, xmax = -1e30;
      for (int k = 0; k < n_out; ++k) {
        const Vec3& a = out[static_cast<std::size_t>(k)];
        const cv::Point2d pt(v.fx * a.x() / a.z() + v.cx, v.fy * a.y() / a.z() + v.cy);
        q.p[static_cast<std::size_t>(k)] = pt;
        ymin = std::min(ymin, pt.y);
        ymax = std::max(ymax, pt.y);
        xmin = std::min(xmin, pt.x);
        xmax = std::max(xmax, pt.x);
      }
      if (xmax < -1 || xmin > v.w || ymax < -1 || ymin > v.h) continue;
      q.y0 = std::max(0, static_cast<int>(std::ceil(ymin - 0.01)));
      q.y1 = std::min(v.h - 1, static_cast<int>(std::floor(ymax + 0.01)));
      if (q.y0 > q.y1) continue;
      const Vec3 nc = v.R_cw * p.n;
      const double dd = nc.dot(in[0]);
      q.A = nc.x() / (v.fx * dd);
      q.B = nc.y() / (v.fy * dd);
      q.Cc = (nc.z() - nc.x() * v.cx / v.fx - nc.y() * v.cy / v.fy) / dd;
      fv.push_back(q);
    }

    // Cylinders: image bounding box of the circumscribed 16-gon prism.
    auto& cv_ = cyl_views[vi];
    cv_.clear();
    for (const CylDef& c : cyls) {
      if (c.r <= 0.0) continue;
      const Eigen::Vector2d m = C.head<2>() - c.c;
      if (m.squaredNorm() <= c.r * c.r) continue;  // camera inside
      CylView q;
      q.cx = c.c.x();
      q.cy = c.c.y();
      q.r = c.r;
      q.z0 = c.z0;
      q.z1 = c.z1;
      q.side = c.side_prim;
      q.top = c.top_prim;
      q.bottom = c.bottom_prim;
      const double rr = c.r / std::cos(kPi / 16);
      double xmin = 1e30, xmax = -1e30, ymin = 1e30, ymax = -1e30;
      bool behind = false, any_front = false;
      for (int k = 0; k < 16; ++k) {
        const double a = 2 * kPi * k / 16;
        for (double z : {c.z0, c.z1}) {
          const Vec3 pc =
              v.R_cw * (Vec3(c.c.x() + rr * std::cos(a), c.c.y() + rr * std::sin(a), z) - C);
          if (pc.z() < kNearM) {
            behind = true;
            continue;
          }
          any_front = true;
          const double x = v.fx * pc.x() / pc.z() + v.cx, y = v.fy * pc.y() / pc.z() + v.cy;
          xmin = std::min(xmin, x);
          xmax = std::max(xmax, x);
          ymin = std::min(ymin, y);
          ymax = std::max(ymax, y);
        }
      }
      if (!any_front) continue;  // entirely behind the camera
      if (behind) {
        // Partly behind the camera: check the whole image (rare: the rover next to a pole).
        q.u0 = 0;
        q.u1 = v.w - 1;
        q.y0 = 0;
        q.y1 = v.h - 1;
      } else {
        q.u0 = std::max(0, static_cast<int>(std::floor(xmin)) - 1);
        q.u1 = std::min(v.w - 1, static_cast<int>(std::ceil(xmax)) + 1);
        q.y0 = std::max(0, static_cast<int>(std::floor(ymin)) - 1);
        q.y1 = std::min(v.h - 1, static_cast<int>(std::ceil(ymax)) + 1);
        if (q.u0 > q.u1 || q.y0 > q.y1) continue;
      }
      cv_.push_back(q);
    }
  }

  // ---- geometry pass ----

  void geometry_rows(int vi, int r0, int r1) {
    const View& v = views[vi];
    ViewBuffers& buf = buffers[vi];
    const auto& ledges = scene.ledges();
    const float h_floor = static_cast<float>(v.C.z());
    const float h_ceil = static_cast<float>(scene.world().room.height_m - v.C.z());
    const float duz = static_cast<float>(v.Du.z());
    for (int y = r0; y < r1; ++y) {
      float* iz = buf.inv_z.ptr<float>(y);
      uint16_t* pr = buf.prim.ptr<uint16_t>(y);
      const Vec3 row = v.D0 + y * v.Dv;
      const float rz = static_cast<float>(row.z());
      for (int x = 0; x < v.w; ++x) {
        const float dz = rz + x * duz;
        if (dz < 0.0f) {
          iz[x] = -dz / h_floor;
          pr[x] = static_cast<uint16_t>(floor_prim);
        } else if (dz > 0.0f) {
          iz[x] = dz / h_ceil;
          pr[x] = static_cast<uint16_t>(ceiling_prim);
        } else {
          iz[x] = 0.0f;
          pr[x] = 0;
        }
      }
      if (!ledges.empty()) {
        for (int x = 0; x < v.w; ++x) {
          if (pr[x] != floor_prim) continue;
          const double t = 1.0 / iz[x];
          const Vec3 d = row + x * v.Du;
          const geom::Vec2 p(v.C.x() + t * d.x(), v.C.y() + t * d.y());
          const int k = scene.ledge_at(p);
          if (k < 0) continue;
          iz[x] =
              static_cast<float>(-d.z() / (v.C.z() - ledges[static_cast<std::size_t>(k)].floor_z));
          pr[x] = static_cast<uint16_t>(first_ledge_prim + k);
        }
      }
    }
    for (const FaceView& f : face_views[vi]) {
      const int y0 = std::max(r0, f.y0), y1 = std::min(r1 - 1, f.y1);
      for (int y = y0; y <= y1; ++y) {
        double xl = 1e30, xr = -1e30;
        for (int k = 0; k < f.n; ++k) {
          const cv::Point2d& a = f.p[static_cast<std::size_t>(k)];
          const cv::Point2d& b = f.p[static_cast<std::size_t>((k + 1) % f.n)];
          if ((y < a.y && y < b.y) || (y > a.y && y > b.y)) continue;
          if (a.y == b.y) {
            xl = std::min({xl, a.x, b.x});
            xr = std::max({xr, a.x, b.x});
          } else {
            const double x = a.x + (y - a.y) * (b.x - a.x) / (b.y - a.y);
            xl = std::min(xl, x);
            xr = std::max(xr, x);
          }
        }
        const int u0 = std::max(0, static_cast<int>(std::ceil(xl - 0.01)));
        const int u1 = std::min(v.w - 1, static_cast<int>(std::floor(xr + 0.01)));
        if (u0 > u1) continue;
        float* iz = buffers[vi].inv_z.ptr<float>(y);
        uint16_t* pr = buffers[vi].prim.ptr<uint16_t>(y);
        const float A = static_cast<float>(f.A);
        float z = static_cast<float>(f.A * u0 + f.B * y + f.Cc);
        const uint16_t id = static_cast<uint16_t>(f.prim);
        for (int x = u0; x <= u1; ++x, z += A) {
          if (z > iz[x]) {
            iz[x] = z;
            pr[x] = id;
          }
        }
      }
    }
    const double Cx = v.C.x(), Cy = v.C.y(), Cz = v.C.z();
    for (const CylView& c : cyl_views[vi]) {
      const int y0 = std::max(r0, c.y0), y1 = std::min(r1 - 1, c.y1);
      const double mx = Cx - c.cx, my = Cy - c.cy;
      const double cc = mx * mx + my * my - c.r * c.r;
      for (int y = y0; y <= y1; ++y) {
        float* iz = buffers[vi].inv_z.ptr<float>(y);
        uint16_t* pr = buffers[vi].prim.ptr<uint16_t>(y);
        const Vec3 row = v.D0 + y * v.Dv;
        // Pixels of this row whose ray line passes within r of the axis: with the 2D ray
        // d(u) = P + u Q, cross(d, m)^2 <= r^2 |d|^2 is a quadratic inequality in u.
        int u0 = c.u0, u1 = c.u1;
        {
          const double Px = row.x(), Py = row.y(), Qx = v.Du.x(), Qy = v.Du.y();
          const double alpha = Px * my - Py * mx, beta = Qx * my - Qy * mx;
          const double r2 = c.r * c.r;
          const double qa = beta * beta - r2 * (Qx * Qx + Qy * Qy);
          const double qb = alpha * beta - r2 * (Px * Qx + Py * Qy);
          const double qc = alpha * alpha - r2 * (Px * Px + Py * Py);
          if (qa > 0.0) {
            const double disc = qb * qb - qa * qc;
            if (disc < 0.0) continue;
            const double sq = std::sqrt(disc);
            const double lo = (-qb - sq) / qa - 1.0, hi = (-qb + sq) / qa + 1.0;
            if (hi < u0 || lo > u1) continue;
            u0 = std::max(u0, static_cast<int>(std::floor(lo)));
            u1 = std::min(u1, static_cast<int>(std::ceil(hi)));
          }
          // ... and that point towards it: d(u) . (c - C) > 0, linear in u.
          const double pm = Px * mx + Py * my, qm = Qx * mx + Qy * my;
          if (qm == 0.0) {
            if (pm >= 0.0) continue;
          } else {
            const double u_turn = -pm / qm;
            if (qm > 0.0) {
              if (u_turn < u0) continue;
              if (u_turn < u1) u1 = static_cast<int>(std::ceil(u_turn));
            } else {
              if (u_turn > u1) continue;
              if (u_turn > u0) u0 = static_cast<int>(std::floor(u_turn));
            }
          }
        }
        for (int x = u0; x <= u1; ++x) {
          const double dx = row.x() + x * v.Du.x(), dy = row.y() + x * v.Du.y();
          const double dz = row.z() + x * v.Du.z();
          const double a = dx * dx + dy * dy;
          const double b = dx * mx + dy * my;
          const double disc = b * b - a * cc;
          if (disc < 0.0 || b >= 0.0) continue;
          const double t = (-b - std::sqrt(disc)) / a;
          const double z = Cz + t * dz;
          double t_hit = -1.0;
          int prim = 0;
          if (z >= c.z0 && z <= c.z1) {
            t_hit = t;
            prim = c.side;
          } else if (z > c.z1 && Cz > c.z1 && dz < 0.0) {
            const double tc = (c.z1 - Cz) / dz;
            const double px = mx + tc * dx, py = my + tc * dy;
            if (px * px + py * py <= c.r * c.r) {
              t_hit = tc;
              prim = c.top;
            }
          } else if (z < c.z0 && Cz < c.z0 && dz > 0.0) {
            const double tc = (c.z0 - Cz) / dz;
            const double px = mx + tc * dx, py = my + tc * dy;
            if (px * px + py * py <= c.r * c.r) {
              t_hit = tc;
              prim = c.bottom;
            }
          }
          if (t_hit <= 0.0) continue;
          const float inv = static_cast<float>(1.0 / t_hit);
          if (inv > iz[x]) {
            iz[x] = inv;
            pr[x] = static_cast<uint16_t>(prim);
          }
        }
      }
    }
  }

  // ---- shading pass ----

  void shade_rows(int vi, cv::Mat& colour, int r0, int r1) {
    const View& v = views[vi];
    const auto& pv = prim_views[vi];
    const World& w = scene.world();
    const float amb = static_cast<float>(w.ambient), dif = static_cast<float>(1.0 - w.ambient);
    const float lit = static_cast<float>(w.lighting);
    const float lx = static_cast<float>(light.x()), ly = static_cast<float>(light.y());
    const float lamp_f[3] = {static_cast<float>(lamp.x()), static_cast<float>(lamp.y()),
                             static_cast<float>(lamp.z())};
    std::array<uint8_t, 4096> lum;  // texture values of one row (width <= 4096)
    for (int y = r0; y < r1; ++y) {
      const float* iz = buffers[vi].inv_z.ptr<float>(y);
      const uint16_t* pr = buffers[vi].prim.ptr<uint16_t>(y);
      uchar* out = colour.ptr<uchar>(y);
      const Vec3 rowd = v.D0 + y * v.Dv;
      const float rdx = static_cast<float>(rowd.x()), rdy = static_cast<float>(rowd.y()),
                  rdz = static_cast<float>(rowd.z());
      const float dux = static_cast<float>(v.Du.x()), duy = static_cast<float>(v.Du.y()),
                  duz = static_cast<float>(v.Du.z());
      const float cxw = static_cast<float>(v.C.x()), cyw = static_cast<float>(v.C.y()),
                  czw = static_cast<float>(v.C.z());
      const float fy = static_cast<float>(y);
      // Runs of pixels showing the same primitive.
      for (int x = 0; x < v.w;) {
        const uint16_t id = pr[x];
        int xe = x + 1;
        while (xe < v.w && pr[xe] == id) ++xe;
        const PrimView& q = pv[id];
        uchar* o = out + 3 * x;
        if (q.type == PrimType::kPlane) {
          if (q.tex)
            plane_texture_run(q, iz, x, xe, fy, lum.data(), avx2);
          else
            std::fill(lum.begin() + x, lum.begin() + xe, uint8_t{0});
          if (q.gloss <= 0.0f) {
            for (int k = x; k < xe; ++k, o += 3) {
              const uchar* c = q.lut + lum[static_cast<std::size_t>(k)] * 3;
              o[0] = c[0];
              o[1] = c[1];
              o[2] = c[2];
            }
          } else {
            for (int k = x; k < xe; ++k, o += 3) {
              const float fx = static_cast<float>(k);
              const float dx = rdx + fx * dux, dy = rdy + fx * duy, dz = rdz + fx * duz;
              const float Z = 1.0f / iz[k];
              const int spec =
                  static_cast<int>(highlight(q.gloss, cxw + Z * dx, cyw + Z * dy, czw + Z * dz,
                                             q.nx, q.ny, q.nz, dx, dy, dz, lamp_f));
              const uchar* c = q.lut + lum[static_cast<std::size_t>(k)] * 3;
              o[0] = cv::saturate_cast<uchar>(c[0] + spec);
              o[1] = cv::saturate_cast<uchar>(c[1] + spec);
              o[2] = cv::saturate_cast<uchar>(c[2] + spec);
            }
          }
        } else if (q.type == PrimType::kCylinderSide) {
          for (int k = x; k < xe; ++k, o += 3) {
            const float Z = 1.0f / iz[k];
            const float fx = static_cast<float>(k);
            const float px = cxw + Z * (rdx + fx * dux) - q.ccx;
            const float py = cyw + Z * (rdy + fx * duy) - q.ccy;
            const float pz = czw + Z * (rdz + fx * duz);
            const float inv_r = 1.0f / std::sqrt(px * px + py * py);
            const float nx = px * inv_r, ny = py * inv_r;
            float t = 0.0f;
            if (q.tex) {
              // Mirrored around the cylinder (angle 0..pi twice) so the texture has no seam.
              const float s = q.s0 + std::abs(std::atan2(ny, nx)) * q.r * q.inv_texel;
              const float tt = q.t0 - pz * q.inv_texel;
              t = static_cast<float>(
                      detail::sample_bilinear(*q.tex, mip_level(Z * q.mip_k), s, tt)) *
                  (1.0f / 255.0f);
            }
            const float shade = lit * (amb + dif * std::max(0.0f, nx * lx + ny * ly));
            float spec = 0.0f;
            if (q.gloss > 0.0f)
              spec = highlight(q.gloss, px + q.ccx, py + q.ccy, pz, nx, ny, 0.0f, rdx + fx * dux,
                               rdy + fx * duy, rdz + fx * duz, lamp_f);
            for (int c = 0; c < 3; ++c)
              o[c] = cv::saturate_cast<uchar>((q.c1[c] + (q.c2[c] - q.c1[c]) * t) * shade + spec +
                                              0.5f);
          }
        } else {
          std::fill(o, o + 3 * (xe - x), uchar{0});
        }
        x = xe;
      }
    }
  }

  // ---- orchestration ----

  /// One camera pass of a render: view index, camera (0 left, 1 right), where the colour goes
  /// (nullptr: geometry only), and the grey image to derive per stripe (nullptr: none).
  struct Pass {
    int vi = 0, cam_index = 0;
    cv::Mat* colour = nullptr;
    cv::Mat* grey = nullptr;
    bool ground_truth = false;  // write StereoRender's ground truth from this pass
    bool noise = false;         // add sensor noise to `colour` (a raw camera image)
  };

  /// Adds the sensor noise to rows [r0, r1) of camera `cam_index`'s image of the pair at
  /// `stamp_ns`.
  void add_noise(cv::Mat& image, int cam_index, int64_t stamp_ns, int r0, int r1) const {
    const uint64_t h = detail::stream_seed(seed ^ static_cast<uint64_t>(stamp_ns),
                                           static_cast<uint64_t>(20 + cam_index));
    const int ox = static_cast<int>(h % kNoisePad), oy = static_cast<int>((h >> 20) % kNoisePad);
    const cv::Rect roi(ox, oy + r0, image.cols, r1 - r0);
    cv::Mat rows = image.rowRange(r0, r1);
    cv::add(rows, noise_plus(roi), rows);
    cv::subtract(rows, noise_minus(roi), rows);
  }

  std::vector<Pass> passes;     // per-render scratch (reused)
  std::vector<int> first_task;  // first task index of each pass (reused)

  /// Runs `passes` in row stripes on the thread pool: one task per (pass, stripe), so the
  /// cameras of a pair render concurrently and the pool synchronises once.
  void run_passes(int64_t stamp_ns, StereoRender& out) {
    first_task.clear();
    int tasks = 0;
    for (const Pass& p : passes) {
      const View& v = views[p.vi];
      buffers[p.vi].create(v.w, v.h);
      prepare_view(p.vi, p.cam_index);
      first_task.push_back(tasks);
      tasks += (v.h + kStripeRows - 1) / kStripeRows;
    }
    cv::parallel_for_(cv::Range(0, tasks), [&](const cv::Range& range) {
      for (int task = range.start; task < range.end; ++task) {
        std::size_t k = passes.size() - 1;
        while (first_task[k] > task) --k;
        const Pass& p = passes[k];
        const int h = views[p.vi].h;
        const int r0 = (task - first_task[k]) * kStripeRows, r1 = std::min(h, r0 + kStripeRows);
        geometry_rows(p.vi, r0, r1);
        if (p.colour) shade_rows(p.vi, *p.colour, r0, r1);
        if (p.noise) add_noise(*p.colour, p.cam_index, stamp_ns, r0, r1);
        if (p.grey) {
          cv::Mat grey_rows = p.grey->rowRange(r0, r1);
          cv::cvtColor(p.colour->rowRange(r0, r1), grey_rows, cv::COLOR_BGR2GRAY);
        }
        if (p.ground_truth) write_ground_truth(p.vi, out, r0, r1);
      }
    });
  }

  void set_raw_view(int vi, int cam_index, const Eigen::Isometry3d& T_world_cam) {
    const Distortion& d = dist[cam_index];
    const double f = cam.focal_px;
    if (d.on)
      views[vi].set(f, f, d.canvas_cx, d.canvas_cy, d.canvas_w, d.canvas_h, T_world_cam);
    else
      views[vi].set(f, f, (cam.width_px - 1) * 0.5, (cam.height_px - 1) * 0.5, cam.width_px,
                    cam.height_px, T_world_cam);
  }

  void render(const Pose2D& pose, const std::vector<PersonPose>& people, int64_t stamp_ns,
              StereoRender& out, const RenderRequest& req) {
    place_people(people);
    const Eigen::Isometry3d T_world_left = pose.to_isometry() * T_robot_left;
    const Eigen::Isometry3d T_world_right = T_world_left * T_left_right;
    const bool images = req.colour || req.grey;
    const cv::Size size(cam.width_px, cam.height_px);
    passes.clear();
    if (images) {
      const Eigen::Isometry3d* poses[2] = {&T_world_left, &T_world_right};
      cv::Mat* targets[2] = {&out.left_bgr, &out.right_bgr};
      cv::Mat* greys[2] = {&out.left_grey, &out.right_grey};
      for (int c = 0; c < 2; ++c) {
        set_raw_view(c, c, *poses[c]);
        targets[c]->create(size, CV_8UC3);
        Pass p;
        p.vi = p.cam_index = c;
        p.colour = targets[c];
        if (dist[c].on) {
          canvas[c].create(views[c].h, views[c].w, CV_8UC3);
          p.colour = &canvas[c];
        } else {
          p.noise = cam.noise_sigma > 0.0;
          if (req.grey && !sensors[c].on) {
            greys[c]->create(size, CV_8UC1);
            p.grey = greys[c];
          }
        }
        passes.push_back(p);
      }
    }
    const bool gt_pass = req.ground_truth && (!cam.ideal() || !images);
    if (req.ground_truth) {
      out.depth_m.create(size, CV_32F);
      out.disparity_px16.create(size, CV_16S);
      out.object_id.create(size, CV_16U);
      if (gt_pass) {
        const double f = rig.focal_px();
        const cv::Point2d c = rig.principal_point_px();
        views[2].set(f, f, c.x, c.y, cam.width_px, cam.height_px, T_world_left * T_left_rect);
        Pass p;
        p.vi = 2;
        p.ground_truth = true;
        passes.push_back(p);
      } else {
        passes[0].ground_truth = true;  // the raw left camera is the rectified one
      }
    }
    run_passes(stamp_ns, out);
    if (images) {
      cv::Mat* targets[2] = {&out.left_bgr, &out.right_bgr};
      cv::Mat* greys[2] = {&out.left_grey, &out.right_grey};
      for (int c = 0; c < 2; ++c) {
        if (!dist[c].on) continue;
        cv::remap(canvas[c], *targets[c], dist[c].map1, dist[c].map2, cv::INTER_LINEAR,
                  cv::BORDER_REPLICATE);
        if (cam.noise_sigma > 0.0) add_noise(*targets[c], c, stamp_ns, 0, targets[c]->rows);
      }
      if (sensors[0].on || sensors[1].on) run_sensors(targets, stamp_ns);
      for (int c = 0; c < 2; ++c)
        if (req.grey && (dist[c].on || sensors[c].on))
          cv::cvtColor(*targets[c], *greys[c], cv::COLOR_BGR2GRAY);
    }
    out.T_world_robot = pose;
    out.stamp_ns = stamp_ns;
  }

  /// Rows [r0, r1) of the ground truth from the buffers of view `vi` (outputs allocated).
  void write_ground_truth(int vi, StereoRender& out, int r0, int r1) const {
    const int w = cam.width_px;
    const float fb16 = static_cast<float>(rig.focal_px() * rig.baseline_m * kDisparityScale);
    const float inf = std::numeric_limits<float>::infinity();
    for (int y = r0; y < r1; ++y) {
      const float* iz = buffers[vi].inv_z.ptr<float>(y);
      const uint16_t* pr = buffers[vi].prim.ptr<uint16_t>(y);
      float* dm = out.depth_m.ptr<float>(y);
      int16_t* dp = out.disparity_px16.ptr<int16_t>(y);
      uint16_t* id = out.object_id.ptr<uint16_t>(y);
      for (int x = 0; x < w; ++x) {
        const float z = iz[x];
        if (z > 0.0f && pr[x] != 0) {
          dm[x] = 1.0f / z;
          dp[x] = cv::saturate_cast<int16_t>(fb16 * z);
          id[x] = static_cast<uint16_t>(prims[pr[x]].object_id);
        } else {
          dm[x] = inf;
          dp[x] = kInvalidDisparity16;
          id[x] = 0;
        }
      }
    }
  }
};

std::string real_material_class(const Surface& surface) {
  return detail::real_look(surface).material_class;
}

StereoRenderer::StereoRenderer(const World& world, const SimCameraParams& camera, uint64_t seed)
    : impl_(std::make_unique<Impl>(world, camera, seed)) {}

StereoRenderer::~StereoRenderer() = default;

void StereoRenderer::render(const Pose2D& T_world_robot, const std::vector<PersonPose>& people,
                            int64_t stamp_ns, StereoRender& out, const RenderRequest& request) {
  impl_->render(T_world_robot, people, stamp_ns, out, request);
}

const StereoRig& StereoRenderer::rig() const {
  return impl_->rig;
}

const SimCameraParams& StereoRenderer::camera() const {
  return impl_->cam;
}

const std::vector<ObjectInfo>& StereoRenderer::objects() const {
  return impl_->objects;
}

void StereoRenderer::textured_mask(const StereoRender& render, cv::Mat& mask) const {
  require(render.object_id.type() == CV_16U && !render.object_id.empty(),
          "StereoRenderer::textured_mask: the render has no object_id image");
  mask.create(render.object_id.size(), CV_8U);
  const auto& textured = impl_->object_textured;
  for (int y = 0; y < mask.rows; ++y) {
    const uint16_t* id = render.object_id.ptr<uint16_t>(y);
    uchar* m = mask.ptr<uchar>(y);
    for (int x = 0; x < mask.cols; ++x) m[x] = id[x] < textured.size() && textured[id[x]] ? 255 : 0;
  }
}

}  // namespace svnav::sim
