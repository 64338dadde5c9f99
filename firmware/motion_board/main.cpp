// Motion board (board B) placeholder: proves the avr-gcc toolchain wiring. It keeps both motor
// PWM pins (PD5/OC0B, PD6/OC0A) low and blinks the on-board LED (PB5) at 2 Hz.
#include <avr/io.h>
#include <util/delay.h>

int main() {
  DDRD |= _BV(DDD5) | _BV(DDD6);
  PORTD &= static_cast<uint8_t>(~(_BV(PORTD5) | _BV(PORTD6)));
  DDRB |= _BV(DDB5);
  for (;;) {
    PORTB ^= _BV(PORTB5);
    _delay_ms(250);
  }
}
