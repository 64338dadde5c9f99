// Robot protocol shared by the host (C++17) and the two ATmega328P boards (avr-gcc 5.4, C++11).
//
// Plain C++11 on purpose: <stdint.h>/<stddef.h> only, no STL, no exceptions, no allocation, so the
// same header builds the firmware and the host library. Everything is inline or constexpr.
//
// Wire format (docs/protocol.md has the full tables):
//   0x00 | COBS( version | seq | msg_id | len | payload[len] | crc16_lo | crc16_hi ) | 0x00
// - COBS removes every 0x00 from the frame, so 0x00 is a certain frame delimiter: a receiver that
//   lost sync (garbage, a dropped byte) is back in sync at the next 0x00. Senders write a 0x00
//   before and after each frame, so a frame that follows line noise is never lost with it.
// - crc16 is CRC-16/MCRF4XX (the X.25 CRC MAVLink uses; "123456789" -> 0x6F91) over
//   version..payload, sent little-endian.
// - Every multi-byte field is little-endian and encoded/decoded byte by byte by the functions
//   below (never a packed-struct memcpy: the host and the AVR differ in alignment and int size).
// - len <= kMaxPayload (48). A payload longer than a receiver's known size is accepted and the
//   tail ignored (fields may be appended within one protocol version); a shorter one is rejected.
//
// Units: time in ms (uint32, board or host clock, wraps after 49.7 days), headings in
// centidegrees (0..35999) clockwise from magnetic north (compass bearing), distances in mm,
// motor PWM in counts (0..255, signed for direction), encoder ticks as cumulative int32 counts
// (they wrap; take differences as int32: int32_t d = int32_t(uint32_t(now) - uint32_t(prev))).
#ifndef SVNAV_PROTOCOL_H_
#define SVNAV_PROTOCOL_H_

#include <stddef.h>
#include <stdint.h>

namespace svnav {
namespace proto {

// ---------------------------------------------------------------------------------------------
// Framing constants

/// Protocol version carried in every frame. Bumped on any incompatible change (docs/protocol.md,
/// "Versioning"); receivers drop frames of another version except HELLO.
constexpr uint8_t kVersion = 1;
/// Largest payload of any message (bytes).
constexpr uint8_t kMaxPayload = 48;
/// Header bytes before the payload: version, seq, msg_id, len.
constexpr uint8_t kHeaderSize = 4;
/// CRC bytes after the payload.
constexpr uint8_t kCrcSize = 2;
/// Largest frame before COBS encoding (header + payload + CRC).
constexpr uint8_t kMaxRawFrame = kHeaderSize + kMaxPayload + kCrcSize;
/// Largest COBS-encoded frame (one code byte per 254 data bytes, plus the first).
constexpr uint8_t kMaxEncodedFrame = kMaxRawFrame + 1;
/// Largest frame on the wire including the leading and trailing 0x00 delimiters.
constexpr uint8_t kMaxWireFrame = kMaxEncodedFrame + 2;
/// Frame delimiter.
constexpr uint8_t kDelimiter = 0x00;

// ---------------------------------------------------------------------------------------------
// Identifiers

/// Message identifiers (byte 2 of the frame). Direction in brackets.
enum MsgId : uint8_t {
  kMsgHello = 0x01,         ///< [board -> host] identity, at start-up and on request
  kMsgHelloRequest = 0x02,  ///< [host -> board] ask for a HELLO (empty payload)
  kMsgHeartbeat = 0x10,     ///< [host -> board] keeps the motion board's watchdog fed
  kMsgDrive = 0x11,         ///< [host -> motion] motion command
  kMsgConfig = 0x12,        ///< [host -> motion] controller parameters
  kMsgStatus = 0x20,        ///< [motion -> host] periodic state (>= 10 Hz)
  kMsgEvent = 0x21,         ///< [motion -> host] e-stop / cliff / watchdog / turn transitions
  kMsgConfigAck = 0x22,     ///< [motion -> host] answer to CONFIG with the active parameters
  kMsgOdometry = 0x30,      ///< [encoder -> host] cumulative wheel ticks (>= 20 Hz)
};

/// Board identities reported in HELLO.
enum BoardId : uint8_t {
  kBoardUnknown = 0,
  kBoardEncoder = 1,  ///< board A: counts the two wheel encoders
  kBoardMotion = 2,   ///< board B: sonar, cliff, compass, motors
};

/// DRIVE actions.
enum DriveAction : uint8_t {
  kActionStop = 0,         ///< motors off
  kActionForward = 1,      ///< drive forward holding target_heading with the heading PID
  kActionTurnLeft = 2,     ///< rotate in place counter-clockwise (to target_heading if given)
  kActionTurnRight = 3,    ///< rotate in place clockwise (to target_heading if given)
  kActionTurn90Left = 4,   ///< rotate 90 deg counter-clockwise by the compass, then stop
  kActionTurn90Right = 5,  ///< rotate 90 deg clockwise by the compass, then stop
  kActionCount = 6,
};

/// Motion board controller state (STATUS.state, EVENT.state).
enum MotionState : uint8_t {
  kStateIdle = 0,       ///< stopped, ready for a command
  kStateForward = 1,    ///< driving forward under heading control
  kStateTurnLeft = 2,   ///< rotating counter-clockwise
  kStateTurnRight = 3,  ///< rotating clockwise
  kStateEStop = 4,      ///< stopped by sonar or cliff; needs a new command and a clear path
  kStateWatchdog = 5,   ///< stopped because the host went silent; any valid frame clears it
};

/// STATUS.flags bits.
enum StatusFlag : uint8_t {
  kFlagEStop = 1u << 0,         ///< e-stop latched
  kFlagCliff = 1u << 1,         ///< a cliff sensor sees no floor now
  kFlagWatchdog = 1u << 2,      ///< watchdog tripped (host silent)
  kFlagCompassFault = 1u << 3,  ///< compass missing or unreadable; heading is kHeadingInvalid
  kFlagSonarFault = 1u << 4,    ///< at least one sonar did not answer its last trigger
  kFlagConfigured = 1u << 5,    ///< a CONFIG from the host is active (else defaults)
};

/// EVENT.kind values.
enum EventKind : uint8_t {
  kEventEStopSonar = 1,       ///< detail: sonar index, value: range in mm
  kEventEStopCliff = 2,       ///< detail: cliff mask
  kEventEStopCleared = 3,     ///< a new command was accepted; value: command_id
  kEventWatchdogStop = 4,     ///< value: ms since the last valid frame
  kEventWatchdogCleared = 5,  ///< a valid frame arrived after the watchdog stop
  kEventCliffOn = 6,          ///< detail: cliff mask
  kEventCliffOff = 7,         ///< detail: cliff mask (now 0)
  kEventTurnDone = 8,         ///< detail: action, value: heading in centidegrees
  kEventCommandRefused = 9,   ///< detail: action, value: RefuseReason
  kEventCompassLost = 10,     ///< compass stopped answering
  kEventCompassOk = 11,       ///< compass answers again
};

/// EVENT.value of kEventCommandRefused.
enum RefuseReason : uint8_t {
  kRefusePathBlocked = 1,  ///< forward refused: sonar below stop distance or cliff
  kRefuseNoCompass = 2,    ///< heading turn refused: compass fault
  kRefuseBadAction = 3,    ///< unknown action
};

/// Cliff mask bits (STATUS.cliff, EVENT.detail).
enum CliffBit : uint8_t {
  kCliffLeft = 1u << 0,
  kCliffRight = 1u << 1,
};

/// Sonar indices (STATUS.sonar_mm[i]): left (aimed ~30 deg left of forward), centre, right.
enum SonarIndex : uint8_t { kSonarLeft = 0, kSonarCentre = 1, kSonarRight = 2, kSonarCount = 3 };

/// Sonar range meaning "no echo within range" (nothing closer than ~4 m).
constexpr uint16_t kRangeNoEcho = 0xFFFF;
/// Sonar range meaning "no reading": not measured yet, or the sensor did not answer (fault).
constexpr uint16_t kRangeNone = 0;
/// Heading value meaning "no heading" (compass fault) / DRIVE: "hold the current heading".
constexpr uint16_t kHeadingInvalid = 0xFFFF;
/// One full turn in centidegrees.
constexpr uint16_t kFullTurnCdeg = 36000;

// ---------------------------------------------------------------------------------------------
// Schema hash: FNV-1a (32 bit) over the schema strings below, computed at compile time. HELLO
// carries it so the host can tell that both sides were built from the same message layouts.
// Each string lists a message's fields in wire order with their types; tests check every string
// against the encoders, so the hash changes whenever a layout does.

/// FNV-1a step over a NUL-terminated string (C++11 constexpr: one return statement).
constexpr uint32_t fnv1a(const char* s, uint32_t h) {
  return *s == 0 ? h : fnv1a(s + 1, (h ^ static_cast<uint8_t>(*s)) * 16777619u);
}
/// FNV-1a offset basis.
constexpr uint32_t kFnvBasis = 2166136261u;

#define SVNAV_SCHEMA_HELLO                                                              \
  "HELLO=0x01:u8 board_id,u8 protocol_version,u32 schema_hash,u8 fw_major,u8 fw_minor," \
  "u8 reset_flags,u8 reserved,u32 board_ms;"
#define SVNAV_SCHEMA_HELLO_REQUEST "HELLO_REQUEST=0x02:;"
#define SVNAV_SCHEMA_HEARTBEAT "HEARTBEAT=0x10:u32 host_ms;"
#define SVNAV_SCHEMA_DRIVE "DRIVE=0x11:u8 action,u8 speed,u16 target_heading_cdeg,u16 command_id;"
#define SVNAV_SCHEMA_CONFIG                                                                  \
  "CONFIG=0x12:u16 kp_centi,u16 ki_centi,u16 kd_centi,u16 stop_distance_mm,u16 watchdog_ms," \
  "u16 sonar_slot_ms,u16 status_period_ms,u16 turn_tolerance_cdeg,u8 max_correction,"        \
  "u8 min_turn_pwm;"
#define SVNAV_SCHEMA_STATUS                                                                \
  "STATUS=0x20:u32 board_ms,u16 sonar_left_mm,u16 sonar_centre_mm,u16 sonar_right_mm,"     \
  "u8 cliff,u8 state,u8 flags,u8 action,u16 heading_cdeg,u16 target_heading_cdeg,"         \
  "i16 pwm_left,i16 pwm_right,u16 command_id,u16 event_count,u16 rx_frames,u16 rx_errors," \
  "u32 last_host_ms,u16 compass_field;"
#define SVNAV_SCHEMA_EVENT \
  "EVENT=0x21:u32 board_ms,u8 kind,u8 detail,u16 value,u16 event_count,u8 state;"
#define SVNAV_SCHEMA_CONFIG_ACK "CONFIG_ACK=0x22:u8 result,u8 reserved,CONFIG config;"
#define SVNAV_SCHEMA_ODOMETRY "ODOMETRY=0x30:u32 board_ms,i32 left_ticks,i32 right_ticks;"

/// Hash of all message layouts of this build (HELLO.schema_hash).
constexpr uint32_t kSchemaHash =
    fnv1a(SVNAV_SCHEMA_ODOMETRY,
          fnv1a(SVNAV_SCHEMA_CONFIG_ACK,
                fnv1a(SVNAV_SCHEMA_EVENT,
                      fnv1a(SVNAV_SCHEMA_STATUS,
                            fnv1a(SVNAV_SCHEMA_CONFIG,
                                  fnv1a(SVNAV_SCHEMA_DRIVE,
                                        fnv1a(SVNAV_SCHEMA_HEARTBEAT,
                                              fnv1a(SVNAV_SCHEMA_HELLO_REQUEST,
                                                    fnv1a(SVNAV_SCHEMA_HELLO, kFnvBasis)))))))));

// ---------------------------------------------------------------------------------------------
// CRC-16/MCRF4XX and COBS

/// Adds one byte to a CRC-16/MCRF4XX (poly 0x1021 reflected, init 0xFFFF, no final xor); this is
/// MAVLink's crc_accumulate, table-free for the AVR's small flash.
inline uint16_t crc16_accumulate(uint8_t byte, uint16_t crc) {
  uint8_t t = static_cast<uint8_t>(byte ^ static_cast<uint8_t>(crc & 0xFF));
  t = static_cast<uint8_t>(t ^ (t << 4));
  return static_cast<uint16_t>((crc >> 8) ^ (static_cast<uint16_t>(t) << 8) ^
                               (static_cast<uint16_t>(t) << 3) ^ (t >> 4));
}

/// Initial CRC value.
constexpr uint16_t kCrcInit = 0xFFFF;

/// CRC-16/MCRF4XX of `n` bytes ("123456789" -> 0x6F91).
inline uint16_t crc16_mcrf4xx(const uint8_t* data, size_t n, uint16_t crc = kCrcInit) {
  for (size_t i = 0; i < n; ++i) crc = crc16_accumulate(data[i], crc);
  return crc;
}

/// COBS-encodes `n` bytes (n <= 253) into `out`, which must hold n + 1 bytes. Returns the
/// encoded length; the result contains no 0x00.
inline size_t cobs_encode(const uint8_t* in, size_t n, uint8_t* out) {
  size_t code_at = 0, o = 1;
  uint8_t code = 1;
  for (size_t i = 0; i < n; ++i) {
    if (in[i] == 0) {
      out[code_at] = code;
      code_at = o++;
      code = 1;
    } else {
      out[o++] = in[i];
      if (++code == 0xFF) {
        out[code_at] = code;
        code_at = o++;
        code = 1;
      }
    }
  }
  out[code_at] = code;
  return o;
}

/// Decodes a COBS block (without delimiters) into `out` (capacity `cap`). Returns false when the
/// block is malformed (a 0x00 inside, a code byte running past the end) or does not fit.
inline bool cobs_decode(const uint8_t* in, size_t n, uint8_t* out, size_t cap, size_t* out_len) {
  size_t i = 0, o = 0;
  while (i < n) {
    const uint8_t code = in[i];
    const size_t end = i + code;  // one past the last data byte of this block
    if (code == 0 || end > n) return false;
    for (size_t k = i + 1; k < end; ++k) {
      if (in[k] == 0 || o >= cap) return false;
      out[o++] = in[k];
    }
    i = end;
    if (code != 0xFF && i < n) {
      if (o >= cap) return false;
      out[o++] = 0;
    }
  }
  *out_len = o;
  return true;
}

// ---------------------------------------------------------------------------------------------
// Little-endian field access

inline void put_u8(uint8_t* p, uint8_t v) {
  p[0] = v;
}
inline void put_u16(uint8_t* p, uint16_t v) {
  p[0] = static_cast<uint8_t>(v);
  p[1] = static_cast<uint8_t>(v >> 8);
}
inline void put_u32(uint8_t* p, uint32_t v) {
  p[0] = static_cast<uint8_t>(v);
  p[1] = static_cast<uint8_t>(v >> 8);
  p[2] = static_cast<uint8_t>(v >> 16);
  p[3] = static_cast<uint8_t>(v >> 24);
}
inline void put_i16(uint8_t* p, int16_t v) {
  put_u16(p, static_cast<uint16_t>(v));
}
inline void put_i32(uint8_t* p, int32_t v) {
  put_u32(p, static_cast<uint32_t>(v));
}
inline uint8_t get_u8(const uint8_t* p) {
  return p[0];
}
inline uint16_t get_u16(const uint8_t* p) {
  return static_cast<uint16_t>(p[0] | (static_cast<uint16_t>(p[1]) << 8));
}
inline uint32_t get_u32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) |
         (static_cast<uint32_t>(p[2]) << 16) | (static_cast<uint32_t>(p[3]) << 24);
}
// Two's-complement reinterpretation (well defined in gcc/clang; C++20 guarantees it).
inline int16_t get_i16(const uint8_t* p) {
  return static_cast<int16_t>(get_u16(p));
}
inline int32_t get_i32(const uint8_t* p) {
  return static_cast<int32_t>(get_u32(p));
}

// ---------------------------------------------------------------------------------------------
// Messages. Each has kId, kSize (payload bytes) and visit(), the list of its fields in wire
// order that encode()/decode() below walk.

/// HELLO [board -> host]: identity, sent once after reset and on every HELLO_REQUEST. Its first
/// six bytes (board_id, protocol_version, schema_hash) keep this layout in every version.
struct Hello {
  static constexpr uint8_t kId = kMsgHello;
  static constexpr uint8_t kSize = 14;
  uint8_t board_id;          ///< BoardId
  uint8_t protocol_version;  ///< kVersion of the firmware
  uint32_t schema_hash;      ///< kSchemaHash of the firmware
  uint8_t fw_major;          ///< firmware version
  uint8_t fw_minor;
  uint8_t reset_flags;  ///< AVR MCUSR at boot: bit0 power-on, 1 external, 2 brown-out, 3 watchdog
  uint8_t reserved;     ///< 0
  uint32_t board_ms;    ///< board clock (ms since reset)
  /// The fields in wire order (see encode()/decode()).
  template <class V, class Self>
  static void visit(V& v, Self& m) {
    v(m.board_id);
    v(m.protocol_version);
    v(m.schema_hash);
    v(m.fw_major);
    v(m.fw_minor);
    v(m.reset_flags);
    v(m.reserved);
    v(m.board_ms);
  }
};

/// HELLO_REQUEST [host -> board]: empty payload; the board answers with HELLO.
struct HelloRequest {
  static constexpr uint8_t kId = kMsgHelloRequest;
  static constexpr uint8_t kSize = 0;
  template <class V, class Self>
  static void visit(V&, Self&) {}
};

/// HEARTBEAT [host -> board]: any valid frame feeds the watchdog; this one carries the host clock
/// so STATUS.last_host_ms lets the host measure the round trip.
struct Heartbeat {
  static constexpr uint8_t kId = kMsgHeartbeat;
  static constexpr uint8_t kSize = 4;
  uint32_t host_ms;  ///< host clock, ms (low 32 bits)
  /// The fields in wire order (see encode()/decode()).
  template <class V, class Self>
  static void visit(V& v, Self& m) {
    v(m.host_ms);
  }
};

/// DRIVE [host -> motion]. The host repeats the current command at >= 10 Hz with the same
/// command_id; a different command_id is a new command (restarts a turn, may clear an e-stop).
struct Drive {
  static constexpr uint8_t kId = kMsgDrive;
  static constexpr uint8_t kSize = 6;
  uint8_t action;  ///< DriveAction
  uint8_t speed;   ///< base PWM 0..255 (forward cruise or turn speed)
  /// FORWARD: heading to hold; TURN_LEFT/RIGHT: heading to stop at; kHeadingInvalid: hold the
  /// heading at the start of the command (FORWARD) / turn until the next command (TURN_*).
  /// Ignored by TURN_90_* and STOP. Centidegrees 0..35999 clockwise from magnetic north.
  uint16_t target_heading_cdeg;
  uint16_t command_id;  ///< changes with every new command from the host
  /// The fields in wire order (see encode()/decode()).
  template <class V, class Self>
  static void visit(V& v, Self& m) {
    v(m.action);
    v(m.speed);
    v(m.target_heading_cdeg);
    v(m.command_id);
  }
};

/// CONFIG [host -> motion]: controller parameters; the board answers CONFIG_ACK. Values outside
/// the documented ranges are rejected as a whole.
struct Config {
  static constexpr uint8_t kId = kMsgConfig;
  static constexpr uint8_t kSize = 18;
  uint16_t kp_centi;             ///< heading P gain, PWM counts per degree x100 (default 400)
  uint16_t ki_centi;             ///< I gain, PWM counts per degree-second x100 (default 50)
  uint16_t kd_centi;             ///< D gain, PWM counts per degree/s x100 (default 20)
  uint16_t stop_distance_mm;     ///< e-stop when a sonar is below this, 50..1000 (default 200)
  uint16_t watchdog_ms;          ///< host silence before motors stop, 100..5000 (default 500)
  uint16_t sonar_slot_ms;        ///< time per sonar in the round robin, 10..100 (default 25)
  uint16_t status_period_ms;     ///< STATUS period, 10..100 (default 50: 20 Hz)
  uint16_t turn_tolerance_cdeg;  ///< heading turn done within this, 50..2000 (default 300)
  uint8_t max_correction;        ///< PID output limit, PWM counts (default 80)
  uint8_t min_turn_pwm;          ///< slowest PWM of a heading turn near its target (default 90)
  /// The fields in wire order (see encode()/decode()).
  template <class V, class Self>
  static void visit(V& v, Self& m) {
    v(m.kp_centi);
    v(m.ki_centi);
    v(m.kd_centi);
    v(m.stop_distance_mm);
    v(m.watchdog_ms);
    v(m.sonar_slot_ms);
    v(m.status_period_ms);
    v(m.turn_tolerance_cdeg);
    v(m.max_correction);
    v(m.min_turn_pwm);
  }
};

/// CONFIG_ACK [motion -> host]: result and the parameters now active.
struct ConfigAck {
  static constexpr uint8_t kId = kMsgConfigAck;
  static constexpr uint8_t kSize = 2 + Config::kSize;
  uint8_t result;  ///< 0 accepted; else 1-based index of the first rejected CONFIG field
  uint8_t reserved;
  Config config;  ///< active parameters
  /// The fields in wire order (see encode()/decode()).
  template <class V, class Self>
  static void visit(V& v, Self& m) {
    v(m.result);
    v(m.reserved);
    Config::visit(v, m.config);
  }
};

/// STATUS [motion -> host], every status_period_ms (default 50 ms).
struct Status {
  static constexpr uint8_t kId = kMsgStatus;
  static constexpr uint8_t kSize = 36;
  uint32_t board_ms;               ///< board clock
  uint16_t sonar_mm[kSonarCount];  ///< left, centre, right; kRangeNoEcho / kRangeNone
  uint8_t cliff;                   ///< CliffBit mask, 1 = no floor
  uint8_t state;                   ///< MotionState
  uint8_t flags;                   ///< StatusFlag bits
  uint8_t action;                  ///< DriveAction of the current command
  uint16_t heading_cdeg;           ///< compass heading, kHeadingInvalid on compass fault
  uint16_t target_heading_cdeg;    ///< heading being held/turned to, kHeadingInvalid if none
  int16_t pwm_left;                ///< applied PWM, -255..255 (negative = reverse)
  int16_t pwm_right;
  uint16_t command_id;    ///< command_id of the last accepted DRIVE
  uint16_t event_count;   ///< EVENTs emitted since reset (detects lost EVENT frames)
  uint16_t rx_frames;     ///< valid frames received since reset (wraps)
  uint16_t rx_errors;     ///< damaged frames received since reset (wraps)
  uint32_t last_host_ms;  ///< host_ms of the last HEARTBEAT
  /// Strength of the horizontal magnetic field with the heading, in the compass's counts
  /// (HMC5883L at its default gain: 1090 per gauss); 0 = not measured (compass fault).
  uint16_t compass_field;
  /// The fields in wire order (see encode()/decode()).
  template <class V, class Self>
  static void visit(V& v, Self& m) {
    v(m.board_ms);
    v(m.sonar_mm[0]);
    v(m.sonar_mm[1]);
    v(m.sonar_mm[2]);
    v(m.cliff);
    v(m.state);
    v(m.flags);
    v(m.action);
    v(m.heading_cdeg);
    v(m.target_heading_cdeg);
    v(m.pwm_left);
    v(m.pwm_right);
    v(m.command_id);
    v(m.event_count);
    v(m.rx_frames);
    v(m.rx_errors);
    v(m.last_host_ms);
    v(m.compass_field);
  }
};

/// EVENT [motion -> host]: sent once, the moment a transition happens.
struct Event {
  static constexpr uint8_t kId = kMsgEvent;
  static constexpr uint8_t kSize = 11;
  uint32_t board_ms;     ///< board clock at the transition
  uint8_t kind;          ///< EventKind
  uint8_t detail;        ///< per kind (sonar index, cliff mask, action)
  uint16_t value;        ///< per kind (range mm, heading, reason)
  uint16_t event_count;  ///< running count including this event
  uint8_t state;         ///< MotionState after the transition
  /// The fields in wire order (see encode()/decode()).
  template <class V, class Self>
  static void visit(V& v, Self& m) {
    v(m.board_ms);
    v(m.kind);
    v(m.detail);
    v(m.value);
    v(m.event_count);
    v(m.state);
  }
};

/// ODOMETRY [encoder -> host], every 20 ms.
struct Odometry {
  static constexpr uint8_t kId = kMsgOdometry;
  static constexpr uint8_t kSize = 12;
  uint32_t board_ms;    ///< board clock at the snapshot
  int32_t left_ticks;   ///< cumulative left wheel ticks (400 per revolution, + = forward)
  int32_t right_ticks;  ///< cumulative right wheel ticks
  /// The fields in wire order (see encode()/decode()).
  template <class V, class Self>
  static void visit(V& v, Self& m) {
    v(m.board_ms);
    v(m.left_ticks);
    v(m.right_ticks);
  }
};

static_assert(Hello::kSize <= kMaxPayload, "HELLO too large");
static_assert(Heartbeat::kSize <= kMaxPayload, "HEARTBEAT too large");
static_assert(Drive::kSize <= kMaxPayload, "DRIVE too large");
static_assert(Config::kSize <= kMaxPayload, "CONFIG too large");
static_assert(ConfigAck::kSize <= kMaxPayload, "CONFIG_ACK too large");
static_assert(Status::kSize <= kMaxPayload, "STATUS too large");
static_assert(Event::kSize <= kMaxPayload, "EVENT too large");
static_assert(Odometry::kSize <= kMaxPayload, "ODOMETRY too large");
static_assert(kMaxRawFrame <= 253, "COBS helpers assume one block");

// ---- encode / decode ------------------------------------------------------------------------
// Each message lists its fields once, in wire order, in its static visit(); the same list drives
// both directions, so encoder and decoder cannot disagree. Every field is written and read byte
// by byte, little-endian, by the put_*/get_* functions above.

namespace detail {
/// Field visitor that writes little-endian bytes.
struct Writer {
  uint8_t* p;
  void operator()(uint8_t v) {
    put_u8(p, v);
    p += 1;
  }
  void operator()(uint16_t v) {
    put_u16(p, v);
    p += 2;
  }
  void operator()(uint32_t v) {
    put_u32(p, v);
    p += 4;
  }
  void operator()(int16_t v) {
    put_i16(p, v);
    p += 2;
  }
  void operator()(int32_t v) {
    put_i32(p, v);
    p += 4;
  }
};
/// Field visitor that reads little-endian bytes.
struct Reader {
  const uint8_t* p;
  void operator()(uint8_t& v) {
    v = get_u8(p);
    p += 1;
  }
  void operator()(uint16_t& v) {
    v = get_u16(p);
    p += 2;
  }
  void operator()(uint32_t& v) {
    v = get_u32(p);
    p += 4;
  }
  void operator()(int16_t& v) {
    v = get_i16(p);
    p += 2;
  }
  void operator()(int32_t& v) {
    v = get_i32(p);
    p += 4;
  }
};
}  // namespace detail

/// Writes message `m` as exactly M::kSize payload bytes at `p`.
template <class M>
inline void encode(const M& m, uint8_t* p) {
  detail::Writer w = {p};
  M::visit(w, m);
}

/// Reads message `m` from a payload of `len` bytes. False (and `m` untouched) when the payload
/// is shorter than M::kSize; a longer one is accepted (fields appended by a newer sender).
template <class M>
inline bool decode(const uint8_t* p, uint8_t len, M& m) {
  if (len < M::kSize) return false;
  detail::Reader r = {p};
  M::visit(r, m);
  return true;
}

// ---------------------------------------------------------------------------------------------
// Frames

/// Writes one complete wire frame (0x00, COBS block, 0x00) into `out` (kMaxWireFrame bytes).
/// Returns the number of bytes written. `len` must be <= kMaxPayload.
inline size_t write_frame(uint8_t seq, uint8_t msg_id, const uint8_t* payload, uint8_t len,
                          uint8_t* out) {
  uint8_t raw[kMaxRawFrame];
  raw[0] = kVersion;
  raw[1] = seq;
  raw[2] = msg_id;
  raw[3] = len;
  for (uint8_t i = 0; i < len; ++i) raw[kHeaderSize + i] = payload[i];
  const size_t body = static_cast<size_t>(kHeaderSize) + len;
  put_u16(raw + body, crc16_mcrf4xx(raw, body));
  out[0] = kDelimiter;
  const size_t n = cobs_encode(raw, body + kCrcSize, out + 1);
  out[1 + n] = kDelimiter;
  return n + 2;
}

/// Encodes message `m` and writes its wire frame into `out` (kMaxWireFrame bytes).
template <class M>
inline size_t write_message(uint8_t seq, const M& m, uint8_t* out) {
  uint8_t payload[M::kSize > 0 ? M::kSize : 1];
  encode(m, payload);
  return write_frame(seq, M::kId, payload, M::kSize, out);
}

/// One received frame (after COBS decoding and CRC check): header fields and payload.
struct Frame {
  uint8_t raw[kMaxRawFrame];  ///< version, seq, msg_id, len, payload..., crc
  uint8_t version() const { return raw[0]; }
  uint8_t seq() const { return raw[1]; }
  uint8_t msg_id() const { return raw[2]; }
  uint8_t len() const { return raw[3]; }
  const uint8_t* payload() const { return raw + kHeaderSize; }
  /// Decodes the payload as message M (false: wrong id or too short).
  template <class M>
  bool as(M& m) const {
    return msg_id() == M::kId && decode(payload(), len(), m);
  }
};

/// Streaming frame decoder: push bytes one at a time as they arrive, in any split. Survives
/// garbage, truncated and merged frames: any damage costs at most the frames it touches, and the
/// decoder is back in sync at the next 0x00.
class FrameDecoder {
 public:
  /// Outcome of one push().
  enum Result : uint8_t {
    kNone = 0,   ///< byte consumed, no frame ended
    kFrame = 1,  ///< a valid frame ended; read it with frame() before the next push()
    kError = 2,  ///< a damaged block ended and was dropped (see the counters)
  };

  FrameDecoder()
      : n_(0), overflow_(false), frames_(0), crc_errors_(0), format_errors_(0), overruns_(0) {}

  /// Feeds one byte.
  Result push(uint8_t b) {
    if (b != kDelimiter) {
      if (n_ < kMaxEncodedFrame) {
        buf_[n_++] = b;
      } else {
        overflow_ = true;
      }
      return kNone;
    }
    if (n_ == 0 && !overflow_) return kNone;  // idle delimiter between frames
    const Result r = finish();
    n_ = 0;
    overflow_ = false;
    return r;
  }

  /// The frame completed by the last push() that returned kFrame.
  const Frame& frame() const { return frame_; }

  uint32_t frames() const { return frames_; }                ///< valid frames decoded
  uint32_t crc_errors() const { return crc_errors_; }        ///< well-formed blocks, bad CRC
  uint32_t format_errors() const { return format_errors_; }  ///< bad COBS, length, too short
  uint32_t overruns() const { return overruns_; }            ///< blocks longer than any valid frame
  /// Times the decoder dropped data and resynchronised at a delimiter (sum of the error kinds).
  uint32_t resyncs() const { return crc_errors_ + format_errors_ + overruns_; }

 private:
  Result finish() {
    if (overflow_) {
      ++overruns_;
      return kError;
    }
    size_t len = 0;
    if (!cobs_decode(buf_, n_, frame_.raw, kMaxRawFrame, &len) ||
        len < static_cast<size_t>(kHeaderSize) + kCrcSize || frame_.raw[3] > kMaxPayload ||
        len != static_cast<size_t>(kHeaderSize) + frame_.raw[3] + kCrcSize) {
      ++format_errors_;
      return kError;
    }
    const size_t body = len - kCrcSize;
    if (crc16_mcrf4xx(frame_.raw, body) != get_u16(frame_.raw + body)) {
      ++crc_errors_;
      return kError;
    }
    ++frames_;
    return kFrame;
  }

  uint8_t buf_[kMaxEncodedFrame];
  uint8_t n_;
  bool overflow_;
  Frame frame_;
  uint32_t frames_, crc_errors_, format_errors_, overruns_;
};

}  // namespace proto
}  // namespace svnav

#endif  // SVNAV_PROTOCOL_H_
