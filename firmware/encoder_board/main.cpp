// Encoder board (board A): counts the two quadrature wheel encoders on INT0/INT1 and reports
// cumulative ticks in ODOMETRY frames every 20 ms (fwlogic/encoder_reporter.hpp). Thin glue: all
// protocol and scheduling logic is in firmware/common/fwlogic, shared with the host.
//
// Counting: every rising edge of channel A interrupts (INT0 left, INT1 right) and adds +1 or -1
// by the level of channel B. The handler is ~40 cycles, so pulses are never lost below ~100 kHz
// per wheel; the rover's top speed is ~300 Hz (tests/firmware checks 5x and 50x that).
#include <avr/interrupt.h>
#include <avr/io.h>
#include <util/atomic.h>

#include "avr_hal/hal.hpp"
#include "fwlogic/encoder_reporter.hpp"
#include "fwlogic/pins.hpp"

namespace fw = svnav::fw;
namespace pins = svnav::fw::encoder_pins;

static_assert(pins::kLeftA.port == 'D' && pins::kLeftA.bit == PD2, "left A must be INT0 (PD2)");
static_assert(pins::kRightA.port == 'D' && pins::kRightA.bit == PD3, "right A must be INT1 (PD3)");
static_assert(pins::kLeftB.port == 'D' && pins::kLeftB.bit == PD4, "left B wiring");
static_assert(pins::kRightB.port == 'D' && pins::kRightB.bit == PD5, "right B wiring");
static_assert(pins::kLed.port == 'B' && pins::kLed.bit == PB5, "LED wiring");

namespace {

// Cumulative ticks, unsigned so that they wrap modulo 2^32 (signed overflow would be undefined);
// reported as int32, so the host's int32 differences stay right across the wrap.
volatile uint32_t g_left = 0;
volatile uint32_t g_right = 0;
fw::EncoderReporter g_reporter;

}  // namespace

ISR(INT0_vect) {
  g_left =
      g_left + static_cast<uint32_t>(static_cast<int32_t>(fw::quadrature_step(PIND & _BV(PD4))));
}
ISR(INT1_vect) {
  g_right =
      g_right + static_cast<uint32_t>(static_cast<int32_t>(fw::quadrature_step(PIND & _BV(PD5))));
}

int main() {
  // Encoder inputs with pull-ups (open-collector optical sensors).
  DDRD &= static_cast<uint8_t>(~(_BV(PD2) | _BV(PD3) | _BV(PD4) | _BV(PD5)));
  PORTD |= _BV(PD2) | _BV(PD3) | _BV(PD4) | _BV(PD5);
  DDRB |= _BV(PB5);
  EICRA = _BV(ISC01) | _BV(ISC00) | _BV(ISC11) | _BV(ISC10);  // rising edges
  EIFR = _BV(INTF0) | _BV(INTF1);
  EIMSK = _BV(INT0) | _BV(INT1);

  fw::hal::clock_init();
  fw::hal::uart_init(&g_reporter.link().tx());
  sei();
  g_reporter.begin(fw::hal::millis(), fw::hal::reset_flags());
  fw::hal::uart_kick();
  fw::hal::watchdog_start();

  for (;;) {
    fw::hal::watchdog_feed();
    const uint32_t now = fw::hal::millis();
    uint8_t b;
    while (fw::hal::uart_read(b)) g_reporter.receive(b, now);
    uint32_t left, right;
    ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
      left = g_left;
      right = g_right;
    }
    // Two's complement: GCC converts modulo 2^32.
    if (g_reporter.update(now, static_cast<int32_t>(left), static_cast<int32_t>(right))) {
      PORTB ^= _BV(PB5);
    }
    fw::hal::uart_kick();
    fw::hal::idle();
  }
}
