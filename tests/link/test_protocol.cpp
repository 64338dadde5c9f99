// protocol.h: CRC, COBS, field encoding, schema, frames.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstring>
#include <map>
#include <random>
#include <sstream>
#include <string>

#include "svnav/link.hpp"
#include "svnav/protocol.h"

using namespace svnav;

namespace {

template <class M>
M round_trip(const M& m) {
  std::uint8_t buf[proto::kMaxPayload];
  proto::encode(m, buf);
  M out;
  REQUIRE(proto::decode(buf, M::kSize, out));
  return out;
}

// Sizes of the schema string's types.
int type_size(const std::string& t) {
  static const std::map<std::string, int> sizes = {
      {"u8", 1}, {"u16", 2}, {"u32", 4}, {"i16", 2}, {"i32", 4}, {"CONFIG", proto::Config::kSize}};
  const auto it = sizes.find(t);
  return it == sizes.end() ? -1000 : it->second;
}

// Sum of the field sizes a schema string "NAME=0xID:type name,type name;" lists.
int schema_size(const std::string& schema) {
  const std::string fields =
      schema.substr(schema.find(':') + 1, schema.find(';') - schema.find(':') - 1);
  int total = 0;
  std::stringstream ss(fields);
  std::string field;
  while (std::getline(ss, field, ',')) {
    if (field.empty()) continue;
    total += type_size(field.substr(0, field.find(' ')));
  }
  return total;
}

bool same(const proto::Hello& a, const proto::Hello& b) {
  return a.board_id == b.board_id && a.protocol_version == b.protocol_version &&
         a.schema_hash == b.schema_hash && a.fw_major == b.fw_major && a.fw_minor == b.fw_minor &&
         a.reset_flags == b.reset_flags && a.reserved == b.reserved && a.board_ms == b.board_ms;
}

bool same(const proto::Config& a, const proto::Config& b) {
  return a.kp_centi == b.kp_centi && a.ki_centi == b.ki_centi && a.kd_centi == b.kd_centi &&
         a.stop_distance_mm == b.stop_distance_mm && a.watchdog_ms == b.watchdog_ms &&
         a.sonar_slot_ms == b.sonar_slot_ms && a.status_period_ms == b.status_period_ms &&
         a.turn_tolerance_cdeg == b.turn_tolerance_cdeg && a.max_correction == b.max_correction &&
         a.min_turn_pwm == b.min_turn_pwm;
}

bool same(const proto::Status& a, const proto::Status& b) {
  return a.board_ms == b.board_ms && a.sonar_mm[0] == b.sonar_mm[0] &&
         a.sonar_mm[1] == b.sonar_mm[1] && a.sonar_mm[2] == b.sonar_mm[2] && a.cliff == b.cliff &&
         a.state == b.state && a.flags == b.flags && a.action == b.action &&
         a.heading_cdeg == b.heading_cdeg && a.target_heading_cdeg == b.target_heading_cdeg &&
         a.pwm_left == b.pwm_left && a.pwm_right == b.pwm_right && a.command_id == b.command_id &&
         a.event_count == b.event_count && a.rx_frames == b.rx_frames &&
         a.rx_errors == b.rx_errors && a.last_host_ms == b.last_host_ms &&
         a.compass_field == b.compass_field;
}

int schema_id(const std::string& schema) {
  return std::stoi(schema.substr(schema.find('=') + 1, 4), nullptr, 16);
}

}  // namespace

TEST_CASE("CRC-16/MCRF4XX check value", "[protocol]") {
  const char* check = "123456789";
  CHECK(proto::crc16_mcrf4xx(reinterpret_cast<const std::uint8_t*>(check), 9) == 0x6F91);
  CHECK(proto::crc16_mcrf4xx(nullptr, 0) == 0xFFFF);
  // Incremental accumulation equals the one-shot value.
  std::uint16_t crc = proto::kCrcInit;
  for (int i = 0; i < 9; ++i)
    crc = proto::crc16_accumulate(static_cast<std::uint8_t>(check[i]), crc);
  CHECK(crc == 0x6F91);
}

TEST_CASE("COBS round trip removes every zero and adds at most one byte", "[protocol]") {
  std::mt19937 rng(1);
  std::uint8_t in[253], enc[254], dec[253];
  for (int trial = 0; trial < 2000; ++trial) {
    const std::size_t n = rng() % 254;
    const int kind = trial % 3;  // random, mostly zeros, no zeros
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint8_t r = static_cast<std::uint8_t>(rng());
      in[i] = kind == 0 ? r : (kind == 1 ? (r < 200 ? 0 : r) : (r | 1));
    }
    const std::size_t m = proto::cobs_encode(in, n, enc);
    CHECK(m <= n + 1);
    CHECK(std::find(enc, enc + m, 0) == enc + m);
    std::size_t out = 0;
    REQUIRE(proto::cobs_decode(enc, m, dec, sizeof dec, &out));
    REQUIRE(out == n);
    CHECK(std::memcmp(in, dec, n) == 0);
  }
}

TEST_CASE("COBS decode rejects malformed blocks", "[protocol]") {
  std::uint8_t out[16];
  std::size_t n = 0;
  const std::uint8_t runs_past_end[] = {0x05, 1, 2};
  CHECK_FALSE(proto::cobs_decode(runs_past_end, 3, out, sizeof out, &n));
  const std::uint8_t zero_inside[] = {0x03, 0, 2};
  CHECK_FALSE(proto::cobs_decode(zero_inside, 3, out, sizeof out, &n));
  const std::uint8_t zero_code[] = {0x00};
  CHECK_FALSE(proto::cobs_decode(zero_code, 1, out, sizeof out, &n));
  const std::uint8_t too_long[] = {0x05, 1, 2, 3, 4};
  CHECK_FALSE(proto::cobs_decode(too_long, 5, out, 3, &n));
}

TEST_CASE("every message survives encode then decode", "[protocol]") {
  std::mt19937 rng(2);
  const auto r8 = [&] { return static_cast<std::uint8_t>(rng()); };
  const auto r16 = [&] { return static_cast<std::uint16_t>(rng()); };
  for (int i = 0; i < 200; ++i) {
    proto::Hello h{r8(), r8(), static_cast<std::uint32_t>(rng()), r8(), r8(),
                   r8(), r8(), static_cast<std::uint32_t>(rng())};
    CHECK(same(round_trip(h), h));

    proto::Drive d{r8(), r8(), r16(), r16()};
    const proto::Drive d2 = round_trip(d);
    CHECK((d2.action == d.action && d2.speed == d.speed &&
           d2.target_heading_cdeg == d.target_heading_cdeg && d2.command_id == d.command_id));

    proto::Config c{r16(), r16(), r16(), r16(), r16(), r16(), r16(), r16(), r8(), r8()};
    CHECK(same(round_trip(c), c));

    proto::ConfigAck a{r8(), r8(), c};
    const proto::ConfigAck a2 = round_trip(a);
    CHECK((a2.result == a.result && a2.reserved == a.reserved && same(a2.config, c)));

    proto::Status s{static_cast<std::uint32_t>(rng()),
                    {r16(), r16(), r16()},
                    r8(),
                    r8(),
                    r8(),
                    r8(),
                    r16(),
                    r16(),
                    static_cast<std::int16_t>(r16()),
                    static_cast<std::int16_t>(r16()),
                    r16(),
                    r16(),
                    r16(),
                    r16(),
                    static_cast<std::uint32_t>(rng()),
                    r16()};
    CHECK(same(round_trip(s), s));

    proto::Event e{static_cast<std::uint32_t>(rng()), r8(), r8(), r16(), r16(), r8()};
    const proto::Event e2 = round_trip(e);
    CHECK((e2.board_ms == e.board_ms && e2.kind == e.kind && e2.detail == e.detail &&
           e2.value == e.value && e2.event_count == e.event_count && e2.state == e.state));

    proto::Odometry o{static_cast<std::uint32_t>(rng()), static_cast<std::int32_t>(rng()),
                      static_cast<std::int32_t>(rng())};
    const proto::Odometry o2 = round_trip(o);
    CHECK((o2.board_ms == o.board_ms && o2.left_ticks == o.left_ticks &&
           o2.right_ticks == o.right_ticks));

    proto::Heartbeat hb{static_cast<std::uint32_t>(rng())};
    CHECK(round_trip(hb).host_ms == hb.host_ms);
  }
}

namespace {
// Visitor that adds up the field sizes a message's visit() lists.
struct SizeCounter {
  std::size_t bytes = 0;
  template <class T>
  void operator()(const T&) {
    bytes += sizeof(T);
  }
};
template <class M>
std::size_t listed_size() {
  SizeCounter c;
  const M m{};
  M::visit(c, m);
  return c.bytes;
}
}  // namespace

TEST_CASE("every message lists exactly kSize bytes of fields", "[protocol]") {
  CHECK(listed_size<proto::Hello>() == proto::Hello::kSize);
  CHECK(listed_size<proto::HelloRequest>() == proto::HelloRequest::kSize);
  CHECK(listed_size<proto::Heartbeat>() == proto::Heartbeat::kSize);
  CHECK(listed_size<proto::Drive>() == proto::Drive::kSize);
  CHECK(listed_size<proto::Config>() == proto::Config::kSize);
  CHECK(listed_size<proto::Status>() == proto::Status::kSize);
  CHECK(listed_size<proto::Event>() == proto::Event::kSize);
  CHECK(listed_size<proto::ConfigAck>() == proto::ConfigAck::kSize);
  CHECK(listed_size<proto::Odometry>() == proto::Odometry::kSize);
}

TEST_CASE("fields are little-endian at the documented byte offsets", "[protocol]") {
  proto::Status s{};
  s.board_ms = 0x04030201;
  s.sonar_mm[0] = 0x0605;
  s.sonar_mm[2] = 0x0A09;
  s.flags = 0x5A;
  s.pwm_left = -2;  // 0xFFFE
  s.pwm_right = 0x1234;
  s.last_host_ms = 0xDDCCBBAA;
  s.compass_field = 0x0123;
  std::uint8_t p[proto::Status::kSize];
  proto::encode(s, p);
  CHECK(p[0] == 0x01);
  CHECK(p[3] == 0x04);
  CHECK(p[4] == 0x05);
  CHECK(p[5] == 0x06);
  CHECK(p[8] == 0x09);
  CHECK(p[12] == 0x5A);
  CHECK(p[18] == 0xFE);
  CHECK(p[19] == 0xFF);
  CHECK(p[20] == 0x34);
  CHECK(p[21] == 0x12);
  CHECK(p[30] == 0xAA);
  CHECK(p[33] == 0xDD);
  CHECK(p[34] == 0x23);
  CHECK(p[35] == 0x01);

  proto::Odometry o{0, -1, 0x7FFFFFFF};
  std::uint8_t q[proto::Odometry::kSize];
  proto::encode(o, q);
  CHECK((q[4] == 0xFF && q[7] == 0xFF && q[8] == 0xFF && q[11] == 0x7F));
  proto::Drive d{proto::kActionTurn90Left, 200, 27000, 0xBEEF};
  std::uint8_t r[proto::Drive::kSize];
  proto::encode(d, r);
  CHECK((r[0] == 4 && r[1] == 200 && r[2] == (27000 & 0xFF) && r[3] == (27000 >> 8) &&
         r[4] == 0xEF && r[5] == 0xBE));
}

TEST_CASE("schema strings describe the encoders and the hash covers them", "[protocol]") {
  const std::pair<const char*, int> schemas[] = {
      {SVNAV_SCHEMA_HELLO, proto::Hello::kSize},
      {SVNAV_SCHEMA_HELLO_REQUEST, proto::HelloRequest::kSize},
      {SVNAV_SCHEMA_HEARTBEAT, proto::Heartbeat::kSize},
      {SVNAV_SCHEMA_DRIVE, proto::Drive::kSize},
      {SVNAV_SCHEMA_CONFIG, proto::Config::kSize},
      {SVNAV_SCHEMA_STATUS, proto::Status::kSize},
      {SVNAV_SCHEMA_EVENT, proto::Event::kSize},
      {SVNAV_SCHEMA_CONFIG_ACK, proto::ConfigAck::kSize},
      {SVNAV_SCHEMA_ODOMETRY, proto::Odometry::kSize}};
  const int ids[] = {proto::Hello::kId, proto::HelloRequest::kId, proto::Heartbeat::kId,
                     proto::Drive::kId, proto::Config::kId,       proto::Status::kId,
                     proto::Event::kId, proto::ConfigAck::kId,    proto::Odometry::kId};
  std::uint32_t h = 2166136261u;
  for (int i = 0; i < 9; ++i) {
    INFO(schemas[i].first);
    CHECK(schema_size(schemas[i].first) == schemas[i].second);
    CHECK(schema_id(schemas[i].first) == ids[i]);
    for (const char* c = schemas[i].first; *c; ++c) {
      h = (h ^ static_cast<std::uint8_t>(*c)) * 16777619u;
    }
  }
  CHECK(h == proto::kSchemaHash);
  // The Hello identity fields keep their offsets in every version (docs/protocol.md).
  CHECK(std::string(SVNAV_SCHEMA_HELLO)
            .rfind("HELLO=0x01:u8 board_id,u8 protocol_version,u32 "
                   "schema_hash,",
                   0) == 0);
}

TEST_CASE("decode rejects short payloads and ignores appended fields", "[protocol]") {
  std::uint8_t p[proto::kMaxPayload] = {};
  proto::Odometry o{1, 2, 3};
  proto::encode(o, p);
  proto::Odometry out;
  CHECK_FALSE(proto::decode(p, proto::Odometry::kSize - 1, out));
  REQUIRE(proto::decode(p, proto::Odometry::kSize + 5, out));
  CHECK(out.right_ticks == 3);
}

TEST_CASE("wire frames are delimited, zero-free inside, and within kMaxWireFrame", "[protocol]") {
  std::uint8_t payload[proto::kMaxPayload];
  for (std::uint8_t fill : {0x00, 0xFF, 0x01}) {
    std::memset(payload, fill, sizeof payload);
    std::uint8_t wire[proto::kMaxWireFrame];
    const std::size_t n = proto::write_frame(200, 0x7E, payload, proto::kMaxPayload, wire);
    CHECK(n <= proto::kMaxWireFrame);
    CHECK(wire[0] == 0);
    CHECK(wire[n - 1] == 0);
    CHECK(std::find(wire + 1, wire + n - 1, 0) == wire + n - 1);
    proto::FrameDecoder d;
    proto::FrameDecoder::Result r = proto::FrameDecoder::kNone;
    for (std::size_t i = 0; i < n; ++i) r = d.push(wire[i]);
    REQUIRE(r == proto::FrameDecoder::kFrame);
    CHECK(d.frame().version() == proto::kVersion);
    CHECK(d.frame().seq() == 200);
    CHECK(d.frame().msg_id() == 0x7E);
    CHECK(d.frame().len() == proto::kMaxPayload);
    CHECK(std::memcmp(d.frame().payload(), payload, proto::kMaxPayload) == 0);
  }
  // Frame::as() checks the id.
  const std::vector<std::uint8_t> w = encode_frame(1, proto::Heartbeat{42});
  proto::FrameDecoder d;
  for (std::uint8_t b : w) d.push(b);
  proto::Heartbeat hb;
  proto::Odometry odo;
  CHECK(d.frame().as(hb));
  CHECK(hb.host_ms == 42);
  CHECK_FALSE(d.frame().as(odo));
}
