// Hardware glue shared by both boards (ATmega328P, avr-libc, no Arduino core): millisecond clock
// on Timer2, interrupt-driven UART0 at 115200 8N1, reset cause, watchdog, idle sleep, and the
// stack paint the simulator uses to measure peak stack depth.
#ifndef SVNAV_FW_AVR_HAL_HPP_
#define SVNAV_FW_AVR_HAL_HPP_

#include <stdint.h>

#include "fwlogic/frame_link.hpp"

namespace svnav {
namespace fw {
namespace hal {

/// Byte written over unused RAM before main() (see hal.cpp); the stack overwrites it.
constexpr uint8_t kStackPaint = 0xC5;

/// MCUSR as it was at reset (bit0 power-on, 1 external, 2 brown-out, 3 watchdog).
uint8_t reset_flags();

/// Timer2 in CTC mode at 1 kHz; millis() counts from here.
void clock_init();
/// Milliseconds since clock_init() (wraps after 49.7 days).
uint32_t millis();

/// UART0 at 115200 8N1 (U2X, UBRR 16). Received bytes go to an internal 64-byte ring; `tx` is
/// drained by the data-register-empty interrupt.
void uart_init(FrameLink::TxRing* tx);
/// Pops one received byte; false when none is waiting.
bool uart_read(uint8_t& b);
/// Starts transmission of whatever `tx` holds (call after queuing frames).
void uart_kick();

/// Enables the hardware watchdog (250 ms); the main loop must call watchdog_feed().
void watchdog_start();
void watchdog_feed();

/// Sleeps (idle mode: timers, UART and pin interrupts keep running) until the next interrupt;
/// Timer2 guarantees a wake-up at least every millisecond.
void idle();

}  // namespace hal
}  // namespace fw
}  // namespace svnav

#endif  // SVNAV_FW_AVR_HAL_HPP_
