// firmware_loop: runs the real encoder and motion firmwares on simulated ATmega328Ps in real
// time, each behind a pseudo-terminal, and runs a host program against them, so an example
// that opens serial ports drives "a robot" without hardware.
//   firmware_loop DIR PROGRAM [--interrupt]
// creates DIR/ttyMOTION and DIR/ttyENCODER (symlinks to the ptys), runs
//   PROGRAM DIR/ttyMOTION DIR/ttyENCODER 1.5 150
// (drive forward 1.5 s at PWM 150), feeds the encoder inputs from the motor outputs (300 pulses/s
// at full PWM), and exits 0 when PROGRAM exited 0, both motors ran forward while it drove, the
// encoder board counted, and the motors are off at the end. With --interrupt PROGRAM is asked
// to drive 30 s and gets SIGINT after 0.5 s of driving: it must stop the motors and exit 130.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>

#include <svnav/error.hpp>

#include "avrsim.hpp"

namespace avrsim = svnav::avrsim;
using avrsim::Side;

int main(int argc, char** argv) {
  const bool interrupt = argc == 4 && std::string(argv[3]) == "--interrupt";
  if (argc != 3 && !interrupt) {
    std::fprintf(stderr, "usage: firmware_loop DIR PROGRAM [--interrupt]\n");
    return 2;
  }
  try {
    const std::string dir = argv[1];
    std::filesystem::create_directories(dir);
    avrsim::EncoderBoardSim enc(avrsim::firmware_dir() + "/encoder_board.elf");
    avrsim::MotionBoardSim mot(avrsim::firmware_dir() + "/motion_board.elf");
    avrsim::PtyBridge pty_mot(dir + "/ttyMOTION"), pty_enc(dir + "/ttyENCODER");
    mot.mcu().attach_uart(&pty_mot);
    enc.mcu().attach_uart(&pty_enc);
    mot.set_heading_deg(90.0);
    for (int i = 0; i < 3; ++i) mot.set_sonar_range_mm(i, -1.0);  // open space: no echo

    std::fflush(nullptr);
    const pid_t child = fork();
    if (child == 0) {
      execl(argv[2], argv[2], pty_mot.path().c_str(), pty_enc.path().c_str(),
            interrupt ? "30" : "1.5", "150", static_cast<char*>(nullptr));
      std::perror("exec");
      _exit(127);
    }
    if (child < 0) throw svnav::Error("fork failed");

    // Real-time lockstep: simulated time follows the steady clock in 1 ms steps.
    const auto start = std::chrono::steady_clock::now();
    const auto elapsed_ns = [&] {
      return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() -
                                                                  start)
          .count();
    };
    int status = 0, max_pwm[2] = {0, 0};
    int applied_pwm[2] = {0, 0};  // set_wheel_rate restarts the pulse train: call it on change only
    bool exited = false;
    int64_t exit_ns = 0, driving_since_ns = -1;
    bool interrupted = false;
    while (!exited || elapsed_ns() < exit_ns + 200'000'000) {  // 200 ms more after the exit
      const int64_t t = elapsed_ns();
      enc.run_until(t);
      mot.run_until(t);
      for (const Side side : {Side::kLeft, Side::kRight}) {
        const int pwm = mot.motor(side).signed_pwm();
        max_pwm[int(side)] = std::max(max_pwm[int(side)], pwm);
        if (pwm != applied_pwm[int(side)]) {
          enc.set_wheel_rate(side, 300.0 * pwm / 255.0);
          applied_pwm[int(side)] = pwm;
        }
      }
      const bool driving = mot.motor(Side::kLeft).signed_pwm() > 0;
      if (driving && driving_since_ns < 0) driving_since_ns = t;
      if (interrupt && !interrupted && driving && t - driving_since_ns > 500'000'000) {
        kill(child, SIGINT);
        interrupted = true;
      }
      if (!exited && waitpid(child, &status, WNOHANG) == child) {
        exited = true;
        exit_ns = t;
      }
      if (!exited && t > 30'000'000'000) {
        kill(child, SIGKILL);
        throw svnav::Error("the program did not finish within 30 s");
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    const int final_left = mot.motor(Side::kLeft).signed_pwm();
    const int final_right = mot.motor(Side::kRight).signed_pwm();
    const int64_t pulses = enc.pulses_emitted(Side::kLeft);
    std::printf("program exit %d; max PWM left %d right %d; encoder pulses %lld; final PWM %d/%d\n",
                WIFEXITED(status) ? WEXITSTATUS(status) : -1, max_pwm[0], max_pwm[1],
                static_cast<long long>(pulses), final_left, final_right);
    const int expected_exit = interrupt ? 130 : 0;
    // 150/255 of 300 pulses/s is 176 pulses/s: 1.5 s of driving gives ~260, 0.5 s ~90.
    const int64_t min_pulses = interrupt ? 60 : 200;
    const bool ok = WIFEXITED(status) && WEXITSTATUS(status) == expected_exit && max_pwm[0] > 0 &&
                    max_pwm[1] > 0 && pulses >= min_pulses && final_left == 0 && final_right == 0;
    return ok ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "firmware_loop: %s\n", e.what());
    return 1;
  }
}
