# Firmware tests. The size check runs avr-size on each ELF and fails when flash or RAM use leaves
# less headroom than the firmware budget (RAM: at least 25 % free for the stack).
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
