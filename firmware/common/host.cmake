# Firmware logic compiled for the host (included by src/CMakeLists.txt). The same sources build
# the ATmega328P firmware (firmware/CMakeLists.txt), the host unit tests (tests/firmware) and the
# simulator's host-side rover model, so all three run identical code.
#   SVNAV_FWLOGIC_SOURCES      absolute paths of the portable .cpp files
#   SVNAV_FWLOGIC_INCLUDE_DIR  include root: #include "fwlogic/motion_controller.hpp"
# The sources also need include/ (svnav/protocol.h), which every svnav target already has.
# Cached (INTERNAL) as well, so directories outside src/ (tests/) see them too.
set(_svnav_fwlogic ${CMAKE_CURRENT_LIST_DIR}/fwlogic)
set(SVNAV_FWLOGIC_INCLUDE_DIR ${CMAKE_CURRENT_LIST_DIR} CACHE INTERNAL "Firmware logic include root")
set(SVNAV_FWLOGIC_SOURCES
  ${_svnav_fwlogic}/frame_link.cpp
  ${_svnav_fwlogic}/heading.cpp
  ${_svnav_fwlogic}/heading_pid.cpp
  ${_svnav_fwlogic}/motion_controller.cpp
  ${_svnav_fwlogic}/encoder_reporter.cpp
  CACHE INTERNAL "Firmware logic sources (portable C++11)")
