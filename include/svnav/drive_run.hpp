// One whole run of the closed loop, as svnav-drive runs it: the run log (manifest, records,
// summary), DriveSession and DriveLoop on the caller's source, clock and link, status and
// per-frame callbacks, the end of the run and its summary.json; plus the annotated-frame
// writer and the recorded-pair source of --replay. Part of the drive module (drive.hpp holds
// its components); the simulator-specific parts stay with svnav::sim.
#pragma once

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include <Eigen/Core>

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "svnav/camera.hpp"
#include "svnav/drive.hpp"
#include "svnav/runlog.hpp"

namespace svnav {

/// The pieces of one robot run_drive composes; all must outlive the call.
struct DriveRig {
  const StereoRig* rig = nullptr;  ///< calibration of the camera pair (required)
  StereoSource* source = nullptr;  ///< frames (required)
  DriveClock* clock = nullptr;     ///< time (required): steady, simulated or replay
  RobotLink* link = nullptr;       ///< the boards; null = vision only (replay)
};

/// Parameters of run_drive.
struct DriveRunParams {
  DriveSessionParams session;  ///< perception, odometry, commands, image logging
  DriveLoopParams loop;        ///< duration, frame period, connect timeout, shutdown flush
  /// Run directory to write (RunLogWriter: must not hold a run yet); empty = no log.
  std::string log_dir;
  /// The log blocks the loop instead of dropping frames when its queue is full: for simulated
  /// time, which does not wait for the disk. Real robots must not block (false).
  bool log_block_when_full = false;
  /// Manifest config (JSON text, any value); drive_config_json gives svnav-drive's.
  std::string config_json = "{}";
  /// Extra manifest sections, name -> JSON text (e.g. "sim" with the world for a scorer).
  std::map<std::string, std::string> manifest_sections;
  /// Wall-clock period of the status callback, seconds; 0 = never. >= 0.
  double status_period_s = 1.0;
  /// Drive to this goal (world frame, metres; DriveSession::set_goal before the first frame).
  std::optional<Eigen::Vector2d> goal_m;
  /// Explore (DriveSession::set_explore) from the first frame; excludes goal_m.
  bool explore = false;

  /// Throws Error naming the first field that breaks its rule (nested structs included).
  void validate() const;
};

/// What the status callback gets, every status_period_s of wall-clock time.
struct DriveStatus {
  double t_s = 0.0;         ///< clock time since the loop started, s
  int64_t frames = 0;       ///< frames processed so far
  double fps = 0.0;         ///< frames per wall-clock second since the last status
  double clock_rate = 0.0;  ///< clock seconds per wall-clock second since the last status
  const FrameResult* frame = nullptr;  ///< the frame just processed (latency, decision)
  std::string link;                    ///< link_state(): up, partial, down or none
  double odometry_distance_m = 0.0;    ///< path length of the odometry, m
};

/// Callbacks of run_drive, on the calling thread; each may be empty.
struct DriveRunCallbacks {
  /// After each processed frame, e.g. to log ground truth (DriveSession::log_event) or
  /// annotate the frame (DriveAnnotator).
  std::function<void(const FrameResult&, DriveSession&)> on_frame;
  /// Every status_period_s (see DriveStatus).
  std::function<void(const DriveStatus&)> on_status;
  /// Once, after the session is set up and before the loop starts.
  std::function<void()> on_start;
  /// Once, after the loop ended (also after a failure) and before the session goes: e.g. to
  /// save its online map (save_plan_png) or score it.
  std::function<void(DriveSession&)> on_end;
};

/// Nearest-rank percentiles of a sample (units of the sample).
struct Percentiles {
  double p50 = 0, p90 = 0, p99 = 0, max = 0, mean = 0;
};
/// The percentiles of `values` (all zero when empty).
Percentiles percentiles(std::vector<double> values);

/// How a run ended, and its counters.
struct DriveRunResult {
  LoopEnd end = LoopEnd::Duration;  ///< why the loop returned (StopRequested after an error)
  /// Empty, or what the component that failed during the loop threw (STOP was still sent).
  std::string error;
  double elapsed_s = 0.0;  ///< clock time from the loop's start to the end, s
  /// DriveLoop::last_latency_ns at the end (simulated decision latency of the last frame), ms.
  double decision_latency_last_ms = 0.0;
  double wall_s = 0.0;                  ///< wall-clock time of the loop, s
  DriveStats stats;                     ///< the session's counters
  Percentiles latency_ms;               ///< decision latency over the frames, ms
  Pose2D final_pose_odometry;           ///< odometry pose at the end, world frame
  double odometry_distance_m = 0.0;     ///< path length of the odometry, m
  std::optional<uint64_t> link_errors;  ///< link_errors() at the end; nullopt without a link
  std::string link_state;               ///< link_state() at the end
  /// The log's writer statistics after closing it; nullopt without a log.
  std::optional<RunLogWriterStats> log;
  /// Goal navigation / exploration: DriveSession::navigation_end() at the end ("" when the
  /// run had neither, or neither ended), the goal (nullopt: none at the end), whether it was
  /// reached and in how long (DriveSession::time_to_goal_s), its nav and plan status.
  std::string navigation_end;
  std::optional<Eigen::Vector2d> goal_m;
  bool exploring = false;  ///< exploration was asked for (DriveRunParams::explore)
  std::optional<double> time_to_goal_s;
  NavStatus nav_status = NavStatus::Idle;
  PlanStatus plan_status = PlanStatus::Ok;
};

/// Runs the closed loop on `robot` (DriveSession + DriveLoop) until the duration, the end of
/// the source, the boards not coming up, or `stop` (may be null; polled between steps, e.g.
/// set by a SIGINT handler) is set; the log, when asked for, is opened first and closed (end
/// marker) at the end. A component failing during the loop is reported in `error` (the loop has
/// sent STOP), not thrown. Throws Error for invalid params, a missing piece of `robot`, or a
/// log directory that cannot be created or already holds a run.
DriveRunResult run_drive(const DriveRig& robot, const DriveRunParams& params,
                         const DriveRunCallbacks& callbacks = {},
                         const std::atomic<bool>* stop = nullptr);

/// svnav-drive's manifest config: the session's parameters (matcher, segmenter, navigation,
/// odometry, command, image logging) as a JSON object, merged with `extra_json` (a JSON object
/// text, e.g. mode, command line, duration; its keys win). Throws Error when extra_json is not
/// a JSON object.
std::string drive_config_json(const DriveSessionParams& session,
                              const std::string& extra_json = "{}");

/// The summary's "end": "error" when the run failed, DriveRunResult::navigation_end when the
/// goal navigation or exploration ended the run, else to_string(LoopEnd).
std::string end_reason(const DriveRunResult& result);

/// svnav-drive's summary.json of a run (`indent` spaces per level, -1 = one line; newline-
/// terminated): end (end_reason), error, goal, goal_reached, time_to_goal_s, nav_status,
/// plan_status, replans, recoveries (by kind), operator_stops, exploration's frontier goals,
/// elapsed and wall time, frames, decisions per action, commands, odometry, firmware event
/// counters, link errors, latency percentiles, dropped log frames, merged with `extra_json`
/// (a JSON object text, e.g. mode, world, collisions; its keys win). Throws Error when
/// extra_json is not a JSON object.
std::string drive_summary_json(const DriveRunResult& result, const std::string& extra_json = "{}",
                               int indent = 2);

/// Writes `text` to `path` through a temporary file and a rename (complete or absent).
/// Throws Error when it cannot.
void write_text_file_atomic(const std::string& path, const std::string& text);

/// The paper's Figure 5 view (disparity, band, blobs, decision; annotate_frame) of every n-th
/// frame, as DIR/frame_NNNNNN.png and/or an MJPG video. Keeps its image buffer.
class DriveAnnotator {
 public:
  /// `dir` (created if missing) and/or `video_path` (.avi; empty = none); every >= 1; `fps` is
  /// the frame rate of the run (the video plays at fps / every). Throws Error when the
  /// directory cannot be created or every < 1.
  DriveAnnotator(const std::string& dir, const std::string& video_path, int every, double fps);
  /// Annotates `r` when it is an every-th frame, from the perception's last frame. Throws Error
  /// when a file cannot be written.
  void add(Perception& perception, const FrameResult& r);
  /// As above, from the session's perception, with the plan inset (annotate_plan_inset) when
  /// the session plans.
  void add(DriveSession& session, const FrameResult& r);
  /// Finishes the video.
  void close();
  int64_t written() const { return written_; }  ///< frames annotated

 private:
  void add_impl(Perception& perception, const DriveSession* session, const FrameResult& r);

  std::string dir_;
  std::string video_path_;
  int every_;
  double fps_;
  cv::VideoWriter video_;
  cv::Mat image_;
  int64_t count_ = 0;
  int64_t written_ = 0;
};

/// A recorded pair for replay: two video files (by extension: .avi .mp4 .mkv .mov .webm
/// .mjpg) or two image sequences (glob, printf pattern, folder or list file) at `fps` Hz.
/// Throws Error as open_video_pair / open_image_sequence_pair do.
std::unique_ptr<StereoSource> open_recorded_pair(const std::string& left, const std::string& right,
                                                 double fps);

/// A clock for replaying recordings without a robot: steady time, never waits (the frames are
/// the only time source).
class ReplayDriveClock final : public DriveClock {
 public:
  int64_t now_ns() override { return steady_.now_ns(); }
  void wait_until(int64_t) override {}
  bool simulated() const override { return false; }

 private:
  SteadyDriveClock steady_;
};

}  // namespace svnav
