// Encoder board (board A) placeholder: proves the avr-gcc toolchain wiring. It blinks the
// on-board LED (PB5, Arduino pin 13) at 1 Hz. The real firmware replaces this file.
#include <avr/io.h>
#include <util/delay.h>

int main() {
  DDRB |= _BV(DDB5);
  for (;;) {
    PORTB ^= _BV(PORTB5);
    _delay_ms(500);
  }
}
