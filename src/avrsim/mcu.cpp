// Mcu: one simavr ATmega328P in simulated time.
#include <cxxabi.h>
#include <fcntl.h>
#include <gelf.h>
#include <libelf.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdarg>
#include <cstdlib>
#include <cstring>
#include <mutex>

#include "avr_extint.h"
#include "avr_ioport.h"
#include "avr_uart.h"
#include "avrsim.hpp"
#include "sim_avr.h"
#include "sim_elf.h"
#include "sim_io.h"
#include "svnav/error.hpp"

namespace svnav::avrsim {

namespace {

// simavr logs through one process-wide function that prints to stdout/stderr by default. The
// harness must stay quiet (the test runner owns the console), so install a logger that drops
// everything; errors surface as svnav::Error from the calls that fail.
void quiet_logger(avr_t*, const int, const char*, va_list) {}

void install_quiet_logger() {
  static std::once_flag once;
  std::call_once(once, [] { avr_global_logger_set(&quiet_logger); });
}

// Simulated time: a sleeping core jumps to its next timer event instead of calling usleep().
void no_sleep(avr_t*, avr_cycle_count_t) {}

// Data-space address of PINx; DDRx = +1, PORTx = +2.
std::uint16_t pin_register(char port) {
  switch (port) {
    case 'B':
      return 0x23;
    case 'C':
      return 0x26;
    case 'D':
      return 0x29;
    default:
      throw Error(std::string("avrsim: port must be B, C or D, got ") + port);
  }
}

struct ElfSymbol {
  std::string name;
  std::uint32_t value;
  std::uint32_t size;
};

// Adds the symbols of a .symtab section to `out`.
void read_symbols(Elf* e, Elf_Scn* scn, const GElf_Shdr& h, std::vector<ElfSymbol>& out) {
  Elf_Data* d = elf_getdata(scn, nullptr);
  if (!d || h.sh_entsize == 0) return;
  const std::size_t n = h.sh_size / h.sh_entsize;
  for (std::size_t i = 0; i < n; ++i) {
    GElf_Sym sym;
    if (!gelf_getsym(d, static_cast<int>(i), &sym)) continue;
    const int type = GELF_ST_TYPE(sym.st_info);
    if (type != STT_FUNC && type != STT_OBJECT) continue;
    const char* name = elf_strptr(e, h.sh_link, sym.st_name);
    if (!name || !*name) continue;
    out.push_back(
        {name, static_cast<std::uint32_t>(sym.st_value), static_cast<std::uint32_t>(sym.st_size)});
  }
}

// Reads the ELF with libelf: false unless it is an AVR executable; else the bytes of the
// sections that occupy SRAM (.data, .bss, .noinit) and the function and variable symbols.
// Checked before simavr's loader, which prints to stderr on bad files.
bool inspect_elf(const std::string& path, std::size_t& static_ram,
                 std::vector<ElfSymbol>& symbols) {
  static_ram = 0;
  if (elf_version(EV_CURRENT) == EV_NONE) return false;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  bool avr = false;
  std::size_t total = 0;
  if (Elf* e = elf_begin(fd, ELF_C_READ, nullptr)) {
    GElf_Ehdr eh;
    avr = elf_kind(e) == ELF_K_ELF && gelf_getehdr(e, &eh) && eh.e_machine == EM_AVR;
    std::size_t shstrndx = 0;
    if (elf_getshdrstrndx(e, &shstrndx) == 0) {
      for (Elf_Scn* s = elf_nextscn(e, nullptr); s; s = elf_nextscn(e, s)) {
        GElf_Shdr h;
        if (!gelf_getshdr(s, &h)) continue;
        if (h.sh_type == SHT_SYMTAB) read_symbols(e, s, h, symbols);
        const char* name = elf_strptr(e, shstrndx, h.sh_name);
        if (name && (!std::strcmp(name, ".data") || !std::strcmp(name, ".bss") ||
                     !std::strcmp(name, ".noinit"))) {
          total += h.sh_size;
        }
      }
    }
    elf_end(e);
  }
  ::close(fd);
  static_ram = total;
  return avr;
}

void free_firmware(elf_firmware_t* f) {
  if (!f) return;
  std::free(f->flash);
  std::free(f->eeprom);
  std::free(f->fuse);
  std::free(f->lockbits);
#if ELF_SYMBOLS
  if (f->symbol) {
    for (std::uint32_t i = 0; i < f->symbolcount; ++i) std::free(f->symbol[i]);
    std::free(f->symbol);
  }
#endif
  std::free(f);
}

}  // namespace

// Sanitizer builds: libsimavr 1.6 never frees its IRQ pool (avr_terminate() leaves it), which
// LeakSanitizer would report at exit. Suppress leaks inside libsimavr only. Weak, so a program
// with its own suppression list keeps it.
extern "C" __attribute__((weak, used)) const char* __lsan_default_suppressions() {
  return "leak:libsimavr.so\n";
}

/// A pin the harness drives (re-asserted when the firmware's pull-up write overrides it) or
/// watches (output changes reported to a callback).
struct Mcu::PinWatch {
  Mcu* mcu = nullptr;
  Pin pin;
  bool driven = false;
  bool level = false;
  bool reassert_pending = false;
  bool last_output = false;
  std::vector<std::function<void(bool, std::int64_t)>> callbacks;
  static void notify(avr_irq_t*, std::uint32_t value, void* param);
};

void Mcu::PinWatch::notify(avr_irq_t*, std::uint32_t value, void* param) {
  auto* w = static_cast<PinWatch*>(param);
  const bool v = (value & 0xFF) != 0;
  if (w->mcu->is_output(w->pin)) {
    if (v != w->last_output) {
      w->last_output = v;
      const std::int64_t t = w->mcu->now_ns();
      for (auto& cb : w->callbacks) cb(v, t);
    }
    return;
  }
  // An input we drive was overwritten (simavr models a PORT write to an input pin, e.g.
  // enabling the pull-up, as the pin going high). The external sensor wins: drive it back.
  if (w->driven && v != w->level && !w->reassert_pending) {
    w->reassert_pending = true;
    w->mcu->schedule(w->mcu->now_ns(), [w] {
      w->reassert_pending = false;
      avr_raise_irq(w->mcu->pin_irq(w->pin), w->level ? 1 : 0);
    });
  }
}

/// An I/O module without registers whose reset() simavr calls at every reset of the core, after
/// it cleared all cycle timers: how the harness learns of a watchdog reset. Standard layout with
/// the avr_io_t first, so the pointer simavr hands back is the hook's.
struct Mcu::ResetHook {
  avr_io_t io;
  Mcu* mcu;
  static void reset(avr_io_t* io) { reinterpret_cast<ResetHook*>(io)->mcu->on_reset(); }
};

Mcu::Mcu(const std::string& elf_path, std::uint32_t frequency_hz) : frequency_hz_(frequency_hz) {
  require(
      frequency_hz >= 1'000'000 && frequency_hz <= 20'000'000,
      "avrsim::Mcu frequency_hz must be in 1000000..20000000, got " + std::to_string(frequency_hz));
  install_quiet_logger();
  if (::access(elf_path.c_str(), R_OK) != 0) {
    throw Error("firmware ELF " + elf_path + ": " + std::strerror(errno));
  }
  std::vector<ElfSymbol> symbols;
  if (!inspect_elf(elf_path, static_ram_bytes_, symbols)) {
    throw Error("firmware ELF " + elf_path + ": not an AVR ELF executable");
  }
  for (const ElfSymbol& sym : symbols) {
    // AVR ELFs place data space at 0x800000 (avr-ld's convention); code addresses are bytes.
    Symbol v{sym.value >= 0x800000 ? sym.value - 0x800000 : sym.value, sym.size};
    symbols_[sym.name] = v;
    int status = 0;
    if (char* d = abi::__cxa_demangle(sym.name.c_str(), nullptr, nullptr, &status)) {
      if (status == 0) symbols_[d] = v;
      std::free(d);
    }
  }
  auto* f = static_cast<elf_firmware_t*>(std::calloc(1, sizeof(elf_firmware_t)));
  if (!f) throw Error("avrsim: out of memory");
  if (elf_read_firmware(elf_path.c_str(), f) != 0 || f->flashsize == 0) {
    free_firmware(f);
    throw Error("firmware ELF " + elf_path + ": not an AVR firmware image");
  }
  avr_ = avr_make_mcu_by_name("atmega328p");
  if (!avr_) {
    free_firmware(f);
    throw Error("avrsim: simavr has no atmega328p core");
  }
  avr_init(avr_);
  std::strncpy(f->mmcu, "atmega328p", sizeof(f->mmcu) - 1);
  f->frequency = frequency_hz;
  avr_load_firmware(avr_, f);
  firmware_ = f;
  avr_->frequency = frequency_hz;
  avr_->sleep = &no_sleep;
  avr_->log = LOG_NONE;
  avr_->gdb_port = 0;
  // simavr emulates a low-level INT0/INT1 (the reset default, ISC = 00) by polling the pin
  // every cycle with a new timer for every low write, even while the interrupt is disabled;
  // on the motion board (cliff sensors on INT0/INT1 pins, held low) that fills simavr's
  // 64-slot timer pool within milliseconds. Neither firmware uses level interrupts, so treat
  // level mode as falling edge.
  avr_extint_set_strict_lvl_trig(avr_, 0, 0);
  avr_extint_set_strict_lvl_trig(avr_, 1, 0);
  ram_end_ = avr_->ramend;
  reset_hook_ = std::make_unique<ResetHook>();
  std::memset(&reset_hook_->io, 0, sizeof reset_hook_->io);
  reset_hook_->io.kind = "svnav-reset-hook";
  reset_hook_->io.reset = &ResetHook::reset;
  reset_hook_->mcu = this;
  avr_register_io(avr_, &reset_hook_->io);
  // 10 bit times per byte at 115200 baud.
  cycles_per_byte_ = static_cast<std::uint64_t>(frequency_hz) * 10 / 115200;

  std::uint32_t uart_flags = 0;  // no stdout echo, no usleep() while the firmware polls
  avr_ioctl(avr_, AVR_IOCTL_UART_SET_FLAGS('0'), &uart_flags);
  avr_irq_register_notify(
      avr_io_getirq(avr_, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
      [](avr_irq_t*, std::uint32_t value, void* p) {
        static_cast<Mcu*>(p)->tx_out_.push_back(static_cast<std::uint8_t>(value));
      },
      this);
  avr_irq_register_notify(
      avr_io_getirq(avr_, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF),
      [](avr_irq_t*, std::uint32_t value, void* p) { static_cast<Mcu*>(p)->uart_xoff_ = value; },
      this);
  avr_irq_register_notify(
      avr_io_getirq(avr_, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON),
      [](avr_irq_t*, std::uint32_t value, void* p) {
        if (value) static_cast<Mcu*>(p)->uart_xoff_ = false;
      },
      this);
}

Mcu::~Mcu() {
  if (avr_) {
    avr_terminate(avr_);
    std::free(avr_);
  }
  free_firmware(static_cast<elf_firmware_t*>(firmware_));
}

// ---- time ----------------------------------------------------------------------------------

std::uint64_t Mcu::cycles() const {
  return avr_->cycle;
}

std::uint64_t Mcu::cycles_at(std::int64_t t_ns) const {
  if (t_ns <= 0) return 0;
  // Split into seconds and a remainder so nothing overflows 64 bits (no __int128 in ISO C++).
  const std::uint64_t f = frequency_hz_, s = static_cast<std::uint64_t>(t_ns / kSecondNs);
  const std::uint64_t r = static_cast<std::uint64_t>(t_ns % kSecondNs);
  return s * f + (r * f + kSecondNs - 1) / kSecondNs;
}

std::int64_t Mcu::ns_at(std::uint64_t cycle) const {
  const std::uint64_t f = frequency_hz_;
  return static_cast<std::int64_t>(cycle / f * kSecondNs + (cycle % f) * kSecondNs / f);
}

std::int64_t Mcu::now_ns() const {
  return ns_at(avr_->cycle);
}

void Mcu::step() {
  const std::uint64_t before = avr_->cycle;
  const int state = avr_run(avr_);
  if (state == cpu_Done || state == cpu_Crashed) {
    throw Error(std::string("avrsim: firmware ") +
                (state == cpu_Done ? "stopped (slept with interrupts disabled)" : "crashed") +
                " at " + std::to_string(now_ns() / 1000) + " us, pc 0x" + [](unsigned pc) {
                  char b[16];
                  std::snprintf(b, sizeof b, "%04x", pc);
                  return std::string(b);
                }(avr_->pc));
  }
  // simavr 1.6 keeps counting cycles across a reset; later versions zero the counter in
  // avr_reset(), which would break simulated time here.
  if (avr_->cycle < before) throw Error("avrsim: simavr reset its cycle counter");
  if (rearm_after_reset_) after_reset();
}

void Mcu::run_until(std::int64_t t_ns) {
  const std::uint64_t target = cycles_at(t_ns);
  if (target <= avr_->cycle) return;
  schedule(t_ns, [] {});  // a sleeping core wakes exactly here instead of overshooting
  while (avr_->cycle < target) step();
  flush_uart_out();
}

bool Mcu::run_to_function(const std::string& function, std::int64_t limit_ns) {
  const Symbol& f = find_symbol(function);
  const std::uint32_t end = f.address + std::max<std::uint32_t>(f.size, 2);
  const std::uint64_t limit = cycles_at(limit_ns);
  schedule(limit_ns, [] {});
  while (avr_->cycle < limit) {
    if (avr_->pc >= f.address && avr_->pc < end) {
      flush_uart_out();
      return true;
    }
    step();
  }
  flush_uart_out();
  return false;
}

// ---- events --------------------------------------------------------------------------------

std::uint64_t Mcu::dispatch_trampoline(avr_t*, std::uint64_t when, void* param) {
  return static_cast<Mcu*>(param)->dispatch(when);
}

std::uint64_t Mcu::dispatch(std::uint64_t) {
  in_dispatch_ = true;
  const std::uint64_t now = avr_->cycle;
  while (!events_.empty() && events_.begin()->first <= now) {
    auto fn = std::move(events_.begin()->second);
    events_.erase(events_.begin());
    fn();
  }
  in_dispatch_ = false;
  armed_at_ = events_.empty() ? 0 : events_.begin()->first;
  return armed_at_;  // simavr re-arms this timer at that absolute cycle (0: none)
}

void Mcu::arm_dispatch() {
  const std::uint64_t first = events_.begin()->first;
  const std::uint64_t now = avr_->cycle;
  avr_cycle_timer_register(avr_, first > now ? first - now : 0, &Mcu::dispatch_trampoline, this);
  armed_at_ = first;
}

void Mcu::schedule(std::int64_t t_ns, std::function<void()> fn) {
  const std::uint64_t c = std::max(cycles_at(t_ns), static_cast<std::uint64_t>(avr_->cycle));
  events_.emplace(c, std::move(fn));
  if (!in_dispatch_ && (armed_at_ == 0 || c < armed_at_)) arm_dispatch();
}

// ---- symbols, fault injection, resets ------------------------------------------------------

const Mcu::Symbol& Mcu::find_symbol(const std::string& name) const {
  const auto it = symbols_.find(name);
  if (it == symbols_.end()) throw Error("avrsim: the firmware ELF has no symbol '" + name + "'");
  return it->second;
}

std::uint32_t Mcu::symbol_address(const std::string& name) const {
  return find_symbol(name).address;
}

void Mcu::write_data(std::uint16_t address, std::uint8_t value) {
  require(address >= 0x100 && address <= ram_end_, "avrsim: write_data() address outside SRAM");
  avr_->data[address] = value;
}

void Mcu::write_u32(const std::string& variable, std::uint32_t value) {
  const Symbol& v = find_symbol(variable);
  require(v.size == 4, "avrsim: '" + variable + "' is not a 4-byte variable");
  for (std::uint32_t i = 0; i < 4; ++i) {
    write_data(static_cast<std::uint16_t>(v.address + i),
               static_cast<std::uint8_t>(value >> (8 * i)));
  }
}

std::uint32_t Mcu::read_u32(const std::string& variable) const {
  const Symbol& v = find_symbol(variable);
  require(v.size == 4, "avrsim: '" + variable + "' is not a 4-byte variable");
  std::uint32_t x = 0;
  for (std::uint32_t i = 0; i < 4; ++i) {
    x |= static_cast<std::uint32_t>(read_data(static_cast<std::uint16_t>(v.address + i)))
         << (8 * i);
  }
  return x;
}

bool Mcu::sleeping() const {
  return avr_->state == cpu_Sleeping;
}

void Mcu::hang_in(const std::string& function, bool interrupts_enabled) {
  const Symbol& f = find_symbol(function);
  // rjmp .-2 (0xCFFF); cli (0x94F8) + rjmp .-4 (0xCFFE); little-endian words.
  static const std::uint8_t kSelfLoop[2] = {0xFF, 0xCF};
  static const std::uint8_t kCliLoop[4] = {0xF8, 0x94, 0xFE, 0xCF};
  const std::uint32_t n = interrupts_enabled ? 2 : 4;
  require(f.size >= n && f.address + f.size <= avr_->flashend + 1,
          "avrsim: '" + function + "' is not a function of at least " + std::to_string(n) +
              " bytes in flash");
  patches_.push_back(
      {f.address, std::vector<std::uint8_t>(avr_->flash + f.address, avr_->flash + f.address + n)});
  std::memcpy(avr_->flash + f.address, interrupts_enabled ? kSelfLoop : kCliLoop, n);
}

void Mcu::after_reset() {
  rearm_after_reset_ = false;
  // The reset restored simavr's level-triggered INT0/INT1 emulation, which fills the cycle
  // timer pool within milliseconds (see the constructor).
  avr_extint_set_strict_lvl_trig(avr_, 0, 0);
  avr_extint_set_strict_lvl_trig(avr_, 1, 0);
  armed_at_ = 0;
  if (!events_.empty()) arm_dispatch();
}

void Mcu::on_reset() {
  ++resets_;
  last_reset_ns_ = now_ns();
  for (auto it = patches_.rbegin(); it != patches_.rend(); ++it) {
    std::memcpy(avr_->flash + it->address, it->original.data(), it->original.size());
  }
  patches_.clear();
  uart_xoff_ = false;  // simavr emptied the receive FIFO
  // avr_reset() cancelled every cycle timer, the event dispatch among them: re-arm it once the
  // reset is over and the extint emulation is tamed again (after_reset()).
  rearm_after_reset_ = true;
}

// ---- UART ----------------------------------------------------------------------------------

void Mcu::uart_send(const std::uint8_t* data, std::size_t n) {
  rx_queue_.insert(rx_queue_.end(), data, data + n);
  if (!uart_tick_armed_) {
    uart_tick_armed_ = true;
    schedule(now_ns(), [this] { uart_tick(); });
  }
}

std::vector<std::uint8_t> Mcu::uart_take() {
  std::vector<std::uint8_t> out;
  out.swap(tx_out_);
  return out;
}

void Mcu::attach_uart(ByteStream* stream) {
  flush_uart_out();
  stream_ = stream;
  if (stream_ && !uart_tick_armed_) {
    uart_tick_armed_ = true;
    schedule(now_ns(), [this] { uart_tick(); });
  }
}

void Mcu::flush_uart_out() {
  if (!stream_ || tx_out_.empty()) return;
  stream_->write(tx_out_.data(), tx_out_.size());  // a full stream drops, like a UART
  tx_out_.clear();
}

void Mcu::uart_tick() {
  std::uint64_t next = 0;
  if (stream_) {
    flush_uart_out();
    std::uint8_t buf[512];
    const IoResult r = stream_->read(buf, sizeof buf, 0);
    rx_queue_.insert(rx_queue_.end(), buf, buf + r.bytes);
    next = static_cast<std::uint64_t>(frequency_hz_) / 5000;  // poll every 200 us
  }
  if (!uart_xoff_ && rx_head_ < rx_queue_.size()) {
    avr_raise_irq(avr_io_getirq(avr_, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT),
                  rx_queue_[rx_head_++]);
  }
  if (rx_head_ == rx_queue_.size()) {
    rx_queue_.clear();
    rx_head_ = 0;
  } else if (rx_head_ > 4096) {
    rx_queue_.erase(rx_queue_.begin(), rx_queue_.begin() + static_cast<std::ptrdiff_t>(rx_head_));
    rx_head_ = 0;
  }
  if (!rx_queue_.empty()) next = cycles_per_byte_;
  if (next == 0) {
    uart_tick_armed_ = false;
    return;
  }
  schedule(ns_at(avr_->cycle + next), [this] { uart_tick(); });
}

// ---- pins ----------------------------------------------------------------------------------

avr_irq_t* Mcu::pin_irq(Pin pin) const {
  pin_register(pin.port);  // validates the port
  require(pin.bit >= 0 && pin.bit <= 7,
          "avrsim: pin bit must be in 0..7, got " + std::to_string(pin.bit));
  return avr_io_getirq(avr_, AVR_IOCTL_IOPORT_GETIRQ(pin.port), pin.bit);
}

std::uint8_t Mcu::read_data(std::uint16_t address) const {
  require(address <= ram_end_, "avrsim: data address beyond RAMEND");
  return avr_->data[address];
}

bool Mcu::is_output(Pin pin) const {
  return (avr_->data[pin_register(pin.port) + 1] >> pin.bit) & 1;
}

bool Mcu::output_level(Pin pin) const {
  return is_output(pin) && ((avr_->data[pin_register(pin.port) + 2] >> pin.bit) & 1);
}

Mcu::PinWatch& Mcu::watch(Pin pin) {
  for (auto& w : watches_) {
    if (w->pin.port == pin.port && w->pin.bit == pin.bit) return *w;
  }
  avr_irq_t* irq = pin_irq(pin);
  watches_.push_back(std::make_unique<PinWatch>());
  PinWatch& w = *watches_.back();
  w.mcu = this;
  w.pin = pin;
  w.last_output = output_level(pin);
  avr_irq_register_notify(irq, &PinWatch::notify, &w);
  return w;
}

void Mcu::set_input(Pin pin, bool level) {
  PinWatch& w = watch(pin);
  w.driven = true;
  w.level = level;
  avr_raise_irq(pin_irq(pin), level ? 1 : 0);
}

void Mcu::on_output_change(Pin pin, std::function<void(bool, std::int64_t)> cb) {
  watch(pin).callbacks.push_back(std::move(cb));
}

std::size_t Mcu::peak_stack_bytes() const {
  // The stack grows down from RAMEND over the paint; the first run of 16 painted bytes below it
  // is untouched RAM.
  constexpr std::uint8_t kPaint = 0xC5;  // firmware/common/avr_hal/hal.hpp kStackPaint
  int run = 0;
  for (int a = ram_end_; a >= 0x100; --a) {
    run = avr_->data[a] == kPaint ? run + 1 : 0;
    if (run == 16) return static_cast<std::size_t>(ram_end_ - (a + 15));
  }
  return static_cast<std::size_t>(ram_end_ - 0x100 + 1);
}

std::string firmware_dir() {
  if (const char* env = std::getenv("SVNAV_FIRMWARE_DIR")) return env;
  return SVNAV_AVRSIM_FIRMWARE_DIR;
}

}  // namespace svnav::avrsim
