#include <algorithm>
#include <exception>

#include "svnav/error.hpp"
#include "svnav/link.hpp"

namespace svnav {

namespace {

const char* board_name(std::uint8_t b) {
  switch (b) {
    case proto::kBoardEncoder:
      return "encoder board";
    case proto::kBoardMotion:
      return "motion board";
    default:
      return "unknown board";
  }
}

std::string ms_text(std::int64_t ns) {
  return std::to_string(ns / 1'000'000) + " ms";
}

}  // namespace

const char* to_string(PortState s) {
  switch (s) {
    case PortState::kClosed:
      return "closed";
    case PortState::kConnecting:
      return "connecting";
    case PortState::kUp:
      return "up";
    case PortState::kDown:
      return "down";
    case PortState::kRejected:
      return "rejected";
  }
  return "?";
}

void RobotLinkParams::validate() const {
  require(command_period_ns > 0 && command_period_ns <= 100'000'000,
          "RobotLinkParams.command_period_ns must be in 1..100000000 (>= 10 Hz), got " +
              std::to_string(command_period_ns));
  require(status_period_ns > 0,
          "RobotLinkParams.status_period_ns must be > 0, got " + std::to_string(status_period_ns));
  require(odometry_period_ns > 0, "RobotLinkParams.odometry_period_ns must be > 0, got " +
                                      std::to_string(odometry_period_ns));
  require(down_after_missed >= 2, "RobotLinkParams.down_after_missed must be >= 2, got " +
                                      std::to_string(down_after_missed));
  require(hello_retry_ns > 0,
          "RobotLinkParams.hello_retry_ns must be > 0, got " + std::to_string(hello_retry_ns));
  require(reopen_period_ns > 0,
          "RobotLinkParams.reopen_period_ns must be > 0, got " + std::to_string(reopen_period_ns));
  require(max_queued_messages > 0, "RobotLinkParams.max_queued_messages must be > 0, got 0");
}

struct RobotLink::Port {
  std::size_t index = 0;
  PortSpec spec;
  std::unique_ptr<ByteStream> stream;
  FrameStreamDecoder decoder;
  FrameStats rx_closed;  // decoder counters of earlier connections
  PortState state = PortState::kClosed;
  std::uint8_t board = proto::kBoardUnknown;
  std::optional<proto::Hello> hello;
  bool schema_mismatch = false;
  bool never_opened = true;
  std::int64_t next_open_ns = 0;
  std::int64_t last_rx_ns = 0;
  std::int64_t last_periodic_ns = 0;
  std::int64_t last_hello_request_ns = 0;
  std::int64_t last_command_ns = 0;
  std::int64_t last_config_ns = 0;
  bool command_sent_once = false;
  bool config_sent_once = false;
  bool have_seq = false;
  std::uint8_t last_seq = 0;
  std::uint8_t tx_seq = 0;
  std::string reason;
  PortStats stats;
};

RobotLink::RobotLink(std::vector<PortSpec> ports, const RobotLinkParams& params) : params_(params) {
  params_.validate();
  require(!ports.empty(), "RobotLink needs at least one port, got none");
  for (std::size_t i = 0; i < ports.size(); ++i) {
    require(static_cast<bool>(ports[i].open),
            "RobotLink port " + std::to_string(i) + " (" + ports[i].name + ") has no opener");
    auto p = std::make_unique<Port>();
    p->index = i;
    p->spec = std::move(ports[i]);
    ports_.push_back(std::move(p));
  }
}

RobotLink::~RobotLink() = default;

void RobotLink::set_command(const DriveCommand& cmd, bool force_new) {
  if (force_new || cmd != command_ || command_id_ == 0) {
    command_ = cmd;
    ++command_id_;
    if (command_id_ == 0) command_id_ = 1;  // 0 only before the first command
    command_dirty_ = true;
  }
}

void RobotLink::set_config(const proto::Config& config) {
  config_ = config;
  config_pending_ = true;
  for (auto& p : ports_) p->config_sent_once = false;
}

void RobotLink::request_hello() {
  hello_requested_ = true;
}

bool RobotLink::pop(BoardMessage& out) {
  if (queue_.empty()) return false;
  out = std::move(queue_.front());
  queue_.pop_front();
  return true;
}

bool RobotLink::board_up(std::uint8_t board) const {
  for (const auto& p : ports_) {
    if (p->board == board && p->state == PortState::kUp) return true;
  }
  return false;
}

std::optional<std::size_t> RobotLink::port_of(std::uint8_t board) const {
  for (const auto& p : ports_) {
    if (p->board == board && (p->state == PortState::kUp || p->state == PortState::kDown)) {
      return p->index;
    }
  }
  return std::nullopt;
}

std::optional<proto::Hello> RobotLink::hello(std::uint8_t board) const {
  const std::optional<std::size_t> i = port_of(board);
  if (!i) return std::nullopt;
  return ports_[*i]->hello;
}

PortInfo RobotLink::port_info(std::size_t i) const {
  const Port& p = *ports_.at(i);
  PortInfo info;
  info.name = p.spec.name;
  info.state = p.state;
  info.board = p.board;
  info.hello = p.hello;
  info.schema_mismatch = p.schema_mismatch;
  info.last_rx_ns = p.last_rx_ns;
  info.reason = p.reason;
  info.stats = p.stats;
  const FrameStats now = p.decoder.stats();
  info.stats.rx = p.rx_closed;
  info.stats.rx.bytes += now.bytes;
  info.stats.rx.frames += now.frames;
  info.stats.rx.crc_errors += now.crc_errors;
  info.stats.rx.format_errors += now.format_errors;
  info.stats.rx.overruns += now.overruns;
  return info;
}

std::int64_t RobotLink::board_period_ns(std::uint8_t board) const {
  return board == proto::kBoardMotion ? params_.status_period_ns : params_.odometry_period_ns;
}

void RobotLink::enqueue(BoardMessage&& m) {
  if (queue_.size() >= params_.max_queued_messages) {
    queue_.pop_front();
    ++queue_overflows_;
  }
  queue_.push_back(std::move(m));
}

void RobotLink::set_state(Port& p, PortState s, const std::string& reason, std::int64_t now_ns) {
  p.reason = reason;
  if (p.state == s) return;
  p.state = s;
  BoardMessage m;
  m.host_stamp_ns = now_ns;
  m.board = p.board;
  m.msg = PortEvent{p.index, s, p.board, reason};
  enqueue(std::move(m));
}

// ---- poll ----------------------------------------------------------------------------------

void RobotLink::poll(std::int64_t now_ns) {
  bool command_delivered = false;
  for (auto& pp : ports_) {
    Port& p = *pp;
    if (!p.stream && (p.never_opened || now_ns >= p.next_open_ns)) open_port(p, now_ns);
    if (p.stream) read_port(p, now_ns);
    if (p.stream) check_timeouts(p, now_ns);
    if (p.stream) {
      const bool motion = p.board == proto::kBoardMotion &&
                          (p.state == PortState::kUp || p.state == PortState::kDown);
      send_due(p, now_ns);
      if (motion && p.stream) command_delivered = true;
    }
  }
  if (command_delivered) command_dirty_ = false;
  hello_requested_ = false;
}

void RobotLink::open_port(Port& p, std::int64_t now_ns) {
  p.never_opened = false;
  p.next_open_ns = now_ns + params_.reopen_period_ns;
  std::unique_ptr<ByteStream> s;
  std::string why = "open returned no stream";
  try {
    s = p.spec.open();
  } catch (const std::exception& e) {
    why = e.what();
  }
  if (!s) {
    ++p.stats.open_failures;
    p.reason = why;
    return;
  }
  p.stream = std::move(s);
  p.decoder = FrameStreamDecoder();
  p.board = proto::kBoardUnknown;
  p.hello.reset();
  p.schema_mismatch = false;
  p.have_seq = false;
  p.last_rx_ns = now_ns;
  p.last_hello_request_ns = now_ns - params_.hello_retry_ns;  // ask at once
  p.command_sent_once = false;
  p.config_sent_once = false;
  ++p.stats.opens;
  set_state(p, PortState::kConnecting, "opened " + p.stream->name(), now_ns);
}

void RobotLink::close_port(Port& p, const std::string& reason, std::int64_t now_ns) {
  const FrameStats s = p.decoder.stats();
  p.rx_closed.bytes += s.bytes;
  p.rx_closed.frames += s.frames;
  p.rx_closed.crc_errors += s.crc_errors;
  p.rx_closed.format_errors += s.format_errors;
  p.rx_closed.overruns += s.overruns;
  p.decoder = FrameStreamDecoder();
  p.stream.reset();
  p.next_open_ns = now_ns + params_.reopen_period_ns;
  set_state(p, PortState::kClosed, reason, now_ns);
  p.board = proto::kBoardUnknown;
  p.hello.reset();
}

void RobotLink::read_port(Port& p, std::int64_t now_ns) {
  std::uint8_t buf[4096];
  for (int round = 0; round < 16 && p.stream; ++round) {  // bounded: poll() never blocks long
    const IoResult r = p.stream->read(buf, sizeof buf, 0);
    if (r.bytes > 0) {
      frames_.clear();
      p.decoder.feed(buf, r.bytes, frames_);
      for (const proto::Frame& f : frames_) handle_frame(p, f, now_ns);
    }
    if (r.closed) {
      close_port(p, "stream closed by " + p.spec.name, now_ns);
      return;
    }
    if (r.bytes < sizeof buf) return;
  }
}

void RobotLink::handle_frame(Port& p, const proto::Frame& f, std::int64_t now_ns) {
  if (f.version() != proto::kVersion) {
    proto::Hello h;
    // HELLO keeps its leading fields in every version, so the mismatch can be named.
    if (f.msg_id() == proto::kMsgHello && proto::decode(f.payload(), f.len(), h)) {
      set_state(p, PortState::kRejected,
                std::string(board_name(h.board_id)) + " speaks protocol version " +
                    std::to_string(f.version()) + ", this host " + std::to_string(proto::kVersion),
                now_ns);
    }
    ++p.stats.version_mismatch;
    return;
  }
  if (f.msg_id() == proto::kMsgHello) p.have_seq = false;  // a reset board restarts at 0
  if (p.have_seq) p.stats.seq_gaps += static_cast<std::uint8_t>(f.seq() - p.last_seq - 1);
  p.have_seq = true;
  p.last_seq = f.seq();

  proto::Hello hello;
  if (f.as(hello)) {
    handle_hello(p, hello, now_ns);
    return;
  }
  if (p.board == proto::kBoardUnknown || p.state == PortState::kRejected) {
    ++p.stats.unidentified;
    return;
  }
  BoardMessage m;
  m.host_stamp_ns = now_ns;
  m.board = p.board;
  bool periodic = false;
  proto::Status status;
  proto::Event event;
  proto::Odometry odo;
  proto::ConfigAck ack;
  if (p.board == proto::kBoardMotion && f.as(status)) {
    last_status_ = Stamped<proto::Status>{now_ns, status};
    m.msg = status;
    periodic = true;
  } else if (p.board == proto::kBoardMotion && f.as(event)) {
    last_event_ = Stamped<proto::Event>{now_ns, event};
    m.msg = event;
  } else if (p.board == proto::kBoardMotion && f.as(ack)) {
    last_ack_ = Stamped<proto::ConfigAck>{now_ns, ack};
    config_pending_ = false;
    m.msg = ack;
  } else if (p.board == proto::kBoardEncoder && f.as(odo)) {
    last_odometry_ = Stamped<proto::Odometry>{now_ns, odo};
    m.msg = odo;
    periodic = true;
  } else {
    ++p.stats.undecodable;
    return;
  }
  p.last_rx_ns = now_ns;
  if (periodic) {
    p.last_periodic_ns = now_ns;
    if (p.state == PortState::kDown) {
      set_state(p, PortState::kUp, std::string(board_name(p.board)) + " sends again", now_ns);
    }
  }
  enqueue(std::move(m));
}

void RobotLink::handle_hello(Port& p, const proto::Hello& h, std::int64_t now_ns) {
  p.last_rx_ns = now_ns;
  if (h.protocol_version != proto::kVersion) {
    set_state(p, PortState::kRejected,
              std::string(board_name(h.board_id)) + " firmware speaks protocol version " +
                  std::to_string(h.protocol_version) + ", this host " +
                  std::to_string(proto::kVersion),
              now_ns);
    return;
  }
  if (h.board_id != proto::kBoardEncoder && h.board_id != proto::kBoardMotion) {
    set_state(p, PortState::kRejected, "unknown board id " + std::to_string(h.board_id), now_ns);
    return;
  }
  for (const auto& other : ports_) {
    if (other.get() != &p && other->board == h.board_id &&
        (other->state == PortState::kUp || other->state == PortState::kDown)) {
      set_state(p, PortState::kRejected,
                std::string(board_name(h.board_id)) + " already on " + other->spec.name, now_ns);
      return;
    }
  }
  p.board = h.board_id;
  p.hello = h;
  p.schema_mismatch = h.schema_hash != proto::kSchemaHash;
  p.last_periodic_ns = now_ns;
  if (h.board_id == proto::kBoardMotion && config_) {
    config_pending_ = true;  // a board that said HELLO may have reset to its defaults
    p.config_sent_once = false;
  }
  set_state(p, PortState::kUp,
            std::string("HELLO: ") + board_name(h.board_id) + ", firmware " +
                std::to_string(h.fw_major) + "." + std::to_string(h.fw_minor) +
                (p.schema_mismatch ? ", schema hash differs" : ""),
            now_ns);
  BoardMessage m;
  m.host_stamp_ns = now_ns;
  m.board = h.board_id;
  m.msg = h;
  enqueue(std::move(m));
}

void RobotLink::check_timeouts(Port& p, std::int64_t now_ns) {
  if (p.state != PortState::kUp) return;
  const std::int64_t limit = params_.down_after_missed * board_period_ns(p.board);
  const std::int64_t silent = now_ns - p.last_periodic_ns;
  if (silent > limit) {
    set_state(p, PortState::kDown,
              std::string(board_name(p.board)) + " silent for " + ms_text(silent), now_ns);
  }
}

template <class M>
void RobotLink::send(Port& p, const M& m, std::int64_t now_ns) {
  if (!p.stream) return;
  std::uint8_t wire[proto::kMaxWireFrame];
  const std::size_t n = proto::write_message(p.tx_seq, m, wire);
  ++p.tx_seq;
  const IoResult r = p.stream->write(wire, n);
  if (r.bytes == n) {
    ++p.stats.tx_frames;
  } else {
    p.stats.tx_dropped_bytes += n - r.bytes;
  }
  if (r.closed) close_port(p, "stream closed by " + p.spec.name, now_ns);
}

void RobotLink::send_due(Port& p, std::int64_t now_ns) {
  const bool identified = p.state == PortState::kUp || p.state == PortState::kDown;
  if (hello_requested_ || (!identified && p.state != PortState::kClosed &&
                           now_ns - p.last_hello_request_ns >= params_.hello_retry_ns)) {
    send(p, proto::HelloRequest(), now_ns);
    p.last_hello_request_ns = now_ns;
  }
  if (!identified) return;
  const bool motion = p.board == proto::kBoardMotion;
  if (!p.command_sent_once || now_ns - p.last_command_ns >= params_.command_period_ns ||
      (motion && command_dirty_)) {
    if (motion && params_.send_drive) {
      proto::Drive d;
      d.action = command_.action;
      d.speed = command_.speed;
      d.target_heading_cdeg = command_.target_heading_cdeg;
      d.command_id = command_id_;
      send(p, d, now_ns);
    }
    proto::Heartbeat hb;
    hb.host_ms = static_cast<std::uint32_t>(now_ns / 1'000'000);
    send(p, hb, now_ns);
    p.last_command_ns = now_ns;
    p.command_sent_once = true;
  }
  if (motion && config_ && config_pending_ &&
      (!p.config_sent_once || now_ns - p.last_config_ns >= params_.hello_retry_ns)) {
    send(p, *config_, now_ns);
    p.last_config_ns = now_ns;
    p.config_sent_once = true;
  }
}

}  // namespace svnav
