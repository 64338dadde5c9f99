#include "fwlogic/heading.hpp"

#include "svnav/protocol.h"

namespace svnav {
namespace fw {

int16_t heading_error_cdeg(uint16_t to_cdeg, uint16_t from_cdeg) {
  int32_t e = static_cast<int32_t>(to_cdeg) - static_cast<int32_t>(from_cdeg);
  if (e >= 18000) e -= 36000;
  if (e < -18000) e += 36000;
  return static_cast<int16_t>(e);
}

uint16_t heading_add_cdeg(uint16_t h_cdeg, int32_t delta_cdeg) {
  int32_t h = (static_cast<int32_t>(h_cdeg) + delta_cdeg) % 36000;
  if (h < 0) h += 36000;
  return static_cast<uint16_t>(h);
}

namespace {
// atan(2^-i) in millidegrees. CORDIC instead of atan2f: no float library on the AVR and the same
// result on every machine.
const uint16_t kAtanMdeg[16] = {45000, 26565, 14036, 7125, 3576, 1790, 895, 448,
                                224,   112,   56,    28,   14,   7,    3,   2};
}  // namespace

uint16_t heading_from_field(int16_t x, int16_t y) {
  if (x == 0 && y == 0) return proto::kHeadingInvalid;
  // Scaled by 2^14: |(x, y)| * 2^14 * sqrt(2) times the CORDIC gain 1.65 stays below 2^31.
  int32_t vx = static_cast<int32_t>(x) * 16384;
  int32_t vy = static_cast<int32_t>(y) * 16384;
  int32_t angle_mdeg = 0;
  if (vx < 0) {  // rotate by 180 deg into the right half-plane where CORDIC converges
    vx = -vx;
    vy = -vy;
    angle_mdeg = 180000;
  }
  for (uint8_t i = 0; i < 16; ++i) {
    const int32_t dx = vy >> i, dy = vx >> i;
    if (vy > 0) {
      vx += dx;
      vy -= dy;
      angle_mdeg += kAtanMdeg[i];
    } else {
      vx -= dx;
      vy += dy;
      angle_mdeg -= kAtanMdeg[i];
    }
  }
  if (angle_mdeg < 0) angle_mdeg += 360000;
  int32_t cdeg = (angle_mdeg + 5) / 10;
  if (cdeg >= 36000) cdeg -= 36000;
  return static_cast<uint16_t>(cdeg);
}

uint16_t field_strength(int16_t x, int16_t y) {
  // Integer square root, bit by bit (no floating point on the AVR): 16 iterations.
  uint32_t n = static_cast<uint32_t>(static_cast<int32_t>(x) * x) +
               static_cast<uint32_t>(static_cast<int32_t>(y) * y);
  uint32_t root = 0;
  uint32_t bit = 1ul << 30;
  while (bit > n) bit >>= 2;
  while (bit != 0) {
    if (n >= root + bit) {
      n -= root + bit;
      root = (root >> 1) + bit;
    } else {
      root >>= 1;
    }
    bit >>= 2;
  }
  return static_cast<uint16_t>(root);
}

}  // namespace fw
}  // namespace svnav
