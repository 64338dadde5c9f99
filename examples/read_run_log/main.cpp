// read_run_log: summarises a run directory written by svnav-drive --log (or any RunLogWriter):
// the manifest, every frame and telemetry record, and whether the log ended cleanly.
//
//   read_run_log RUN_DIR [--frames]
//
// --frames prints one line per frame record (time, pose, decision). Images are not decoded
// (RunLogReadOptions::decode_images = false), so this is a fast pass even over long runs.
// A log cut short by a crash or kill -9 is not an error: every complete record is read and
// the damaged tail is reported.
#include <cmath>
#include <cstdint>
#include <iostream>
#include <map>
#include <string>

#include <svnav/svnav.hpp>

int main(int argc, char** argv) {
  const bool print_frames = argc == 3 && std::string(argv[2]) == "--frames";
  if (argc != 2 && !print_frames) {
    std::cerr << "usage: read_run_log RUN_DIR [--frames]\n";
    return 2;
  }
  try {
    svnav::RunLogReadOptions options;
    options.decode_images = false;                 // poses, decisions and telemetry only
    svnav::RunLogReader reader(argv[1], options);  // throws if it is not a run directory

    const svnav::Manifest& m = reader.manifest();
    std::cout << "run " << reader.directory() << "\n  format " << m.format_version
              << ", written by svnav " << m.software_version << ", started " << m.start_time_utc
              << '\n';
    if (m.rig)
      std::cout << "  rig " << m.rig->image_size.width << "x" << m.rig->image_size.height
                << ", focal " << m.rig->focal_px() << " px, baseline " << m.rig->baseline_m * 1000
                << " mm, rectify " << (m.rig->rectify ? "yes" : "no") << '\n';
    else
      std::cout << "  no rig (run without cameras)\n";
    for (const auto& [name, json] : m.sections_json)
      std::cout << "  section '" << name << "' (" << json.size() << " bytes of JSON)\n";

    // One pass over the records. The reader reuses `record`'s buffers between calls.
    svnav::RunLogRecord record;
    std::map<std::string, int> decisions;  // decision name -> frames
    int64_t first_ns = -1, last_ns = -1;
    double path_m = 0.0;
    svnav::Pose2D previous;
    bool first_odometry = true;
    int32_t left_ticks0 = 0, right_ticks0 = 0, left_ticks = 0, right_ticks = 0;
    int32_t nearest_sonar_mm = 0;  // over all STATUS records; 0 = never an echo
    while (reader.next(record)) {
      if (const auto* f = std::get_if<svnav::FrameRecord>(&record)) {
        if (first_ns < 0)
          first_ns = f->stamp_ns;
        else
          path_m +=
              std::hypot(f->T_world_robot.x_m - previous.x_m, f->T_world_robot.y_m - previous.y_m);
        last_ns = f->stamp_ns;
        previous = f->T_world_robot;
        ++decisions[f->decision_name];
        if (print_frames)
          std::cout << "  frame " << f->sequence << " t " << f->stamp_ns * 1e-9 << " s  x "
                    << f->T_world_robot.x_m << " y " << f->T_world_robot.y_m << " theta "
                    << f->T_world_robot.theta_rad << "  " << f->decision_name << ": "
                    << f->decision_reason << '\n';
      } else if (const auto* o = std::get_if<svnav::OdometryRecord>(&record)) {
        if (first_odometry) {  // ticks are cumulative since the board's reset
          left_ticks0 = o->left_ticks;
          right_ticks0 = o->right_ticks;
          first_odometry = false;
        }
        left_ticks = o->left_ticks;
        right_ticks = o->right_ticks;
      } else if (const auto* s = std::get_if<svnav::StatusRecord>(&record)) {
        for (const int32_t mm : s->sonar_mm)
          if (mm != svnav::kSonarNoEchoMm && (nearest_sonar_mm == 0 || mm < nearest_sonar_mm))
            nearest_sonar_mm = mm;
      } else if (const auto* e = std::get_if<svnav::EventRecord>(&record)) {
        std::cout << "  event " << e->code << " " << e->name << " at " << e->stamp_ns * 1e-9
                  << " s: " << e->text << '\n';
      }
    }

    const svnav::RunLogReadStats& st = reader.stats();
    std::cout << "frames " << st.frames;
    if (st.frames > 0)
      std::cout << " over " << (last_ns - first_ns) * 1e-9 << " s, path " << path_m << " m";
    std::cout << "\ndecisions";
    for (const auto& [name, count] : decisions) std::cout << ' ' << name << ' ' << count;
    std::cout << "\nodometry " << st.odometry << " records, ticks left " << left_ticks - left_ticks0
              << " right " << right_ticks - right_ticks0 << "\nstatus " << st.status
              << " records, nearest sonar echo " << nearest_sonar_mm << " mm\nevents " << st.events
              << ", unknown records skipped " << st.unknown_skipped << '\n';
    for (const svnav::LogDamage& d : st.corrupt)
      std::cout << "corrupt: " << d.bytes << " bytes at offset " << d.offset << " skipped ("
                << d.reason << ")\n";
    if (st.closed_cleanly)
      std::cout << "closed cleanly; writer dropped " << st.writer_frames_dropped << " frames and "
                << st.writer_records_dropped << " records\n";
    else if (st.tail)
      std::cout << "truncated tail: " << st.tail->bytes << " bytes at offset " << st.tail->offset
                << " (" << st.tail->reason << "); every record before it was read\n";
    else
      std::cout << "not closed (no end marker): the writer stopped between two records\n";
  } catch (const svnav::Error& e) {  // not a run directory, garbled manifest, I/O error
    std::cerr << "read_run_log: " << e.what() << '\n';
    return 1;
  } catch (const std::exception& e) {  // anything else (out of memory, OpenCV)
    std::cerr << "read_run_log: " << e.what() << '\n';
    return 1;
  }
  return 0;
}
