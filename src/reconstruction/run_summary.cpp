#include "run_summary.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <variant>

namespace svnav::detail {
namespace {

// {"sequence": N, "T_world_robot": [x, y, theta], ...}; nullopt when malformed.
std::optional<std::pair<int64_t, Pose2D>> parse_truth(const std::string& text) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j.contains("sequence") ||
      !j.contains("T_world_robot")) {
    return std::nullopt;
  }
  const nlohmann::json& p = j["T_world_robot"];
  if (!j["sequence"].is_number_integer() || !p.is_array() || p.size() != 3) return std::nullopt;
  for (const auto& v : p) {
    if (!v.is_number()) return std::nullopt;
  }
  return std::make_pair(j["sequence"].get<int64_t>(),
                        Pose2D{p[0].get<double>(), p[1].get<double>(), p[2].get<double>()});
}

}  // namespace

RunSummary read_run_summary(const std::filesystem::path& run_dir) {
  RunLogReadOptions options;
  options.decode_images = false;
  RunLogReader reader(run_dir.string(), options);
  RunSummary out;
  out.manifest = reader.manifest();
  out.simulated = out.manifest.sections_json.count("sim") > 0;
  std::map<int64_t, std::size_t> index_of_sequence;
  RunLogRecord record;
  while (reader.next(record)) {
    if (const auto* f = std::get_if<FrameRecord>(&record)) {
      FrameSummary s;
      s.sequence = f->sequence;
      s.stamp_ns = f->stamp_ns;
      s.T_world_robot = f->T_world_robot;
      s.sonar_mm = f->sonar_mm;
      index_of_sequence[f->sequence] = out.frames.size();
      out.frames.push_back(s);
    } else if (const auto* st = std::get_if<StatusRecord>(&record)) {
      out.status.push_back({st->host_stamp_ns, st->sonar_mm});
    } else if (const auto* e = std::get_if<EventRecord>(&record)) {
      if (e->code != kSimTruthEventCode || e->name != kSimTruthEventName) continue;
      if (const auto truth = parse_truth(e->text)) {
        const auto it = index_of_sequence.find(truth->first);
        if (it != index_of_sequence.end())
          out.frames[it->second].T_world_robot_true = truth->second;
      }
    }
  }
  out.stats = reader.stats();
  return out;
}

std::optional<Pose2D> pose_at(const std::vector<FrameSummary>& frames,
                              const std::vector<Pose2D>& poses, int64_t stamp_ns,
                              int64_t max_gap_ns) {
  if (frames.empty()) return std::nullopt;
  const auto after =
      std::upper_bound(frames.begin(), frames.end(), stamp_ns,
                       [](int64_t t, const FrameSummary& f) { return t < f.stamp_ns; });
  if (after == frames.begin()) {
    if (frames.front().stamp_ns - stamp_ns > max_gap_ns) return std::nullopt;
    return poses.front();
  }
  if (after == frames.end()) {
    if (stamp_ns - frames.back().stamp_ns > max_gap_ns) return std::nullopt;
    return poses.back();
  }
  const std::size_t i = static_cast<std::size_t>(after - frames.begin()) - 1;
  const int64_t span = frames[i + 1].stamp_ns - frames[i].stamp_ns;
  if (span > 2 * max_gap_ns) return std::nullopt;  // a gap in the log: no pose to trust
  const double a = span > 0 ? static_cast<double>(stamp_ns - frames[i].stamp_ns) / span : 0.0;
  const Pose2D& p = poses[i];
  const Pose2D& q = poses[i + 1];
  return Pose2D{p.x_m + a * (q.x_m - p.x_m), p.y_m + a * (q.y_m - p.y_m),
                wrap_angle(p.theta_rad + a * wrap_angle(q.theta_rad - p.theta_rad))};
}

}  // namespace svnav::detail
