// Drive: the closed loop of the paper composed from the library's modules. Camera frames go
// through Perception (Rectifier -> BlockMatcher -> Segmenter -> NavigationPolicy) to a Decision;
// DriveSession turns decisions into DRIVE commands on a RobotLink, board telemetry into the
// policy's SensorSnapshot and the Odometry pose, and writes the run log; DriveLoop runs a session
// against a clock (real time, or simulated time stepped by a robot backend). svnav-drive is a
// thin shell around these classes, so a robot project can embed the same loop. See docs/drive.md.
//
// Conventions: protocol headings are centidegrees clockwise from magnetic north (compass
// bearing); the policy works in the Odometry's counter-clockwise world theta, converted with
// compass_from_theta / theta_from_compass and Odometry::north_theta_rad(). Sonars are in the
// order left (+30 deg), centre, right (-30 deg) everywhere.
#pragma once

#include <opencv2/core.hpp>

#include <Eigen/Core>

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "svnav/camera.hpp"
#include "svnav/link.hpp"
#include "svnav/matcher.hpp"
#include "svnav/navigation.hpp"
#include "svnav/odometry.hpp"
#include "svnav/planning.hpp"
#include "svnav/rectify.hpp"
#include "svnav/runlog.hpp"
#include "svnav/segmenter.hpp"
#include "svnav/stereo_rig.hpp"

namespace svnav {

// ---- perception ---------------------------------------------------------------------------------

/// Matcher parameters svnav-drive uses by default: the full disparity range 0..175 px (depth
/// down to 0.198 m with f = 550 px, B = 63 mm), so the 20-40 cm band (86.6..173.3 px) is
/// covered and every farther surface finds its true match instead of a false one inside the
/// band; the log then holds full-range disparity maps for reconstruction. 1 thread, no speckle
/// filter (under the real camera it cuts near surfaces into fragments: recall 0.45 against
/// 0.80 with the segmenter's support rule). A 9x9 window, texture_threshold 30 and presmoothing
/// with sigma 2 px (presmooth_sigma_px: real textures are coarse, webcam noise is fine): chosen
/// on real-profile frames (docs/navigation.md, "Perception that copes"; the 7x7 window of the
/// ideal renderer gives fewer confident pixels under real sensor noise). Other fields as
/// MatcherParams.
MatcherParams drive_matcher_params();

/// Segmenter parameters svnav-drive uses by default: the paper's band 0.20-0.40 m, a 9x9
/// dilation (joins the fragments block matching leaves on a near surface into one blob, so a
/// wall does not show up in both image halves), min_area_px 800 (a 2.8 cm square at 0.40 m)
/// and the support rule min_support 0.25 over 9x9 (noise matches on untextured surfaces are
/// scattered and no longer dilate into blobs; a 1 cm leg at 0.4 m is 14 px wide and dense),
/// and view coverage per half from its least confident of 3 strips (coverage_strips).
/// Other fields as SegmenterParams.
SegmenterParams drive_segmenter_params();

/// Parameters of Perception.
struct PerceptionParams {
  RectifierParams rectifier;                       ///< rectification kernels (SIMD target)
  MatcherParams matcher = drive_matcher_params();  ///< block matcher (see drive_matcher_params)
  SegmenterParams segmenter = drive_segmenter_params();  ///< band and blob rules (see above)
  NavigationParams navigation;                           ///< decision policy

  /// Throws svnav::Error naming the first field that breaks its rule (nested structs included),
  /// also when the matcher's range [min_disparity, min_disparity + num_disparities) cannot hold
  /// the segmenter's band for `rig` (checked by Perception's constructor).
  void validate() const;
};

/// Wall time of each stage of the last frame, milliseconds (steady clock).
struct StageTimings {
  double rectify_ms = 0.0;  ///< Rectifier (0 when the rig passes images through)
  double match_ms = 0.0;    ///< BlockMatcher
  double segment_ms = 0.0;  ///< Segmenter
  double decide_ms = 0.0;   ///< NavigationPolicy::decide
  /// DriveSession only: online map update (sonar + stereo layer) and the goal navigator's step
  /// (a replan included); 0 when planning is off. Perception leaves it 0.
  double plan_ms = 0.0;
  double total_ms = 0.0;  ///< all of the above: the decision latency
};

/// One camera frame to one Decision: rectify, match, segment, decide. Colour pairs are converted
/// to grey before rectification (the matcher works on grey; a third of the remapping work); the
/// colour left image is rectified only when asked for (rectified_left(), e.g. for the log).
/// Keeps every buffer between frames (no allocation after warm-up beyond what the components
/// document). Not thread-safe.
class Perception {
 public:
  /// Throws svnav::Error for invalid params, a rig the components reject, or a matcher range
  /// that does not cover the band's disparities for this rig.
  explicit Perception(const StereoRig& rig, const PerceptionParams& params = {});

  /// Rectifies, matches and segments a raw pair (the rig's image size; grey or BGR). Returns the
  /// blobs (valid until the next call). Throws svnav::Error for images of the wrong size.
  const std::vector<Blob>& perceive(const StereoFrame& raw);
  /// Decides on the blobs of the last perceive() with `sensors` (timed as decide_ms).
  Decision decide(const SensorSnapshot& sensors);
  /// perceive() then decide(): the whole decision latency is timings().total_ms.
  Decision process(const StereoFrame& raw, const SensorSnapshot& sensors);

  /// Rectified grey pair of the last perceive() (what the matcher saw; stamp and sequence set).
  const StereoFrame& rectified_grey() const { return rectified_; }
  /// Rectified left image of the last perceive() in its original colour (BGR stays BGR).
  /// Computed on the first call after each perceive() (the decision does not need colour),
  /// from the raw frame given to perceive(), which must still hold its pixels.
  const cv::Mat& rectified_left();
  const cv::Mat& disparity_px16() const { return disparity_; }  ///< last map, CV_16S 1/16 px
  const std::vector<Blob>& blobs() const { return segmenter_.blobs(); }  ///< last blobs
  const StageTimings& timings() const { return timings_; }               ///< last frame
  const StereoRig& rig() const { return rig_; }
  const PerceptionParams& params() const { return params_; }
  Segmenter& segmenter() { return segmenter_; }
  NavigationPolicy& policy() { return policy_; }
  BlockMatcher& matcher() { return matcher_; }

 private:
  StereoRig rig_;
  PerceptionParams params_;
  Rectifier rectifier_;
  BlockMatcher matcher_;
  Segmenter segmenter_;
  NavigationPolicy policy_;
  StereoFrame grey_raw_;           ///< grey copies of a colour raw pair
  StereoFrame rectified_;          ///< rectified grey pair
  cv::Mat raw_left_;               ///< header of the last raw left image (shares its pixels)
  cv::Mat left_map1_, left_map2_;  ///< left rectification maps for the colour image
  cv::Mat rectified_left_;         ///< rectified colour left, valid when rectified_left_valid_
  bool rectified_left_valid_ = false;
  cv::Mat disparity_;
  StageTimings timings_;
};

// ---- protocol mapping ---------------------------------------------------------------------------

/// Motor speeds of the DRIVE commands (base PWM, 0..255; the rover's dead band is ~20).
struct DriveCommandParams {
  int forward_pwm = 255;  ///< FORWARD cruise PWM (255: 0.20 m/s on the paper's rover)
  int turn_pwm = 170;     ///< PWM of turns in place; the firmware slows down near the target
  /// FORWARD PWM while vision cannot see a half of the view (Decision::reduced_speed): the
  /// sonars alone watch the path, so the rover creeps (150: about 0.11 m/s).
  int reduced_forward_pwm = 150;
  /// true: TURN_90 decisions become the protocol's TURN_90_* (the firmware turns 90 degrees by
  /// its compass); false: TURN_LEFT/RIGHT to the policy's target heading.
  bool firmware_turn90 = false;

  /// Throws svnav::Error naming the field and the rule.
  void validate() const;
};

/// The DRIVE command for a decision. Headings: the policy's target theta (counter-clockwise
/// world frame, rad) becomes centidegrees clockwise from north via `north_theta_rad`
/// (Odometry::north_theta_rad()). STOP has no heading.
DriveCommand to_drive_command(const Decision& decision, double north_theta_rad,
                              const DriveCommandParams& params = {});

/// A protocol sonar range (mm, proto::kRangeNoEcho / kRangeNone) as the policy's value (mm,
/// kSonarNoEcho for no echo or no reading).
int sonar_mm_from_proto(uint16_t range_mm);

/// A policy sonar value as a run-log value (mm, kSonarNoEchoMm = 0 for no echo).
int32_t sonar_mm_for_log(int sonar_mm);

/// Copies a STATUS into the snapshot: sonars (left, centre, right), cliff flags, the e-stop
/// flag. Leaves stamp, heading, link_up and estop_event alone.
void apply_status(const proto::Status& status, SensorSnapshot& snapshot);

/// True for the EVENT kinds that are firmware e-stops (sonar or cliff).
bool is_estop_event(const proto::Event& event);

// ---- session ------------------------------------------------------------------------------------

/// Goal navigator parameters the drive uses by default: GoalNavigatorParams with
/// planner.unknown_cost 1 (unknown space costs as much as observed free space). On the online
/// map of a drive most of the space is unknown and the observed free space is the sonar cones'
/// fans; a higher unknown cost bends the plan from fan to fan (a straight 3 m corridor run
/// planned as a zig-zag of 5-8 waypoints with cost 2).
inline GoalNavigatorParams drive_navigator_params() {
  GoalNavigatorParams p;
  p.planner.unknown_cost = 1.0;
  return p;
}

/// Online map parameters the drive uses by default: PlanningMapParams with
/// grid.sonar.no_echo_clear_range_m 0.05 m (svnav-reconstruct's 0.3 m). A sonar facing a wall
/// at a glancing angle reports no echo; with the rover's bumper a few centimetres from that
/// wall, clearing 0.3 m from the sensor erased the wall behind it and the planner drove into
/// the hole (a goal outside a closed 2.4 m room was planned through its east wall for 120 s).
/// For planning, an unseen cell is as good as a free one (unknown_cost 1), so clearing on no
/// echo buys nothing and costs walls.
inline PlanningMapParams drive_planning_map_params() {
  PlanningMapParams p;
  p.grid.sonar.no_echo_clear_range_m = 0.05;
  return p;
}

/// How a DriveSession explores (set_explore): frontier goals, their time budget, the turns in
/// place that sweep the sensors round, and the end. Frontier selection itself is
/// DrivePlanningParams::frontiers (select_frontier_goal).
struct ExplorationParams {
  /// A full turn in place (RecoveryBehaviour's rotate) when exploration starts: the sonars and
  /// cameras sweep the surroundings into the map before the first frontier is chosen (at the
  /// start the map may hold no free cell at all, hence no frontier).
  bool initial_sweep = true;
  /// When no frontier is left: one more full turn in place, then look again; the exploration
  /// ends only when a sweep made since the last frontier goal found none either.
  bool sweep_before_done = true;
  /// A full turn in place whenever a frontier goal is reached (or its frontier has receded):
  /// walls are seen head-on from there, which the sonars need (they miss walls beyond ~20 deg
  /// of incidence) and the cameras' 60 deg view does not give while driving past.
  bool sweep_at_goal = false;
  /// A frontier goal not reached after this many seconds plus goal_timeout_per_m_s per metre of
  /// its path cost when chosen is abandoned (excluded from later choices), s (> 0).
  double goal_timeout_s = 30.0;
  double goal_timeout_per_m_s = 10.0;  ///< s per metre (>= 0), see goal_timeout_s
  /// A frontier goal during which the rover got no farther than stall_distance_m from where it
  /// was stall_time_s ago is abandoned: the reactive layer and the path can hold the rover in
  /// place (turning back and forth beside a chair leg) for longer than the recoveries take to
  /// run out. s (> 0), m (> 0).
  double stall_time_s = 20.0;
  double stall_distance_m = 0.2;
  /// Every this many seconds the current goal is checked: when no frontier cell is left within
  /// frontier_recede_radius_m of it (the sensors saw past it), the goal counts as done and the
  /// next one is chosen, s (> 0).
  double recheck_period_s = 1.0;
  double frontier_recede_radius_m = 0.15;  ///< metres (>= 0), see recheck_period_s
  /// Throws svnav::Error naming the first field that breaks its rule.
  void validate() const;
};

/// Online planning of a DriveSession: the map it builds while driving and the goal navigator
/// (planning.hpp). Off by default (the paper's reactive drive); DriveSession::set_goal turns it
/// on at runtime.
struct DrivePlanningParams {
  /// Build the online PlanningMap from every frame's sonar readings and stereo obstacle points
  /// from the start (a goal set later then plans on everything seen so far).
  bool enabled = false;
  /// Online grid, sensor models, inflation (robot radius); see drive_planning_map_params.
  PlanningMapParams map = drive_planning_map_params();
  /// Planner, follower (goal_tolerance_m), recovery (see drive_navigator_params).
  GoalNavigatorParams navigator = drive_navigator_params();
  FrontierParams frontiers;       ///< exploration's frontier clusters and goal selection
  ExplorationParams exploration;  ///< exploration's goals, sweeps and end (set_explore)
  /// Stereo obstacle layer: every n-th pixel of the disparity map in x and y is reprojected
  /// (Q of the rig), 1..16 (4: ~19,000 samples of a 640 x 480 map, a 1.5 cm footprint at 2 m).
  int stereo_pixel_stride = 4;
  /// Points deeper than this along the optical axis are left out, metres, in (0, 20]; as
  /// svnav-reconstruct's cloud (ReconstructionParams::max_range_m): the depth error grows
  /// with the square of the depth.
  double stereo_max_range_m = 2.0;
  /// A sample is used only when at least this many of its 8 neighbours on the stride lattice
  /// hold a disparity within max(1 px, 5 %) of its own (a surface, not a scattered noise
  /// match), 0..8.
  int stereo_min_support = 5;
  /// The planning grid covers the start and the goal with this margin around them, metres
  /// (>= 0): a goal in unseen space can be planned to (PlanningMap::require_region).
  double region_margin_m = 2.0;
  /// With a run log: the planning grid is written as a "map.snapshot" event
  /// (encode_map_snapshot) every this many seconds of session time and when the session stops,
  /// so the log holds the map as it grew; 0 = never. >= 0.
  double map_snapshot_period_s = 10.0;

  /// Throws svnav::Error naming the first field that breaks its rule (nested structs included).
  void validate() const;
};

/// Parameters of DriveSession.
struct DriveSessionParams {
  PerceptionParams perception;  ///< matcher, segmenter, policy
  OdometryParams odometry;      ///< encoder geometry and compass fusion
  DriveCommandParams command;   ///< PWM of the DRIVE commands
  /// Pose the odometry starts from, world frame (default: the world frame is the start pose).
  /// Simulated runs start from the world's start pose, so logged poses compare with the truth.
  Pose2D initial_pose;
  /// Log every n-th frame's images (disparity and left); the other frame records carry pose,
  /// decision and sensors only. >= 1.
  int log_images_every = 1;
  DrivePlanningParams planning;  ///< online map and goal navigation (off by default)

  /// Throws svnav::Error naming the first field that breaks its rule.
  void validate() const;
};

/// Counters of a session (for status lines and summary.json).
struct DriveStats {
  int64_t frames = 0;  ///< frames processed
  /// Decisions per Action (index static_cast<int>(Action)), one per frame.
  std::array<int64_t, 6> decisions{};
  int64_t commands_sent = 0;         ///< distinct DRIVE commands set on the link (new command ids)
  int64_t estop_events = 0;          ///< firmware e-stop EVENTs (sonar or cliff)
  int64_t cliff_events = 0;          ///< firmware cliff-on EVENTs
  int64_t watchdog_stops = 0;        ///< firmware watchdog-stop EVENTs
  int64_t refused_commands = 0;      ///< firmware command-refused EVENTs
  int64_t status_messages = 0;       ///< STATUS messages received
  int64_t odometry_messages = 0;     ///< ODOMETRY messages received
  int64_t board_resets = 0;          ///< HELLOs of the encoder board after its first
  int64_t odometry_jumps = 0;        ///< tick samples rejected as counter jumps
  int64_t compass_rejected = 0;      ///< compass readings the innovation gate left out
  int64_t compass_disturbed = 0;     ///< compass readings left out for their field strength
  int64_t port_events = 0;           ///< link state changes
  int64_t link_down_events = 0;      ///< ports that went down or were closed after being up
  int64_t log_frames_dropped = 0;    ///< frames the run log could not take (queue full)
  int64_t unknown_view_frames = 0;   ///< frames with an image half below min_confident_fraction
  int64_t reduced_speed_frames = 0;  ///< FORWARD decisions at reduced speed (VisionUnknown)
  int64_t escapes = 0;               ///< escape turns started after a stall
  int64_t operator_stops = 0;        ///< operator holds started (DriveSession::set_hold)
  int64_t operator_hold_frames = 0;  ///< frames commanded STOP by an operator hold
  int64_t goals_set = 0;             ///< goals started (set_goal with a goal)
  int64_t path_frames = 0;           ///< frames whose command came from the path follower
  int64_t recovery_frames = 0;       ///< frames whose command came from a recovery behaviour
  int64_t reactive_override_frames = 0;  ///< frames with a goal where the reactive layer won
  int64_t replans = 0;                   ///< plans after each goal's first, all goals summed
  RecoveryCounts recoveries;             ///< recoveries started, all goals summed
  int64_t frontier_goals = 0;            ///< exploration goals chosen (frontiers)
  int64_t frontiers_abandoned =
      0;                          ///< exploration goals that ended unreachable, failed or timed out
  int64_t frontiers_receded = 0;  ///< exploration goals whose frontier the sensors saw past
  int64_t exploration_sweeps = 0;  ///< full turns in place of the exploration
  /// Decision latency (Perception total, planning included) of every frame, ms, in order.
  std::vector<double> latency_ms;
  /// Planning's part of it (StageTimings::plan_ms) per frame while planning is on, ms, and
  /// whether the frame (re)planned (1) or not (0); both empty while planning is off.
  std::vector<double> plan_ms;
  std::vector<uint8_t> replanned;
};

/// Link error counters summed over all ports (CRC and format errors, overruns, sequence gaps,
/// version mismatches, undecodable frames, bytes the port did not accept, failed opens).
uint64_t link_errors(const RobotLink& link);

/// One-word link state: "up" (both boards up), "partial", "down", or "none" (no link).
std::string link_state(const RobotLink* link);

/// The per-frame result of DriveSession::process_frame.
struct FrameResult {
  int64_t stamp_ns = 0;  ///< frame stamp
  int64_t sequence = 0;  ///< frame sequence
  /// The decision the command was made from: the policy's, the path follower's or a
  /// recovery's with a goal, STOP during an operator hold (see source).
  Decision decision;
  Decision reactive;  ///< what the navigation policy (the reactive layer) decided this frame
  /// Who chose `decision`: Reactive (the policy; always without a goal), Path, Recovery, Goal
  /// (stopped at or without a reachable goal) or Operator (a hold).
  CommandSource source = CommandSource::Reactive;
  /// The decision as one line for logs and views: describe(decision), prefixed by the source
  /// when it is not the policy's, e.g. "operator_stop (viewer: pause) STOP ...".
  std::string reason;
  DriveCommand command;    ///< the command now set on the link
  SensorSnapshot sensors;  ///< the snapshot the decision used
  StageTimings timings;    ///< decision latency by stage
  ViewCoverage view;       ///< confident share of each image half (also in decision.view)
  Pose2D T_world_robot;    ///< odometry pose at the frame
  NavStatus nav_status = NavStatus::Idle;  ///< the goal navigator's state after this frame
  bool replanned = false;                  ///< the navigator planned during this frame
};

/// One robot's run: Perception + Odometry + the command mapping on an (optional) RobotLink, and
/// the (optional) run log. The caller owns the link and polls it; the session reads what the
/// link received (handle_messages) and processes frames. Without a link (replay of recorded
/// images) decisions are made from vision alone and no command goes anywhere. Not thread-safe.
class DriveSession {
 public:
  /// `link` and `log` may be null; both must outlive the session. Throws svnav::Error for
  /// invalid params or rig.
  DriveSession(const StereoRig& rig, RobotLink* link, RunLogWriter* log,
               const DriveSessionParams& params = {});

  /// Pops and handles every message the link has queued: ODOMETRY -> odometry (board time),
  /// STATUS -> sensors and compass, EVENT -> e-stop flags and counters, HELLO -> board resets,
  /// port events -> counters; each is also written to the log, stamped with the host time the
  /// link received it. `now_ns`: the current host time (the poll's), for symmetry with poll().
  void handle_messages(int64_t now_ns);

  /// Processes one raw stereo pair: perception and decision with the latest sensors, the DRIVE
  /// command set on the link (if any), a frame record in the log. `now_ns` is the host time of
  /// the decision (the snapshot stamp; simulated or steady clock).
  const FrameResult& process_frame(const StereoFrame& frame, int64_t now_ns);

  /// Commands STOP (a new command id) on the link and logs an event; call before shutting down.
  void stop(int64_t now_ns, const std::string& why);

  /// Appends an event record to the log (if any).
  void log_event(int64_t stamp_ns, int32_t code, const std::string& name, const std::string& text);

  // ---- operator and goals (call from the loop's thread between frames, e.g. from DriveLoop's
  // frame callback; nothing here is thread-safe) ----

  /// Operator hold: while held, perception and the policy keep running (their state stays
  /// current, the map keeps growing) but every frame commands STOP, with source Operator and
  /// the reason "operator_stop (why)". A hold that starts is counted (DriveStats::
  /// operator_stops) and logged (event "operator.hold", text `why`); releasing logs
  /// "operator.release" and normal driving resumes with the next frame (the goal navigator's
  /// progress timer restarts, so the hold does not count as being stuck). Setting the state it
  /// already has changes nothing.
  void set_hold(bool held, const std::string& why = "operator");
  bool held() const { return held_; }
  const std::string& hold_reason() const { return hold_reason_; }  ///< `why` of the last hold

  /// Starts goal navigation to `goal_world_m` (world frame, metres), replacing any current goal;
  /// nullopt cancels it (the reactive policy drives again). Turns planning on when it is off:
  /// the online map then starts from the next frame. Logged as "goal.set" / "goal.cancel".
  /// Throws svnav::Error for a non-finite goal.
  void set_goal(const std::optional<Eigen::Vector2d>& goal_world_m);
  /// The current goal (nullopt: none, or cancelled); during exploration the frontier driven to.
  const std::optional<Eigen::Vector2d>& goal() const { return goal_; }
  /// Frontier exploration (on: turns planning on; off: stops choosing frontiers and cancels the
  /// frontier goal). Whenever there is no goal or the current one has ended, the session picks
  /// the next frontier cell (select_frontier_goal on find_frontiers and GridPlanner::cost_to_all
  /// of the planning grid, DrivePlanningParams::frontiers); a goal ends when reached, when its
  /// frontier receded (no frontier cell left near it), when unreachable or failed, or after its
  /// time budget (ExplorationParams). Goals reached or abandoned are excluded from later
  /// choices (within FrontierParams::exclusion_radius_m). Turns in place sweep the sensors at
  /// the start and before giving up (ExplorationParams). When no frontier is left, exploration
  /// ends (navigation_end() "exploration_done"). Logged as "explore.start" / "explore.goal" /
  /// "explore.goal_end" (text: reached, receded, unreachable, failed, timeout or stalled) /
  /// "explore.sweep" / "explore.done".
  void set_explore(bool on);
  bool exploring() const { return exploring_; }
  /// How goal navigation or exploration ended: "" while running or when neither was asked for;
  /// "goal_reached", "goal_unreachable" (the planner proved it: plan_status() says why),
  /// "goal_failed" (recoveries exhausted), "exploration_done" (no reachable frontier left).
  const std::string& navigation_end() const { return navigation_end_; }
  /// navigation_end() is set.
  bool navigation_done() const { return !navigation_end_.empty(); }
  /// Session time (process_frame's now_ns) from the first frame with the current user goal
  /// to the frame it was reached, s; nullopt while not reached.
  std::optional<double> time_to_goal_s() const { return time_to_goal_s_; }
  /// The planned path of the current goal, world metres (the follower's waypoints, start to
  /// goal); empty without a goal or a plan.
  std::vector<Eigen::Vector2d> planned_path_m() const;
  /// The navigator's last plan (cells and waypoints on planning_grid()); empty without one.
  const Path& planned_path() const;
  /// The goal navigator's state (Idle without a goal).
  NavStatus nav_status() const;
  /// Why the last plan failed or succeeded (PlanStatus::Ok without a plan).
  PlanStatus plan_status() const;
  /// Recoveries started for the current goal.
  RecoveryCounts recoveries() const;
  /// Plans after the first one for the current goal.
  int replans() const;
  /// The online planning map (nullptr while planning is off): its occupancy grid and the
  /// inflated PlanningGrid the planner searches.
  const PlanningMap* planning_map() const { return map_ ? &*map_ : nullptr; }
  /// The inflated planning grid (nullptr while planning is off).
  const PlanningGrid* planning_grid() const { return map_ ? &map_->grid() : nullptr; }
  /// The online occupancy grid (nullptr while planning is off).
  const OccupancyGrid* occupancy_grid() const { return map_ ? &map_->occupancy() : nullptr; }

  const FrameResult& last() const { return last_; }
  const DriveStats& stats() const { return stats_; }
  const Odometry& odometry() const { return odometry_; }
  const SensorSnapshot& sensors() const { return sensors_; }
  Perception& perception() { return perception_; }
  const DriveSessionParams& params() const { return params_; }
  RobotLink* link() const { return link_; }

 private:
  void on_message(const BoardMessage& m);
  void enable_planning();
  void update_map(const Pose2D& pose);
  void require_goal_region(const Pose2D& pose);
  void next_frontier(const Pose2D& pose, int64_t now_ns);
  void explore_step(const Pose2D& pose, int64_t now_ns);
  void end_frontier_goal(int64_t now_ns, const char* why, bool exclude);
  void start_sweep(const Pose2D& pose, int64_t now_ns);
  void account_goal(int64_t now_ns);

  DriveSessionParams params_;
  Perception perception_;
  Odometry odometry_;
  RobotLink* link_;
  RunLogWriter* log_;
  SensorSnapshot sensors_;
  bool pending_estop_event_ = false;
  bool encoder_hello_seen_ = false;
  std::optional<uint32_t> last_encoder_ms_;
  int64_t encoder_epoch_ns_ = 0;  ///< board-ms unwrapping: ns added after a board reset
  int64_t last_encoder_stamp_ns_ = 0;
  FrameResult last_;
  DriveStats stats_;
  FrameRecord record_;  ///< reused frame record
  bool held_ = false;
  std::string hold_reason_;
  std::optional<Eigen::Vector2d> goal_;
  bool goal_started_ = false;  ///< the navigator got the current goal (on the next frame)
  std::optional<PlanningMap> map_;
  std::optional<GoalNavigator> navigator_;
  std::vector<Eigen::Vector3f> stereo_points_;  ///< scratch: this frame's world points
  cv::Mat samples_;                             ///< scratch: disparities on the stride lattice
  std::optional<Pose2D> last_sonar_pose_;       ///< pose of the last integrated sonar set
  std::array<int, 3> last_sonar_mm_{};          ///< its readings (policy mm)
  Path no_path_;                                ///< planned_path() without a goal
  bool exploring_ = false;
  bool frontier_goal_ = false;  ///< the current goal is a frontier (exploration)
  /// Frontier goals reached or abandoned: not chosen again (FrontierParams::exclusion_radius_m).
  std::vector<Eigen::Vector2d> excluded_frontiers_;
  std::optional<GridPlanner> frontier_planner_;  ///< Dijkstra for ranking frontiers
  std::optional<RecoveryBehaviour> sweep_;       ///< the exploration's turns in place
  bool sweep_pending_ = false;        ///< turn in place before choosing the next frontier
  bool swept_since_goal_ = false;     ///< a sweep ran since the last frontier goal ended
  int64_t frontier_deadline_ns_ = 0;  ///< the current frontier goal's time budget ends
  int64_t frontier_check_ns_ = 0;     ///< next check that the goal's frontier is still there
  Eigen::Vector2d stall_from_m_ = Eigen::Vector2d::Zero();  ///< where the stall window began
  int64_t stall_since_ns_ = 0;                              ///< when it began
  std::string navigation_end_;
  int64_t goal_start_ns_ = -1;  ///< first frame with the current goal
  std::optional<double> time_to_goal_s_;
  int last_replans_ = 0;  ///< navigator counts already added to stats_
  RecoveryCounts last_recoveries_;
  bool goal_ended_ = false;  ///< the current goal's end was accounted
  int64_t last_snapshot_ns_ = INT64_MIN;
};

/// Event codes DriveSession writes to the run log (EventRecord::code).
enum DriveEventCode : int32_t {
  kEventCodeBoard = 1,    ///< a firmware EVENT (name "board.<kind>", text with the fields)
  kEventCodePort = 2,     ///< a link port changed state (name "link.<state>")
  kEventCodeHello = 3,    ///< a board said HELLO (name "hello.<board>")
  kEventCodeSession = 4,  ///< the session started or stopped (name "session.start"/"session.stop")
  /// An operator hold or release (name "operator.hold" / "operator.release", text: why).
  kEventCodeOperator = 5,
  /// A snapshot of the online planning grid (name "map.snapshot", text encode_map_snapshot).
  kEventCodeMap = 7,
  /// Goal navigation: "goal.set" / "goal.cancel" (text: the goal), "goal.end" (text: the
  /// navigator's status and plan status), "nav.plan" (text: plan status, path length and
  /// waypoints of each plan), "explore.start" / "explore.goal" (text: the frontier goal) /
  /// "explore.done" / "explore.stop".
  kEventCodeGoal = 6,
  kEventCodeSimTruth = 1000,  ///< simulated ground truth after each frame (name "sim.truth")
};

/// Version of the map snapshot text encode_map_snapshot writes.
inline constexpr int kMapSnapshotVersion = 1;

/// A planning grid as the text of a "map.snapshot" event: one JSON object {"format":
/// "svnav.map_snapshot", "version": kMapSnapshotVersion, "stamp_ns", "resolution_m",
/// "origin_m": [x, y], "rows", "cols", "cells"} where "cells" run-length encodes the cell
/// classes row by row from row 0 (lowest y) as "<count><class>" with class f (free),
/// u (unknown), i (inflated) or o (occupied), e.g. "120u3f2o".
std::string encode_map_snapshot(const PlanningGrid& grid, int64_t stamp_ns);
/// Parses encode_map_snapshot's text (and its stamp into `stamp_ns` when not null). Throws
/// svnav::Error for another format or version, or malformed or inconsistent cells.
PlanningGrid decode_map_snapshot(const std::string& text, int64_t* stamp_ns = nullptr);

// ---- loop ---------------------------------------------------------------------------------------

/// Where time comes from. Real robots use SteadyClock; simulations step their robot backend.
class DriveClock {
 public:
  virtual ~DriveClock() = default;
  /// Current time, ns (any fixed epoch).
  virtual int64_t now_ns() = 0;
  /// Returns once now_ns() >= t_ns: sleeps (real time) or advances the simulation.
  virtual void wait_until(int64_t t_ns) = 0;
  /// true when time only moves through wait_until (a simulation): the loop then reads a frame
  /// every frame period of this clock instead of waiting for the camera.
  virtual bool simulated() const = 0;
};

/// std::chrono::steady_clock; wait_until sleeps.
class SteadyDriveClock final : public DriveClock {
 public:
  int64_t now_ns() override;
  void wait_until(int64_t t_ns) override;
  bool simulated() const override { return false; }
};

/// A simulated clock from two functions: `now` reads the simulation time, `advance_to` steps the
/// simulation (e.g. sim::RobotBackend::time_ns / advance_to, which move the boards and the
/// physics together).
class SimulatedDriveClock final : public DriveClock {
 public:
  SimulatedDriveClock(std::function<int64_t()> now, std::function<void(int64_t)> advance_to)
      : now_(std::move(now)), advance_to_(std::move(advance_to)) {}
  int64_t now_ns() override { return now_(); }
  void wait_until(int64_t t_ns) override { advance_to_(t_ns); }
  bool simulated() const override { return true; }

 private:
  std::function<int64_t()> now_;
  std::function<void(int64_t)> advance_to_;
};

/// A simulated clock kept at wall-clock pace: wait_until(t) advances the wrapped simulated clock
/// to t and then sleeps until (t - t0) / rate of wall time has passed since the first wait (t0:
/// the wrapped clock's time then). With rate 1 the simulated camera delivers a frame every
/// frame period of real time, as a webcam does, and the loop waits for it between frames
/// instead of running flat out: to watch a simulated run at the rover's speed, or to measure
/// what runs beside the loop (the live view) under the rover's conditions. When the loop is
/// slower than the pace the clock does not sleep: up to kMaxCatchUpNs behind it catches up
/// (runs without sleeping), further behind the pace restarts from the late instant, as a webcam
/// delivers its next frame and not the ones the loop missed; max_lag_ns() says by how much the
/// loop was late at most.
class PacedDriveClock final : public DriveClock {
 public:
  /// `inner` must be simulated (simulated() true) and non-null; rate: simulated seconds per
  /// wall-clock second, in [0.01, 100]. Throws svnav::Error otherwise.
  explicit PacedDriveClock(std::unique_ptr<DriveClock> inner, double rate = 1.0);
  int64_t now_ns() override { return inner_->now_ns(); }
  void wait_until(int64_t t_ns) override;
  bool simulated() const override { return true; }

  double rate() const { return rate_; }
  /// Largest wall-clock lag behind the pace at a wait, ns (0 while the loop keeps up).
  int64_t max_lag_ns() const { return max_lag_ns_; }
  /// Waits that found the wall clock already past the pace by more than 1 ms, and all waits.
  int64_t late_waits() const { return late_waits_; }
  int64_t waits() const { return waits_; }
  /// Lag up to which the clock catches up instead of restarting the pace, ns.
  static constexpr int64_t kMaxCatchUpNs = 50'000'000;

 private:
  std::unique_ptr<DriveClock> inner_;
  double rate_;
  bool anchored_ = false;
  int64_t sim0_ns_ = 0;
  int64_t wall0_ns_ = 0;
  int64_t max_lag_ns_ = 0;
  int64_t late_waits_ = 0;
  int64_t waits_ = 0;
};

/// Simulated clocks: when a frame's decision reaches the robot (see DriveLoopParams).
enum class DecisionLatency : uint8_t {
  kNone,      ///< at the frame's own instant (the world waits for the computer: kinder than real)
  kFixed,     ///< fixed_latency_ns after the frame was rendered
  kMeasured,  ///< after the measured processing time of the frame, at least min_latency_ns
};
/// "none", "fixed", "measured".
const char* to_string(DecisionLatency latency);
/// Parses "none", "fixed" or "measured"; throws svnav::Error otherwise.
DecisionLatency parse_decision_latency(const std::string& name);

/// Parameters of DriveLoop.
struct DriveLoopParams {
  /// Run length from the loop's start, ns; <= 0 runs until the source ends or stop is requested.
  int64_t duration_ns = 240'000'000'000;
  /// Simulated clocks: link poll step, ns (the boards' lockstep is 1 ms); in (0, 10 ms].
  int64_t poll_period_ns = 1'000'000;
  /// Simulated clocks: camera frame period, ns (10 Hz as SimStereoSource's default); > 0.
  int64_t frame_period_ns = 100'000'000;
  /// Before the first frame, wait up to this long for both boards to be up (0: don't wait), ns.
  int64_t connect_timeout_ns = 3'000'000'000;
  /// After the end or a stop request: keep polling this long so the STOP goes out, ns; >= 0.
  int64_t shutdown_flush_ns = 200'000'000;
  /// Simulated clocks: the world moves on while a frame is processed. The frame is rendered at
  /// t; the link is not polled again (so the decision's command does not go out and the boards
  /// keep the previous one) until t + latency, as on the real rover whose loop is busy. Default
  /// kFixed at one frame period: the USB webcam's delivery delay, which the processing (7 ms
  /// median on a quiet machine) stays below; kMeasured makes runs depend on the machine's load
  /// (docs/simulation.md).
  DecisionLatency latency = DecisionLatency::kFixed;
  /// kFixed: the latency, ns; < 0 = one frame period.
  int64_t fixed_latency_ns = -1;
  /// kMeasured: the floor of the latency, ns; < 0 = one frame period (the USB webcam delivers a
  /// frame about one frame period after its exposure).
  int64_t min_latency_ns = -1;
  /// End the run (LoopEnd::NavigationEnded) once the session's goal navigation or exploration
  /// has ended (DriveSession::navigation_done()): svnav-drive --goal / --explore. false: keep
  /// going (e.g. a viewer that sets goals at runtime).
  bool end_on_navigation = false;

  /// Throws svnav::Error naming the field and the rule.
  void validate() const;
};

/// Why DriveLoop::run returned.
enum class LoopEnd : uint8_t {
  Duration,       ///< the duration elapsed
  SourceEnded,    ///< the camera source has no more frames
  StopRequested,  ///< the stop flag was set (SIGINT / SIGTERM)
  ConnectFailed,  ///< the boards did not come up within connect_timeout_ns
  /// DriveLoopParams::end_on_navigation and the session's goal navigation or exploration
  /// ended (DriveSession::navigation_end() says how).
  NavigationEnded,
};
/// "duration", "source_ended", "stop_requested", "connect_failed", "navigation_ended".
const char* to_string(LoopEnd end);

/// Runs a DriveSession: polls the link, hands its messages to the session, reads frames from
/// the source and processes them, until the duration, the end of the source or a stop request;
/// then commands STOP and flushes it. In simulated time it polls every poll_period_ns and reads
/// a frame every frame_period_ns (the source renders at the clock's time), and the decision on
/// a frame reaches the link only after DriveLoopParams::latency; in real time the
/// camera paces the loop (read() blocks until the next frame) and the link is polled around
/// every frame (keep the camera faster than the firmware's 500 ms watchdog).
class DriveLoop {
 public:
  /// Called after every processed frame (e.g. to log ground truth, annotate, print status).
  using FrameCallback = std::function<void(const FrameResult&, const StereoFrame& raw)>;

  /// All references must outlive the loop. `link` may be null (no robot).
  DriveLoop(DriveSession& session, StereoSource& source, DriveClock& clock, RobotLink* link,
            const DriveLoopParams& params = {});

  /// Runs to the end (see class comment). `stop_requested` may be null; it is read, never
  /// written. Exceptions of the components propagate (after STOP was set on the link).
  LoopEnd run(const std::atomic<bool>* stop_requested, const FrameCallback& on_frame = {});

  /// Clock time at which run() started, ns.
  int64_t start_ns() const { return start_ns_; }
  /// Simulated clocks: latency applied to the last frame's decision, ns (0 before a frame).
  int64_t last_latency_ns() const { return last_latency_ns_; }

 private:
  void poll(int64_t t_ns);
  void shutdown(const std::string& why);
  int64_t decision_latency_ns(const FrameResult& r) const;

  DriveSession& session_;
  StereoSource& source_;
  DriveClock& clock_;
  RobotLink* link_;
  DriveLoopParams params_;
  StereoFrame frame_;
  int64_t start_ns_ = 0;
  int64_t last_latency_ns_ = 0;
};

// ---- annotation ---------------------------------------------------------------------------------

/// Draws the paper's Figure 5 view of one frame into `out_bgr` (CV_8UC3, the disparity map's
/// size): the disparity map in false colour (invalid black), pixels in the obstacle band
/// highlighted, each blob's bounding box, centre and median depth, the image split, and the
/// decision with its reason as text. `band_mask` (CV_8U, Segmenter::band_mask()) may be empty.
void annotate_frame(const cv::Mat& disparity_px16, const cv::Mat& band_mask,
                    const std::vector<Blob>& blobs, double split_column_px,
                    const Decision& decision, int num_disparities, cv::Mat& out_bgr);

/// Replaces annotate_frame's banner with the frame's reason line (FrameResult::reason: who
/// chose the command, e.g. "path", "recovery", "operator_stop (why)", and the decision).
void annotate_source(const FrameResult& frame, cv::Mat& out_bgr);

/// Draws a plan inset into the lower-right corner of `out_bgr` (CV_8UC3): the planning grid
/// around the rover (3 m each way, rover at the centre, heading up), free white, unknown grey,
/// inflated light red, occupied black, the planned path in blue and the goal as a magenta disc
/// (an arrow on the inset's edge when it lies farther). Nothing is drawn for an image smaller
/// than 200 x 200 px.
void annotate_plan_inset(const PlanningGrid& grid, const Pose2D& T_world_robot,
                         const std::vector<Eigen::Vector2d>& path_m,
                         const std::optional<Eigen::Vector2d>& goal_m, cv::Mat& out_bgr);

/// The online map as a picture: render_map of the occupancy grid (fused sonar + stereo layer,
/// map2d.hpp; the whole grid) with the inflated cells tinted, the trajectory, the planned
/// path (blue) and the goal (magenta disc with a ring of the goal tolerance when > 0).
cv::Mat render_plan_map(const PlanningMap& map, const std::vector<Pose2D>& trajectory,
                        const std::vector<Eigen::Vector2d>& path_m,
                        const std::optional<Eigen::Vector2d>& goal_m, double goal_tolerance_m,
                        int pixels_per_cell = 4);

/// render_plan_map of a session's online map (with its path, goal and tolerance) written as a
/// PNG (temporary name, then rename). Throws Error when the session does not plan or the file
/// cannot be written.
void save_plan_png(const DriveSession& session, const std::vector<Pose2D>& trajectory,
                   const std::string& png_path);

}  // namespace svnav
