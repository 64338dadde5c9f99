# Firmware tests.
#  - fwlogic (label unit): the portable board logic (firmware/common/fwlogic) compiled for the
#    host, the same sources the AVR build uses.
#  - firmware (label firmware): the real ELFs on simulated ATmega328Ps (src/avrsim, libsimavr).
#  - size checks (labels firmware;unit): avr-size on each ELF fails when flash or RAM use leaves
#    less headroom than the firmware budget (RAM: at least 25 % free for the stack).
if(SVNAV_FWLOGIC_SOURCES)
  svnav_add_test(fwlogic SOURCES test_fwlogic.cpp ${SVNAV_FWLOGIC_SOURCES} LABELS unit)
  target_include_directories(test_fwlogic PRIVATE ${SVNAV_FWLOGIC_INCLUDE_DIR})
endif()

if(NOT SVNAV_BUILD_FIRMWARE)
  return()
endif()
find_program(SVNAV_AVR_SIZE avr-size REQUIRED)
foreach(board ${SVNAV_FIRMWARE_BOARDS})
  add_test(NAME "firmware/${board} fits the ATmega328P with RAM headroom"
    COMMAND ${CMAKE_COMMAND} -DELF=${SVNAV_FIRMWARE_DIR}/${board}.elf -DAVR_SIZE=${SVNAV_AVR_SIZE}
            -DMAX_FLASH=30720 -DMAX_RAM=1536 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_size.cmake)
  set_tests_properties("firmware/${board} fits the ATmega328P with RAM headroom"
    PROPERTIES LABELS "firmware;unit")
endforeach()

if(TARGET svnav_avrsim)
  # test_firmware_sonar.cpp: echo timing at every sonar slot length.
  # test_firmware_faults.cpp: timers at their limits, counter wraps, watchdog resets of a hung
  # main loop (fault injected by the harness, the ELFs are the production ones).
  # test_firmware_in_loop.cpp: the simulator drives the firmware (shares the closed-loop
  # scenarios of tests/sim/robot_scenarios.hpp with the host-side board model).
  svnav_add_test(firmware
                 SOURCES test_firmware_sim.cpp test_firmware_sonar.cpp test_firmware_faults.cpp
                         test_firmware_in_loop.cpp
                 LIBS svnav_avrsim svnav::sim LABELS firmware)
  target_include_directories(test_firmware PRIVATE ${SVNAV_FWLOGIC_INCLUDE_DIR}
                                                   ${PROJECT_SOURCE_DIR}/tests/sim)
  target_compile_definitions(test_firmware PRIVATE SVNAV_FIRMWARE_DIR="${SVNAV_FIRMWARE_DIR}")
  add_dependencies(test_firmware svnav_firmware)
endif()
