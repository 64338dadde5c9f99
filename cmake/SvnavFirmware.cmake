# Build firmware/ (its own CMake project, cross-compiled with avr-gcc) as an external project.
# The ELF files land in ${SVNAV_FIRMWARE_DIR}; tests and svnav-drive --firmware-sim load them.
include(ExternalProject)

set(SVNAV_FIRMWARE_DIR ${PROJECT_BINARY_DIR}/firmware CACHE INTERNAL "Firmware ELF directory")
set(SVNAV_FIRMWARE_BOARDS encoder_board motion_board)
set(_svnav_fw_elfs)
foreach(board ${SVNAV_FIRMWARE_BOARDS})
  list(APPEND _svnav_fw_elfs ${SVNAV_FIRMWARE_DIR}/${board}.elf)
endforeach()

ExternalProject_Add(svnav_firmware
  SOURCE_DIR ${PROJECT_SOURCE_DIR}/firmware
  BINARY_DIR ${SVNAV_FIRMWARE_DIR}
  CMAKE_ARGS
    -DCMAKE_TOOLCHAIN_FILE=${PROJECT_SOURCE_DIR}/cmake/avr-gcc-toolchain.cmake
    -DCMAKE_BUILD_TYPE=MinSizeRel
    -DSVNAV_INCLUDE_DIR=${PROJECT_SOURCE_DIR}/include
  BUILD_ALWAYS ON
  INSTALL_COMMAND ""
  BUILD_BYPRODUCTS ${_svnav_fw_elfs}
  USES_TERMINAL_BUILD ON)

if(SVNAV_INSTALL)
  install(FILES ${_svnav_fw_elfs} DESTINATION ${CMAKE_INSTALL_DATADIR}/svnav/firmware)
endif()
