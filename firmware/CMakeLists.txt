# Firmware for the rover's two ATmega328P boards. Cross-compiled with avr-gcc; the top-level
# project builds this as an external project (cmake/SvnavFirmware.cmake). Standalone:
#   cmake -S firmware -B build-fw -DCMAKE_TOOLCHAIN_FILE=cmake/avr-gcc-toolchain.cmake
cmake_minimum_required(VERSION 3.16...3.25)
project(svnav_firmware C CXX)

if(NOT CMAKE_SYSTEM_PROCESSOR STREQUAL "avr")
  message(FATAL_ERROR "firmware/ must be configured with cmake/avr-gcc-toolchain.cmake")
endif()

set(SVNAV_INCLUDE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/../include CACHE PATH "svnav public headers")
set(CMAKE_CXX_STANDARD 11)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS ON)   # gnu++11: avr-libc relies on GNU extensions

# svnav_avr_firmware(<board> SOURCES ...): <board>.elf plus <board>.hex for avrdude, and prints
# flash/RAM use after every link.
function(svnav_avr_firmware board)
  cmake_parse_arguments(FW "" "" "SOURCES" ${ARGN})
  add_executable(${board} ${FW_SOURCES})
  set_target_properties(${board} PROPERTIES OUTPUT_NAME ${board}.elf)
  target_include_directories(${board} PRIVATE ${SVNAV_INCLUDE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/common)
  target_compile_options(${board} PRIVATE -Wall -Wextra -Os)
  target_link_options(${board} PRIVATE -Wl,-Map=${board}.map)
  add_custom_command(TARGET ${board} POST_BUILD
    COMMAND ${AVR_OBJCOPY} -O ihex -R .eeprom $<TARGET_FILE:${board}> ${board}.hex
    COMMAND ${AVR_SIZE} --format=avr --mcu=${SVNAV_AVR_MCU} $<TARGET_FILE:${board}>
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
    COMMENT "Flash/RAM use of ${board} (${SVNAV_AVR_MCU}):")
endfunction()

# Portable board logic (the same list the host build compiles) plus the AVR glue.
include(${CMAKE_CURRENT_SOURCE_DIR}/common/host.cmake)
set(SVNAV_AVR_HAL_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/common/avr_hal/hal.cpp)

svnav_avr_firmware(encoder_board
  SOURCES encoder_board/main.cpp ${SVNAV_AVR_HAL_SOURCES} ${SVNAV_FWLOGIC_SOURCES})
svnav_avr_firmware(motion_board
  SOURCES motion_board/main.cpp ${SVNAV_AVR_HAL_SOURCES} ${SVNAV_FWLOGIC_SOURCES})
