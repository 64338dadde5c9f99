// Firmware version reported in HELLO (fw_major.fw_minor).
#ifndef SVNAV_FWLOGIC_VERSION_HPP_
#define SVNAV_FWLOGIC_VERSION_HPP_

#include <stdint.h>

namespace svnav {
namespace fw {

constexpr uint8_t kFirmwareMajor = 1;
constexpr uint8_t kFirmwareMinor = 0;

}  // namespace fw
}  // namespace svnav

#endif  // SVNAV_FWLOGIC_VERSION_HPP_
