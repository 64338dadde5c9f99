// Host side of the robot link: byte streams (serial port, in-memory pipe), a streaming frame
// decoder, and RobotLink, which talks to both boards.
//
// Time is injected: nothing in this module reads a clock or sleeps on its own. RobotLink::poll()
// takes the current time in nanoseconds, so the same code runs against real serial ports in
// real time and against simulated boards in lockstep simulated time. (ByteStream::read() can wait
// when given a timeout; RobotLink always passes 0.)
#pragma once

#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "svnav/protocol.h"

namespace svnav {

// ---------------------------------------------------------------------------------------------
// Byte streams

/// Outcome of a ByteStream transfer.
struct IoResult {
  std::size_t bytes = 0;  ///< bytes transferred
  bool closed = false;    ///< the stream is gone (device unplugged, peer closed): drop it
};

/// A bidirectional byte stream with non-blocking writes and reads with a timeout.
class ByteStream {
 public:
  virtual ~ByteStream() = default;
  /// Reads up to `max` bytes. Waits at most `timeout_ms` for the first byte (0: never waits).
  /// Returns 0 bytes on timeout; `closed` once the other end is gone.
  virtual IoResult read(std::uint8_t* buf, std::size_t max, int timeout_ms) = 0;
  /// Writes without blocking; returns how many bytes were accepted (fewer when the stream's
  /// buffer is full: the rest is dropped, as a UART would when nobody reads).
  virtual IoResult write(const std::uint8_t* data, std::size_t n) = 0;
  /// Human-readable name for messages ("/dev/ttyUSB0", "pipe").
  virtual std::string name() const = 0;
};

/// Serial port settings.
struct SerialParams {
  int baud = 115200;      ///< line speed; one of the standard termios rates 9600..1000000
  bool exclusive = true;  ///< TIOCEXCL: refuse other opens of the same tty while open
  /// Throws svnav::Error naming the field and the rule.
  void validate() const;
};

/// POSIX serial port (termios): raw 8N1, no flow control, non-blocking; works on USB serial
/// adapters (/dev/ttyUSB*, /dev/ttyACM*) and on pseudo-terminals.
class SerialPort final : public ByteStream {
 public:
  /// Opens and configures `path`; drops bytes already waiting in the input buffer. Throws
  /// svnav::Error ("serial port /dev/ttyUSB0: No such file or directory") when the device is
  /// missing, busy or not a terminal.
  explicit SerialPort(const std::string& path, const SerialParams& params = {});
  ~SerialPort() override;
  SerialPort(const SerialPort&) = delete;
  SerialPort& operator=(const SerialPort&) = delete;

  IoResult read(std::uint8_t* buf, std::size_t max, int timeout_ms) override;
  IoResult write(const std::uint8_t* data, std::size_t n) override;
  std::string name() const override { return path_; }
  /// File descriptor (for poll()/select() in an application's own event loop).
  int fd() const { return fd_; }

 private:
  std::string path_;
  int fd_ = -1;
};

/// Two connected in-memory streams, like a null-modem cable: bytes written to one are read from
/// the other. Thread-safe. Destroying one end makes the other report `closed` once it has read
/// everything left. Used by tests and by the simulator's host-side rover model.
struct StreamPair {
  std::unique_ptr<ByteStream> a;
  std::unique_ptr<ByteStream> b;
};
/// Creates a connected pair; each direction buffers up to `capacity_bytes` (writes beyond are
/// dropped and reported as short writes). Names are "<name>:a" and "<name>:b".
StreamPair make_pipe_pair(std::size_t capacity_bytes = 65536, const std::string& name = "pipe");

// ---------------------------------------------------------------------------------------------
// Frame stream decoder

/// Counters of a frame decoder.
struct FrameStats {
  std::uint64_t bytes = 0;          ///< bytes fed
  std::uint64_t frames = 0;         ///< valid frames (CRC ok)
  std::uint64_t crc_errors = 0;     ///< well-formed blocks with a bad CRC
  std::uint64_t format_errors = 0;  ///< bad COBS, length mismatch, too short
  std::uint64_t overruns = 0;       ///< blocks longer than any valid frame
  /// Times data was dropped and the decoder resynchronised at a delimiter (sum of the errors).
  std::uint64_t resyncs() const { return crc_errors + format_errors + overruns; }
};

/// Streaming decoder for byte chunks of any size: frames may be split across or merged within
/// reads, and garbage between them is skipped (counted in stats()).
class FrameStreamDecoder {
 public:
  /// Decodes `n` bytes, appending each complete valid frame to `out` in order. Returns the
  /// number of frames appended.
  std::size_t feed(const std::uint8_t* data, std::size_t n, std::vector<proto::Frame>& out);
  /// Counters since construction.
  FrameStats stats() const;

 private:
  proto::FrameDecoder decoder_;
  std::uint64_t bytes_ = 0;
};

/// Encodes message `m` as one wire frame (leading and trailing 0x00 included).
template <class M>
std::vector<std::uint8_t> encode_frame(std::uint8_t seq, const M& m) {
  std::uint8_t wire[proto::kMaxWireFrame];
  const std::size_t n = proto::write_message(seq, m, wire);
  return std::vector<std::uint8_t>(wire, wire + n);
}

// ---------------------------------------------------------------------------------------------
// RobotLink

/// Opens a port's stream; returns nullptr or throws svnav::Error when it is not available now
/// (RobotLink retries later).
using StreamOpener = std::function<std::unique_ptr<ByteStream>()>;

/// One port RobotLink manages. Which board is behind it is learnt from its HELLO.
struct PortSpec {
  std::string name;   ///< for messages, e.g. the device path
  StreamOpener open;  ///< called on start and after every loss of the port
};

/// A PortSpec that opens the serial device `path`.
PortSpec serial_port_spec(const std::string& path, const SerialParams& params = {});

/// State of one port.
enum class PortState {
  kClosed,      ///< no stream (not opened yet, or lost): reopened every reopen_period_ns
  kConnecting,  ///< stream open, waiting for the board's HELLO
  kUp,          ///< board identified and its periodic frames arrive
  kDown,        ///< identified board silent for down_after_missed periods (stream still open)
  kRejected,    ///< HELLO not acceptable: other protocol version, unknown or duplicate board
};

/// Human-readable name of a PortState ("up", "down", ...).
const char* to_string(PortState s);

/// Motion command as the application states it.
struct DriveCommand {
  std::uint8_t action = proto::kActionStop;  ///< proto::DriveAction
  std::uint8_t speed = 0;                    ///< base PWM 0..255
  /// Heading to hold / turn to (centidegrees clockwise from magnetic north), or
  /// proto::kHeadingInvalid (see proto::Drive).
  std::uint16_t target_heading_cdeg = proto::kHeadingInvalid;
  bool operator==(const DriveCommand& o) const {
    return action == o.action && speed == o.speed && target_heading_cdeg == o.target_heading_cdeg;
  }
  bool operator!=(const DriveCommand& o) const { return !(*this == o); }
};

/// RobotLink parameters. Defaults match the firmware defaults.
struct RobotLinkParams {
  /// Period of DRIVE + HEARTBEAT to the motion board and HEARTBEAT to the encoder board (ns).
  /// Must be <= 100 ms (>= 10 Hz, well inside the 500 ms firmware watchdog). Default 50 ms.
  std::int64_t command_period_ns = 50'000'000;
  /// Expected STATUS period of the motion board (ns), CONFIG.status_period_ms. Default 50 ms.
  std::int64_t status_period_ns = 50'000'000;
  /// Expected ODOMETRY period of the encoder board (ns). Default 20 ms.
  std::int64_t odometry_period_ns = 20'000'000;
  /// A board is down after this many periods without its periodic frame. Default 5, >= 2.
  int down_after_missed = 5;
  /// HELLO_REQUEST repeat while a port is connecting or down (ns). Default 250 ms.
  std::int64_t hello_retry_ns = 250'000'000;
  /// Retry period for opening a closed port (ns). Default 1 s.
  std::int64_t reopen_period_ns = 1'000'000'000;
  /// false: HEARTBEAT only, never DRIVE (dry run: the robot stays where it is). Default true.
  bool send_drive = true;
  /// Received messages kept for pop(); the oldest are dropped (counted) beyond. Default 4096.
  std::size_t max_queued_messages = 4096;
  /// Throws svnav::Error naming the field and the rule.
  void validate() const;
};

/// A port changed state (also queued as a message, in order with the frames).
struct PortEvent {
  std::size_t port = 0;                       ///< index into the PortSpec list
  PortState state = PortState::kClosed;       ///< new state
  std::uint8_t board = proto::kBoardUnknown;  ///< board identified on the port (if any)
  std::string reason;  ///< why, for logs ("HELLO: motion board", "silent 250 ms")
};

/// A message from a board (or a port event), stamped with the host time of the poll() that read
/// it.
struct BoardMessage {
  std::int64_t host_stamp_ns = 0;
  std::uint8_t board = proto::kBoardUnknown;  ///< proto::BoardId of the sender
  std::variant<proto::Hello, proto::Status, proto::Event, proto::Odometry, proto::ConfigAck,
               PortEvent>
      msg;
};

/// A value with the host time it was received.
template <class T>
struct Stamped {
  std::int64_t host_stamp_ns = 0;
  T value{};
};

/// Counters of one port.
struct PortStats {
  FrameStats rx;                       ///< frame decoder counters (all connections)
  std::uint64_t version_mismatch = 0;  ///< valid frames of another protocol version (dropped)
  std::uint64_t unidentified = 0;      ///< frames dropped before the port's HELLO
  std::uint64_t undecodable = 0;       ///< frames with an unknown id or a short payload
  std::uint64_t seq_gaps = 0;          ///< frames missing according to the sequence numbers
  std::uint64_t tx_frames = 0;         ///< frames written completely
  std::uint64_t tx_dropped_bytes = 0;  ///< bytes the stream did not accept
  std::uint64_t opens = 0;             ///< successful opens (1 + reconnects)
  std::uint64_t open_failures = 0;     ///< failed open attempts
};

/// Read-only view of one port.
struct PortInfo {
  std::string name;
  PortState state = PortState::kClosed;
  std::uint8_t board = proto::kBoardUnknown;  ///< identified board, kBoardUnknown if none yet
  std::optional<proto::Hello> hello;          ///< last HELLO on the current connection
  bool schema_mismatch = false;  ///< HELLO schema hash differs from this build's (same version)
  std::int64_t last_rx_ns = 0;   ///< host time of the last valid frame
  std::string reason;            ///< reason of the last state change
  PortStats stats;
};

/// Talks to the encoder and motion boards over any ByteStreams.
///
/// - Matches boards by their HELLO, not by port order (USB adapters enumerate in any order).
/// - Sends the current DRIVE and a HEARTBEAT every command_period_ns (>= 10 Hz) and at once
///   when the command changes.
/// - A board is down after down_after_missed of its periods without STATUS (motion) or
///   ODOMETRY (encoder); it is up again at its next frame. A port whose stream fails is closed
///   and reopened every reopen_period_ns; the board is identified again by HELLO.
/// - CONFIG, once set, is re-sent after every HELLO of the motion board (a reset board has
///   defaults) until acknowledged.
/// - Everything received is queued for pop() with the host time of the poll() that read it,
///   and the latest of each kind is kept.
/// Not thread-safe: call everything from one thread (the application's control loop).
class RobotLink {
 public:
  /// Throws svnav::Error if `params` is invalid or `ports` is empty. Opens nothing yet.
  explicit RobotLink(std::vector<PortSpec> ports, const RobotLinkParams& params = {});
  ~RobotLink();
  RobotLink(const RobotLink&) = delete;
  RobotLink& operator=(const RobotLink&) = delete;

  /// Does all I/O due at host time `now_ns` (monotonic; any epoch): opens ports, reads and
  /// decodes everything available, updates link states, sends what is due. Never blocks.
  void poll(std::int64_t now_ns);

  /// Sets the motion command. A command different from the current one gets a new command_id
  /// (so the firmware treats it as new: restarts turns, may clear an e-stop); `force_new` gives
  /// an unchanged command a new id too. Sent at the next poll(), then repeated.
  void set_command(const DriveCommand& cmd, bool force_new = false);
  /// Current command and its id.
  const DriveCommand& command() const { return command_; }
  std::uint16_t command_id() const { return command_id_; }

  /// Sets the motion board parameters; sent at the next poll() and after every motion HELLO
  /// until a CONFIG_ACK arrives.
  void set_config(const proto::Config& config);

  /// Asks every open port for a HELLO at the next poll().
  void request_hello();

  /// Takes the oldest queued message; false when the queue is empty.
  bool pop(BoardMessage& out);
  /// Messages waiting in the queue.
  std::size_t queued() const { return queue_.size(); }
  /// Messages dropped because the queue was full.
  std::uint64_t queue_overflows() const { return queue_overflows_; }

  /// True when `board` (proto::BoardId) is identified on some port and up.
  bool board_up(std::uint8_t board) const;
  /// Port index `board` is identified on, if any.
  std::optional<std::size_t> port_of(std::uint8_t board) const;
  std::size_t port_count() const { return ports_.size(); }
  /// State, identity and counters of port `i` (< port_count()).
  PortInfo port_info(std::size_t i) const;

  /// Latest messages of each kind (empty until the first one arrives).
  const std::optional<Stamped<proto::Status>>& last_status() const { return last_status_; }
  const std::optional<Stamped<proto::Odometry>>& last_odometry() const { return last_odometry_; }
  const std::optional<Stamped<proto::Event>>& last_event() const { return last_event_; }
  const std::optional<Stamped<proto::ConfigAck>>& last_config_ack() const { return last_ack_; }
  /// Last HELLO of `board`, if one arrived on the current connection.
  std::optional<proto::Hello> hello(std::uint8_t board) const;

  const RobotLinkParams& params() const { return params_; }

 private:
  struct Port;
  void open_port(Port& p, std::int64_t now_ns);
  void close_port(Port& p, const std::string& reason, std::int64_t now_ns);
  void read_port(Port& p, std::int64_t now_ns);
  void handle_frame(Port& p, const proto::Frame& f, std::int64_t now_ns);
  void handle_hello(Port& p, const proto::Hello& h, std::int64_t now_ns);
  void check_timeouts(Port& p, std::int64_t now_ns);
  void send_due(Port& p, std::int64_t now_ns);
  template <class M>
  void send(Port& p, const M& m, std::int64_t now_ns);
  void set_state(Port& p, PortState s, const std::string& reason, std::int64_t now_ns);
  void enqueue(BoardMessage&& m);
  std::int64_t board_period_ns(std::uint8_t board) const;

  RobotLinkParams params_;
  std::vector<std::unique_ptr<Port>> ports_;
  DriveCommand command_;
  std::uint16_t command_id_ = 0;
  bool command_dirty_ = true;
  std::optional<proto::Config> config_;
  bool config_pending_ = false;
  bool hello_requested_ = false;
  std::deque<BoardMessage> queue_;
  std::uint64_t queue_overflows_ = 0;
  std::vector<proto::Frame> frames_;  // scratch, reused
  std::optional<Stamped<proto::Status>> last_status_;
  std::optional<Stamped<proto::Odometry>> last_odometry_;
  std::optional<Stamped<proto::Event>> last_event_;
  std::optional<Stamped<proto::ConfigAck>> last_ack_;
};

}  // namespace svnav
