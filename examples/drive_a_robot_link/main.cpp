// drive_a_robot_link: drives the rover straight ahead for a few seconds over svnav::RobotLink.
//
//   drive_a_robot_link PORT PORT [SECONDS] [SPEED]
//
// PORT PORT: the serial ports of the two boards (e.g. /dev/ttyUSB0 /dev/ttyACM0), in any order:
// RobotLink learns which board is where from their HELLO. SECONDS (default 3, 0.1..600) is how
// long to drive; SPEED the base PWM 1..255 (default 120). The rover drives forward holding the
// compass heading it has when it starts; RobotLink repeats DRIVE and HEARTBEAT every 50 ms
// (the firmware stops the motors by itself 500 ms after the host goes silent). STATUS and
// ODOMETRY are printed twice a second. On the end of the run, Ctrl-C or an error, the program
// sends STOP and waits until the motion board reports it stopped.
//
// Before trying it on a robot: put the rover on blocks (wheels in the air).
#include <chrono>
#include <csignal>
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <string>
#include <thread>

#include <svnav/svnav.hpp>

namespace {

volatile std::sig_atomic_t g_interrupted = 0;  // set by SIGINT/SIGTERM, read by the loop
void on_signal(int) {
  g_interrupted = 1;
}

int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// Polls the link every 5 ms for `duration_ns` or until `done()` is true; returns done().
// Prints what the boards send: HELLOs, port changes, events; STATUS/ODOMETRY at 2 Hz.
template <class Done>
bool run_link(svnav::RobotLink& link, int64_t duration_ns, Done done, bool allow_interrupt) {
  const int64_t start = now_ns();
  int64_t next_print = start;
  while (now_ns() - start < duration_ns && !(allow_interrupt && g_interrupted)) {
    const int64_t t = now_ns();
    link.poll(t);  // opens ports, reads, sends DRIVE + HEARTBEAT when due; never blocks
    svnav::BoardMessage m;
    while (link.pop(m)) {
      if (const auto* h = std::get_if<svnav::proto::Hello>(&m.msg))
        std::cout << "HELLO from the "
                  << (h->board_id == svnav::proto::kBoardMotion ? "motion" : "encoder")
                  << " board, firmware " << int(h->fw_major) << "." << int(h->fw_minor) << '\n';
      else if (const auto* p = std::get_if<svnav::PortEvent>(&m.msg))
        std::cout << "port " << link.port_info(p->port).name << ": " << svnav::to_string(p->state)
                  << " (" << p->reason << ")\n";
      else if (const auto* e = std::get_if<svnav::proto::Event>(&m.msg))
        std::cout << "EVENT kind " << int(e->kind) << " detail " << int(e->detail) << " value "
                  << e->value << '\n';
    }
    if (t >= next_print && link.last_status() && link.last_odometry()) {
      const svnav::proto::Status& s = link.last_status()->value;
      const svnav::proto::Odometry& o = link.last_odometry()->value;
      std::cout << "STATUS state " << int(s.state) << " heading " << s.heading_cdeg / 100.0
                << " deg, pwm " << s.pwm_left << "/" << s.pwm_right << ", sonar " << s.sonar_mm[0]
                << "/" << s.sonar_mm[1] << "/" << s.sonar_mm[2] << " mm | ODOMETRY ticks "
                << o.left_ticks << "/" << o.right_ticks << '\n';
      next_print = t + 500'000'000;
    }
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return done();
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3 || argc > 5) {
    std::cerr << "usage: drive_a_robot_link PORT PORT [SECONDS] [SPEED]\n";
    return 2;
  }
  const double seconds = argc > 3 ? std::atof(argv[3]) : 3.0;
  const int speed = argc > 4 ? std::atoi(argv[4]) : 120;
  if (!(seconds >= 0.1 && seconds <= 600.0) || speed < 1 || speed > 255) {
    std::cerr << "drive_a_robot_link: SECONDS must be in 0.1..600 and SPEED in 1..255\n";
    return 2;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);

  try {
    // Ports are (re)opened by the link itself; a missing device is retried every second.
    svnav::RobotLink link({svnav::serial_port_spec(argv[1]), svnav::serial_port_spec(argv[2])});
    const auto both_up = [&] {
      return link.board_up(svnav::proto::kBoardMotion) &&
             link.board_up(svnav::proto::kBoardEncoder) && link.last_status().has_value();
    };
    if (!run_link(link, 5'000'000'000, both_up, true)) {
      if (g_interrupted) return 130;
      throw svnav::Error(
          "no HELLO from both boards within 5 s: check the ports and the firmware"
          " (docs/troubleshooting.md)");
    }

    // Forward at the current heading (the firmware's PID holds it); without a compass the
    // firmware drives open loop (kHeadingInvalid).
    svnav::DriveCommand forward;
    forward.action = svnav::proto::kActionForward;
    forward.speed = static_cast<uint8_t>(speed);
    forward.target_heading_cdeg = link.last_status()->value.heading_cdeg;
    link.set_command(forward);
    std::cout << "driving forward at PWM " << speed << " for " << seconds << " s\n";
    run_link(
        link, static_cast<int64_t>(seconds * 1e9), [] { return false; }, true);

    // STOP, repeated by the link until the motion board reports idle motors.
    link.set_command(svnav::DriveCommand{});
    const auto stopped = [&] {
      const auto& s = link.last_status();
      return s && s->value.action == svnav::proto::kActionStop && s->value.pwm_left == 0 &&
             s->value.pwm_right == 0;
    };
    if (!run_link(link, 1'000'000'000, stopped, false))
      throw svnav::Error("the motion board did not confirm STOP within 1 s");
    std::cout << (g_interrupted ? "interrupted: " : "") << "stopped\n";
  } catch (const svnav::Error& e) {  // bad port, link lost; the firmware watchdog stops motors
    std::cerr << "drive_a_robot_link: " << e.what() << '\n';
    return 1;
  } catch (const std::exception& e) {  // anything else (out of memory, OpenCV)
    std::cerr << "drive_a_robot_link: " << e.what() << '\n';
    return 1;
  }
  return g_interrupted ? 130 : 0;
}
