// Deterministic records for the run log tests: every record is a function of its sequence
// number, so a reader's output can be checked against what the writer was given.
#pragma once

#include <catch2/catch.hpp>

#include <opencv2/core.hpp>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "svnav/runlog.hpp"
#include "svnav/triangulation.hpp"

namespace svnav::test {

inline std::string fresh_dir(const std::string& name) {
  const std::filesystem::path p =
      std::filesystem::path(SVNAV_BINARY_DIR) / "tests" / "runlog" / "tmp" / name;
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p.parent_path());
  return p.string();
}

inline FrameRecord make_frame(int64_t seq, cv::Size size = {64, 48}, bool grey = false) {
  FrameRecord f;
  f.stamp_ns = 1'700'000'000'000'000'000 + seq * 33'333'333;
  f.sequence = seq;
  f.T_world_robot = {0.01 * static_cast<double>(seq), -0.02 * static_cast<double>(seq),
                     wrap_angle(0.05 * static_cast<double>(seq))};
  if (seq % 2 == 0) {
    Eigen::Matrix3d cov;
    cov << 1e-4, 2e-6, 0, 2e-6, 3e-4, -1e-6, 0, -1e-6, 1e-3 * static_cast<double>(seq + 1);
    f.pose_covariance = cov;
  }
  static const char* kNames[] = {"FORWARD", "TURN_LEFT", "TURN_RIGHT", "TURN_90", "STOP"};
  f.decision_code = static_cast<int32_t>(seq % 5);
  f.decision_name = kNames[seq % 5];
  f.decision_reason = "blob " + std::to_string(seq) + " at 0.31 m, centre sonar \xC2\xB1 ok";
  f.sonar_mm = {static_cast<int32_t>(20 + seq % 4000), kSonarNoEchoMm, 1234};
  f.cliff_flags = static_cast<uint32_t>(seq % 4);
  cv::RNG rng(static_cast<uint64_t>(seq) * 7919u + 17u);
  if (size.area() > 0) {
    f.disparity_px16.create(size, CV_16SC1);
    rng.fill(f.disparity_px16, cv::RNG::UNIFORM, -16 * 4, 16 * 96);
    for (int i = 0; i < size.area(); i += 5) {
      f.disparity_px16.at<int16_t>(i / size.width, i % size.width) = kInvalidDisparity16;
    }
    f.disparity_px16.at<int16_t>(0, 0) = 32767;
    f.left.create(size, grey ? CV_8UC1 : CV_8UC3);
    rng.fill(f.left, cv::RNG::UNIFORM, 0, 256);
  }
  return f;
}

inline OdometryRecord make_odometry(int64_t seq) {
  OdometryRecord o;
  o.host_stamp_ns = 1'700'000'000'000'000'000 + seq * 20'000'000 + 7;
  o.board_time_ms = static_cast<uint32_t>(4'294'967'000u + static_cast<uint32_t>(seq) * 20u);
  o.board = 1;
  o.left_ticks = static_cast<int32_t>(2'147'483'000 + seq * 3);  // wraps like the board counter
  o.right_ticks = static_cast<int32_t>(-seq * 5);
  return o;
}

inline StatusRecord make_status(int64_t seq) {
  StatusRecord s;
  s.host_stamp_ns = 1'700'000'000'000'000'000 + seq * 100'000'000;
  s.board_time_ms = static_cast<uint32_t>(seq * 100);
  s.board = 2;
  s.sonar_mm = {static_cast<int32_t>(seq), 4000, kSonarNoEchoMm};
  s.cliff_flags = 2;
  s.heading_rad = -1.25 + 0.001 * static_cast<double>(seq);
  s.motor_pwm = {-255, static_cast<int32_t>(seq % 256)};
  s.state = 3;
  s.flags = 0x80000001u;
  for (int i = 0; i < static_cast<int>(seq % 17); ++i) s.raw_payload.push_back(uint8_t(i * 37));
  return s;
}

inline EventRecord make_event(int64_t seq) {
  EventRecord e;
  e.stamp_ns = -5 + seq;
  e.code = static_cast<int32_t>(-seq);
  e.name = "ESTOP";
  e.text = std::string("centre sonar 150 mm\n\0binary-safe", 32) + std::to_string(seq);
  return e;
}

inline bool same_image(const cv::Mat& a, const cv::Mat& b) {
  if (a.empty() || b.empty()) return a.empty() && b.empty();
  return a.type() == b.type() && a.size() == b.size() && cv::norm(a, b, cv::NORM_INF) == 0.0;
}

inline void check_same(const FrameRecord& got, const FrameRecord& want, bool images = true) {
  CHECK(got.stamp_ns == want.stamp_ns);
  CHECK(got.sequence == want.sequence);
  CHECK(got.T_world_robot.x_m == want.T_world_robot.x_m);
  CHECK(got.T_world_robot.y_m == want.T_world_robot.y_m);
  CHECK(got.T_world_robot.theta_rad == want.T_world_robot.theta_rad);
  REQUIRE(got.pose_covariance.has_value() == want.pose_covariance.has_value());
  if (want.pose_covariance) CHECK(*got.pose_covariance == *want.pose_covariance);
  CHECK(got.decision_code == want.decision_code);
  CHECK(got.decision_name == want.decision_name);
  CHECK(got.decision_reason == want.decision_reason);
  CHECK(got.sonar_mm == want.sonar_mm);
  CHECK(got.cliff_flags == want.cliff_flags);
  if (images) {
    CHECK(same_image(got.disparity_px16, want.disparity_px16));
    CHECK(same_image(got.left, want.left));
  } else {
    CHECK(got.disparity_px16.empty());
    CHECK(got.left.empty());
  }
}

inline void check_same(const OdometryRecord& got, const OdometryRecord& want) {
  CHECK(got.host_stamp_ns == want.host_stamp_ns);
  CHECK(got.board_time_ms == want.board_time_ms);
  CHECK(got.board == want.board);
  CHECK(got.left_ticks == want.left_ticks);
  CHECK(got.right_ticks == want.right_ticks);
}

inline void check_same(const StatusRecord& got, const StatusRecord& want) {
  CHECK(got.host_stamp_ns == want.host_stamp_ns);
  CHECK(got.board_time_ms == want.board_time_ms);
  CHECK(got.board == want.board);
  CHECK(got.sonar_mm == want.sonar_mm);
  CHECK(got.cliff_flags == want.cliff_flags);
  CHECK(got.heading_rad == want.heading_rad);
  CHECK(got.motor_pwm == want.motor_pwm);
  CHECK(got.state == want.state);
  CHECK(got.flags == want.flags);
  CHECK(got.raw_payload == want.raw_payload);
}

inline void check_same(const EventRecord& got, const EventRecord& want) {
  CHECK(got.stamp_ns == want.stamp_ns);
  CHECK(got.code == want.code);
  CHECK(got.name == want.name);
  CHECK(got.text == want.text);
}

/// Start offset and size of every record in a records file, found by walking the length
/// prefixes as docs/runlog.md describes (independent of the library's reader).
struct RecordSpan {
  int64_t offset;
  int64_t size;
  uint16_t type;
};

inline std::vector<RecordSpan> record_spans(const std::vector<uint8_t>& file) {
  std::vector<RecordSpan> spans;
  std::size_t pos = 16;
  while (pos + 20 <= file.size()) {
    const uint16_t type = static_cast<uint16_t>(file[pos + 4] | (file[pos + 5] << 8));
    uint32_t len = 0;
    for (int i = 0; i < 4; ++i) len |= static_cast<uint32_t>(file[pos + 8 + i]) << (8 * i);
    const std::size_t size = 20 + len;
    if (pos + size > file.size()) break;
    spans.push_back({static_cast<int64_t>(pos), static_cast<int64_t>(size), type});
    pos += size;
  }
  return spans;
}

}  // namespace svnav::test
