// NavigationPolicy: the paper's obstacle-avoidance decisions (section 3.3) with ultrasound,
// cliff and firmware e-stop priority, debouncing and committed turns.
//
// Vision rule (per frame, NavigationPolicy::vision_rule): no blob -> FORWARD; blobs only in the
// left half -> TURN_RIGHT; only in the right half -> TURN_LEFT; in both halves -> TURN_90.
// Safety first: link down, a firmware e-stop, a cliff, or a sonar below the stop distance while
// driving forward -> STOP; after `stop_hold_ms` the policy decides again from vision and sonar
// and never commands FORWARD while a sonar still sees something nearer than
// `avoid_distance_mm`. Turns are committed manoeuvres towards a target heading, so a noisy frame
// in the middle of a turn cannot reverse it. Headings are counter-clockwise-positive angles in
// one fixed frame (e.g. the world theta of Odometry, geometry.hpp); a host maps the Action and
// the target heading to the robot protocol's DRIVE message. See docs/navigation.md.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "svnav/segmenter.hpp"

namespace svnav {

/// What the robot should do. Kept independent of the robot protocol; the host maps it.
enum class Action : uint8_t {
  Forward,      ///< drive forward holding Decision::target_heading_rad
  TurnLeft,     ///< turn in place counter-clockwise to target_heading_rad (a turn step)
  TurnRight,    ///< turn in place clockwise to target_heading_rad (a turn step)
  Turn90Left,   ///< turn in place 90 degrees counter-clockwise to target_heading_rad
  Turn90Right,  ///< turn in place 90 degrees clockwise to target_heading_rad
  Stop,         ///< motors off
};

/// Why the policy chose its action (the trigger of the current manoeuvre).
enum class Reason : uint8_t {
  Startup,              ///< first frames: stopped until the path is confirmed clear or blocked
  PathClear,            ///< no blob in the band (and no sonar obstacle): forward
  BlobLeft,             ///< blobs only in the left half: turn right
  BlobRight,            ///< blobs only in the right half: turn left
  BlobsBothSides,       ///< blobs in both halves: turn 90 degrees
  KeepDirection,        ///< blobs still in view after a turn step: keep turning the same way
  ObstacleUnconfirmed,  ///< obstacle seen for fewer than `confirm_frames` frames: keep forward
  ClearUnconfirmed,     ///< path clear for fewer than `clear_frames` frames: wait stopped
  SonarAvoid,           ///< vision clear, a sonar below avoid_distance_mm: turn away from it
  SonarStop,            ///< a sonar below stop_distance_mm while driving forward: stop
  Cliff,                ///< a cliff sensor fired: stop, then turn 90 degrees away from it
  EStop,                ///< the firmware reported an e-stop: stop
  LinkDown,             ///< no link to the robot (sensor data stale): stop
  /// Vision clear where it can see, but an image half has too few confident pixels to tell
  /// (NavigationParams::min_confident_fraction): forward on the sonars at reduced speed.
  VisionUnknown,
  /// No progress for stall_timeout_ms: turn towards the most open sonar direction.
  Escape,
  /// Blind: a remembered sonar echo (SonarMemory) lies in the corridor the footprint would sweep
  /// driving on: turn away from it.
  MemoryBlocked,
  /// Blind: a look turn after blind_leg_m of sonar-only driving, so the side sonars sweep the
  /// walls a straight drive meets at glancing angles (where they give no echo).
  BlindScan,
  /// FORWARD for NavigationParams::forward_blocked_ms without moving: against something no
  /// sensor sees; remembered across the front edge, turn 90 degrees away.
  Bumped,
};

/// A sensor a decision refers to.
enum class Sensor : uint8_t {
  None,         ///< the decision comes from vision alone
  SonarLeft,    ///< left (+30 deg) sonar
  SonarCentre,  ///< centre sonar
  SonarRight,   ///< right (-30 deg) sonar
  CliffLeft,    ///< left IR cliff sensor
  CliffRight,   ///< right IR cliff sensor
  CliffBoth,    ///< both cliff sensors
  EStop,        ///< firmware e-stop flag or event
  Link,         ///< the serial link to the motion board
};

/// Index of each sonar in SensorSnapshot::sonar_mm.
enum SonarIndex : int { kSonarLeft = 0, kSonarCentre = 1, kSonarRight = 2 };

/// Sonar value meaning "no echo" (nothing in range, or a glancing surface).
inline constexpr int kSonarNoEcho = -1;

/// The robot's sensors at decision time, filled by the host from the firmware's STATUS/EVENT.
struct SensorSnapshot {
  int64_t stamp_ns = 0;  ///< time of this snapshot (host steady clock or simulated), ns
  /// Ranges of the left (+30 deg), centre and right (-30 deg) sonars, mm; kSonarNoEcho = none.
  std::array<int, 3> sonar_mm{kSonarNoEcho, kSonarNoEcho, kSonarNoEcho};
  bool cliff_left = false;   ///< left IR cliff sensor sees no floor
  bool cliff_right = false;  ///< right IR cliff sensor sees no floor
  /// Firmware STATUS e-stop flag (the policy reacts to its rising edge).
  bool estop_active = false;
  bool estop_event = false;  ///< an e-stop EVENT arrived since the previous snapshot
  bool link_up = true;       ///< the host hears the motion board (STATUS not timed out)
  double heading_rad = 0.0;  ///< robot heading, counter-clockwise-positive, rad (any fixed frame)
  /// Robot position (e.g. Odometry::pose()), m, in the frame of heading_rad: the stall detector
  /// measures progress with it. A host without a position must set
  /// NavigationParams::stall_timeout_ms = 0, or the robot looks stalled and escapes every
  /// stall_timeout_ms.
  double x_m = 0.0;
  double y_m = 0.0;
  /// The robot did not carry out this policy's previous decision: the host commanded something
  /// else (an operator hold, a path follower's turn, a recovery). The policy then restarts its
  /// progress timers (bump, blocked turn, stall), which would otherwise read the robot standing
  /// still or turning on someone else's command as being blocked.
  bool host_override = false;
};

/// Where one sonar sits on the robot (robot frame: x forward, y left; angles counter-clockwise).
struct SonarMountGeometry {
  double x_m = 0.16;     ///< forward of the robot origin, m
  double y_m = 0.0;      ///< left of the robot origin, m
  double yaw_deg = 0.0;  ///< pointing direction from the robot's x axis, deg
};

/// Parameters of the NavigationPolicy.
struct NavigationParams {
  int stop_distance_mm = 200;  ///< sonar range below which forward motion stops, mm; > 0
  /// Sonar range below which the path ahead counts as blocked (no FORWARD; turn away), mm;
  /// >= stop_distance_mm.
  int avoid_distance_mm = 300;
  int sonar_max_range_mm = 4000;  ///< range assumed for "no echo" when comparing sides, mm
  /// Consecutive frames an obstacle (blob or sonar below avoid distance) must persist before
  /// forward driving is interrupted by a turn; 1 = react to every frame (the paper's policy).
  int confirm_frames = 2;
  /// Consecutive clear frames needed before driving forward again after a turn or stop; >= 1.
  int clear_frames = 3;
  int stop_hold_ms = 300;       ///< how long a safety stop is held before deciding again, ms; >= 0
  double turn_step_deg = 20.0;  ///< size of a TurnLeft/TurnRight step, deg; in (0, 90)
  double heading_tolerance_deg = 5.0;  ///< a turn is complete within this of its target, deg
  int turn_timeout_ms = 4000;          ///< a turn not complete after this is abandoned, ms; > 0
  /// After a turn, keep turning the same way while blobs remain in view, even if their centre
  /// crosses to the other half (stops left-right oscillation on wide obstacles), and make a
  /// TURN_90 that follows a turn go the same way round (stops corner ping-pong).
  bool keep_turn_direction = true;
  /// Side sonars must differ by more than this to pick the TURN_90 direction by sonar, mm.
  int side_margin_mm = 100;
  /// An image half whose share of confident (valid-disparity) pixels is below this is unknown:
  /// neither obstacle nor free. 0 disables. In [0, 1).
  double min_confident_fraction = 0.15;
  /// While a half is unknown, the path counts as blocked below this sonar range (instead of
  /// avoid_distance_mm): the sonars alone must see obstacles before the band does, mm;
  /// >= avoid_distance_mm.
  int blind_avoid_distance_mm = 450;
  /// No progress: when the robot has not moved stall_distance_m from where it was
  /// stall_timeout_ms ago, it escapes (turns towards the most open sonar direction). 0 disables.
  int stall_timeout_ms = 20000;
  double stall_distance_m = 0.5;   ///< progress that resets the stall timer, m; > 0
  double escape_turn_deg = 135.0;  ///< size of an escape turn, deg; in [90, 180]
  /// A turn that has not changed the heading by turn_blocked_deg after this long is blocked
  /// (a corner of the footprint against something): it is turned the other way round instead,
  /// once per manoeuvre, ms; 0 disables. >= 0.
  int turn_blocked_ms = 1500;
  double turn_blocked_deg = 4.0;  ///< see turn_blocked_ms, deg; > 0
  /// FORWARD that has not moved the robot forward_blocked_m in this long is blocked by
  /// something no sensor sees (a box corner, a low step): the robot remembers it across its
  /// front edge and turns away (Reason::Bumped), ms; 0 disables. >= 0.
  int forward_blocked_ms = 1200;
  double forward_blocked_m = 0.03;  ///< see forward_blocked_ms, m; > 0

  // ---- sonar memory (used while blind: see docs/navigation.md, "Driving blind") ----
  /// Mounts of the left, centre and right sonar (SensorSnapshot::sonar_mm order); the defaults
  /// are the paper's rover (and the simulator's SonarParams).
  std::array<SonarMountGeometry, 3> sonar_mounts{
      {{0.15, 0.07, 30.0}, {0.16, 0.0, 0.0}, {0.15, -0.07, -30.0}}};
  double sonar_cone_deg = 15.0;          ///< full opening angle of a sonar beam, deg; in (0, 90)
  double footprint_front_m = 0.16;       ///< robot outline: front edge ahead of the origin, m; > 0
  double footprint_half_width_m = 0.14;  ///< robot outline: half its width, m; > 0
  /// How long an echo stays in the memory, ms; 0 disables the memory (and the corridor check
  /// and blind scans that use it). >= 0.
  int memory_ms = 20000;
  double memory_range_m = 1.5;  ///< echoes farther than this are not remembered, m; > 0
  /// An echo is remembered as a wall piece perpendicular to the beam (a smooth surface echoes
  /// only near normal incidence), this long either side of the beam axis plus the beam's
  /// half-width at that range, m; >= 0.
  double memory_segment_half_m = 0.4;
  /// An echo is remembered only when the same sonar's previous reading was within this of it
  /// (a single false short reading is not), mm; > 0.
  int memory_confirm_mm = 80;
  /// While blind, the path counts as blocked when a remembered echo lies in the corridor the
  /// footprint sweeps over the next blind_corridor_m (beyond its front edge), widened by
  /// corridor_margin_m each side, m; > 0.
  double blind_corridor_m = 0.35;
  double corridor_margin_m = 0.04;  ///< see blind_corridor_m, m; >= 0
  /// Sonar-only driving goes in legs: after this distance without a turn the robot makes a look
  /// turn (Reason::BlindScan) of blind_scan_deg to alternate sides (twice that after the first),
  /// m; 0 disables look turns. >= 0.
  double blind_leg_m = 0.4;
  double blind_scan_deg = 30.0;  ///< size of a look turn, deg; in (0, 90)
  /// Weak vision: an image half above min_confident_fraction but below this is seen only in
  /// part (dim light, low-contrast walls: the confident pixels lie on textured things, a smooth
  /// wall beside them is not matched and the band stays empty). While a half has been weak
  /// within the last weak_hold_ms, forward driving keeps full speed and vision's verdicts but
  /// adds the blind safeguards: the corridor check of the sonar memory and look turns after
  /// weak_leg_m. 0 disables. In [min_confident_fraction, 1) or 0.
  double weak_confident_fraction = 0.3;
  int weak_hold_ms = 2000;  ///< see weak_confident_fraction, ms; >= 0
  double weak_leg_m = 0.6;  ///< look-turn leg while vision is weak, m; 0 = no look turns; >= 0
  /// Blob memory: while a half is weak or unknown (and on every frame while near_guard_m > 0),
  /// a blob (of any frame, persistent or not) that an earlier blob confirms is remembered in
  /// the sonar memory, as a piece across its ray
  /// this long either side of Blob::position_robot_m, m; 0 disables. Under dim light a near
  /// obstacle shows up as a blob in every second or third frame only, never in confirm_frames
  /// consecutive ones, and the robot drove into it; remembered, it blocks the corridor check.
  /// Confirmed: an earlier blob within blob_confirm_ms lies within blob_confirm_m of it in the
  /// odometry frame although the robot drove blob_parallax_m in between (a turn in place does
  /// not count: noise blobs at one depth then lie on a circle round the robot and can meet).
  /// Noise blobs under dim light (as frequent as real ones) sit at a fixed place in the image
  /// and move with the robot; a real obstacle stays where it is. While weak is held the forward
  /// legs end in look turns; the memory's corridor check applies to the frames that are weak
  /// (or blind) themselves. >= 0.
  double blob_memory_half_m = 0.05;
  int blob_confirm_ms = 2000;    ///< see blob_memory_half_m, ms; > 0
  double blob_confirm_m = 0.05;  ///< see blob_memory_half_m, m; > 0
  /// See blob_memory_half_m, m; > blob_confirm_m (a blob that moves with the robot then moves
  /// farther than blob_confirm_m in the odometry frame).
  double blob_parallax_m = 0.08;
  /// Out-of-view guard: on a frame that sees well (no half weak or unknown), a remembered blob,
  /// bump or sonar echo heard within 0.5 m (kept for it at the beam's own width as well; the
  /// wide wall pieces of sonar echoes do not count) within the footprint's next near_guard_m of
  /// travel blocks forward driving, and the robot
  /// steps away from it. That strip, just beyond the front corners and the band's near side,
  /// is where the cameras cannot see a leg they saw a moment ago, and the sonars' cones miss
  /// it. Blobs are remembered (confirmed as above) on every frame for it. m; 0 disables; >= 0.
  /// 0.10 removed 42 of 43 collisions of the evaluation sweep (docs/navigation.md, "Out-of-view
  /// guard").
  double near_guard_m = 0.10;

  /// Throws svnav::Error naming the first field that breaks its rule.
  void validate() const;
};

/// What the paper's vision rule says about one frame's blobs.
enum class VisionAction : uint8_t {
  Forward,    ///< no blob
  TurnRight,  ///< blobs only in the left half
  TurnLeft,   ///< blobs only in the right half
  Turn90,     ///< blobs in both halves (the policy picks the direction)
};

/// The paper's per-frame vision rule, without sensors or state.
struct VisionVerdict {
  VisionAction action = VisionAction::Forward;  ///< the rule's verdict
  int left_blobs = 0;                           ///< blobs whose centre is in the left half
  int right_blobs = 0;                          ///< blobs whose centre is in the right half
  int left_area_px = 0;                         ///< summed area of the left blobs, px
  int right_area_px = 0;                        ///< summed area of the right blobs, px
  double nearest_depth_m = 0.0;  ///< smallest median depth over all blobs; 0 when none
  int nearest_blob = -1;         ///< index of that blob in the input vector; -1 when none
};

/// One decision with its evidence.
struct Decision {
  int64_t stamp_ns = 0;             ///< SensorSnapshot::stamp_ns it was taken at
  Action action = Action::Stop;     ///< what to do
  Reason reason = Reason::Startup;  ///< why (the trigger of the current manoeuvre)
  /// true when the action continues a manoeuvre started earlier (committed turn, stop hold,
  /// forward run, or a debounced frame that did not change the action).
  bool continuing = false;
  /// Heading to hold (Forward) or reach (turns); the current heading for Stop. Same frame and
  /// sign as SensorSnapshot::heading_rad, wrapped to (-pi, pi].
  double target_heading_rad = 0.0;
  /// Signed size of the current turn manoeuvre, counter-clockwise positive, rad; 0 otherwise.
  double turn_angle_rad = 0.0;
  VisionVerdict vision;        ///< what the blobs alone said this frame
  ViewCoverage view;           ///< confident share of each image half this frame
  bool left_unknown = false;   ///< left half below min_confident_fraction
  bool right_unknown = false;  ///< right half below min_confident_fraction
  /// Forward at reduced speed (vision cannot vouch for the path: VisionUnknown).
  bool reduced_speed = false;
  Sensor sensor = Sensor::None;  ///< the sensor behind a sensor reason
  int sensor_value_mm = 0;       ///< its sonar range (sonar reasons), mm; 0 otherwise
};

/// "FORWARD", "TURN_LEFT", "TURN_RIGHT", "TURN_90_LEFT", "TURN_90_RIGHT", "STOP".
const char* to_string(Action action);
/// "FORWARD", "TURN_LEFT", "TURN_RIGHT", "TURN_90".
const char* to_string(VisionAction action);
/// Short snake_case name of a reason, e.g. "blob_left", "sonar_stop".
const char* to_string(Reason reason);
/// Short snake_case name of a sensor, e.g. "sonar_centre".
const char* to_string(Sensor sensor);
/// One line for logs and status displays, e.g. "TURN_RIGHT blob_left (vision TURN_RIGHT:
/// left 2 blobs 5400 px, right 0 blobs 0 px, nearest 0.31 m) target 1.220 rad".
std::string describe(const Decision& decision);

/// The decision policy. Stateful (debounce counters, committed turns, stop holds); call decide()
/// once per segmented frame with the latest sensor snapshot. Not thread-safe.
class NavigationPolicy {
 public:
  /// Throws svnav::Error for invalid params.
  explicit NavigationPolicy(const NavigationParams& params = {});

  /// Decides what to do now from the frame's blobs and view coverage (Segmenter output) and the
  /// sensors. Throws svnav::Error when a snapshot stamp is earlier than the previous one.
  Decision decide(const std::vector<Blob>& blobs, const SensorSnapshot& sensors,
                  const ViewCoverage& coverage = {});

  /// The paper's vision rule on one frame's blobs: no state, no sensors. This is the per-frame
  /// decision to score against ground truth; decide() adds priorities, debouncing and commitment.
  static VisionVerdict vision_rule(const std::vector<Blob>& blobs);

  /// Back to the startup state (stopped, counters cleared).
  void reset();

  const NavigationParams& params() const { return params_; }

 private:
  enum class Mode : uint8_t { Stopped, Forward, Turning };

  Decision choose(const VisionVerdict& vision, const SensorSnapshot& s, bool after_turn,
                  bool blind);
  Decision start_escape(const SensorSnapshot& s);
  bool stalled(const SensorSnapshot& s);
  Decision start_turn(Action action, Reason reason, Sensor sensor, int value_mm,
                      const SensorSnapshot& s, double size_rad = 0.0);
  Decision start_step(Action wanted, Reason reason, Sensor sensor, int value_mm,
                      const SensorSnapshot& s, bool after_turn);
  Decision start_turn90(Reason reason, Sensor sensor, int value_mm, const VisionVerdict& vision,
                        const SensorSnapshot& s, bool after_turn);
  Decision stop(Reason reason, Sensor sensor, int value_mm, int64_t hold_ns,
                const SensorSnapshot& s);
  Decision make(Action action, Reason reason, bool continuing, const SensorSnapshot& s) const;
  bool turn90_left(const VisionVerdict& vision, const SensorSnapshot& s) const;
  bool side_blocked(int sonar_mm, int avoid_mm) const;  ///< an echo nearer than avoid_mm
  int free_range_mm(int sonar_mm) const;
  void remember_echoes(const SensorSnapshot& s);
  void remember_blobs(const std::vector<Blob>& blobs, const SensorSnapshot& s);
  void start_leg(const SensorSnapshot& s);
  double leg_m(bool blind) const;  ///< look-turn leg: blind_leg_m blind, weak_leg_m weak
  void add_echo(double ax_m, double ay_m, double bx_m, double by_m, int64_t stamp_ns,
                bool precise = false);
  Decision bumped(const VisionVerdict& vision, const SensorSnapshot& s);
  bool forward_stuck(const SensorSnapshot& s);  ///< FORWARD for forward_blocked_ms, no motion
  /// A remembered echo in the corridor ahead of a robot at s's position turned by offset_rad;
  /// *side gets +1 (left) / -1 (right) / 0 (centre) of the nearest one when given.
  /// depth_m < 0: blind_corridor_m; precise_only: only blobs and bumps count.
  bool corridor_blocked(const SensorSnapshot& s, double offset_rad, int* side = nullptr,
                        double depth_m = -1.0, bool precise_only = false) const;
  /// Whether to turn left, from the remembered echoes: the side whose corridor frees first at
  /// 45, 90 or 135 degrees; 0 when the memory cannot tell.
  int memory_turn_side(const SensorSnapshot& s) const;

  /// One blob seen while weak or blind, waiting for confirmation (blob memory).
  struct BlobSighting {
    double x_m = 0.0, y_m = 0.0;              ///< where the blob was, odometry frame, m
    double robot_x_m = 0.0, robot_y_m = 0.0;  ///< robot position then
    int64_t stamp_ns = 0;
  };

  /// One remembered echo: a wall piece in the frame of SensorSnapshot::x_m/y_m.
  struct Echo {
    double ax_m = 0.0, ay_m = 0.0, bx_m = 0.0, by_m = 0.0;  ///< end points, m
    int64_t stamp_ns = 0;                                   ///< when it was heard
    bool precise = false;  ///< a blob, a bump or a near echo at beam width (not a wall piece)
  };

  NavigationParams params_;
  Mode mode_ = Mode::Stopped;
  Reason reason_ = Reason::Startup;  ///< trigger of the current manoeuvre
  Sensor sensor_ = Sensor::None;
  int sensor_value_mm_ = 0;
  Action turn_action_ = Action::Stop;
  double target_heading_rad_ = 0.0;
  double turn_angle_rad_ = 0.0;
  int64_t mode_since_ns_ = 0;
  int64_t hold_ns_ = 0;  ///< how long the current stop lasts at least
  int64_t last_stamp_ns_ = 0;
  bool started_ = false;
  int obstacle_frames_ = 0;
  int clear_frames_ = 0;
  bool prev_estop_ = false;
  bool prev_cliff_left_ = false;
  bool prev_cliff_right_ = false;
  bool last_turn_left_ = true;
  bool blind_ = false;  ///< the current forward run is on the sonars (VisionUnknown)
  double progress_x_m_ = 0.0, progress_y_m_ = 0.0;  ///< where the stall timer last restarted
  int64_t progress_ns_ = 0;                         ///< when it did
  std::vector<Echo> echoes_;  ///< ring buffer of remembered echoes (capacity fixed at start)
  std::array<BlobSighting, 64> sightings_{};  ///< ring of recent blob sightings
  std::size_t sighting_next_ = 0, sighting_count_ = 0;
  std::size_t echo_next_ = 0;   ///< ring position of the next echo
  std::size_t echo_count_ = 0;  ///< filled entries of echoes_
  std::array<int, 3> prev_sonar_mm_{kSonarNoEcho, kSonarNoEcho, kSonarNoEcho};
  double leg_x_m_ = 0.0, leg_y_m_ = 0.0;  ///< where the current blind leg began
  bool leg_started_ = false;              ///< a blind leg is being measured
  int scan_side_ = 0;  ///< direction of the last look turn (+1 left, -1 right), 0 none yet
  double turn_start_heading_rad_ = 0.0;   ///< heading at the turn's last progress
  int64_t turn_progress_ns_ = 0;          ///< when the turn last made turn_blocked_deg
  double fwd_x_m_ = 0.0, fwd_y_m_ = 0.0;  ///< where forward progress was last measured
  int64_t fwd_ns_ = 0;                    ///< when
  bool turn_reversed_ = false;            ///< the current turn was blocked and reversed
  bool guarded_now_ = false;  ///< this frame checks the memory's corridor (blind or weak now)
  bool looking_now_ = false;  ///< this frame's forward legs end in look turns (blind or weak held)
  bool near_now_ = false;     ///< this frame checks the out-of-view guard (sees well)
  int64_t weak_ns_ = 0;       ///< when a half was last weak (weak_confident_fraction)
  bool weak_seen_ = false;    ///< a half has been weak at all
};

}  // namespace svnav
