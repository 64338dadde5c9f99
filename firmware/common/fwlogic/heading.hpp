// Heading arithmetic in integer centidegrees (0..35999, clockwise from magnetic north), and the
// heading of an HMC5883L field reading. Integer-only so the AVR and the host compute bit-identical
// results (the host rover model runs this same code).
#ifndef SVNAV_FWLOGIC_HEADING_HPP_
#define SVNAV_FWLOGIC_HEADING_HPP_

#include <stdint.h>

namespace svnav {
namespace fw {

/// Signed smallest rotation from `from_cdeg` to `to_cdeg`, in [-18000, 18000): positive means
/// clockwise (towards larger headings).
int16_t heading_error_cdeg(uint16_t to_cdeg, uint16_t from_cdeg);

/// (h + delta) wrapped into 0..35999.
uint16_t heading_add_cdeg(uint16_t h_cdeg, int32_t delta_cdeg);

/// Heading of the horizontal field (x, y) measured by a magnetometer whose x axis points forward
/// and y axis to the left (z up): atan2(y, x) as a compass bearing, rounded to 0.01 deg. CORDIC in
/// integers, error < 0.02 deg. Returns proto::kHeadingInvalid for a zero vector.
uint16_t heading_from_field(int16_t x, int16_t y);

/// Strength of the horizontal field (x, y): sqrt(x^2 + y^2) rounded down, in the magnetometer's
/// counts (0..2897 for axes within +-2048). The host compares it with the field it usually
/// measures: steel furniture and radiators bend the heading and change the strength with it.
uint16_t field_strength(int16_t x, int16_t y);

/// HMC5883L register map (datasheet rev. E) and the settings the motion board uses.
namespace hmc5883l {
constexpr uint8_t kRegConfigA = 0x00;
constexpr uint8_t kRegConfigB = 0x01;
constexpr uint8_t kRegMode = 0x02;
constexpr uint8_t kRegDataXMsb = 0x03;  ///< then X LSB, Z MSB, Z LSB, Y MSB, Y LSB (big-endian)
constexpr uint8_t kRegStatus = 0x09;
constexpr uint8_t kRegIdA = 0x0A;           ///< 'H', then '4', '3'
constexpr uint8_t kConfigA75Hz8Avg = 0x78;  ///< 8-sample average, 75 Hz output, normal bias
constexpr uint8_t kConfigBGain1090 = 0x20;  ///< +-1.3 Ga, 1090 counts per gauss
constexpr uint8_t kModeContinuous = 0x00;
constexpr int16_t kOverflow = -4096;  ///< value of an axis that saturated
}  // namespace hmc5883l

}  // namespace fw
}  // namespace svnav

#endif  // SVNAV_FWLOGIC_HEADING_HPP_
