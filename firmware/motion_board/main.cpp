// Motion board (board B): three HC-SR04 sonars, two IR cliff sensors, an HMC5883L compass and an
// L298N-style motor driver. Thin glue: the state machine, e-stop, watchdog, heading PID, turns
// and the sonar schedule are in fwlogic/motion_controller.hpp, shared with the host.
//
// Timers: Timer0 fast PWM (976 Hz) on OC0A/OC0B for the motors; Timer1 at 250 kHz, restarted at
// every sonar trigger, timestamps the echo edges (pin-change interrupt on A0..A2); Timer2 is the
// 1 ms clock.
// The compass is polled over I2C (400 kHz) every 20 ms with bounded waits, so a missing compass
// costs ~1 ms and sets the compass-fault flag instead of hanging the board.
#include <avr/interrupt.h>
#include <avr/io.h>
#include <util/atomic.h>
#include <util/delay.h>

#include "avr_hal/hal.hpp"
#include "fwlogic/heading.hpp"
#include "fwlogic/motion_controller.hpp"
#include "fwlogic/pins.hpp"

namespace fw = svnav::fw;
namespace proto = svnav::proto;
namespace pins = svnav::fw::motion_pins;

static_assert(pins::kLeftPwm.port == 'D' && pins::kLeftPwm.bit == PD6, "left PWM must be OC0A");
static_assert(pins::kRightPwm.port == 'D' && pins::kRightPwm.bit == PD5, "right PWM must be OC0B");
static_assert(pins::kLeftIn1.port == 'D' && pins::kLeftIn1.bit == PD7, "left IN1 wiring");
static_assert(pins::kLeftIn2.port == 'B' && pins::kLeftIn2.bit == PB0, "left IN2 wiring");
static_assert(pins::kRightIn1.port == 'D' && pins::kRightIn1.bit == PD4, "right IN1 wiring");
static_assert(pins::kRightIn2.port == 'B' && pins::kRightIn2.bit == PB1, "right IN2 wiring");
static_assert(pins::kSonarTrig[0].port == 'B' && pins::kSonarTrig[0].bit == PB2 &&
                  pins::kSonarTrig[1].bit == PB3 && pins::kSonarTrig[2].bit == PB4,
              "sonar triggers on PB2..PB4");
static_assert(pins::kSonarEcho[0].port == 'C' && pins::kSonarEcho[0].bit == PC0 &&
                  pins::kSonarEcho[1].bit == PC1 && pins::kSonarEcho[2].bit == PC2,
              "sonar echoes on PC0..PC2 (PCINT8..10)");
static_assert(pins::kCliffLeft.port == 'D' && pins::kCliffLeft.bit == PD2 &&
                  pins::kCliffRight.bit == PD3,
              "cliff sensors on PD2, PD3");
static_assert(pins::kLed.port == 'B' && pins::kLed.bit == PB5, "LED wiring");

namespace {

fw::MotionController g_ctrl;

// ---- sonar echo timing (PCINT1 on PC0..PC2, Timer1 at 250 kHz) -----------------------------
//
// Timer1 runs at clk/64: 4 us per tick, 0.69 mm of range per tick (sound takes 5.8 us per mm
// there and back), finer than the HC-SR04 resolves (~3 mm) and than the pin-change interrupt's
// latency behind another handler (a few us). Every trigger restarts it, so TCNT1 is the time
// since the trigger; it wraps after 262 ms, longer than any slot (<= 100 ms) plus the main
// loop's worst delay, and the overflow flag marks an echo that ended later anyway, so an echo
// length can never wrap into a short one. (The former clk/8, 0.5 us per tick, wrapped after
// 32.77 ms: shorter than the 38 ms no-echo pulse, which slots of 39 ms or more then read as
// ~0.9 m. Counting overflows would keep 0.5 us ticks at the cost of another interrupt and the
// race between TCNT1 and the overflow count, for a resolution the sensor does not have.)
static_assert(F_CPU % 1000000UL == 0 && 64 % (F_CPU / 1000000UL) == 0,
              "F_CPU must be a whole number of MHz dividing 64");
constexpr uint8_t kUsPerTick = 64 / (F_CPU / 1000000UL);  // 4 at 16 MHz

enum EchoState : uint8_t {
  kEchoWaitRise,  // triggered, echo line low
  kEchoHigh,      // echo line high since g_echo_start
  kEchoDone,      // g_echo_ticks holds the pulse
  kEchoBusy,      // echo line was still high at the trigger: the sensor ignored it
  kEchoStuck,     // ... for the second trigger in a row: no HC-SR04 pulse lasts that long
  kEchoReported
};
volatile uint8_t g_echo_sensor = 0xFF;  // sensor being measured, 0xFF = none
volatile uint8_t g_echo_state = kEchoReported;
volatile uint16_t g_echo_start = 0;
volatile uint16_t g_echo_ticks = 0;  // Timer1 ticks, 0xFFFF = longer than Timer1 covers
uint8_t g_busy_mask = 0;             // sensors whose last trigger found the echo line high

}  // namespace

ISR(PCINT1_vect) {
  const uint16_t t = TCNT1;
  const uint8_t s = g_echo_sensor;
  if (s > 2) return;
  const bool high = PINC & static_cast<uint8_t>(1u << s);
  if (g_echo_state == kEchoWaitRise && high) {
    g_echo_start = t;
    g_echo_state = kEchoHigh;
  } else if (g_echo_state == kEchoHigh && !high) {
    // TOV1: Timer1 wrapped since the trigger, the echo is longer than 262 ms.
    g_echo_ticks = (TIFR1 & _BV(TOV1)) ? 0xFFFF : static_cast<uint16_t>(t - g_echo_start);
    g_echo_state = kEchoDone;
  }
}

namespace {

// Echo length in microseconds for MotionController::sonar_echo(): saturates at kEchoNone (any
// pulse over 65.5 ms is far beyond the sensor's range), never 0 (that means "no pulse").
uint16_t echo_us(uint16_t ticks) {
  if (ticks >= 0xFFFF / kUsPerTick) return fw::MotionController::kEchoNone;
  return ticks == 0 ? 1 : static_cast<uint16_t>(ticks * kUsPerTick);
}

// Reports a finished measurement, or at the end of a slot the one that did not finish.
void sonar_poll(uint32_t now, bool slot_over) {
  uint8_t s, state;
  uint16_t ticks;
  ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
    s = g_echo_sensor;
    state = g_echo_state;
    ticks = g_echo_ticks;
  }
  if (s > 2 || state == kEchoReported) return;
  if (state == kEchoDone) {
    g_ctrl.sonar_echo(s, echo_us(ticks), now);
  } else if (slot_over) {
    // Still high, or busy with a pulse that outlasted the whole round robin (> 3 slots, so
    // beyond 4 m): nothing in range. Never high, or high for two triggers in a row: no sensor.
    const bool none = state == kEchoHigh || state == kEchoBusy;
    g_ctrl.sonar_echo(s, none ? fw::MotionController::kEchoNone : fw::MotionController::kEchoAbsent,
                      now);
  } else {
    return;
  }
  g_echo_state = kEchoReported;
}

// Starts a measurement of sensor `s`. An HC-SR04 ignores a trigger until its echo line of the
// previous measurement dropped: with slots under 13 ms the 38 ms no-echo pulse outlasts the
// round robin, and a rising edge timed from then on would be another sensor's pin change.
void sonar_trigger(uint8_t s) {
  const uint8_t mask = static_cast<uint8_t>(1u << s);
  const bool busy = PINC & static_cast<uint8_t>(_BV(PC0) << s);
  uint8_t state = kEchoWaitRise;
  if (busy) state = (g_busy_mask & mask) ? kEchoStuck : kEchoBusy;
  g_busy_mask = static_cast<uint8_t>(busy ? (g_busy_mask | mask) : (g_busy_mask & ~mask));
  ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
    g_echo_sensor = s;
    g_echo_state = state;
    TCNT1 = 0;  // 16-bit access through TEMP: not while the echo interrupt may read TCNT1
    TIFR1 = _BV(TOV1);
  }
  if (busy) return;
  const uint8_t bit = static_cast<uint8_t>(_BV(PB2) << s);
  PORTB |= bit;
  _delay_us(12);  // HC-SR04 wants >= 10 us
  PORTB &= static_cast<uint8_t>(~bit);
}

// ---- motors (Timer0 fast PWM) --------------------------------------------------------------

// One driver channel: PWM on a Timer0 compare output (enable pin on PORTD), IN1/IN2 direction
// pins. Always inlined so the register arguments become constant single-instruction accesses.
inline __attribute__((always_inline)) void apply_channel(
    const fw::MotorOutput& o, volatile uint8_t& ocr, uint8_t com1, uint8_t com0, uint8_t pwm_bit,
    volatile uint8_t& in1_port, uint8_t in1_bit, volatile uint8_t& in2_port, uint8_t in2_bit) {
  if (o.pwm == 0 || o.dir == 0) {
    // Disconnect the compare output so the pin is truly low (fast PWM with OCR0x = 0 still
    // emits a one-count pulse every period).
    TCCR0A &= static_cast<uint8_t>(~(_BV(com1) | _BV(com0)));
    PORTD &= static_cast<uint8_t>(~_BV(pwm_bit));
    in1_port &= static_cast<uint8_t>(~_BV(in1_bit));
    in2_port &= static_cast<uint8_t>(~_BV(in2_bit));
    return;
  }
  ocr = o.pwm;
  TCCR0A |= _BV(com1);
  // Release one direction input before raising the other: never both high.
  if (o.dir > 0) {
    in2_port &= static_cast<uint8_t>(~_BV(in2_bit));
    in1_port |= _BV(in1_bit);
  } else {
    in1_port &= static_cast<uint8_t>(~_BV(in1_bit));
    in2_port |= _BV(in2_bit);
  }
}

void apply_motors(const fw::MotionOutputs& o) {
  apply_channel(o.left, OCR0A, COM0A1, COM0A0, PD6, PORTD, PD7, PORTB, PB0);
  apply_channel(o.right, OCR0B, COM0B1, COM0B0, PD5, PORTD, PD4, PORTB, PB1);
}

// ---- HMC5883L over I2C (polled TWI master with bounded waits) ------------------------------

constexpr uint8_t kSlaW = static_cast<uint8_t>(fw::kCompassI2cAddress << 1);
constexpr uint8_t kSlaR = static_cast<uint8_t>(kSlaW | 1);

bool twi_wait() {
  for (uint16_t n = 0; n < 3000; ++n) {  // ~1 ms
    if (TWCR & _BV(TWINT)) return true;
  }
  return false;
}

bool twi_start(uint8_t sla) {
  TWCR = _BV(TWINT) | _BV(TWSTA) | _BV(TWEN);
  if (!twi_wait()) return false;
  const uint8_t st = TWSR & 0xF8;
  if (st != 0x08 && st != 0x10) return false;  // START / repeated START sent
  TWDR = sla;
  TWCR = _BV(TWINT) | _BV(TWEN);
  if (!twi_wait()) return false;
  const uint8_t ack = TWSR & 0xF8;
  return ack == 0x18 || ack == 0x40;  // SLA+W / SLA+R acknowledged
}

bool twi_write(uint8_t b) {
  TWDR = b;
  TWCR = _BV(TWINT) | _BV(TWEN);
  return twi_wait() && (TWSR & 0xF8) == 0x28;
}

bool twi_read(uint8_t& b, bool ack) {
  TWCR = static_cast<uint8_t>(_BV(TWINT) | _BV(TWEN) | (ack ? _BV(TWEA) : 0));
  if (!twi_wait()) return false;
  b = TWDR;
  return true;
}

void twi_stop() {
  TWCR = _BV(TWINT) | _BV(TWSTO) | _BV(TWEN);
}

// Reads `n` registers from `reg` on. False on any bus error.
bool compass_read(uint8_t reg, uint8_t* out, uint8_t n) {
  bool ok = twi_start(kSlaW) && twi_write(reg) && twi_start(kSlaR);
  for (uint8_t i = 0; ok && i < n; ++i) ok = twi_read(out[i], i + 1 < n);
  twi_stop();
  return ok;
}

bool compass_init() {
  namespace r = fw::hmc5883l;
  uint8_t id[3];
  if (!compass_read(r::kRegIdA, id, 3) || id[0] != 'H' || id[1] != '4' || id[2] != '3') {
    return false;
  }
  const bool ok = twi_start(kSlaW) && twi_write(r::kRegConfigA) && twi_write(r::kConfigA75Hz8Avg) &&
                  twi_write(r::kConfigBGain1090) && twi_write(r::kModeContinuous);
  twi_stop();
  return ok;
}

// Reads the compass into the controller: heading in centidegrees (kHeadingInvalid on a fault)
// and the horizontal field's strength. Returns whether the heading is valid.
bool read_compass(bool compass_ok, uint32_t now_ms) {
  uint8_t d[6];
  uint16_t heading = proto::kHeadingInvalid, field = 0;
  if (compass_ok && compass_read(fw::hmc5883l::kRegDataXMsb, d, 6)) {
    const int16_t x = static_cast<int16_t>((d[0] << 8) | d[1]);
    const int16_t y = static_cast<int16_t>((d[4] << 8) | d[5]);  // register order X, Z, Y
    if (x != fw::hmc5883l::kOverflow && y != fw::hmc5883l::kOverflow) {
      heading = fw::heading_from_field(x, y);
      field = fw::field_strength(x, y);
    }
  }
  g_ctrl.set_heading(heading, now_ms, field);
  return heading != proto::kHeadingInvalid;
}

void io_init() {
  // Motor driver: PWM and direction pins low, outputs.
  PORTD &= static_cast<uint8_t>(~(_BV(PD4) | _BV(PD5) | _BV(PD6) | _BV(PD7)));
  DDRD |= _BV(PD4) | _BV(PD5) | _BV(PD6) | _BV(PD7);
  PORTB &= static_cast<uint8_t>(~(_BV(PB0) | _BV(PB1) | _BV(PB2) | _BV(PB3) | _BV(PB4)));
  DDRB |= _BV(PB0) | _BV(PB1) | _BV(PB2) | _BV(PB3) | _BV(PB4) | _BV(PB5);
  TCCR0A = _BV(WGM01) | _BV(WGM00);  // fast PWM, outputs connected per channel when driving
  TCCR0B = _BV(CS01) | _BV(CS00);    // clk/64: 976 Hz
  // Cliff sensors: inputs with pull-ups (an unplugged sensor reads "no floor": fail safe).
  DDRD &= static_cast<uint8_t>(~(_BV(PD2) | _BV(PD3)));
  PORTD |= _BV(PD2) | _BV(PD3);
  // Sonar echoes: inputs, pin-change interrupt; Timer1 normal mode at clk/64 (250 kHz).
  DDRC &= static_cast<uint8_t>(~(_BV(PC0) | _BV(PC1) | _BV(PC2)));
  TCCR1A = 0;
  TCCR1B = _BV(CS11) | _BV(CS10);
  PCMSK1 = _BV(PCINT8) | _BV(PCINT9) | _BV(PCINT10);
  PCIFR = _BV(PCIF1);
  PCICR = _BV(PCIE1);
  // I2C at 400 kHz: SCL = F_CPU / (16 + 2 * TWBR).
  TWSR = 0;
  TWBR = 12;
}

}  // namespace

int main() {
  io_init();
  fw::hal::clock_init();
  fw::hal::uart_init(&g_ctrl.link().tx());
  sei();
  g_ctrl.begin(fw::hal::millis(), fw::hal::reset_flags());
  fw::hal::uart_kick();
  fw::hal::watchdog_start();

  bool compass_ok = compass_init();
  uint32_t last_compass = fw::hal::millis();
  uint32_t last_compass_init = last_compass;
  read_compass(compass_ok, last_compass);

  for (;;) {
    fw::hal::watchdog_feed();
    const uint32_t now = fw::hal::millis();
    uint8_t b;
    while (fw::hal::uart_read(b)) g_ctrl.receive(b, now);
    sonar_poll(now, false);
    const uint8_t pind = PIND;
    g_ctrl.set_cliff(static_cast<uint8_t>(((pind & _BV(PD2)) ? proto::kCliffLeft : 0) |
                                          ((pind & _BV(PD3)) ? proto::kCliffRight : 0)),
                     now);
    if (now - last_compass >= 20) {
      last_compass = now;
      if (!compass_ok && now - last_compass_init >= 1000) {
        last_compass_init = now;
        compass_ok = compass_init();
      }
      compass_ok = read_compass(compass_ok, now);
    }
    g_ctrl.update(now);
    const int8_t s = g_ctrl.take_sonar_trigger();
    if (s >= 0) {
      sonar_poll(now, true);  // the previous sensor's slot is over
      sonar_trigger(static_cast<uint8_t>(s));
    }
    apply_motors(g_ctrl.outputs());
    if (g_ctrl.state() == proto::kStateEStop) {
      PORTB |= _BV(PB5);
    } else {
      PORTB &= static_cast<uint8_t>(~_BV(PB5));
    }
    fw::hal::uart_kick();
    fw::hal::idle();
  }
}
