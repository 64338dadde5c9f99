// Small private helpers of the simulator: number formatting for messages, range checks for
// validate(), seed mixing.
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <cstdint>
#include <sstream>
#include <string>

#include "svnav/error.hpp"

namespace svnav::sim::detail {

/// A number as a short string for error messages ("0.25", "1e-05").
inline std::string fmt(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

/// "[x, y]" / "[x, y, z]".
template <int N>
std::string fmt(const Eigen::Matrix<double, N, 1>& v) {
  std::string out = "[";
  for (int i = 0; i < N; ++i) out += (i ? ", " : "") + fmt(v[i]);
  return out + "]";
}

/// Throws Error "FIELD must be in LO..HI, got V" unless v is finite and within [lo, hi].
inline void in_range(double v, double lo, double hi, const std::string& field) {
  require(std::isfinite(v) && v >= lo && v <= hi,
          field + " must be in " + fmt(lo) + ".." + fmt(hi) + ", got " + fmt(v));
}

/// Throws Error "FIELD must be > 0, got V" unless v is finite and positive.
inline void positive(double v, const std::string& field) {
  require(std::isfinite(v) && v > 0.0, field + " must be > 0, got " + fmt(v));
}

/// SplitMix64 finaliser: mixes a 64-bit value into a well-distributed one (seeds derived
/// streams: seed ^ stream id -> independent generators).
inline uint64_t mix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

/// Seed of the derived random stream `stream` of master seed `seed`.
inline uint64_t stream_seed(uint64_t seed, uint64_t stream) {
  return mix64(seed ^ mix64(stream + 0x51ED270B27E5D1ull));
}

}  // namespace svnav::sim::detail
