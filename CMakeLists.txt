cmake_minimum_required(VERSION 3.16...3.25)
project(svnav
  VERSION 0.1.0
  DESCRIPTION "Stereo-vision indoor navigation for low-cost rovers"
  LANGUAGES C CXX)

# Extras (tests, apps, firmware, install rules) default on only when svnav is the top-level
# project, so add_subdirectory(svnav) users get just the library.
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(SVNAV_MASTER_PROJECT ON)
else()
  set(SVNAV_MASTER_PROJECT OFF)
endif()

find_program(SVNAV_AVR_GCC avr-gcc)
if(SVNAV_MASTER_PROJECT AND SVNAV_AVR_GCC)
  set(_svnav_fw_default ON)
else()
  set(_svnav_fw_default OFF)
endif()

option(SVNAV_BUILD_TESTS "Build the Catch2 test suite" ${SVNAV_MASTER_PROJECT})
option(SVNAV_BUILD_APPS "Build svnav-calibrate, svnav-drive, svnav-reconstruct, svnav-bench"
       ${SVNAV_MASTER_PROJECT})
option(SVNAV_BUILD_FIRMWARE "Build the ATmega328P firmware with avr-gcc" ${_svnav_fw_default})
option(SVNAV_INSTALL "Generate install and package-export rules" ${SVNAV_MASTER_PROJECT})
option(SVNAV_SANITIZE "Build project targets with AddressSanitizer + UBSan" OFF)
option(SVNAV_WERROR "Treat warnings in project code as errors" ON)
# Fail the configuration when a part of the test suite cannot be built (cmake/SvnavFullSuite.cmake);
# OFF builds a reduced suite and prints what it leaves out (scripts/test.sh --reduced).
option(SVNAV_FULL_SUITE "Require every part of the test suite (tools, Python packages, data)"
       ${SVNAV_MASTER_PROJECT})
# The Python the interop tests run (Debian's python3-* packages install for /usr/bin/python3).
find_program(SVNAV_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(GNUInstallDirs)
include(SvnavHelpers)

# ---- dependencies (Debian 12 packages; scripts/install-deps.sh) ----
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d videoio)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

configure_file(cmake/version.hpp.in ${PROJECT_BINARY_DIR}/include/svnav/version.hpp @ONLY)

add_subdirectory(src)

if(SVNAV_BUILD_FIRMWARE)
  include(SvnavFirmware)   # firmware/ is its own AVR CMake project, built as an external project
endif()

if(SVNAV_BUILD_APPS)
  add_subdirectory(apps)
endif()

if(SVNAV_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(SVNAV_INSTALL)
  include(SvnavInstall)
endif()

include(SvnavFullSuite)
svnav_check_full_suite()
