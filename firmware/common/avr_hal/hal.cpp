#include "avr_hal/hal.hpp"

#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <avr/wdt.h>
#include <util/atomic.h>

#include "fwlogic/pins.hpp"
#include "fwlogic/ring.hpp"

namespace {

volatile uint32_t g_millis = 0;
svnav::fw::ByteRing<64> g_rx;
svnav::fw::FrameLink::TxRing* volatile g_tx = nullptr;

}  // namespace

// Reset cause, read before anything else runs: MCUSR must be cleared and the watchdog switched
// off at once, or a watchdog reset would repeat forever (avr-libc FAQ). .noinit: not zeroed.
uint8_t g_mcusr __attribute__((section(".noinit")));
extern "C" void svnav_read_mcusr() __attribute__((naked, used, section(".init3")));
extern "C" void svnav_read_mcusr() {
  g_mcusr = MCUSR;
  MCUSR = 0;
  wdt_disable();
}

// Paints the RAM between the end of static data and the stack top with kStackPaint, so the peak
// stack depth can be read back afterwards (the simavr harness does). Runs in .init3: the stack
// pointer and the zero register are set up, nothing is on the stack yet.
extern "C" uint8_t _end;
extern "C" uint8_t __stack;
extern "C" void svnav_paint_stack() __attribute__((naked, used, section(".init3")));
extern "C" void svnav_paint_stack() {
  for (volatile uint8_t* p = &_end; p <= &__stack; ++p) *p = svnav::fw::hal::kStackPaint;
}

ISR(TIMER2_COMPA_vect) {
  g_millis = g_millis + 1;
}

ISR(USART_RX_vect) {
  const uint8_t b = UDR0;  // a framing error still delivers the byte; the frame CRC catches it
  g_rx.push(b);
}

ISR(USART_UDRE_vect) {
  uint8_t b;
  if (g_tx->pop(b)) {
    UDR0 = b;
  } else {
    UCSR0B &= static_cast<uint8_t>(~_BV(UDRIE0));
  }
}

namespace svnav {
namespace fw {
namespace hal {

static_assert(kBaudRate == 115200, "uart_init() sets UBRR for 115200 baud");

uint8_t reset_flags() {
  return g_mcusr;
}

void clock_init() {
  TCCR2A = _BV(WGM21);            // CTC, TOP = OCR2A
  TCCR2B = _BV(CS22);             // clk/64: 250 kHz
  OCR2A = F_CPU / 64 / 1000 - 1;  // 249: 1 kHz
  TIMSK2 = _BV(OCIE2A);
}

uint32_t millis() {
  uint32_t ms;
  ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
    ms = g_millis;
  }
  return ms;
}

void uart_init(FrameLink::TxRing* tx) {
  g_tx = tx;
  UCSR0A = _BV(U2X0);
  UBRR0 = F_CPU / 8 / kBaudRate - 1;   // 16 at 16 MHz: 117647 baud, +2.1 % (Arduino's setting)
  UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);  // 8N1
  UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
}

bool uart_read(uint8_t& b) {
  return g_rx.pop(b);
}

void uart_kick() {
  if (!g_tx->empty()) UCSR0B |= _BV(UDRIE0);
}

void watchdog_start() {
  wdt_enable(WDTO_250MS);
}
void watchdog_feed() {
  wdt_reset();
}

void idle() {
  set_sleep_mode(SLEEP_MODE_IDLE);
  cli();
  if (g_rx.empty()) {
    sleep_enable();
    sei();  // the instruction after sei runs before any interrupt: no lost wake-up
    sleep_cpu();
    sleep_disable();
  }
  sei();
}

}  // namespace hal
}  // namespace fw
}  // namespace svnav
