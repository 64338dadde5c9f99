# svnav_avrsim: firmware-in-the-loop harness on libsimavr (tests with label `firmware`,
# svnav-drive --firmware-sim). Built only when simavr and libelf are installed; not installed or
# exported (it is a test and simulation tool, and libsimavr is GPL-3).
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(SIMAVR QUIET IMPORTED_TARGET simavr)
  pkg_check_modules(LIBELF QUIET IMPORTED_TARGET libelf)
endif()
if(NOT SIMAVR_FOUND OR NOT LIBELF_FOUND)
  message(STATUS "svnav_avrsim: simavr or libelf not found, firmware-in-the-loop disabled "
                 "(apt install libsimavr-dev libelf-dev)")
  return()
endif()

add_library(svnav_avrsim STATIC
  ${CMAKE_CURRENT_SOURCE_DIR}/mcu.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/boards.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/pty.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/firmware_in_loop.cpp)
target_include_directories(svnav_avrsim
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
  PRIVATE ${SVNAV_FWLOGIC_INCLUDE_DIR})
target_link_libraries(svnav_avrsim PUBLIC svnav::svnav svnav::sim PRIVATE PkgConfig::SIMAVR PkgConfig::LIBELF)
# Same formula as cmake/SvnavFirmware.cmake (included after src/): where the ELFs are built.
target_compile_definitions(svnav_avrsim PRIVATE
  SVNAV_AVRSIM_FIRMWARE_DIR="${PROJECT_BINARY_DIR}/firmware")
svnav_target_defaults(svnav_avrsim)
