// Run log: a crash-safe record of one run, written by svnav-drive and read by svnav-reconstruct.
//
// A run directory holds
//   manifest.json   rig calibration, software version, start time, app config, extra sections
//   rig.yaml        copy of the calibration (save_stereo_rig format), when the run has one
//   records.svlog   append-only records, each length-prefixed and CRC-protected
// The byte-level format is specified in docs/runlog.md so other languages can read it.
//
// RunLogWriter encodes and writes on a background thread behind a bounded queue, so a 15-30 Hz
// control loop never waits for the disk. RunLogReader returns every complete record, resyncs past
// corrupt regions in the middle and reports a truncated or corrupt tail (e.g. after kill -9)
// without throwing.
#pragma once

#include <opencv2/core.hpp>

#include <Eigen/Core>

#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "svnav/geometry.hpp"
#include "svnav/stereo_rig.hpp"

namespace svnav {

/// Version of the run directory layout and record format written by RunLogWriter.
inline constexpr int kRunLogFormatVersion = 1;
/// Sonar range value meaning "no echo" in FrameRecord / StatusRecord (ranges are in mm, > 0).
inline constexpr int32_t kSonarNoEchoMm = 0;

// ---- records ------------------------------------------------------------------------------------

/// One processed camera frame: what the robot saw, where it thought it was, what it decided.
struct FrameRecord {
  int64_t stamp_ns = 0;  ///< capture time of the stereo pair (StereoFrame::stamp_ns), ns
  int64_t sequence = 0;  ///< frame counter (StereoFrame::sequence)
  Pose2D T_world_robot;  ///< pose estimate of the robot in the world at stamp_ns
  /// Covariance of (x_m, y_m, theta_rad), row-major: m^2, m*rad, rad^2. Absent when unknown.
  std::optional<Eigen::Matrix3d> pose_covariance;
  int32_t decision_code = 0;    ///< decision as a plain integer (the navigation module's enum)
  std::string decision_name;    ///< decision as text, e.g. "TURN_LEFT"
  std::string decision_reason;  ///< why (which blobs, which sensor), free text
  /// Sonar ranges in mm in the app's sensor order (svnav: left, centre, right);
  /// kSonarNoEchoMm (0) = no echo.
  std::array<int32_t, 3> sonar_mm{};
  uint32_t cliff_flags = 0;  ///< bit i set = cliff sensor i sees a drop
  /// Disparity map, CV_16S in 1/16 px (kInvalidDisparity16 = no match), or empty. Lossless.
  cv::Mat disparity_px16;
  cv::Mat left;  ///< rectified left image, CV_8UC3 (BGR) or CV_8UC1, or empty. Lossless.
};

/// Raw encoder counts from one ODOMETRY telemetry message.
struct OdometryRecord {
  int64_t host_stamp_ns = 0;   ///< host clock when the message was received, ns
  uint32_t board_time_ms = 0;  ///< board clock (millis()) when the counts were sampled, ms
  uint8_t board = 0;           ///< board id the message came from
  int32_t left_ticks = 0;      ///< cumulative left wheel ticks (wraps as the board's counter does)
  int32_t right_ticks = 0;     ///< cumulative right wheel ticks
};

/// Raw values of one STATUS telemetry message (sensor board).
struct StatusRecord {
  int64_t host_stamp_ns = 0;           ///< host clock when the message was received, ns
  uint32_t board_time_ms = 0;          ///< board clock, ms
  uint8_t board = 0;                   ///< board id
  std::array<int32_t, 3> sonar_mm{};   ///< sonar ranges, mm; kSonarNoEchoMm = no echo
  uint32_t cliff_flags = 0;            ///< bit i set = cliff sensor i sees a drop
  double heading_rad = 0.0;            ///< compass heading as reported, radians
  std::array<int32_t, 2> motor_pwm{};  ///< left, right motor command as reported (signed duty)
  int32_t state = 0;                   ///< board state machine value
  uint32_t flags = 0;                  ///< board flag bits (e-stop, cliff, watchdog, ...)
  std::vector<uint8_t> raw_payload;    ///< the message payload exactly as received (may be empty)
};

/// A discrete event: e-stop, link down/up, mode change... Plain code + text.
struct EventRecord {
  int64_t stamp_ns = 0;  ///< host clock, ns
  int32_t code = 0;      ///< app-defined event code
  std::string name;      ///< short event name, e.g. "ESTOP"
  std::string text;      ///< free-text detail
};

/// Any record of a run log.
using RunLogRecord = std::variant<FrameRecord, OdometryRecord, StatusRecord, EventRecord>;

// ---- manifest -----------------------------------------------------------------------------------

/// The run's manifest.json: what is needed to interpret the records.
struct Manifest {
  /// Record format version. The writer always writes kRunLogFormatVersion; the reader returns
  /// the file's value.
  int format_version = kRunLogFormatVersion;
  /// Library version that wrote the log. The writer fills svnav::kVersion when empty.
  std::string software_version;
  /// Start of the run, ISO 8601 UTC ("2024-05-01T12:34:56.789Z"). Writer fills "now" when empty.
  std::string start_time_utc;
  /// Calibration of the rig used for the run; absent for runs without cameras.
  std::optional<StereoRig> rig;
  /// The app's configuration as JSON text (any JSON value). Stored as JSON, returned re-serialised.
  std::string config_json = "{}";
  /// Extra named sections (name -> JSON text, any JSON value), stored under "sections", e.g.
  /// "sim" -> {"world": "data/worlds/office.yaml", "seed": 7}, so a scorer can find the ground
  /// truth. Names must be non-empty.
  std::map<std::string, std::string> sections_json;
};

/// Formats a UTC time in ns since the Unix epoch as ISO 8601 with milliseconds:
/// "2024-05-01T12:34:56.789Z".
std::string format_iso8601_utc(int64_t unix_time_ns);

/// Reads and validates RUN_DIR/manifest.json. Throws Error when the directory is missing, is not
/// a run directory, or the manifest is malformed or from a newer format.
Manifest read_manifest(const std::string& run_dir);

// ---- writer -------------------------------------------------------------------------------------

/// How images are stored in frame records.
enum class ImageCodec : uint8_t {
  kPng = 1,  ///< lossless PNG (8-bit BGR/grey, 16-bit for disparities); smaller, costs CPU
  kRaw = 2,  ///< uncompressed samples; fastest, about 1.5 MB per VGA frame
};

/// Parameters of RunLogWriter.
struct RunLogWriterParams {
  /// Frames that may wait for the background thread; a further frame is dropped (or waits,
  /// see block_when_full). Each waiting frame holds a copy of its images. 1..1024.
  std::size_t max_queued_frames = 8;
  /// Small records (odometry, status, event) that may wait. 1..1000000.
  std::size_t max_queued_records = 4096;
  /// false: append() never waits; a record that does not fit is dropped and counted.
  /// true: append() waits for room (offline converters that must not lose data).
  bool block_when_full = false;
  ImageCodec image_codec = ImageCodec::kPng;  ///< how images are stored
  int png_compression_level = 1;              ///< zlib level for PNG, 0 (none)..9 (smallest)
  /// Period of fdatasync() on the background thread, ms; 0 = only at close(). Data written
  /// before a kill -9 survives without it (the kernel has it); this bounds loss at power cut.
  int64_t sync_interval_ms = 0;

  /// Throws Error naming the first field out of range.
  void validate() const;
};

/// Counters of a RunLogWriter (a snapshot; safe to call from any thread).
struct RunLogWriterStats {
  int64_t frames_written = 0;              ///< frame records fully written to the file
  int64_t frames_dropped = 0;              ///< frames not logged because the queue was full
  int64_t records_written = 0;             ///< non-frame records written
  int64_t records_dropped = 0;             ///< non-frame records dropped because the queue was full
  int64_t bytes_written = 0;               ///< bytes in records.svlog, including the file header
  std::size_t max_queued_frames_seen = 0;  ///< high-water mark of the frame queue
  double encode_ms_mean = 0.0;             ///< mean time to encode one frame (images, CRC), ms
  double encode_ms_max = 0.0;              ///< longest frame encode, ms
  double write_ms_max = 0.0;               ///< longest write() of one record, ms
  int64_t blocked_ns = 0;  ///< total time append() waited (block_when_full only), ns
  bool failed = false;     ///< an I/O error stopped the writer (see error)
  std::string error;       ///< message of that error
};

/// Writes one run directory. Thread-compatible: call append()/close() from one thread at a time
/// (stats() from any thread).
class RunLogWriter {
 public:
  /// Creates `run_dir` (and parents) and writes rig.yaml, manifest.json and the records file
  /// header. Throws Error when params are invalid, the directory already holds a run log, the
  /// manifest's JSON texts do not parse, or a file cannot be written.
  RunLogWriter(const std::string& run_dir, const Manifest& manifest,
               const RunLogWriterParams& params = {});
  /// Calls close(); errors are kept in stats() instead of thrown.
  ~RunLogWriter();
  RunLogWriter(const RunLogWriter&) = delete;
  RunLogWriter& operator=(const RunLogWriter&) = delete;

  /// Queues a copy of `frame` (images are copied into reused buffers). Returns false when the
  /// frame was dropped (queue full, writer failed or closed). Throws Error when an image has
  /// the wrong type (disparity must be CV_16S; left CV_8UC3 or CV_8UC1).
  bool append(const FrameRecord& frame);
  /// Queues a copy of a small record. Returns false when it was dropped.
  bool append(const OdometryRecord& record);
  bool append(const StatusRecord& record);
  bool append(const EventRecord& record);

  /// Writes everything queued, an end-of-log marker, syncs and closes the file. Idempotent.
  /// Throws Error (once) when an I/O error happened while writing.
  void close();

  RunLogWriterStats stats() const;
  const std::string& directory() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// ---- reader -------------------------------------------------------------------------------------

/// A byte range of the records file that did not hold a valid record.
struct LogDamage {
  int64_t offset = 0;  ///< position in records.svlog, bytes
  int64_t bytes = 0;   ///< length of the range, bytes
  std::string reason;  ///< e.g. "payload CRC mismatch", "record truncated (header says ...)"
};

/// What the reader has seen so far.
struct RunLogReadStats {
  int64_t frames = 0;              ///< frame records returned
  int64_t odometry = 0;            ///< odometry records returned
  int64_t status = 0;              ///< status records returned
  int64_t events = 0;              ///< event records returned
  int64_t unknown_skipped = 0;     ///< valid records of a type this reader does not know
  std::vector<LogDamage> corrupt;  ///< damaged ranges in the middle, skipped by resyncing
  std::optional<LogDamage> tail;   ///< damaged or truncated end of the file (no record after it)
  /// The writer closed the log (end marker seen). false after a crash or kill.
  bool closed_cleanly = false;
  int64_t writer_frames_dropped = -1;   ///< from the end marker; -1 when there is none
  int64_t writer_records_dropped = -1;  ///< from the end marker; -1 when there is none
  int64_t file_bytes = 0;               ///< size of records.svlog when the reader opened it
};

/// Options of RunLogReader.
struct RunLogReadOptions {
  /// false: frame records come back with empty images (fast pass over poses and sonar).
  bool decode_images = true;
};

/// Reads a run directory record by record.
class RunLogReader {
 public:
  /// Opens `run_dir`. Throws Error when it is not a run directory (missing or garbled manifest,
  /// missing records file, wrong file magic). Never throws for damaged records.
  explicit RunLogReader(const std::string& run_dir, const RunLogReadOptions& options = {});
  ~RunLogReader();
  RunLogReader(const RunLogReader&) = delete;
  RunLogReader& operator=(const RunLogReader&) = delete;

  /// Reads the next complete, intact record into `record` (reusing its buffers when it already
  /// holds the same type). Returns false at the end of the log; stats() then says whether the
  /// end was clean, and where the tail damage is. Skips corrupt regions (recorded in stats()).
  /// Throws Error only when the file cannot be read at all (I/O error).
  bool next(RunLogRecord& record);

  const Manifest& manifest() const;
  const RunLogReadStats& stats() const;
  const std::string& directory() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// File names inside a run directory.
inline constexpr const char* kManifestFileName = "manifest.json";
inline constexpr const char* kRecordsFileName = "records.svlog";
inline constexpr const char* kRigFileName = "rig.yaml";

}  // namespace svnav
