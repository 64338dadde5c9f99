# CMake toolchain for the rover's Arduino boards: ATmega328P at 16 MHz, avr-gcc from Debian gcc-avr.
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR avr)

find_program(AVR_GCC avr-gcc REQUIRED)
find_program(AVR_GXX avr-g++ REQUIRED)
find_program(AVR_OBJCOPY avr-objcopy REQUIRED)
find_program(AVR_SIZE avr-size REQUIRED)

set(CMAKE_C_COMPILER ${AVR_GCC})
set(CMAKE_CXX_COMPILER ${AVR_GXX})
set(CMAKE_ASM_COMPILER ${AVR_GCC})
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

set(SVNAV_AVR_MCU atmega328p CACHE STRING "AVR part")
set(SVNAV_AVR_F_CPU 16000000UL CACHE STRING "CPU clock in Hz")

set(CMAKE_C_FLAGS_INIT "-mmcu=${SVNAV_AVR_MCU} -DF_CPU=${SVNAV_AVR_F_CPU} -ffunction-sections -fdata-sections")
set(CMAKE_CXX_FLAGS_INIT "-mmcu=${SVNAV_AVR_MCU} -DF_CPU=${SVNAV_AVR_F_CPU} -ffunction-sections -fdata-sections -fno-exceptions -fno-rtti -fno-threadsafe-statics")
set(CMAKE_EXE_LINKER_FLAGS_INIT "-mmcu=${SVNAV_AVR_MCU} -Wl,--gc-sections")

set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
