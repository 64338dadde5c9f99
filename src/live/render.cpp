// Live view: a snapshot as status JSON and as the annotated decision view (server threads).
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

#include "svnav/drive_run.hpp"
#include "svnav/live_view.hpp"

namespace svnav::live {

namespace {

using json = nlohmann::json;

json sonar_json(int mm) {
  return mm == kSonarNoEcho ? json(nullptr) : json(mm);
}

json pose_json(const Pose2D& p) {
  return {{"x_m", p.x_m}, {"y_m", p.y_m}, {"theta_deg", p.theta_rad * 180.0 / M_PI}};
}

json latency_json(const LiveSnapshot& s) {
  std::vector<double> v(s.latency_ms.begin(), s.latency_ms.begin() + s.latency_count);
  const Percentiles p = percentiles(v);
  return {{"last", s.frame.timings.total_ms},
          {"p50", p.p50},
          {"p90", p.p90},
          {"p99", p.p99},
          {"max", p.max},
          {"window", s.latency_count}};
}

}  // namespace

std::string status_json(const LiveSnapshot& s, int64_t recording_index, int64_t recording_frames) {
  const FrameResult& f = s.frame;
  const Decision& d = f.decision;
  const LiveCounters& c = s.counters;
  const LiveExtras& e = s.extras;
  json j = {
      {"version", s.version},
      {"t_s", s.t_s},
      {"sequence", f.sequence},
      {"frames", c.frames},
      {"action", to_string(d.action)},
      {"reason", to_string(d.reason)},
      {"continuing", d.continuing},
      {"vision", to_string(d.vision.action)},
      {"reduced_speed", d.reduced_speed},
      {"view", {{"left", d.view.left_fraction}, {"right", d.view.right_fraction}}},
      {"unknown", {{"left", d.left_unknown}, {"right", d.right_unknown}}},
      {"sonar_mm",
       {sonar_json(f.sensors.sonar_mm[0]), sonar_json(f.sensors.sonar_mm[1]),
        sonar_json(f.sensors.sonar_mm[2])}},
      {"cliff", {{"left", f.sensors.cliff_left}, {"right", f.sensors.cliff_right}}},
      {"estop_active", f.sensors.estop_active},
      {"link", std::string(s.link.data())},
      {"pose", pose_json(f.T_world_robot)},
      {"odometry_distance_m", s.odometry_distance_m},
      {"latency_ms", latency_json(s)},
      {"counters",
       {{"commands_sent", c.commands_sent},
        {"estops", c.estop_events},
        {"cliff_events", c.cliff_events},
        {"watchdog_stops", c.watchdog_stops},
        {"link_down_events", c.link_down_events},
        {"unknown_view_frames", c.unknown_view_frames},
        {"reduced_speed_frames", c.reduced_speed_frames},
        {"escapes", c.escapes},
        {"operator_stops", c.operator_stops},
        {"operator_hold_frames", c.operator_hold_frames},
        {"recovery_frames", c.recovery_frames},
        {"path_frames", c.path_frames},
        {"log_frames_dropped", c.log_frames_dropped}}},
      {"held", e.held},
      {"hold_reason", e.held ? json(e.hold_reason) : json(nullptr)},
      {"source", to_string(f.source)},
      {"nav_status", to_string(f.nav_status)},
      {"reactive",
       {{"action", to_string(f.reactive.action)}, {"reason", to_string(f.reactive.reason)}}},
      {"run_ended", e.run_ended},
      {"goal", e.goal_m ? json{{"x_m", e.goal_m->x}, {"y_m", e.goal_m->y}} : json(nullptr)},
      {"sim", nullptr},
      {"recording", nullptr},
  };
  if (e.collisions >= 0) {
    j["sim"] = {{"distance_m", e.sim_distance_m},
                {"collisions", e.collisions},
                {"falls", e.falls},
                {"true_pose", e.true_pose ? pose_json(*e.true_pose) : json(nullptr)}};
  }
  if (recording_frames > 0) {
    j["recording"] = {{"index", recording_index}, {"frames", recording_frames}};
  }
  return j.dump();
}

void render_grid(const LiveGrid& grid, cv::Mat& out_bgra) {
  out_bgra.create(grid.log_odds.rows, grid.log_odds.cols, CV_8UC4);
  for (int r = 0; r < grid.log_odds.rows; ++r) {
    const int16_t* lo = grid.log_odds.ptr<int16_t>(r);
    const uint8_t* seen = grid.observed.ptr<uint8_t>(r);
    cv::Vec4b* out = out_bgra.ptr<cv::Vec4b>(grid.log_odds.rows - 1 - r);  // top = highest y
    for (int c = 0; c < grid.log_odds.cols; ++c) {
      if (!seen[c]) {
        out[c] = {0, 0, 0, 0};
        continue;
      }
      const double p = 1.0 / (1.0 + std::exp(-lo[c] / double(OccupancyGrid::kLogOddsScale)));
      const auto v = static_cast<uint8_t>(std::lround(230.0 * (1.0 - p)));
      out[c] = p > 0.65 ? cv::Vec4b(40, 40, 220, 255) : cv::Vec4b(v, v, v, 140);
    }
  }
}

void render_view(const LiveSnapshot& s, cv::Mat& out_bgr) {
  if (s.disparity_px16.empty()) {
    out_bgr.create(480, 640, CV_8UC3);
    out_bgr.setTo(cv::Scalar(40, 40, 40));
    cv::putText(out_bgr, "no disparity image in this frame", {40, 240}, cv::FONT_HERSHEY_SIMPLEX,
                0.8, cv::Scalar(220, 220, 220), 2, cv::LINE_AA);
    return;
  }
  annotate_frame(s.disparity_px16, s.band_mask, s.blobs, s.split_column_px, s.frame.decision,
                 std::max(s.num_disparities, 16), out_bgr);
  if (s.extras.held) {
    const int h = out_bgr.rows, w = out_bgr.cols;
    cv::rectangle(out_bgr, {0, h - 34}, {w - 1, h - 1}, cv::Scalar(0, 0, 200), cv::FILLED);
    cv::putText(out_bgr, "STOPPED BY OPERATOR (" + s.extras.hold_reason + ")", {10, h - 10},
                cv::FONT_HERSHEY_SIMPLEX, 0.7, cv::Scalar(255, 255, 255), 2, cv::LINE_AA);
  }
}

}  // namespace svnav::live
