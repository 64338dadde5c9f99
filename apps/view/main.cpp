// svnav-view RUN_DIR: the live view's page (include/svnav/live_view.hpp) over a recorded run, with
// a time slider. Reads the run log once (RunLogReader), re-segments each logged disparity map
// with the run's rig and segmenter settings (for the band and the blob boxes) and keeps its
// decision view as JPEG in memory; the server then serves the frame the slider selects.
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include <atomic>
#include <chrono>
#include <csignal>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "app.hpp"
#include "svnav/drive.hpp"
#include "svnav/error.hpp"
#include "svnav/live_view.hpp"
#include "svnav/runlog.hpp"

namespace {

using namespace svnav;
using json = nlohmann::json;

std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) {
  g_stop.store(true);
}

struct Options {
  std::string run_dir;
  std::string serve = "0";
  int every = 0;  ///< 0: as needed to stay within max_frames
  int max_frames = 3000;
  int jpeg_quality = 75;
  double serve_for_s = 0.0;
};

/// The decision's reason, continuation and vision verdict from the logged text (describe():
/// "ACTION reason [cont] (vision VISION: ...").
void parse_description(const std::string& text, Decision& d) {
  std::istringstream in(text);
  std::string action, reason, next;
  in >> action >> reason >> next;
  for (int i = 0; i < 64; ++i) {
    if (reason == to_string(static_cast<Reason>(i))) d.reason = static_cast<Reason>(i);
  }
  d.continuing = next == "cont";
  const auto v = text.find("(vision ");
  if (v == std::string::npos) return;
  const std::string vision = text.substr(v + 8, text.find(':', v) - v - 8);
  for (int i = 0; i < 4; ++i) {
    if (vision == to_string(static_cast<VisionAction>(i)))
      d.vision.action = static_cast<VisionAction>(i);
  }
}

SegmenterParams segmenter_from_config(const std::string& config_json) {
  SegmenterParams p = drive_segmenter_params();
  const json c = json::parse(config_json, nullptr, false);
  if (c.is_discarded() || !c.contains("segmenter")) return p;
  const json& s = c["segmenter"];
  p.min_depth_m = s.value("min_depth_m", p.min_depth_m);
  p.max_depth_m = s.value("max_depth_m", p.max_depth_m);
  p.dilation_size_px = s.value("dilation_size_px", p.dilation_size_px);
  p.min_area_px = s.value("min_area_px", p.min_area_px);
  p.split_column_px = s.value("split_column_px", p.split_column_px);
  return p;
}

int num_disparities_from_config(const std::string& config_json) {
  const json c = json::parse(config_json, nullptr, false);
  if (c.is_discarded() || !c.contains("matcher")) return 176;
  const json& m = c["matcher"];
  return m.value("min_disparity", 0) + m.value("num_disparities", 176);
}

/// One recorded frame as the slider shows it.
struct Frame {
  live::LiveSnapshot snapshot;  ///< status fields (no images: those are in `jpeg`)
  std::vector<uchar> jpeg;      ///< the decision view
};

int view(const Options& o) {
  require(o.every >= 0, "--every must be >= 0");
  require(o.max_frames >= 1, "--max-frames must be >= 1");
  RunLogReader reader(o.run_dir);
  const Manifest& manifest = reader.manifest();
  std::unique_ptr<Segmenter> segmenter;
  if (manifest.rig) {
    try {
      segmenter =
          std::make_unique<Segmenter>(*manifest.rig, segmenter_from_config(manifest.config_json));
    } catch (const Error& e) {
      std::cerr << "svnav-view: no blobs (the run's segmenter settings do not fit its rig: "
                << e.what() << ")" << std::endl;
    }
  }
  const int num_disparities = num_disparities_from_config(manifest.config_json);

  // Frames with images; `every` thins a long run to at most max_frames of them.
  std::vector<Frame> frames;
  std::vector<cv::Point2d> trajectory;
  std::map<int64_t, std::size_t> by_sequence;
  RunLogRecord record;
  int64_t image_frames = 0, first_stamp = -1;
  double distance_m = 0.0;
  cv::Mat view_bgr;
  live::LiveSnapshot work;
  const int every = o.every > 0 ? o.every : 1;
  while (reader.next(record)) {
    if (const auto* f = std::get_if<FrameRecord>(&record)) {
      const cv::Point2d p(f->T_world_robot.x_m, f->T_world_robot.y_m);
      if (!trajectory.empty()) distance_m += cv::norm(p - trajectory.back());
      trajectory.push_back(p);
      if (first_stamp < 0) first_stamp = f->stamp_ns;
      if (f->disparity_px16.empty() || image_frames++ % every != 0) continue;
      if (static_cast<int>(frames.size()) >= o.max_frames) continue;
      Frame fr;
      live::LiveSnapshot& s = fr.snapshot;
      s.frame.stamp_ns = f->stamp_ns;
      s.frame.sequence = f->sequence;
      s.frame.T_world_robot = f->T_world_robot;
      s.frame.decision.action = f->decision_code >= 0 && f->decision_code <= 5
                                    ? static_cast<Action>(f->decision_code)
                                    : Action::Stop;
      parse_description(f->decision_reason, s.frame.decision);
      for (int i = 0; i < 3; ++i) {
        s.frame.sensors.sonar_mm[i] =
            f->sonar_mm[i] == kSonarNoEchoMm ? kSonarNoEcho : f->sonar_mm[i];
      }
      s.frame.sensors.cliff_left = (f->cliff_flags & 1u) != 0;
      s.frame.sensors.cliff_right = (f->cliff_flags & 2u) != 0;
      s.t_s = (f->stamp_ns - first_stamp) * 1e-9;
      s.odometry_distance_m = distance_m;
      s.counters.frames = static_cast<int64_t>(trajectory.size());
      std::snprintf(s.link.data(), s.link.size(), "recorded");
      // The decision view: the logged disparity with the band and blobs segmented again.
      work.frame = s.frame;
      work.disparity_px16 = f->disparity_px16;
      work.num_disparities = num_disparities;
      if (segmenter) {
        work.blobs = segmenter->segment(f->disparity_px16);
        work.band_mask = segmenter->band_mask();
        work.split_column_px = segmenter->split_column_px();
        work.frame.decision.view = segmenter->coverage();
      } else {
        work.split_column_px = f->disparity_px16.cols / 2.0;
      }
      s.frame.decision.view = work.frame.decision.view;
      live::render_view(work, view_bgr);
      cv::imencode(".jpg", view_bgr, fr.jpeg, {cv::IMWRITE_JPEG_QUALITY, o.jpeg_quality});
      by_sequence[f->sequence] = frames.size();
      frames.push_back(std::move(fr));
    } else if (const auto* e = std::get_if<EventRecord>(&record)) {
      if (e->code != kEventCodeSimTruth) continue;  // simulated ground truth of a frame
      const json t = json::parse(e->text, nullptr, false);
      if (t.is_discarded() || !t.contains("sequence")) continue;
      const auto it = by_sequence.find(t["sequence"].get<int64_t>());
      if (it == by_sequence.end()) continue;
      live::LiveExtras& x = frames[it->second].snapshot.extras;
      x.collisions = t.value("collisions", 0);
      x.falls = t.value("falls", 0);
      x.sim_distance_m = -1.0;
      if (t.contains("T_world_robot") && t["T_world_robot"].size() == 3) {
        x.true_pose = Pose2D{t["T_world_robot"][0], t["T_world_robot"][1], t["T_world_robot"][2]};
      }
    }
  }
  require(!frames.empty(), "svnav-view: " + o.run_dir +
                               " has no frame with a disparity image (was it logged with "
                               "--log-images-every?)");
  if (image_frames > static_cast<int64_t>(frames.size()) * every) {
    std::cerr << "svnav-view: kept the first " << frames.size() << " of " << image_frames
              << " frames with images (--max-frames, --every)" << std::endl;
  }

  live::LiveRecording recording;
  recording.frames = static_cast<int64_t>(frames.size());
  recording.trajectory_m = trajectory;
  recording.load = [&frames](int64_t index, live::LiveSnapshot& out, std::vector<uchar>& jpeg) {
    out = frames[static_cast<std::size_t>(index)].snapshot;
    jpeg = frames[static_cast<std::size_t>(index)].jpeg;
  };
  live::LiveServerParams params;
  params.address = live::parse_serve_address(o.serve);
  params.priority = live::ServerPriority::Normal;  // no drive loop to yield to
  live::LiveServer server(params, std::move(recording));
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::cerr << "svnav-view: " << frames.size() << " frames of " << o.run_dir << " at "
            << server.url() << " (Ctrl-C to stop)" << std::endl;
  const auto t0 = std::chrono::steady_clock::now();
  while (!g_stop.load()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    if (o.serve_for_s > 0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() >=
            o.serve_for_s) {
      break;
    }
  }
  server.stop();
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App cli{
      "Show a recorded run (svnav-drive --log) in the browser: the live view's page with "
      "a time slider over the decision view, the map and the status (docs/live_view.md).",
      "svnav-view"};
  Options o;
  cli.add_option("RUN_DIR", o.run_dir, "Run directory written by svnav-drive --log")->required();
  cli.add_option("--serve", o.serve,
                 "[ADDR:]PORT to serve on; 127.0.0.1 unless ADDR is given; 0 = a free port "
                 "(printed)")
      ->capture_default_str();
  cli.add_option("--every", o.every, "Keep every N-th frame with images (0 = every frame)")
      ->capture_default_str();
  cli.add_option("--max-frames", o.max_frames, "Frames kept in memory at most")
      ->capture_default_str();
  cli.add_option("--jpeg-quality", o.jpeg_quality, "JPEG quality of the decision views, 10..100")
      ->check(CLI::Range(10, 100))
      ->capture_default_str();
  cli.add_option("--serve-for", o.serve_for_s, "Stop serving after this long, s (0 = until Ctrl-C)")
      ->capture_default_str();
  return svnav::app::run(cli, argc, argv, [&] { return view(o); });
}
