// The board side of the serial link, shared by both boards: decodes host frames byte by byte,
// answers HELLO_REQUEST, and queues outgoing frames whole (a frame that does not fit is dropped
// and counted, never sent in part).
#ifndef SVNAV_FWLOGIC_FRAME_LINK_HPP_
#define SVNAV_FWLOGIC_FRAME_LINK_HPP_

#include <stdint.h>

#include "fwlogic/ring.hpp"
#include "svnav/protocol.h"

namespace svnav {
namespace fw {

class FrameLink {
 public:
  /// Outgoing byte queue size. Holds the largest burst (STATUS + EVENT + CONFIG_ACK + HELLO).
  static constexpr uint16_t kTxCapacity = 256;
  typedef ByteRing<kTxCapacity> TxRing;

  explicit FrameLink(uint8_t board_id);

  /// Starts over after a reset: clears the queues and counters and queues a HELLO.
  void begin(uint32_t now_ms, uint8_t reset_flags);

  /// Feeds one received byte. Returns the completed frame when it is a valid frame of this
  /// protocol version, else nullptr. HELLO_REQUEST is answered here (of any version, so a host
  /// of another version learns ours) and then returned like any frame.
  const proto::Frame* receive(uint8_t byte, uint32_t now_ms);

  /// Queues message `m`. False (and tx_dropped() + 1) when the queue has no room for the frame.
  template <class M>
  bool send(const M& m) {
    uint8_t wire[proto::kMaxWireFrame];
    const uint8_t n = static_cast<uint8_t>(proto::write_message(seq_, m, wire));
    return queue(wire, n);
  }

  /// Queues a HELLO with the given board clock.
  bool send_hello(uint32_t now_ms);

  /// Outgoing bytes (the UART drains this; on the AVR from its data-register-empty interrupt).
  TxRing& tx() { return tx_; }

  uint16_t rx_frames() const { return rx_frames_; }    ///< valid frames received (wraps)
  uint16_t rx_errors() const { return rx_errors_; }    ///< damaged frames received (wraps)
  uint16_t tx_dropped() const { return tx_dropped_; }  ///< frames dropped for lack of room

 private:
  bool queue(const uint8_t* wire, uint8_t n);

  uint8_t board_id_;
  uint8_t reset_flags_;
  uint8_t seq_;
  uint16_t rx_frames_;
  uint16_t rx_errors_;
  uint16_t tx_dropped_;
  proto::FrameDecoder decoder_;
  TxRing tx_;
};

}  // namespace fw
}  // namespace svnav

#endif  // SVNAV_FWLOGIC_FRAME_LINK_HPP_
