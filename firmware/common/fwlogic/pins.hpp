// Wiring of both boards (Arduino Uno / Nano pin numbers in comments). The firmware HAL checks its
// register use against these with static_assert, and the simavr harness (src/avrsim) stimulates
// and reads exactly these pins, so this file is the one source of truth for the wiring that
// docs/hardware.md describes.
#ifndef SVNAV_FWLOGIC_PINS_HPP_
#define SVNAV_FWLOGIC_PINS_HPP_

#include <stdint.h>

namespace svnav {
namespace fw {

/// An ATmega328P I/O pin: port letter ('B', 'C', 'D') and bit (0..7).
struct PinDef {
  char port;
  uint8_t bit;
};

/// Board A: the two optical wheel encoders (quadrature, 400 pulses per revolution).
namespace encoder_pins {
constexpr PinDef kLeftA = {'D', 2};   ///< D2, INT0: left channel A (counted on its rising edge)
constexpr PinDef kLeftB = {'D', 4};   ///< D4: left channel B (direction)
constexpr PinDef kRightA = {'D', 3};  ///< D3, INT1: right channel A
constexpr PinDef kRightB = {'D', 5};  ///< D5: right channel B
constexpr PinDef kLed = {'B', 5};     ///< D13: on-board LED, toggles with every ODOMETRY frame
}  // namespace encoder_pins

/// Board B: sonar, cliff sensors, compass, motor driver (L298N-style: PWM enable + two direction
/// inputs per side).
namespace motion_pins {
constexpr PinDef kLeftPwm = {'D', 6};   ///< D6, OC0A: driver ENA (left motors)
constexpr PinDef kLeftIn1 = {'D', 7};   ///< D7: driver IN1 (high = forward)
constexpr PinDef kLeftIn2 = {'B', 0};   ///< D8: driver IN2 (high = reverse)
constexpr PinDef kRightPwm = {'D', 5};  ///< D5, OC0B: driver ENB (right motors)
constexpr PinDef kRightIn1 = {'D', 4};  ///< D4: driver IN3 (high = forward)
constexpr PinDef kRightIn2 = {'B', 1};  ///< D9: driver IN4 (high = reverse)
constexpr PinDef kSonarTrig[3] = {{'B', 2}, {'B', 3}, {'B', 4}};  ///< D10, D11, D12: L, C, R
constexpr PinDef kSonarEcho[3] = {{'C', 0}, {'C', 1}, {'C', 2}};  ///< A0, A1, A2 (PCINT8..10)
constexpr PinDef kCliffLeft = {'D', 2};   ///< D2: IR cliff sensor, high = no floor
constexpr PinDef kCliffRight = {'D', 3};  ///< D3
constexpr PinDef kSda = {'C', 4};         ///< A4: I2C data (HMC5883L)
constexpr PinDef kScl = {'C', 5};         ///< A5: I2C clock
constexpr PinDef kLed = {'B', 5};         ///< D13: on-board LED, lit while the e-stop is latched
}  // namespace motion_pins

/// 7-bit I2C address of the HMC5883L compass.
constexpr uint8_t kCompassI2cAddress = 0x1E;

/// UART speed of both boards (8N1).
constexpr uint32_t kBaudRate = 115200;

}  // namespace fw
}  // namespace svnav

#endif  // SVNAV_FWLOGIC_PINS_HPP_
