// Part models wired to the two boards: quadrature encoders, HC-SR04 sonars, IR cliff sensors,
// HMC5883L compass (I2C slave on simavr's TWI) and the motor driver read-back. The pins come
// from firmware/common/fwlogic/pins.hpp, the wiring the firmware itself is checked against.
#include <cmath>
#include <limits>

#include "avr_twi.h"
#include "avrsim.hpp"
#include "fwlogic/heading.hpp"
#include "fwlogic/pins.hpp"
#include "sim_avr.h"
#include "svnav/error.hpp"

namespace svnav::avrsim {

namespace {

Pin to_pin(const fw::PinDef& p) {
  return Pin{p.port, p.bit};
}

constexpr std::uint16_t kRegDdrB = 0x24;
constexpr std::uint16_t kRegPortB = 0x25;
constexpr std::uint16_t kRegDdrD = 0x2A;
constexpr std::uint16_t kRegPortD = 0x2B;
constexpr std::uint16_t kRegTccr0a = 0x44;
constexpr std::uint16_t kRegTccr0b = 0x45;
constexpr std::uint16_t kRegOcr0a = 0x47;
constexpr std::uint16_t kRegOcr0b = 0x48;

// motor() reads IN1 from PORTD and IN2 from PORTB, PWM from Timer0's compare outputs.
static_assert(fw::motion_pins::kLeftIn1.port == 'D' && fw::motion_pins::kRightIn1.port == 'D' &&
                  fw::motion_pins::kLeftIn2.port == 'B' && fw::motion_pins::kRightIn2.port == 'B' &&
                  fw::motion_pins::kLeftPwm.port == 'D' && fw::motion_pins::kRightPwm.port == 'D',
              "motor read-back assumes this wiring");

void check_index(int index) {
  require(index >= 0 && index < 3,
          "avrsim: sonar index must be 0..2, got " + std::to_string(index));
}

}  // namespace

// ---- encoder board -------------------------------------------------------------------------

EncoderBoardSim::EncoderBoardSim(const std::string& elf_path) : mcu_(elf_path) {
  wheels_[0].a = to_pin(fw::encoder_pins::kLeftA);
  wheels_[0].b = to_pin(fw::encoder_pins::kLeftB);
  wheels_[1].a = to_pin(fw::encoder_pins::kRightA);
  wheels_[1].b = to_pin(fw::encoder_pins::kRightB);
  for (Wheel& w : wheels_) {
    mcu_.set_input(w.a, false);
    mcu_.set_input(w.b, false);
  }
}

void EncoderBoardSim::set_wheel_rate(Side side, double pulses_per_s) {
  require(std::isfinite(pulses_per_s), "EncoderBoardSim: pulse rate must be finite");
  Wheel& w = wheels_[static_cast<int>(side)];
  w.rate = pulses_per_s;
  w.remaining = -1;
  ++w.generation;
  w.stepping = false;
  if (pulses_per_s != 0.0) schedule_step(side);
}

void EncoderBoardSim::emit_pulses(Side side, std::int64_t n, double pulses_per_s) {
  require(pulses_per_s > 0.0 && std::isfinite(pulses_per_s),
          "EncoderBoardSim::emit_pulses: pulses_per_s must be > 0");
  Wheel& w = wheels_[static_cast<int>(side)];
  ++w.generation;
  w.stepping = false;
  if (n == 0) {
    w.rate = 0.0;
    return;
  }
  w.rate = n > 0 ? pulses_per_s : -pulses_per_s;
  w.remaining = n > 0 ? n : -n;
  schedule_step(side);
}

std::int64_t EncoderBoardSim::pulses_emitted(Side side) const {
  return wheels_[static_cast<int>(side)].emitted;
}

bool EncoderBoardSim::busy(Side side) const {
  const Wheel& w = wheels_[static_cast<int>(side)];
  return w.remaining > 0;
}

void EncoderBoardSim::schedule_edge(Side side, int channel, bool level, std::int64_t t_ns) {
  require(channel == 0 || channel == 1,
          "EncoderBoardSim::schedule_edge: channel must be 0 (A) or 1 (B), got " +
              std::to_string(channel));
  mcu_.schedule(t_ns, [this, side, channel, level] {
    Wheel& w = wheels_[static_cast<int>(side)];
    if (channel == 0) {
      if (level && !w.level_a) w.emitted += w.level_b ? -1 : 1;
      w.level_a = level;
      mcu_.set_input(w.a, level);
    } else {
      w.level_b = level;
      mcu_.set_input(w.b, level);
    }
  });
}

void EncoderBoardSim::set_levels(Side side, bool a, bool b) {
  Wheel& w = wheels_[static_cast<int>(side)];
  w.level_a = a;
  w.level_b = b;
  mcu_.set_input(w.b, b);
  mcu_.set_input(w.a, a);
}

void EncoderBoardSim::schedule_step(Side side) {
  Wheel& w = wheels_[static_cast<int>(side)];
  // Four quadrature edges per pulse.
  const double quarter_ns = 1e9 / (4.0 * std::fabs(w.rate));
  const std::uint64_t gen = w.generation;
  w.stepping = true;
  mcu_.schedule(mcu_.now_ns() + static_cast<std::int64_t>(std::llround(quarter_ns)),
                [this, side, gen] { step(side, gen); });
}

void EncoderBoardSim::step(Side side, std::uint64_t generation) {
  Wheel& w = wheels_[static_cast<int>(side)];
  if (generation != w.generation || w.rate == 0.0) return;
  // Phases (A, B): 0 = 00, 1 = 10, 2 = 11, 3 = 01. Forward counts up: A leads B.
  static const bool kA[4] = {false, true, true, false};
  static const bool kB[4] = {false, false, true, true};
  const int prev = w.phase;
  w.phase = (w.phase + (w.rate > 0 ? 1 : 3)) % 4;
  mcu_.set_input(w.b, kB[w.phase]);
  mcu_.set_input(w.a, kA[w.phase]);
  if (!kA[prev] && kA[w.phase]) {  // rising edge of A: one pulse
    w.emitted += w.rate > 0 ? 1 : -1;
    if (w.remaining > 0 && --w.remaining == 0) {
      w.rate = 0.0;
      w.stepping = false;
      return;
    }
  }
  schedule_step(side);
}

// ---- motion board --------------------------------------------------------------------------

/// HMC5883L slave on simavr's TWI bus: answers its address, keeps a register pointer that
/// auto-increments (data registers wrap 0x08 -> 0x03, the rest 0x0C -> 0x00, as the datasheet
/// describes), serves X/Z/Y big-endian and the 'H43' identification.
struct MotionBoardSim::TwiSlave {
  MotionBoardSim* owner = nullptr;
  avr_irq_t* to_mcu = nullptr;
  bool selected = false;
  std::uint8_t addr = 0;
  int index = 0;
  std::uint8_t reg = 0;
  bool sla_w_acked = false;  // see status_hook()

  std::uint8_t read_reg(std::uint8_t r) const {
    const CompassModel& c = owner->compass_;
    const auto hi = [](std::int16_t v) { return static_cast<std::uint8_t>((v >> 8) & 0xFF); };
    const auto lo = [](std::int16_t v) { return static_cast<std::uint8_t>(v & 0xFF); };
    switch (r) {
      case 0x00:
        return c.config_a;
      case 0x01:
        return c.config_b;
      case 0x02:
        return c.mode;
      case 0x03:
        return hi(c.x);
      case 0x04:
        return lo(c.x);
      case 0x05:
        return hi(c.z);
      case 0x06:
        return lo(c.z);
      case 0x07:
        return hi(c.y);
      case 0x08:
        return lo(c.y);
      case 0x09:
        return 0x01;  // RDY
      case 0x0A:
        return 'H';
      case 0x0B:
        return '4';
      case 0x0C:
        return '3';
      default:
        return 0;
    }
  }
  void write_reg(std::uint8_t r, std::uint8_t v) {
    CompassModel& c = owner->compass_;
    if (r == 0x00) c.config_a = v;
    if (r == 0x01) c.config_b = v;
    if (r == 0x02) c.mode = v;
  }
  static std::uint8_t next(std::uint8_t r) {
    if (r == 0x08) return 0x03;
    if (r >= 0x0C) return 0x00;
    return static_cast<std::uint8_t>(r + 1);
  }
  // simavr 1.6 reports status 0x28 (data byte sent, ACK) after an acknowledged SLA+W, where
  // the ATmega328P reports 0x18 (SLA+W sent, ACK): firmware that checks the status by the
  // datasheet would see a protocol error. Show the status the real part shows.
  static void status_hook(avr_irq_t*, std::uint32_t value, void* param) {
    auto* s = static_cast<TwiSlave*>(param);
    if (s->sla_w_acked && (value & 0xF8) == 0x28) {
      constexpr std::uint16_t kRegTwsr = 0xB9;
      avr_t* avr = s->owner->mcu_.raw();
      avr->data[kRegTwsr] = static_cast<std::uint8_t>((avr->data[kRegTwsr] & 0x07) | 0x18);
    }
    s->sla_w_acked = false;
  }
  // simavr 1.6 does not clear TWINT when the firmware writes a one to it (the datasheet's
  // write-one-to-clear), so a polling master sees the previous TWINT and runs ahead. This
  // handler runs after simavr's own TWCR handler (simavr chains handlers of one register).
  static void twcr_write(avr_t* avr, avr_io_addr_t addr, std::uint8_t v, void*) {
    constexpr std::uint8_t kTwint = 0x80;
    if (v & kTwint) avr->data[addr] = static_cast<std::uint8_t>(avr->data[addr] & ~kTwint);
  }
  static void hook(avr_irq_t*, std::uint32_t value, void* param) {
    auto* s = static_cast<TwiSlave*>(param);
    avr_twi_msg_irq_t v;
    v.u.v = value;
    const std::uint8_t msg = v.u.twi.msg;
    if (msg & TWI_COND_STOP) s->selected = false;
    if (msg & TWI_COND_START) {
      s->selected = false;
      s->index = 0;
      if (s->owner->compass_.present && (v.u.twi.addr >> 1) == fw::kCompassI2cAddress) {
        s->selected = true;
        s->addr = v.u.twi.addr;
        s->sla_w_acked = !(s->addr & 1);
        avr_raise_irq(s->to_mcu, avr_twi_irq_msg(TWI_COND_ACK, s->addr, 1));
        if (s->addr & 1 && s->reg == 0x03) ++s->owner->compass_.reads;
      }
      return;
    }
    if (!s->selected) return;
    if (msg & TWI_COND_WRITE) {
      avr_raise_irq(s->to_mcu, avr_twi_irq_msg(TWI_COND_ACK, s->addr, 1));
      if (s->index++ == 0) {
        s->reg = v.u.twi.data;
      } else {
        s->write_reg(s->reg, v.u.twi.data);
        s->reg = next(s->reg);
      }
    } else if (msg & TWI_COND_READ) {
      avr_raise_irq(s->to_mcu, avr_twi_irq_msg(TWI_COND_READ, s->addr, s->read_reg(s->reg)));
      s->reg = next(s->reg);
    }
  }
};

MotionBoardSim::MotionBoardSim(const std::string& elf_path)
    : mcu_(elf_path), twi_(std::make_unique<TwiSlave>()) {
  namespace mp = fw::motion_pins;
  for (int i = 0; i < 3; ++i) {
    mcu_.set_input(to_pin(mp::kSonarEcho[i]), false);
    mcu_.on_output_change(to_pin(mp::kSonarTrig[i]),
                          [this, i](bool level, std::int64_t t) { on_trigger(i, level, t); });
  }
  mcu_.set_input(to_pin(mp::kCliffLeft), false);
  mcu_.set_input(to_pin(mp::kCliffRight), false);
  twi_->owner = this;
  twi_->to_mcu = avr_io_getirq(mcu_.raw(), AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_INPUT);
  avr_irq_register_notify(avr_io_getirq(mcu_.raw(), AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_OUTPUT),
                          &TwiSlave::hook, twi_.get());
  avr_irq_register_notify(avr_io_getirq(mcu_.raw(), AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_STATUS),
                          &TwiSlave::status_hook, twi_.get());
  constexpr avr_io_addr_t kRegTwcr = 0xBC;
  avr_register_io_write(mcu_.raw(), kRegTwcr, &TwiSlave::twcr_write, twi_.get());
  set_heading_deg(0.0);
}

MotionBoardSim::~MotionBoardSim() = default;

void MotionBoardSim::set_sonar_range_mm(int index, double range_mm) {
  check_index(index);
  sonars_[index].range_mm = std::isfinite(range_mm) ? range_mm : -1.0;
}

void MotionBoardSim::set_sonar_present(int index, bool present) {
  check_index(index);
  sonars_[index].present = present;
}

void MotionBoardSim::set_echo_source(EchoSource source) {
  echo_source_ = std::move(source);
}

const SonarModel& MotionBoardSim::sonar(int index) const {
  check_index(index);
  return sonars_[index];
}

void MotionBoardSim::on_trigger(int i, bool level, std::int64_t t_ns) {
  if (level) {
    trigger_rise_ns_[i] = t_ns;
    return;
  }
  if (trigger_rise_ns_[i] < 0 || t_ns - trigger_rise_ns_[i] < 9'500) return;  // needs >= 10 us
  SonarModel& s = sonars_[i];
  ++s.triggers;
  s.last_trigger_ns = t_ns;
  if (t_ns < busy_until_ns_[i]) {  // the HC-SR04 ignores triggers until its echo line drops
    ++s.ignored_triggers;
    return;
  }
  double pulse_us;
  if (echo_source_) {
    pulse_us = echo_source_(i, t_ns);
    if (!(pulse_us > 0.0)) return;
  } else {
    if (!s.present) return;
    pulse_us = s.range_mm >= 0.0 ? s.range_mm * 5.8 : s.no_echo_pulse_us;
  }
  const Pin echo = to_pin(fw::motion_pins::kSonarEcho[i]);
  const std::int64_t rise = t_ns + static_cast<std::int64_t>(s.echo_delay_us * 1000.0);
  const std::int64_t fall = rise + static_cast<std::int64_t>(pulse_us * 1000.0);
  busy_until_ns_[i] = fall;
  const std::uint64_t gen = ++sonar_generation_[i];
  mcu_.schedule(rise, [this, i, echo, gen] {
    if (gen == sonar_generation_[i]) mcu_.set_input(echo, true);
  });
  mcu_.schedule(fall, [this, i, echo, gen] {
    if (gen == sonar_generation_[i]) mcu_.set_input(echo, false);
  });
}

void MotionBoardSim::set_cliff(Side side, bool no_floor) {
  const fw::PinDef& p =
      side == Side::kLeft ? fw::motion_pins::kCliffLeft : fw::motion_pins::kCliffRight;
  mcu_.set_input(to_pin(p), no_floor);
}

void MotionBoardSim::set_heading_deg(double heading_deg, double horizontal_counts) {
  require(std::isfinite(heading_deg) && horizontal_counts > 0.0 && horizontal_counts < 2000.0,
          "MotionBoardSim::set_heading_deg: heading must be finite and the field in 0..2000 "
          "counts");
  // Sensor x forward, y left: the field points to magnetic north, so at bearing h (clockwise)
  // it is at -h in the robot frame, i.e. (cos h, sin h) in (forward, left).
  const double h = heading_deg * 3.14159265358979323846 / 180.0;
  compass_.x = static_cast<std::int16_t>(std::lround(horizontal_counts * std::cos(h)));
  compass_.y = static_cast<std::int16_t>(std::lround(horizontal_counts * std::sin(h)));
  compass_.z = static_cast<std::int16_t>(-std::lround(horizontal_counts * 1.5));
}

void MotionBoardSim::set_field(std::int16_t x, std::int16_t y, std::int16_t z) {
  compass_.x = x;
  compass_.y = y;
  compass_.z = z;
}

void MotionBoardSim::set_compass_present(bool present) {
  compass_.present = present;
}

MotorReadback MotionBoardSim::motor(Side side) const {
  const bool left = side == Side::kLeft;
  const std::uint8_t tccr0a = mcu_.read_data(kRegTccr0a);
  const std::uint8_t tccr0b = mcu_.read_data(kRegTccr0b);
  const std::uint8_t com = static_cast<std::uint8_t>((tccr0a >> (left ? 6 : 4)) & 3);
  const bool fast_pwm = (tccr0a & 3) == 3 && (tccr0b & 0x08) == 0 && (tccr0b & 7) != 0;
  const std::uint8_t ocr = mcu_.read_data(left ? kRegOcr0a : kRegOcr0b);
  const std::uint8_t portd = mcu_.read_data(kRegPortD);
  const std::uint8_t portb = mcu_.read_data(kRegPortB);
  namespace mp = fw::motion_pins;
  MotorReadback m;
  if (com == 2 && fast_pwm) {  // non-inverting: high from BOTTOM to OCR0x, (OCR + 1) / 256
    m.pwm = ocr;
    m.duty = (ocr + 1) / 256.0;
  } else {
    const bool high = (portd >> (left ? mp::kLeftPwm.bit : mp::kRightPwm.bit)) & 1;
    m.pwm = high ? 255 : 0;
    m.duty = high ? 1.0 : 0.0;
  }
  const bool in1 = (portd >> (left ? mp::kLeftIn1.bit : mp::kRightIn1.bit)) & 1;
  const bool in2 = (portb >> (left ? mp::kLeftIn2.bit : mp::kRightIn2.bit)) & 1;
  m.direction = in1 == in2 ? 0 : (in1 ? 1 : -1);
  const std::uint8_t ddrd = mcu_.read_data(kRegDdrD);
  const std::uint8_t ddrb = mcu_.read_data(kRegDdrB);
  m.driven = ((ddrd >> (left ? mp::kLeftPwm.bit : mp::kRightPwm.bit)) & 1) &&
             ((ddrd >> (left ? mp::kLeftIn1.bit : mp::kRightIn1.bit)) & 1) &&
             ((ddrb >> (left ? mp::kLeftIn2.bit : mp::kRightIn2.bit)) & 1);
  if (!m.driven) m = MotorReadback{};
  return m;
}

}  // namespace svnav::avrsim
