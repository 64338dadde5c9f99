// RobotLink against the real board logic (firmware/common/fwlogic) on in-memory pipes, stepped
// in lockstep simulated time: the same frames the firmware sends, no hardware, deterministic.
#include <catch2/catch.hpp>

#include "fwlogic/encoder_reporter.hpp"
#include "fwlogic/motion_controller.hpp"
#include "svnav/error.hpp"
#include "svnav/link.hpp"

using namespace svnav;

namespace {

constexpr std::int64_t kMs = 1'000'000;

// Device side of one board: its logic and the stream end it talks on.
struct FakeBoard {
  std::uint8_t id;
  fw::MotionController motion;
  fw::EncoderReporter encoder;
  std::unique_ptr<ByteStream> dev;
  bool powered = true;  // false: hears nothing, says nothing
  std::int32_t left = 0, right = 0;
  std::vector<std::uint8_t> noise;  // bytes to put on the line once

  explicit FakeBoard(std::uint8_t board) : id(board) {}

  void boot(std::uint32_t now_ms) {
    if (id == proto::kBoardMotion) {
      motion.begin(now_ms, 1);
      motion.set_heading(9000, now_ms);
    } else {
      encoder.begin(now_ms, 1);
    }
  }
  fw::FrameLink& link() { return id == proto::kBoardMotion ? motion.link() : encoder.link(); }

  void step(std::uint32_t now_ms) {
    if (!dev || !powered) return;
    std::uint8_t buf[512];
    const IoResult r = dev->read(buf, sizeof buf, 0);
    for (std::size_t i = 0; i < r.bytes; ++i) {
      if (id == proto::kBoardMotion) {
        motion.receive(buf[i], now_ms);
      } else {
        encoder.receive(buf[i], now_ms);
      }
    }
    if (id == proto::kBoardMotion) {
      motion.update(now_ms);
      const int s = motion.take_sonar_trigger();
      if (s >= 0) motion.sonar_echo(static_cast<std::uint8_t>(s), 5800, now_ms);  // 1 m
    } else {
      left += 3;
      right += 2;
      encoder.update(now_ms, left, right);
    }
    if (!noise.empty()) {
      dev->write(noise.data(), noise.size());
      noise.clear();
    }
    std::vector<std::uint8_t> out;
    std::uint8_t b;
    while (link().tx().pop(b)) out.push_back(b);
    if (!out.empty()) dev->write(out.data(), out.size());
  }
};

// A port whose cable can be unplugged and plugged back: each open() makes a new pipe pair and
// hands the device end to the board.
struct Cable {
  FakeBoard* board;
  bool plugged = true;
  int opens = 0;
  PortSpec spec(const std::string& name) {
    PortSpec s;
    s.name = name;
    s.open = [this]() -> std::unique_ptr<ByteStream> {
      if (!plugged) throw Error("no such device");
      StreamPair p = make_pipe_pair(4096, "cable");
      board->dev = std::move(p.b);
      ++opens;
      return std::move(p.a);
    };
    return s;
  }
  void unplug() {
    plugged = false;
    board->dev.reset();
  }
};

struct Rig {
  FakeBoard motion{proto::kBoardMotion};
  FakeBoard encoder{proto::kBoardEncoder};
  Cable motion_cable{&motion};
  Cable encoder_cable{&encoder};
  std::unique_ptr<RobotLink> link;
  std::uint32_t now_ms = 0;

  explicit Rig(bool motion_first, RobotLinkParams params = {}) {
    motion.boot(0);
    encoder.boot(0);
    std::vector<PortSpec> ports;
    if (motion_first) {
      ports.push_back(motion_cable.spec("port0"));
      ports.push_back(encoder_cable.spec("port1"));
    } else {
      ports.push_back(encoder_cable.spec("port0"));
      ports.push_back(motion_cable.spec("port1"));
    }
    link = std::make_unique<RobotLink>(std::move(ports), params);
  }
  void run_to(std::uint32_t t_ms) {
    for (; now_ms < t_ms; ++now_ms) {
      motion.step(now_ms);
      encoder.step(now_ms);
      link->poll(static_cast<std::int64_t>(now_ms) * kMs);
    }
  }
  std::vector<BoardMessage> take() {
    std::vector<BoardMessage> out;
    BoardMessage m;
    while (link->pop(m)) out.push_back(m);
    return out;
  }
};

template <class T>
std::size_t count_of(const std::vector<BoardMessage>& msgs) {
  std::size_t n = 0;
  for (const auto& m : msgs) n += std::holds_alternative<T>(m.msg) ? 1 : 0;
  return n;
}

std::vector<PortEvent> port_events(const std::vector<BoardMessage>& msgs) {
  std::vector<PortEvent> out;
  for (const auto& m : msgs) {
    if (const auto* e = std::get_if<PortEvent>(&m.msg)) out.push_back(*e);
  }
  return out;
}

}  // namespace

TEST_CASE("RobotLink identifies the boards by HELLO whatever the port order", "[link]") {
  for (bool motion_first : {true, false}) {
    Rig rig(motion_first);
    rig.run_to(200);
    REQUIRE(rig.link->board_up(proto::kBoardMotion));
    REQUIRE(rig.link->board_up(proto::kBoardEncoder));
    CHECK(rig.link->port_of(proto::kBoardMotion) ==
          std::optional<std::size_t>(motion_first ? 0 : 1));
    CHECK(rig.link->port_of(proto::kBoardEncoder) ==
          std::optional<std::size_t>(motion_first ? 1 : 0));
    const auto hello = rig.link->hello(proto::kBoardMotion);
    REQUIRE(hello);
    CHECK(hello->schema_hash == proto::kSchemaHash);
    CHECK_FALSE(rig.link->port_info(0).schema_mismatch);
    const auto msgs = rig.take();
    CHECK(count_of<proto::Hello>(msgs) >= 2);
    CHECK(count_of<proto::Status>(msgs) >= 3);
    CHECK(count_of<proto::Odometry>(msgs) >= 9);
  }
}

TEST_CASE("RobotLink sends DRIVE and HEARTBEAT at 20 Hz and a changed command at once", "[link]") {
  Rig rig(true);
  rig.run_to(100);
  const std::uint16_t frames_before = rig.motion.motion.link().rx_frames();
  rig.run_to(1100);
  const int per_second = rig.motion.motion.link().rx_frames() - frames_before;
  CHECK(per_second >= 38);  // DRIVE + HEARTBEAT every 50 ms: 40 in this second
  CHECK(per_second <= 42);
  CHECK(rig.motion.motion.state() == proto::kStateIdle);

  DriveCommand fwd;
  fwd.action = proto::kActionForward;
  fwd.speed = 140;
  fwd.target_heading_cdeg = 9000;
  rig.link->set_command(fwd);
  const std::uint16_t id = rig.link->command_id();
  rig.run_to(rig.now_ms + 2);  // next poll sends it, the board acts within a millisecond
  CHECK(rig.motion.motion.state() == proto::kStateForward);
  CHECK(rig.motion.motion.outputs().left.pwm == 140);
  rig.link->set_command(fwd);  // unchanged: same id
  CHECK(rig.link->command_id() == id);
  rig.link->set_command(fwd, true);
  CHECK(rig.link->command_id() == id + 1);
  rig.run_to(rig.now_ms + 1000);
  const auto& st = rig.link->last_status();
  REQUIRE(st);
  CHECK(st->value.command_id == id + 1);
  CHECK(st->value.pwm_left == 140);
  CHECK(st->value.last_host_ms + 60 >= rig.now_ms);  // heartbeats echo the host clock
}

TEST_CASE("RobotLink reports a silent board down after 5 STATUS periods and up again", "[link]") {
  Rig rig(true);
  rig.run_to(300);
  rig.take();
  rig.motion.powered = false;
  const std::int64_t last_status = rig.link->last_status()->host_stamp_ns;
  std::int64_t down_at = -1;
  while (rig.now_ms < 1000 && down_at < 0) {
    rig.run_to(rig.now_ms + 1);
    for (const auto& e : port_events(rig.take())) {
      if (e.state == PortState::kDown) down_at = static_cast<std::int64_t>(rig.now_ms - 1) * kMs;
    }
  }
  REQUIRE(down_at > 0);
  // Down once more than 5 x 50 ms passed without STATUS.
  CHECK(down_at - last_status > 250 * kMs);
  CHECK(down_at - last_status <= 252 * kMs);
  CHECK_FALSE(rig.link->board_up(proto::kBoardMotion));
  CHECK(rig.link->board_up(proto::kBoardEncoder));
  rig.motion.powered = true;
  rig.run_to(rig.now_ms + 100);
  CHECK(rig.link->board_up(proto::kBoardMotion));
}

TEST_CASE("RobotLink reopens a port that came back and identifies the board again", "[link]") {
  RobotLinkParams p;
  p.reopen_period_ns = 200 * kMs;
  Rig rig(true, p);
  rig.run_to(200);
  REQUIRE(rig.link->board_up(proto::kBoardEncoder));
  rig.encoder_cable.unplug();
  rig.run_to(300);
  CHECK(rig.link->port_info(1).state == PortState::kClosed);
  CHECK_FALSE(rig.link->board_up(proto::kBoardEncoder));
  rig.run_to(900);  // retries fail while unplugged
  CHECK(rig.link->port_info(1).stats.open_failures >= 2);
  CHECK(rig.link->port_info(1).reason == "no such device");
  rig.encoder_cable.plugged = true;
  rig.encoder.boot(rig.now_ms);  // the board resets when USB power comes back
  rig.run_to(1300);
  CHECK(rig.link->board_up(proto::kBoardEncoder));
  CHECK(rig.link->port_info(1).stats.opens == 2);
  const auto events = port_events(rig.take());
  bool closed = false, reconnected = false;
  for (const auto& e : events) {
    closed = closed || e.state == PortState::kClosed;
    reconnected = reconnected || (closed && e.state == PortState::kUp);
  }
  CHECK(closed);
  CHECK(reconnected);
}

TEST_CASE("RobotLink re-sends CONFIG after a board reset until acknowledged", "[link]") {
  Rig rig(true);
  proto::Config c = fw::MotionController::default_config();
  c.stop_distance_mm = 350;
  rig.link->set_config(c);
  rig.run_to(200);
  REQUIRE(rig.link->last_config_ack());
  CHECK(rig.link->last_config_ack()->value.result == 0);
  CHECK(rig.motion.motion.config().stop_distance_mm == 350);
  rig.motion.boot(rig.now_ms);  // reset: defaults and a fresh HELLO
  CHECK(rig.motion.motion.config().stop_distance_mm == 200);
  rig.run_to(rig.now_ms + 100);
  CHECK(rig.motion.motion.config().stop_distance_mm == 350);
}

TEST_CASE("RobotLink rejects other protocol versions and a second board of the same kind",
          "[link]") {
  // Two motion boards.
  FakeBoard a(proto::kBoardMotion), b(proto::kBoardMotion);
  a.boot(0);
  b.boot(0);
  Cable ca{&a}, cb{&b};
  RobotLink link({ca.spec("a"), cb.spec("b")});
  for (std::uint32_t t = 0; t < 200; ++t) {
    a.step(t);
    b.step(t);
    link.poll(t * kMs);
  }
  CHECK(link.port_info(0).state == PortState::kUp);
  CHECK(link.port_info(1).state == PortState::kRejected);
  CHECK(link.port_info(1).reason.find("already on a") != std::string::npos);

  // A board speaking version 2: its HELLO is recognised and the port rejected.
  StreamPair p = make_pipe_pair();
  ByteStream* dev = p.b.get();
  std::unique_ptr<ByteStream> host = std::move(p.a);
  PortSpec s;
  s.name = "v2";
  s.open = [&host]() { return std::move(host); };
  RobotLink link2({s});
  proto::Hello h{proto::kBoardEncoder, 2, 0, 2, 0, 0, 0, 0};
  std::uint8_t raw[proto::kMaxRawFrame];
  raw[0] = 2;
  raw[1] = 0;
  raw[2] = proto::kMsgHello;
  raw[3] = proto::Hello::kSize;
  proto::encode(h, raw + 4);
  proto::put_u16(raw + 4 + proto::Hello::kSize, proto::crc16_mcrf4xx(raw, 4 + proto::Hello::kSize));
  std::uint8_t wire[proto::kMaxWireFrame] = {0};
  const std::size_t n =
      proto::cobs_encode(raw, 4 + proto::Hello::kSize + proto::kCrcSize, wire + 1) + 2;
  link2.poll(0);
  dev->write(wire, n);
  link2.poll(kMs);
  CHECK(link2.port_info(0).state == PortState::kRejected);
  CHECK(link2.port_info(0).reason.find("protocol version 2") != std::string::npos);
  CHECK(link2.port_info(0).stats.version_mismatch == 1);
}

TEST_CASE("RobotLink survives line noise and counts it", "[link]") {
  Rig rig(true);
  rig.run_to(100);
  for (int burst = 0; burst < 20; ++burst) {
    rig.motion.noise.assign(37, static_cast<std::uint8_t>(0x5A + burst));
    rig.run_to(rig.now_ms + 50);
  }
  CHECK(rig.link->board_up(proto::kBoardMotion));
  const PortInfo info = rig.link->port_info(0);
  CHECK(info.stats.rx.resyncs() == 20);
  CHECK(info.stats.seq_gaps == 0);
  CHECK(info.stats.rx.frames >= 20);
}

TEST_CASE("RobotLink is deterministic in injected time", "[link]") {
  // Two identical runs give identical message streams with identical host stamps.
  const auto run = [] {
    Rig rig(false);
    DriveCommand c;
    c.action = proto::kActionTurnLeft;
    c.speed = 100;
    rig.run_to(150);
    rig.link->set_command(c);
    rig.run_to(700);
    std::vector<std::pair<std::int64_t, std::size_t>> out;
    for (const auto& m : rig.take()) out.emplace_back(m.host_stamp_ns, m.msg.index());
    return out;
  };
  const auto a = run(), b = run();
  CHECK(a.size() > 40);
  CHECK(a == b);
}

TEST_CASE("RobotLinkParams and RobotLink reject bad arguments with the rule", "[link]") {
  RobotLinkParams p;
  p.command_period_ns = 200 * kMs;
  CHECK_THROWS_WITH(p.validate(), Catch::Contains("RobotLinkParams.command_period_ns"));
  p = RobotLinkParams();
  p.down_after_missed = 1;
  CHECK_THROWS_WITH(p.validate(), Catch::Contains("RobotLinkParams.down_after_missed"));
  p = RobotLinkParams();
  p.max_queued_messages = 0;
  CHECK_THROWS_AS(p.validate(), Error);
  CHECK_THROWS_WITH(RobotLink({}), Catch::Contains("at least one port"));
  PortSpec no_opener;
  no_opener.name = "x";
  CHECK_THROWS_WITH(RobotLink({no_opener}), Catch::Contains("has no opener"));
}
