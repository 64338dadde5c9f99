// Writes the inputs the package test runs the examples on:
//   OUT/aloe_rig.yaml   an ideal rig for the (already rectified) Aloe pair: 1282x1110 px,
//                       f = 1000 px, 40 mm baseline, so the obstacle band 0.20-0.40 m is the
//                       disparities 100-200 px, where Aloe's nearest leaves are (ground truth)
//   OUT/paper_rig.yaml  the paper's rig as an ideal rig: 640x480, f = 550 px, 63 mm baseline
//   OUT/wall_left.png, OUT/wall_right.png
//                       a plain wall as two webcams see it: flat grey 128 with independent
//                       sensor noise (sigma 2 grey levels) in each image
//   OUT/run             a closed run log: frames on a straight path with decisions, odometry,
//                       status and one event, as svnav-drive writes them
//   OUT/run_killed      a copy of it with records.svlog cut to 60 % of its length, as a kill -9
//                       or a power cut in the middle of writing leaves it
// and prints what it wrote ("wrote frames 20 odometry 40 status 5 events 1") so the test
// compares the reader's counts against the writer's instead of fixed numbers.
//   make_example_data OUT_DIR
#include <filesystem>
#include <iostream>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include <svnav/svnav.hpp>

namespace fs = std::filesystem;

namespace {

struct Written {
  int frames = 0, odometry = 0, status = 0, events = 0;
};

Written write_run(const std::string& dir) {
  svnav::Manifest manifest;
  manifest.rig = svnav::StereoRig::ideal({64, 48}, 55.0, 0.063);  // small images: a small log
  manifest.config_json = R"({"mode": "example", "fps": 10})";
  manifest.sections_json["example"] = R"({"generator": "make_example_data"})";
  svnav::RunLogWriterParams params;
  params.block_when_full = true;  // an offline writer must not drop records
  svnav::RunLogWriter writer(dir, manifest, params);
  Written w;
  const int64_t frame_ns = 100'000'000;  // 10 Hz
  for (int i = 0; i < 20; ++i) {
    const int64_t t = i * frame_ns;
    for (int k = 0; k < 2; ++k) {  // ODOMETRY at 20 Hz: 40 ticks per wheel per 50 ms
      svnav::OdometryRecord o;
      o.host_stamp_ns = t + k * frame_ns / 2;
      o.board = svnav::proto::kBoardEncoder;
      o.board_time_ms = static_cast<uint32_t>(o.host_stamp_ns / 1'000'000);
      o.left_ticks = o.right_ticks = (2 * i + k) * 40;
      w.odometry += writer.append(o);
    }
    if (i % 4 == 0) {  // STATUS: the left sonar sees a wall coming closer
      svnav::StatusRecord s;
      s.host_stamp_ns = t;
      s.board = svnav::proto::kBoardMotion;
      s.sonar_mm = {1500 - 50 * i, svnav::kSonarNoEchoMm, 2000};
      w.status += writer.append(s);
    }
    if (i == 10) {
      svnav::EventRecord e;
      e.stamp_ns = t;
      e.code = 1;
      e.name = "EXAMPLE";
      e.text = "half way";
      w.events += writer.append(e);
    }
    svnav::FrameRecord f;
    f.stamp_ns = t;
    f.sequence = i;
    f.T_world_robot = {0.02 * i, 0.0, 0.0};  // 2 cm per frame: 20 cm/s straight ahead
    f.decision_name = i < 3 ? "STOP" : "FORWARD";
    f.decision_reason = i < 3 ? "startup" : "path_clear";
    f.decision_code = i < 3 ? 5 : 0;
    f.disparity_px16.create(48, 64, CV_16S);
    f.disparity_px16.setTo(16 * (10 + i));
    f.left.create(48, 64, CV_8UC3);
    cv::randu(f.left, 0, 255);  // incompressible: frames dominate the file
    w.frames += writer.append(f);
  }
  writer.close();
  return w;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: make_example_data OUT_DIR\n";
    return 2;
  }
  try {
    const fs::path out = argv[1];
    fs::create_directories(out);
    svnav::save_stereo_rig(svnav::StereoRig::ideal({1282, 1110}, 1000.0, 0.040),
                           (out / "aloe_rig.yaml").string());
    svnav::save_stereo_rig(svnav::StereoRig::ideal({640, 480}, 550.0, 0.063),
                           (out / "paper_rig.yaml").string());
    cv::RNG rng(1);
    for (const char* name : {"wall_left.png", "wall_right.png"}) {
      cv::Mat noise(480, 640, CV_32F), wall;
      rng.fill(noise, cv::RNG::NORMAL, 128.0, 2.0);
      noise.convertTo(wall, CV_8U);
      if (!cv::imwrite((out / name).string(), wall))
        throw svnav::Error("cannot write " + std::string(name));
    }
    for (const char* name : {"run", "run_killed"}) fs::remove_all(out / name);
    const Written w = write_run((out / "run").string());
    fs::copy(out / "run", out / "run_killed");
    const fs::path records = out / "run_killed" / svnav::kRecordsFileName;
    fs::resize_file(records, fs::file_size(records) * 6 / 10);
    std::cout << "wrote frames " << w.frames << " odometry " << w.odometry << " status " << w.status
              << " events " << w.events << '\n';
  } catch (const std::exception& e) {
    std::cerr << "make_example_data: " << e.what() << '\n';
    return 1;
  }
  return 0;
}
