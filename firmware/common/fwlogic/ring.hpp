// Single-producer / single-consumer byte ring, safe between one interrupt handler and the main
// loop on the AVR (8-bit indices are written atomically; the buffer is volatile so stores are not
// reordered past the index update). On the host it is an ordinary bounded FIFO.
#ifndef SVNAV_FWLOGIC_RING_HPP_
#define SVNAV_FWLOGIC_RING_HPP_

#include <stdint.h>

namespace svnav {
namespace fw {

/// FIFO of up to N - 1 bytes; N must be a power of two <= 256.
template <uint16_t N>
class ByteRing {
  static_assert(N >= 2 && N <= 256 && (N & (N - 1)) == 0, "N must be a power of two <= 256");

 public:
  ByteRing() : head_(0), tail_(0) {}

  /// Bytes stored.
  uint8_t size() const { return static_cast<uint8_t>((head_ - tail_) & (N - 1)); }
  /// Bytes that still fit.
  uint8_t free() const { return static_cast<uint8_t>(N - 1 - size()); }
  bool empty() const { return head_ == tail_; }

  /// Appends one byte (producer side); false when full.
  bool push(uint8_t b) {
    const uint8_t next = static_cast<uint8_t>((head_ + 1) & (N - 1));
    if (next == tail_) return false;
    buf_[head_] = b;
    head_ = next;
    return true;
  }
  /// Removes the oldest byte (consumer side); false when empty.
  bool pop(uint8_t& b) {
    if (head_ == tail_) return false;
    b = buf_[tail_];
    tail_ = static_cast<uint8_t>((tail_ + 1) & (N - 1));
    return true;
  }
  /// Drops everything (only when neither side is active).
  void clear() { head_ = tail_ = 0; }

 private:
  volatile uint8_t buf_[N];
  volatile uint8_t head_;
  volatile uint8_t tail_;
};

}  // namespace fw
}  // namespace svnav

#endif  // SVNAV_FWLOGIC_RING_HPP_
