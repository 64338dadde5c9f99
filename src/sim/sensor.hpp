// The webcam sensor model shared by the renderer and apply_sensor() (private).
#pragma once

#include <opencv2/core.hpp>

#include <cmath>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace svnav::sim::detail {

/// One row of `n` channel values through the sensor: signal v = in * gain, then
/// out = round(v + noise * sqrt(r2 + k * v)) saturated to 0..255 (noise: unit Gaussian values, or
/// nullptr for none). SSE2 for 16 values at a time; the scalar tail computes the same.
inline void sensor_row(const uchar* in, const float* gain, const float* noise, float r2, float k,
                       int n, uchar* out) {
  int i = 0;
#if defined(__SSE2__)
  const __m128i zero = _mm_setzero_si128();
  const __m128 vr2 = _mm_set1_ps(r2), vk = _mm_set1_ps(k);
  for (; i + 16 <= n; i += 16) {
    const __m128i bytes = _mm_loadu_si128(reinterpret_cast<const __m128i*>(in + i));
    const __m128i lo16 = _mm_unpacklo_epi8(bytes, zero), hi16 = _mm_unpackhi_epi8(bytes, zero);
    const __m128i w[4] = {_mm_unpacklo_epi16(lo16, zero), _mm_unpackhi_epi16(lo16, zero),
                          _mm_unpacklo_epi16(hi16, zero), _mm_unpackhi_epi16(hi16, zero)};
    __m128i r[4];
    for (int q = 0; q < 4; ++q) {
      __m128 v = _mm_mul_ps(_mm_cvtepi32_ps(w[q]), _mm_loadu_ps(gain + i + 4 * q));
      if (noise) {
        const __m128 sigma = _mm_sqrt_ps(_mm_add_ps(vr2, _mm_mul_ps(vk, v)));
        v = _mm_add_ps(v, _mm_mul_ps(_mm_loadu_ps(noise + i + 4 * q), sigma));
      }
      r[q] = _mm_cvtps_epi32(v);  // round to nearest
    }
    const __m128i a = _mm_packs_epi32(r[0], r[1]), b = _mm_packs_epi32(r[2], r[3]);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out + i), _mm_packus_epi16(a, b));
  }
#endif
  for (; i < n; ++i) {
    float v = in[i] * gain[i];
    if (noise) v += noise[i] * std::sqrt(r2 + k * v);
    out[i] = cv::saturate_cast<uchar>(v);
  }
}

}  // namespace svnav::sim::detail
