// DriveSession: telemetry -> sensors and odometry, frames -> decisions -> DRIVE commands, and the
// run log.
#include <limits>
#include <string>
#include <type_traits>
#include <variant>

#include "svnav/drive.hpp"
#include "svnav/error.hpp"

namespace svnav {

namespace {

const char* event_kind_name(uint8_t kind) {
  switch (kind) {
    case proto::kEventEStopSonar:
      return "estop_sonar";
    case proto::kEventEStopCliff:
      return "estop_cliff";
    case proto::kEventEStopCleared:
      return "estop_cleared";
    case proto::kEventWatchdogStop:
      return "watchdog_stop";
    case proto::kEventWatchdogCleared:
      return "watchdog_cleared";
    case proto::kEventCliffOn:
      return "cliff_on";
    case proto::kEventCliffOff:
      return "cliff_off";
    case proto::kEventTurnDone:
      return "turn_done";
    case proto::kEventCommandRefused:
      return "command_refused";
    case proto::kEventCompassLost:
      return "compass_lost";
    case proto::kEventCompassOk:
      return "compass_ok";
    default:
      return "unknown";
  }
}

const char* board_name(uint8_t board) {
  return board == proto::kBoardEncoder  ? "encoder"
         : board == proto::kBoardMotion ? "motion"
                                        : "unknown";
}

}  // namespace

void DriveSessionParams::validate() const {
  perception.validate();
  odometry.validate();
  command.validate();
  require(log_images_every >= 1, "DriveSessionParams.log_images_every must be >= 1, got " +
                                     std::to_string(log_images_every));
}

uint64_t link_errors(const RobotLink& link) {
  uint64_t n = 0;
  for (std::size_t i = 0; i < link.port_count(); ++i) {
    const PortStats s = link.port_info(i).stats;
    n += s.rx.resyncs() + s.version_mismatch + s.undecodable + s.seq_gaps + s.tx_dropped_bytes +
         s.open_failures;
  }
  return n;
}

std::string link_state(const RobotLink* link) {
  if (!link) return "none";
  const bool motion = link->board_up(proto::kBoardMotion);
  const bool encoder = link->board_up(proto::kBoardEncoder);
  if (motion && encoder) return "up";
  if (motion || encoder) return "partial";
  return "down";
}

DriveSession::DriveSession(const StereoRig& rig, RobotLink* link, RunLogWriter* log,
                           const DriveSessionParams& params)
    : params_((params.validate(), params)),
      perception_(rig, params.perception),
      odometry_(params.odometry, params.initial_pose),
      link_(link),
      log_(log) {
  sensors_.link_up = link_ == nullptr;  // without a robot: vision only, never "link down"
  log_event(0, kEventCodeSession, "session.start", link_ ? "with robot link" : "no robot link");
}

void DriveSession::log_event(int64_t stamp_ns, int32_t code, const std::string& name,
                             const std::string& text) {
  if (!log_) return;
  EventRecord e;
  e.stamp_ns = stamp_ns;
  e.code = code;
  e.name = name;
  e.text = text;
  log_->append(e);
}

void DriveSession::handle_messages(int64_t now_ns) {
  if (!link_) return;
  BoardMessage m;
  while (link_->pop(m)) on_message(m);
  sensors_.link_up = link_->board_up(proto::kBoardMotion);
  (void)now_ns;
}

void DriveSession::on_message(const BoardMessage& m) {
  std::visit(
      [&](const auto& msg) {
        using T = std::decay_t<decltype(msg)>;
        if constexpr (std::is_same_v<T, proto::Odometry>) {
          ++stats_.odometry_messages;
          // Board clock (ms) -> ns, unwrapped across 32-bit wrap and board resets.
          if (last_encoder_ms_ && msg.board_ms < *last_encoder_ms_) {
            encoder_epoch_ns_ = last_encoder_stamp_ns_;  // wrapped (or reset): continue after
          }
          last_encoder_ms_ = msg.board_ms;
          const int64_t stamp = encoder_epoch_ns_ + static_cast<int64_t>(msg.board_ms) * 1'000'000;
          last_encoder_stamp_ns_ = stamp;
          if (odometry_.update_ticks(stamp, msg.left_ticks, msg.right_ticks) == TickStatus::Jump) {
            ++stats_.odometry_jumps;
          }
          if (log_) {
            OdometryRecord r;
            r.host_stamp_ns = m.host_stamp_ns;
            r.board_time_ms = msg.board_ms;
            r.board = m.board;
            r.left_ticks = msg.left_ticks;
            r.right_ticks = msg.right_ticks;
            log_->append(r);
          }
        } else if constexpr (std::is_same_v<T, proto::Status>) {
          ++stats_.status_messages;
          apply_status(msg, sensors_);
          if (msg.heading_cdeg < proto::kFullTurnCdeg) {
            odometry_.update_compass(deg_to_rad(msg.heading_cdeg / 100.0));
          }
          if (log_) {
            StatusRecord r;
            r.host_stamp_ns = m.host_stamp_ns;
            r.board_time_ms = msg.board_ms;
            r.board = m.board;
            for (int i = 0; i < 3; ++i) r.sonar_mm[i] = sonar_mm_for_log(sensors_.sonar_mm[i]);
            r.cliff_flags = msg.cliff;
            r.heading_rad = msg.heading_cdeg < proto::kFullTurnCdeg
                                ? deg_to_rad(msg.heading_cdeg / 100.0)
                                : std::numeric_limits<double>::quiet_NaN();
            r.motor_pwm = {msg.pwm_left, msg.pwm_right};
            r.state = msg.state;
            r.flags = msg.flags;
            uint8_t payload[proto::Status::kSize];
            proto::encode(msg, payload);
            r.raw_payload.assign(payload, payload + proto::Status::kSize);
            log_->append(r);
          }
        } else if constexpr (std::is_same_v<T, proto::Event>) {
          if (is_estop_event(msg)) {
            ++stats_.estop_events;
            pending_estop_event_ = true;
          }
          if (msg.kind == proto::kEventCliffOn) ++stats_.cliff_events;
          if (msg.kind == proto::kEventWatchdogStop) ++stats_.watchdog_stops;
          if (msg.kind == proto::kEventCommandRefused) ++stats_.refused_commands;
          log_event(
              m.host_stamp_ns, kEventCodeBoard, std::string("board.") + event_kind_name(msg.kind),
              "board_ms " + std::to_string(msg.board_ms) + " detail " + std::to_string(msg.detail) +
                  " value " + std::to_string(msg.value) + " state " + std::to_string(msg.state) +
                  " count " + std::to_string(msg.event_count));
        } else if constexpr (std::is_same_v<T, proto::Hello>) {
          if (msg.board_id == proto::kBoardEncoder) {
            // A HELLO whose clock is behind the last ODOMETRY is a board that restarted.
            if (encoder_hello_seen_ && last_encoder_ms_ && msg.board_ms < *last_encoder_ms_) {
              ++stats_.board_resets;
              odometry_.board_reset();
              encoder_epoch_ns_ = last_encoder_stamp_ns_;
              last_encoder_ms_.reset();
            }
            encoder_hello_seen_ = true;
          }
          log_event(m.host_stamp_ns, kEventCodeHello,
                    std::string("hello.") + board_name(msg.board_id),
                    "fw " + std::to_string(msg.fw_major) + "." + std::to_string(msg.fw_minor) +
                        " reset_flags " + std::to_string(msg.reset_flags) + " board_ms " +
                        std::to_string(msg.board_ms));
        } else if constexpr (std::is_same_v<T, PortEvent>) {
          ++stats_.port_events;
          if (msg.state == PortState::kDown || msg.state == PortState::kClosed) {
            ++stats_.link_down_events;
          }
          log_event(m.host_stamp_ns, kEventCodePort, std::string("link.") + to_string(msg.state),
                    "port " + std::to_string(msg.port) + " board " + board_name(msg.board) + ": " +
                        msg.reason);
        }
      },
      m.msg);
}

const FrameResult& DriveSession::process_frame(const StereoFrame& frame, int64_t now_ns) {
  sensors_.stamp_ns = now_ns;
  sensors_.heading_rad = odometry_.pose().theta_rad;
  sensors_.x_m = odometry_.pose().x_m;
  sensors_.y_m = odometry_.pose().y_m;
  sensors_.estop_event = pending_estop_event_;
  pending_estop_event_ = false;
  if (link_) sensors_.link_up = link_->board_up(proto::kBoardMotion);

  FrameResult& r = last_;
  r.stamp_ns = frame.stamp_ns;
  r.sequence = frame.sequence;
  r.decision = perception_.process(frame, sensors_);
  r.sensors = sensors_;
  r.timings = perception_.timings();
  r.view = r.decision.view;
  r.T_world_robot = odometry_.pose();
  r.command = to_drive_command(r.decision, odometry_.north_theta_rad(), params_.command);
  if (link_) {
    if (r.command != link_->command()) ++stats_.commands_sent;
    link_->set_command(r.command);
  }
  ++stats_.frames;
  ++stats_.decisions[static_cast<int>(r.decision.action)];
  if (r.decision.left_unknown || r.decision.right_unknown) ++stats_.unknown_view_frames;
  if (r.decision.reduced_speed) ++stats_.reduced_speed_frames;
  if (r.decision.reason == Reason::Escape && !r.decision.continuing) ++stats_.escapes;
  stats_.latency_ms.push_back(r.timings.total_ms);

  if (log_) {
    FrameRecord& f = record_;
    f.stamp_ns = frame.stamp_ns;
    f.sequence = frame.sequence;
    f.T_world_robot = r.T_world_robot;
    f.pose_covariance = odometry_.covariance();
    f.decision_code = static_cast<int32_t>(r.decision.action);
    f.decision_name = to_string(r.decision.action);
    f.decision_reason = describe(r.decision);
    for (int i = 0; i < 3; ++i) f.sonar_mm[i] = sonar_mm_for_log(sensors_.sonar_mm[i]);
    f.cliff_flags = (sensors_.cliff_left ? 1u : 0u) | (sensors_.cliff_right ? 2u : 0u);
    const bool images = (stats_.frames - 1) % params_.log_images_every == 0;
    if (images) {
      f.disparity_px16 = perception_.disparity_px16();
      f.left = perception_.rectified_left();
    } else {
      f.disparity_px16 = cv::Mat();
      f.left = cv::Mat();
    }
    if (!log_->append(f)) ++stats_.log_frames_dropped;
  }
  return r;
}

void DriveSession::stop(int64_t now_ns, const std::string& why) {
  if (link_) {
    DriveCommand c;
    c.action = proto::kActionStop;
    link_->set_command(c, true);
    ++stats_.commands_sent;
  }
  log_event(now_ns, kEventCodeSession, "session.stop", why);
}

}  // namespace svnav
