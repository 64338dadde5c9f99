// Firmware-in-the-loop harness: runs the real firmware ELFs on simulated ATmega328Ps (libsimavr)
// in deterministic simulated time, with models of the parts wired to them (encoders, HC-SR04
// sonars, IR cliff sensors, HMC5883L compass, motor driver read-back) and a pseudo-terminal
// bridge so a host program talks to the simulated board exactly as to /dev/ttyUSB0.
//
// Not part of the installed library (target svnav_avrsim). Time is simulated: nothing here
// sleeps or reads a clock; run_until(t_ns) executes firmware instructions until the simulated
// time t_ns (sleeping firmware jumps straight to its next timer event), so a test is exact and
// runs faster than real time. Several Mcu objects (both boards) can live in one process; step
// them in lockstep:
//
//   avrsim::EncoderBoardSim enc(elf_dir + "/encoder_board.elf");
//   avrsim::MotionBoardSim mot(elf_dir + "/motion_board.elf");
//   avrsim::PtyBridge pty_a, pty_b;            // /dev/pts/N each, raw mode
//   enc.mcu().attach_uart(&pty_a);  mot.mcu().attach_uart(&pty_b);
//   RobotLink link({serial_port_spec(pty_a.path()), serial_port_spec(pty_b.path())});
//   for (int64_t t = 0; t < 10'000'000'000; t += 1'000'000) {   // 1 ms steps
//     enc.run_until(t);  mot.run_until(t);  link.poll(t);
//   }
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "svnav/link.hpp"

struct avr_t;
struct avr_irq_t;

namespace svnav::avrsim {

/// Simulated time of one second, in ns.
inline constexpr std::int64_t kSecondNs = 1'000'000'000;

/// An I/O pin: port letter ('B', 'C', 'D') and bit (0..7).
struct Pin {
  char port = 'B';
  int bit = 0;
};

/// One simulated ATmega328P running one firmware ELF. The ELFs carry no simavr .mmcu section:
/// the harness sets the part (atmega328p) and the clock itself. simavr's own console output is
/// silenced; failures surface as svnav::Error.
class Mcu {
 public:
  /// Loads `elf_path` into a fresh ATmega328P clocked at `frequency_hz` and resets it (time 0).
  /// Throws svnav::Error when the file cannot be read or is not an AVR ELF.
  explicit Mcu(const std::string& elf_path, std::uint32_t frequency_hz = 16'000'000);
  ~Mcu();
  Mcu(const Mcu&) = delete;
  Mcu& operator=(const Mcu&) = delete;

  /// Simulated time since reset (ns).
  std::int64_t now_ns() const;
  /// CPU cycles since reset.
  std::uint64_t cycles() const;
  std::uint32_t frequency_hz() const { return frequency_hz_; }

  /// Runs the firmware until simulated time `t_ns` (no-op if already past). Throws svnav::Error
  /// if the firmware crashed or stopped (e.g. slept with interrupts off).
  void run_until(std::int64_t t_ns);
  /// run_until(now_ns() + dt_ns).
  void run_for(std::int64_t dt_ns) { run_until(now_ns() + dt_ns); }

  // ---- UART0 ------------------------------------------------------------------------------
  /// Queues bytes for the firmware's RX line; they arrive at the line rate (one byte per 10 bit
  /// times at 115200 baud), paused while simavr's receive FIFO is full.
  void uart_send(const std::uint8_t* data, std::size_t n);
  void uart_send(const std::vector<std::uint8_t>& data) { uart_send(data.data(), data.size()); }
  /// Bytes queued by uart_send() or the attached stream and not yet delivered.
  std::size_t uart_pending() const { return rx_queue_.size(); }
  /// Takes the bytes the firmware transmitted since the last call (only when no stream is
  /// attached; with a stream they go there).
  std::vector<std::uint8_t> uart_take();
  /// Connects UART0 to `stream` (not owned; nullptr detaches): during run_until() bytes the
  /// firmware sends are written to it and bytes read from it (polled every 200 us of simulated
  /// time) are fed to the firmware. Used with PtyBridge or an in-memory pipe end.
  void attach_uart(ByteStream* stream);

  // ---- pins -------------------------------------------------------------------------------
  /// Drives an input pin from outside (as a sensor would), now.
  void set_input(Pin pin, bool level);
  /// Level the firmware drives on a pin (PORT bit; false for an input).
  bool output_level(Pin pin) const;
  /// True when the firmware configured the pin as an output (DDR bit).
  bool is_output(Pin pin) const;
  /// Calls `cb(level, t_ns)` whenever the firmware changes the level of output `pin`.
  void on_output_change(Pin pin, std::function<void(bool level, std::int64_t t_ns)> cb);

  // ---- simulated-time events --------------------------------------------------------------
  /// Runs `fn` at simulated time `t_ns` (or at once, at the next instruction, if in the past).
  void schedule(std::int64_t t_ns, std::function<void()> fn);

  // ---- introspection ----------------------------------------------------------------------
  /// One byte of data space (registers, I/O at 0x20.., SRAM at 0x100..0x8FF).
  std::uint8_t read_data(std::uint16_t address) const;
  /// Static RAM of the firmware (.data + .bss + .noinit), bytes.
  std::size_t static_ram_bytes() const { return static_ram_bytes_; }
  /// Peak stack depth so far (bytes), from the paint pattern the firmware writes over free RAM
  /// at reset (firmware/common/avr_hal/hal.cpp).
  std::size_t peak_stack_bytes() const;
  /// Raw simavr core (for parts models).
  avr_t* raw() { return avr_; }
  /// simavr IRQ of a port pin.
  avr_irq_t* pin_irq(Pin pin) const;

  /// Converts simulated time to cycles (rounded up) and back.
  std::uint64_t cycles_at(std::int64_t t_ns) const;
  std::int64_t ns_at(std::uint64_t cycle) const;

  // ---- firmware symbols, fault injection, resets -----------------------------------------
  /// Address of a symbol of the ELF, by its mangled or demangled name (e.g.
  /// "(anonymous namespace)::g_millis", "svnav::fw::hal::watchdog_feed()"): a byte address in
  /// flash for code, a data-space address (0x100..) for variables. Throws svnav::Error when the
  /// ELF has no such symbol (for instance after the compiler inlined a function).
  std::uint32_t symbol_address(const std::string& name) const;
  /// Writes one byte of data space (RAM or an I/O register) as the firmware would, between two
  /// instructions. Changing a multi-byte variable the firmware reads with interrupts off is only
  /// consistent while the core sleeps (sleeping()) or before the code that uses it ran.
  void write_data(std::uint16_t address, std::uint8_t value);
  /// Writes a little-endian 32-bit variable of the firmware (write_data() per byte).
  void write_u32(const std::string& variable, std::uint32_t value);
  /// Reads a little-endian 32-bit variable of the firmware.
  std::uint32_t read_u32(const std::string& variable) const;
  /// True while the core is in a sleep mode (between two main-loop passes of the firmware).
  bool sleeping() const;
  /// Executes instructions until the program counter enters `function` (symbol_address() and
  /// its size), or until simulated time `limit_ns`; false if the limit came first. Lets a test
  /// change a variable after the C runtime initialised it but before main() uses it.
  bool run_to_function(const std::string& function, std::int64_t limit_ns);

  /// Fault injection, for tests of the hardware watchdog: overwrites the first instruction(s) of
  /// firmware function `function` in the simulated flash with a jump to itself, so the next call
  /// never returns, as a firmware bug would hang it. With `interrupts_enabled` false the loop is
  /// `cli; rjmp .-4` (interrupt handlers stop too), else `rjmp .-2` (they keep running). The
  /// ELF on disk and the firmware image are not changed: the original instructions come back at
  /// the next reset of the MCU. Throws svnav::Error if the function is too short to patch.
  void hang_in(const std::string& function, bool interrupts_enabled = true);
  /// Resets of the MCU since it was created (watchdog resets; the power-on reset is not
  /// counted).
  int resets() const { return resets_; }
  /// Simulated time of the last reset counted by resets(), or -1.
  std::int64_t last_reset_ns() const { return last_reset_ns_; }

 private:
  struct PinWatch;
  PinWatch& watch(Pin pin);  // finds or creates the watch of a pin
  static std::uint64_t dispatch_trampoline(avr_t* avr, std::uint64_t when, void* param);
  std::uint64_t dispatch(std::uint64_t when);
  void arm_dispatch();
  void step();         // one avr_run(), throwing when the firmware crashed
  void on_reset();     // from simavr's avr_reset(), while it resets the I/O modules
  void after_reset();  // once avr_reset() returned
  struct Symbol {
    std::uint32_t address = 0;
    std::uint32_t size = 0;
  };
  const Symbol& find_symbol(const std::string& name) const;
  void uart_tick();
  void flush_uart_out();

  avr_t* avr_ = nullptr;
  void* firmware_ = nullptr;  // elf_firmware_t, kept for the symbol table
  std::uint32_t frequency_hz_;
  std::size_t static_ram_bytes_ = 0;
  std::uint16_t ram_end_ = 0x8FF;

  std::multimap<std::uint64_t, std::function<void()>> events_;
  bool in_dispatch_ = false;
  std::uint64_t armed_at_ = 0;

  std::vector<std::uint8_t> rx_queue_;  // to the firmware
  std::size_t rx_head_ = 0;
  std::vector<std::uint8_t> tx_out_;  // from the firmware
  bool uart_xoff_ = false;
  bool uart_tick_armed_ = false;
  ByteStream* stream_ = nullptr;
  std::uint64_t cycles_per_byte_ = 1389;

  std::vector<std::unique_ptr<PinWatch>> watches_;

  std::map<std::string, Symbol> symbols_;  // mangled and demangled names
  struct Patch {
    std::uint32_t address;
    std::vector<std::uint8_t> original;
  };
  std::vector<Patch> patches_;  // undone at the next reset
  struct ResetHook;
  std::unique_ptr<ResetHook> reset_hook_;
  bool rearm_after_reset_ = false;
  int resets_ = 0;
  std::int64_t last_reset_ns_ = -1;
};

/// Left / right motor or wheel.
enum class Side { kLeft = 0, kRight = 1 };

/// Motor driver channel as the firmware drives it (L298N-style: PWM on the enable pin, two
/// direction inputs).
struct MotorReadback {
  double duty = 0.0;  ///< fraction of time the enable pin is high, 0..1
  int pwm = 0;        ///< duty in firmware counts 0..255 (255 = always on)
  int direction = 0;  ///< +1 forward (IN1 high), -1 reverse (IN2 high), 0 off/brake
  /// The enable pin and both direction pins are outputs. False while the MCU is in reset or has
  /// not yet run its I/O set-up: the pins float, and what the driver does then depends on its
  /// input pull resistors, not on the firmware (pwm and direction above read 0 then).
  bool driven = false;
  /// Signed PWM (direction * pwm), the value STATUS reports.
  int signed_pwm() const { return direction * pwm; }
};

/// Board A on a simulated MCU with two quadrature encoders (400 pulses per revolution).
class EncoderBoardSim {
 public:
  explicit EncoderBoardSim(const std::string& elf_path);
  Mcu& mcu() { return mcu_; }
  void run_until(std::int64_t t_ns) { mcu_.run_until(t_ns); }

  /// Continuous pulse rate of one wheel (pulses per second; negative = reverse; 0 stops).
  /// Rates take effect at the next pulse edge; the phase of the quadrature is kept.
  void set_wheel_rate(Side side, double pulses_per_s);
  /// Emits exactly `n` pulses (n < 0: reverse) at `pulses_per_s`, then stops that wheel.
  void emit_pulses(Side side, std::int64_t n, double pulses_per_s);
  /// Signed pulses generated so far on a wheel (rising edges of channel A).
  std::int64_t pulses_emitted(Side side) const;
  /// True while an emit_pulses() burst is still running.
  bool busy(Side side) const;
  /// Drives encoder channel `channel` (0 = A, 1 = B) of a wheel to `level` at simulated time
  /// `t_ns` (at once if in the past): edges of a wheel model outside the harness, such as the
  /// simulator's encoder edges. Rising edges of A count in pulses_emitted() (B low: forward).
  /// Do not mix with set_wheel_rate()/emit_pulses() on the same wheel.
  void schedule_edge(Side side, int channel, bool level, std::int64_t t_ns);
  /// Sets both channels of a wheel now, without counting a pulse: the initial state of a wheel
  /// model driven by schedule_edge().
  void set_levels(Side side, bool a, bool b);

 private:
  struct Wheel {
    Pin a, b;
    int phase = 0;  // quadrature state 0..3: (A,B) = 00, 10, 11, 01 going forward
    double rate = 0.0;
    std::int64_t remaining = -1;  // pulses left of a burst, -1: continuous
    std::int64_t emitted = 0;
    std::uint64_t generation = 0;  // invalidates pending steps after a rate change
    bool stepping = false;
    bool level_a = false, level_b = false;  // levels set by schedule_edge()
  };
  void schedule_step(Side side);
  void step(Side side, std::uint64_t generation);

  Mcu mcu_;
  Wheel wheels_[2];
};

/// One HC-SR04: a trigger pulse >= 10 us starts a measurement; after `echo_delay_us` the echo
/// pin goes high for 5.8 us per mm of range (the firmware's us/58 = cm), or for
/// `no_echo_pulse_us` when nothing is in range. Like the real module it ignores triggers until
/// the echo pin of its measurement dropped.
struct SonarModel {
  double range_mm = -1.0;        ///< distance to the obstacle; < 0: no echo
  bool present = true;           ///< false: never answers (missing sensor)
  double echo_delay_us = 450.0;  ///< trigger end to echo start (8-cycle 40 kHz burst)
  double no_echo_pulse_us = 38000.0;
  std::int64_t triggers = 0;          ///< trigger pulses seen
  std::int64_t ignored_triggers = 0;  ///< of those, arrived while the last echo was not over
  std::int64_t last_trigger_ns = -1;  ///< end of the last trigger pulse
};

/// HMC5883L register file as the I2C slave model serves it.
struct CompassModel {
  bool present = true;               ///< false: does not acknowledge its address
  std::int16_t x = 0, y = 0, z = 0;  ///< raw field in counts (gain 1090/Ga)
  std::uint8_t config_a = 0x10, config_b = 0x20, mode = 0x01;  ///< as written by the firmware
  std::int64_t reads = 0;  ///< data-register read transactions served
};

/// Board B on a simulated MCU with three sonars, two cliff sensors, a compass and the motor
/// driver read-back.
class MotionBoardSim {
 public:
  explicit MotionBoardSim(const std::string& elf_path);
  ~MotionBoardSim();
  Mcu& mcu() { return mcu_; }
  void run_until(std::int64_t t_ns) { mcu_.run_until(t_ns); }

  /// Range seen by sonar `index` (0 left, 1 centre, 2 right) for the next triggers, in mm; a
  /// negative value or infinity means no echo.
  void set_sonar_range_mm(int index, double range_mm);
  /// Makes a sonar unplugged (never answers) or present.
  void set_sonar_present(int index, bool present);
  /// Echo pulse width (us) of sonar `index` for a trigger at simulated time `t_ns`; <= 0: the
  /// sensor does not answer.
  using EchoSource = std::function<double(int index, std::int64_t t_ns)>;
  /// When set, every trigger asks `source` for its echo pulse instead of using the scripted
  /// range and presence (a sensor model outside the harness, e.g. the simulator's sonars);
  /// an empty function restores the scripted models.
  void set_echo_source(EchoSource source);
  const SonarModel& sonar(int index) const;

  /// Cliff sensor state: true = no floor (pin high).
  void set_cliff(Side side, bool no_floor);

  /// Sets the compass field for a heading (degrees clockwise from magnetic north) with a
  /// horizontal field of `horizontal_counts` (default ~0.22 Ga at gain 1090).
  void set_heading_deg(double heading_deg, double horizontal_counts = 240.0);
  /// Sets the raw compass field (counts).
  void set_field(std::int16_t x, std::int16_t y, std::int16_t z);
  void set_compass_present(bool present);
  const CompassModel& compass() const { return compass_; }

  /// Motor driver channel as the firmware drives it now.
  MotorReadback motor(Side side) const;

 private:
  struct TwiSlave;
  void on_trigger(int index, bool level, std::int64_t t_ns);

  Mcu mcu_;
  SonarModel sonars_[3];
  EchoSource echo_source_;
  std::int64_t trigger_rise_ns_[3] = {-1, -1, -1};
  std::int64_t busy_until_ns_[3] = {-1, -1, -1};  // end of the echo pulse in progress
  std::uint64_t sonar_generation_[3] = {0, 0, 0};
  CompassModel compass_;
  std::unique_ptr<TwiSlave> twi_;
};

/// Master side of a pseudo-terminal, as a ByteStream the Mcu's UART attaches to. The slave
/// side (path()) behaves like a USB serial adapter: a host opens it with SerialPort. The bridge
/// keeps the slave in raw mode and open itself, so the host may close and reopen it; destroying
/// the bridge hangs the slave up (the host sees the port vanish).
class PtyBridge final : public ByteStream {
 public:
  /// Opens a new pty. If `link_path` is given, also creates a symlink there to the slave
  /// (replacing an existing symlink), so a fixed path can come back after the bridge is
  /// recreated. Throws svnav::Error on failure.
  explicit PtyBridge(const std::string& link_path = {});
  ~PtyBridge() override;
  PtyBridge(const PtyBridge&) = delete;
  PtyBridge& operator=(const PtyBridge&) = delete;

  /// Path a host opens: the symlink if one was requested, else the slave device (/dev/pts/N).
  std::string path() const { return link_path_.empty() ? slave_path_ : link_path_; }
  /// The slave device.
  const std::string& slave_path() const { return slave_path_; }

  IoResult read(std::uint8_t* buf, std::size_t max, int timeout_ms) override;
  IoResult write(const std::uint8_t* data, std::size_t n) override;
  std::string name() const override { return "pty:" + path(); }

 private:
  int master_fd_ = -1;
  int slave_fd_ = -1;
  std::string slave_path_;
  std::string link_path_;
};

/// Directory holding encoder_board.elf and motion_board.elf of this build.
std::string firmware_dir();

}  // namespace svnav::avrsim
