// Live view: an embedded HTTP server (cpp-httplib) that shows a drive in a browser: the
// annotated decision view, the map with the robot's trajectory, the status (decision, sonars,
// cliffs, odometry, latency percentiles, link, blind halves, recoveries) pushed by Server-Sent
// Events, and Stop / Resume / goal controls behind a token. The page (HTML, CSS, JavaScript) is
// compiled into the library; nothing is fetched from outside.
//
// The loop never waits for the server: it hands a frame to a SnapshotStore when the server's
// encoder thread waits for one (a copy of a small status struct and, while someone watches, the
// disparity map, band mask and blobs into preallocated buffers, then a pointer swap under a
// mutex); other frames cost it an atomic load. The encoder thread (SCHED_IDLE by default)
// annotates, JPEG-encodes and serialises the newest snapshot at most max_fps times a second.
// Request threads only send what the encoder produced. See docs/live_view.md.
#pragma once

#include <opencv2/core.hpp>

#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "svnav/drive.hpp"
#include "svnav/map2d.hpp"

namespace svnav::live {

// ---- addresses and parameters -------------------------------------------------------------------

/// Where the server listens.
struct ServeAddress {
  std::string host = "127.0.0.1";  ///< IPv4 address to bind (loopback unless given)
  int port = 0;                    ///< TCP port; 0 = any free port
};

/// Parses "[ADDR:]PORT" (e.g. "8080", "127.0.0.1:0", "0.0.0.0:8080"). Without an address the
/// server binds 127.0.0.1: another address must be written out. Throws svnav::Error for a port
/// outside 0..65535, an empty or malformed address, or trailing garbage.
ServeAddress parse_serve_address(const std::string& spec);

/// Scheduling of the live view's threads (LiveServerParams::priority).
enum class ServerPriority {
  Normal,  ///< as started (the caller's policy and nice value)
  Nice,    ///< niced by LiveServerParams::nice
  Idle,    ///< SCHED_IDLE: only CPU time nothing else wants
};

/// "normal", "nice" or "idle".
const char* to_string(ServerPriority p);
/// Parses "normal", "nice" or "idle"; throws svnav::Error for anything else.
ServerPriority parse_server_priority(const std::string& name);

/// Lowers the calling thread's scheduling as `p` says (Linux: per thread) and returns what it
/// got: Idle, or Nice where SCHED_IDLE is refused, or Normal where nothing could be changed
/// (or p is Normal). A thread can lower itself without privilege, not raise itself back.
ServerPriority lower_this_thread(ServerPriority p, int nice);
/// The calling thread's scheduling as ServerPriority: Idle under SCHED_IDLE, Nice with a nice
/// value above the process's, Normal otherwise.
ServerPriority this_thread_priority();

/// Parameters of LiveServer.
struct LiveServerParams {
  ServeAddress address;  ///< host and port (see parse_serve_address)
  /// Token the control endpoints (stop, resume, goal) require in the X-Svnav-Token header;
  /// empty = a random 128-bit token (LiveServer::token()). If given: >= 8 characters, no
  /// whitespace.
  std::string token;
  int max_clients = 4;           ///< event streams (open pages) at once; more get 503; 1..64
  double max_fps = 10.0;         ///< frames encoded and pushed per second at most, Hz; (0, 60]
  int jpeg_quality = 80;         ///< JPEG quality of the decision view, 10..100
  int max_body_bytes = 4096;     ///< larger request bodies are refused with 413, bytes; >= 64
  double io_timeout_s = 2.0;     ///< a socket read or write that waits longer drops it, s; (0, 60]
  int max_map_points = 20000;    ///< trajectory points kept for the map (then every 2nd); >= 100
  double map_min_step_m = 0.01;  ///< a pose closer than this to the last map point is skipped, m
  /// How the encoder thread (annotation, JPEG, status JSON: the server's CPU work) yields the
  /// CPU to the loop: Idle (default) runs it under SCHED_IDLE (Linux; no privilege needed), so it
  /// only gets CPU time the loop's threads leave and never preempts them; Nice adds `nice` to
  /// its nice value; Normal leaves it as started. Where SCHED_IDLE is refused, Idle falls back
  /// to Nice. The listener and request threads keep the caller's scheduling: they only send
  /// what the encoder made, and a Stop must be served within a loop period.
  ServerPriority priority = ServerPriority::Idle;
  int nice = 10;  ///< nice increment for ServerPriority::Nice (and Idle's fallback); 0..19

  /// Throws svnav::Error naming the first field that breaks its rule.
  void validate() const;
};

/// A random 128-bit token as 32 hex digits (std::random_device).
std::string random_token();

/// True when `given` equals `expected` (time independent of where they differ).
bool token_matches(const std::string& given, const std::string& expected);

/// A goal sent to POST /api/goal: {"x_m": X, "y_m": Y} (world frame, m) or {"clear": true}.
struct GoalRequest {
  bool clear = false;  ///< true: no goal
  double x_m = 0.0;    ///< goal x, world frame, m (when !clear)
  double y_m = 0.0;    ///< goal y, world frame, m (when !clear)
};

/// Parses a goal request body. Throws svnav::Error with the reason for text that is not a JSON
/// object, missing or non-finite coordinates, or coordinates beyond +-1000 m.
GoalRequest parse_goal_request(const std::string& body);

// ---- snapshots ----------------------------------------------------------------------------------

/// What the application adds to a frame (sim truth, operator state); plain values.
struct LiveExtras {
  bool held = false;                  ///< operator stop in force (Stop pressed, not resumed)
  bool run_ended = false;             ///< the loop has stopped (the page says so)
  double sim_distance_m = -1.0;       ///< simulated distance travelled, m; < 0 = not simulated
  int collisions = -1;                ///< simulated collisions; < 0 = not simulated
  int falls = -1;                     ///< simulated falls; < 0 = not simulated
  std::optional<Pose2D> true_pose;    ///< simulated true pose, world frame
  std::optional<cv::Point2d> goal_m;  ///< current goal, world frame, m
  std::vector<cv::Point2d> path_m;    ///< planned path to the goal, world frame, m (may be empty)
  std::string hold_reason;            ///< why the operator holds (when held)
};

/// A copy of the drive's online occupancy grid (OccupancyGrid, map2d.hpp) for the map.
struct LiveGrid {
  int64_t version = 0;        ///< 1, 2, ... per copy (0 = none yet)
  cv::Mat log_odds;           ///< CV_16S log-odds * OccupancyGrid::kLogOddsScale
  cv::Mat observed;           ///< CV_8U, 1 where a reading touched the cell
  cv::Point2d origin_m;       ///< corner (min x, min y) of cell (0, 0), world frame, m
  double resolution_m = 0.0;  ///< cell side, m
};

/// Frames the latency percentiles of the live status cover.
inline constexpr int kLatencyWindow = 512;

/// The session counters the page shows (DriveStats without its latency vector).
struct LiveCounters {
  int64_t frames = 0;                ///< frames processed
  int64_t commands_sent = 0;         ///< distinct DRIVE commands
  int64_t estop_events = 0;          ///< firmware e-stops
  int64_t cliff_events = 0;          ///< cliff-on events
  int64_t watchdog_stops = 0;        ///< firmware watchdog stops
  int64_t link_down_events = 0;      ///< ports that went down
  int64_t unknown_view_frames = 0;   ///< frames with a blind image half
  int64_t reduced_speed_frames = 0;  ///< FORWARD at reduced speed
  int64_t escapes = 0;               ///< stall escapes (recoveries)
  int64_t operator_stops = 0;        ///< operator holds started
  int64_t operator_hold_frames = 0;  ///< frames commanded STOP by an operator hold
  int64_t recovery_frames = 0;       ///< frames driven by a recovery behaviour
  int64_t path_frames = 0;           ///< frames driven by the path follower
  int64_t log_frames_dropped = 0;    ///< frames the run log could not take
};

/// One frame as the live view shows it. Buffers are reused between frames.
struct LiveSnapshot {
  int64_t version = 0;    ///< 1, 2, ... per publish (0 = nothing yet)
  FrameResult frame;      ///< decision, command, sensors, timings, pose
  LiveCounters counters;  ///< the session's counters
  /// Decision latencies of the last kLatencyWindow frames (in no particular order), ms;
  /// the first latency_count are valid.
  std::array<float, kLatencyWindow> latency_ms{};
  int latency_count = 0;  ///< valid entries of latency_ms
  double t_s = 0.0;       ///< time since the first published frame (clock of the frame), s
  double odometry_distance_m = 0.0;  ///< path length of the odometry, m
  std::array<char, 16> link{};       ///< link_state(): up, partial, down or none
  cv::Mat disparity_px16;            ///< the frame's disparity map (CV_16S, 1/16 px)
  cv::Mat band_mask;                 ///< in-band pixels (CV_8U), may be empty
  std::vector<Blob> blobs;           ///< the frame's blobs
  double split_column_px = 0.0;      ///< image split of the segmenter
  int num_disparities = 0;           ///< matcher range end (for the false colours)
  /// disparity_px16, band_mask and blobs belong to this frame. SnapshotStore's loop-side
  /// publish copies them only for a consumer that asked for them (take's `images`); false:
  /// they are an older frame's (the decision view is not drawn from them).
  bool images = true;
  LiveExtras extras;  ///< application state
};

/// Hands frames from the loop to the server without ever waiting for it: a triple buffer. The
/// loop fills its own slot (copyTo into buffers of the same size: no allocation after the first
/// frame) and swaps it with the "latest" slot under a mutex held for a pointer swap; the
/// consumer swaps the latest slot into its own. Frames the consumer did not take are replaced,
/// never queued. The loop copies a frame only while the consumer waits for one in take(), and
/// the images only when it asked for them: a consumer that takes 10 frames a second costs the
/// loop 10 copies a second, whatever the loop's rate, and one that only wants the status never
/// costs it the image copies. Thread-safe for one producer and one consumer.
class SnapshotStore {
 public:
  SnapshotStore();

  /// Loop side: true when a consumer waits in take() (a publish now reaches it); `images`
  /// (optional) gets whether it asked for the images. Lock-free: an atomic load.
  bool wanted(bool* images = nullptr) const;
  /// Loop side: when a consumer waits (wanted()), copies the frame `r` that the session just
  /// processed, the session's counters, `extras` and, if the consumer asked for them, the
  /// disparity map, band mask and blobs, then publishes it (wakes the consumer) and returns
  /// true. Otherwise copies nothing and returns false. Either way the frame's latency goes into
  /// the latency window. Never blocks on the consumer.
  bool publish(const FrameResult& r, DriveSession& session, const LiveExtras& extras);
  /// Loop side: publishes `snapshot` as it is (recorded runs, tests); its buffers are swapped
  /// with the store's slot (the caller gets an unspecified snapshot back).
  void publish(LiveSnapshot& snapshot);
  /// Loop side: copies `grid` for the map unless the consumer has not taken the previous copy
  /// yet or is reading it (then this one is skipped: the loop never waits). Call every few
  /// frames.
  void publish_grid(const OccupancyGrid& grid);
  /// Consumer side: copies the newest grid into `out` when it is newer than out.version.
  bool take_grid(LiveGrid& out);
  /// Loop side: marks the run as ended (the page shows it); wakes the consumer.
  void mark_ended();

  /// Consumer side: waits up to `timeout_ms` for a snapshot newer than `after_version` and
  /// swaps it into `out`; `images`: ask the loop side for the images too (else `out.images` is
  /// false). Returns false on timeout (out unchanged) or after close().
  bool take(LiveSnapshot& out, int64_t after_version, int timeout_ms, bool images = true);
  /// Wakes the consumer for good (take returns false).
  void close();

  bool ended() const;         ///< mark_ended() was called
  int64_t published() const;  ///< versions published so far

 private:
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::unique_ptr<LiveSnapshot> writing_, latest_;
  std::array<float, kLatencyWindow> latency_ring_{};  ///< producer side
  int latency_count_ = 0;
  int latency_next_ = 0;
  int64_t version_ = 0;
  bool closed_ = false;
  bool ended_ = false;
  int64_t first_stamp_ns_ = -1;
  /// What a waiting consumer asked for: 0 nothing (no one waits), 1 status, 2 status and images.
  std::atomic<int> want_{0};
  std::mutex grid_mutex_;  ///< guards grid_ (try_lock on the loop side)
  LiveGrid grid_;
  std::atomic<bool> grid_taken_{true};  ///< the consumer has the newest grid copy
};

// ---- server -------------------------------------------------------------------------------------

/// What the control endpoints call, on server threads (each must be thread-safe, e.g. set an
/// atomic the loop reads). An empty function makes its endpoint answer 501. A function returns
/// an empty string on success or a reason the request cannot be done (answered with 409).
struct LiveControls {
  std::function<std::string(const std::string& why)> stop;   ///< POST /api/stop
  std::function<std::string()> resume;                       ///< POST /api/resume
  std::function<std::string(const GoalRequest& goal)> goal;  ///< POST /api/goal
};

/// A recorded run for the page's time slider (svnav-view): the server asks for frame `index`
/// (0..frames-1) and gets its snapshot, and optionally its decision view already encoded as
/// JPEG (left empty: the server renders `out`). Called on the encoder thread only.
struct LiveRecording {
  int64_t frames = 0;  ///< number of frames
  /// Fills `out` (and optionally `jpeg`) for a frame.
  std::function<void(int64_t index, LiveSnapshot& out, std::vector<uchar>& jpeg)> load;
  std::vector<cv::Point2d> trajectory_m;  ///< the whole run's odometry positions, world frame
};

/// Server counters (for tests and the summary).
struct LiveServerStats {
  int64_t requests = 0;          ///< HTTP requests answered
  int64_t forbidden = 0;         ///< control requests refused with 403 (token missing or wrong)
  int64_t rejected_clients = 0;  ///< event streams refused with 503 (max_clients reached)
  int64_t frames_encoded = 0;    ///< snapshots the encoder took (status JSON, map)
  /// Of these, decision views drawn and JPEG-encoded (skipped while nobody watches: no event
  /// stream open and no frame fetched for 2 s).
  int64_t frames_rendered = 0;
  int64_t control_requests = 0;  ///< control requests carried out (2xx)
  int64_t grids_encoded = 0;     ///< occupancy grid copies turned into PNG
  double encoder_cpu_s = 0.0;    ///< CPU time of the encoder thread so far, s
  int clients = 0;               ///< event streams open now
  /// The scheduling the encoder thread got (lower_this_thread) and the one the request threads
  /// run with; Normal until they have started.
  ServerPriority encoder_priority = ServerPriority::Normal;
  ServerPriority request_priority = ServerPriority::Normal;
};

/// The live-view HTTP server. Endpoints (docs/live_view.md):
///   GET  /, /app.js, /style.css      the page (compiled in)
///   GET  /api/status                 newest status (JSON)
///   GET  /api/events                 Server-Sent Events: "status" events as they come
///   GET  /api/frame.jpg              newest decision view (JPEG); ?index=N with a recording
///   GET  /api/map?since=N            trajectory points from the N-th, pose, goal, path, grid
///   GET  /api/grid.png               the online occupancy grid (PNG, top row = highest y)
///   POST /api/stop, /api/resume      operator stop / resume (token)
///   POST /api/goal                   {"x_m":..,"y_m":..} or {"clear":true} (token)
///   POST /api/seek                   {"index": N}: recordings only (no token: changes nothing)
/// Unknown paths get 404, wrong methods 405, bad JSON 400, large bodies 413, control requests
/// without the right token 403.
class LiveServer {
 public:
  /// Live: serves what `store` receives (must outlive the server). Binds and starts its threads;
  /// throws svnav::Error for invalid params or an address that cannot be bound. Sets SIGPIPE to
  /// SIG_IGN when it has the default action (a closed page must not end the process).
  LiveServer(const LiveServerParams& params, SnapshotStore& store, LiveControls controls);
  /// Recorded: serves `recording` with a time slider; starts at frame 0.
  LiveServer(const LiveServerParams& params, LiveRecording recording);
  ~LiveServer();  ///< stops the server (closes open streams within io_timeout_s)
  LiveServer(const LiveServer&) = delete;
  LiveServer& operator=(const LiveServer&) = delete;

  int port() const;                  ///< the bound port (the free one chosen for port 0)
  const std::string& token() const;  ///< the control token
  std::string url() const;           ///< http://HOST:PORT/
  LiveServerStats stats() const;
  void stop();  ///< stops serving (idempotent)

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// ---- pieces the server uses (tested separately) -------------------------------------------------

/// The status JSON of a snapshot (one line), as /api/status and the event stream send it;
/// `recording_frames` > 0 adds the slider position `recording_index`.
std::string status_json(const LiveSnapshot& s, int64_t recording_index = 0,
                        int64_t recording_frames = 0);

/// The occupancy grid as a BGRA image for the map: unknown cells transparent, observed cells
/// grey from white (free) to black, likely occupied ones red; row 0 is the highest y.
void render_grid(const LiveGrid& grid, cv::Mat& out_bgra);

/// Draws the decision view of a snapshot (annotate_frame plus a status strip) into `out_bgr`.
void render_view(const LiveSnapshot& s, cv::Mat& out_bgr);

/// The page's files compiled into the library: "/", "/app.js", "/style.css"; nullptr for any
/// other path. `mime` gets the content type.
const std::string* page_asset(const std::string& path, std::string& mime);

}  // namespace svnav::live
