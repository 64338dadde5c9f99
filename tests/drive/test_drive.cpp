// Protocol mapping, parameter checks, Perception on rendered frames, DriveSession with the
// simulated boards and its run log.
#include <catch2/catch.hpp>
#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <variant>

#include "drive_test_util.hpp"
#include "svnav/drive.hpp"
#include "svnav/error.hpp"
#include "svnav/sim/closed_loop.hpp"
#include "svnav/sim/sim.hpp"
#include "svnav/triangulation.hpp"

using namespace svnav;

namespace {

Decision decision(Action a, double target_rad) {
  Decision d;
  d.action = a;
  d.target_heading_rad = target_rad;
  return d;
}

std::string temp_dir(const std::string& name) {
  const std::string d = std::string(SVNAV_BINARY_DIR) + "/tests/drive/tmp_" + name;
  std::filesystem::remove_all(d);
  return d;
}

}  // namespace

TEST_CASE("drive commands: actions, speeds and compass headings", "[drive]") {
  DriveCommandParams p;
  p.forward_pwm = 240;
  p.turn_pwm = 150;
  const double north = kPi / 2;  // world y is north: theta 0 (east) is compass 90 deg
  DriveCommand c = to_drive_command(decision(Action::Forward, 0.0), north, p);
  CHECK(c.action == proto::kActionForward);
  CHECK(c.speed == 240);
  CHECK(c.target_heading_cdeg == 9000);
  Decision creep = decision(Action::Forward, 0.0);
  creep.reduced_speed = true;  // vision cannot see a half: forward on the sonars, slowly
  p.reduced_forward_pwm = 120;
  CHECK(to_drive_command(creep, north, p).speed == 120);
  CHECK(to_drive_command(creep, north, p).action == proto::kActionForward);
  c = to_drive_command(decision(Action::TurnLeft, kPi / 2), north, p);  // facing north
  CHECK(c.action == proto::kActionTurnLeft);
  CHECK(c.speed == 150);
  CHECK(c.target_heading_cdeg == 0);
  c = to_drive_command(decision(Action::TurnRight, -kPi / 2), north, p);  // south
  CHECK(c.action == proto::kActionTurnRight);
  CHECK(c.target_heading_cdeg == 18000);
  c = to_drive_command(decision(Action::Turn90Left, deg_to_rad(100.0)), north, p);
  CHECK(c.action == proto::kActionTurnLeft);
  CHECK(c.target_heading_cdeg == 35000);  // 10 deg west of north
  p.firmware_turn90 = true;
  c = to_drive_command(decision(Action::Turn90Right, 0.3), north, p);
  CHECK(c.action == proto::kActionTurn90Right);
  CHECK(c.target_heading_cdeg == proto::kHeadingInvalid);
  c = to_drive_command(decision(Action::Stop, 1.0), north, p);
  CHECK(c.action == proto::kActionStop);
  CHECK(c.speed == 0);
  CHECK(c.target_heading_cdeg == proto::kHeadingInvalid);
  // Rounding near a full turn stays inside 0..35999.
  c = to_drive_command(decision(Action::Forward, north + deg_to_rad(0.001)), north, p);
  CHECK(c.target_heading_cdeg < proto::kFullTurnCdeg);
}

TEST_CASE("drive sensors: STATUS to the policy's snapshot", "[drive]") {
  proto::Status s{};
  s.sonar_mm[0] = 250;
  s.sonar_mm[1] = proto::kRangeNoEcho;
  s.sonar_mm[2] = proto::kRangeNone;
  s.cliff = proto::kCliffRight;
  s.flags = proto::kFlagEStop;
  SensorSnapshot snap;
  apply_status(s, snap);
  CHECK(snap.sonar_mm[kSonarLeft] == 250);
  CHECK(snap.sonar_mm[kSonarCentre] == kSonarNoEcho);
  CHECK(snap.sonar_mm[kSonarRight] == kSonarNoEcho);
  CHECK_FALSE(snap.cliff_left);
  CHECK(snap.cliff_right);
  CHECK(snap.estop_active);
  CHECK(sonar_mm_for_log(kSonarNoEcho) == kSonarNoEchoMm);
  CHECK(sonar_mm_for_log(1234) == 1234);
  proto::Event e{};
  e.kind = proto::kEventEStopSonar;
  CHECK(is_estop_event(e));
  e.kind = proto::kEventTurnDone;
  CHECK_FALSE(is_estop_event(e));
}

TEST_CASE("drive parameters: bad values name the field", "[drive]") {
  const StereoRig rig = StereoRig::ideal({640, 480}, 550.0, 0.063);
  PerceptionParams p;
  p.matcher.num_disparities = 64;  // 0..63 px cannot hold the 86.6..173.3 px band
  CHECK_THROWS_WITH(Perception(rig, p), Catch::Contains("PerceptionParams.matcher"));
  p = PerceptionParams{};
  p.matcher.min_disparity = 100;
  CHECK_THROWS_WITH(Perception(rig, p), Catch::Contains("cover the segmenter's band"));
  p = PerceptionParams{};
  p.segmenter.dilation_size_px = 4;
  CHECK_THROWS_WITH(p.validate(), Catch::Contains("SegmenterParams.dilation_size_px"));
  DriveCommandParams c;
  c.forward_pwm = 300;
  CHECK_THROWS_WITH(c.validate(), Catch::Contains("DriveCommandParams.forward_pwm"));
  c = DriveCommandParams{};
  c.turn_pwm = -1;
  CHECK_THROWS_WITH(c.validate(), Catch::Contains("DriveCommandParams.turn_pwm"));
  c = DriveCommandParams{};
  c.reduced_forward_pwm = 256;
  CHECK_THROWS_WITH(c.validate(), Catch::Contains("DriveCommandParams.reduced_forward_pwm"));
  DriveSessionParams s;
  s.log_images_every = 0;
  CHECK_THROWS_WITH(s.validate(), Catch::Contains("DriveSessionParams.log_images_every"));
  DriveLoopParams l;
  l.poll_period_ns = 20'000'000;
  CHECK_THROWS_WITH(l.validate(), Catch::Contains("DriveLoopParams.poll_period_ns"));
  l = DriveLoopParams{};
  l.frame_period_ns = 0;
  CHECK_THROWS_WITH(l.validate(), Catch::Contains("DriveLoopParams.frame_period_ns"));
  // Images of another size than the rig's.
  Perception perception(rig);
  StereoFrame small;
  small.left = cv::Mat(240, 320, CV_8UC1, cv::Scalar(0));
  small.right = small.left.clone();
  CHECK_THROWS_AS(perception.perceive(small), Error);
}

TEST_CASE("perception: a box on the left of a rendered frame makes the robot turn right",
          "[drive]") {
  const std::string world = R"(
name: box_left
room: {polygon_m: [[0, 0], [6, 0], [6, 6], [0, 6]]}
boxes:
  - {center_m: [2.70, 3.10], size_m: [0.1, 0.1, 0.3]}
start: {x_m: 2.2, y_m: 3.0, yaw_deg: 0}
)";
  sim::Simulator sim(sim::parse_world(world, "box_left"));
  sim::StereoRender r;
  sim.render(r);
  StereoFrame f;
  f.left = r.left_bgr;
  f.right = r.right_bgr;
  Perception perception(sim.rig());
  SensorSnapshot s;
  const Decision d = perception.process(f, s);
  REQUIRE(!perception.blobs().empty());
  CHECK(perception.blobs()[0].side == ImageSide::Left);
  CHECK(perception.blobs()[0].median_depth_m == Approx(0.35).margin(0.02));
  CHECK(d.vision.action == VisionAction::TurnRight);
  const StageTimings& t = perception.timings();
  CHECK(t.match_ms > 0.0);
  CHECK(t.total_ms >= t.match_ms + t.segment_ms);
  CHECK(perception.disparity_px16().type() == CV_16SC1);
  // The annotated view: the disparity's size, the blob's box drawn in green.
  cv::Mat view;
  const Blob& b = perception.blobs()[0];
  annotate_frame(perception.disparity_px16(), perception.segmenter().band_mask(),
                 perception.blobs(), perception.segmenter().split_column_px(), d, 176, view);
  REQUIRE(view.size() == perception.disparity_px16().size());
  REQUIRE(view.type() == CV_8UC3);
  CHECK(view.at<cv::Vec3b>(b.bbox_px.y + b.bbox_px.height / 2, b.bbox_px.x) ==
        cv::Vec3b(0, 255, 0));

  // The serial colour lookup gives cv::applyColorMap's JET colours on every valid pixel away
  // from the band and the drawings (the rows below the banner, outside every blob's box).
  cv::Mat grey, jet;
  perception.disparity_px16().convertTo(grey, CV_8U, 255.0 / (kDisparityScale * 176));
  cv::applyColorMap(grey, jet, cv::COLORMAP_JET);
  const cv::Mat& disp = perception.disparity_px16();
  const cv::Mat& band = perception.segmenter().band_mask();
  int compared = 0, differ = 0;
  for (int y = 40; y < disp.rows; y += 7) {
    for (int x = 0; x < disp.cols; x += 5) {
      if (disp.at<int16_t>(y, x) == kInvalidDisparity16 || band.at<uint8_t>(y, x)) continue;
      bool in_box = std::abs(x - static_cast<int>(perception.segmenter().split_column_px())) <= 1;
      for (const Blob& bl : perception.blobs()) {
        const cv::Rect grown(bl.bbox_px.x - 20, bl.bbox_px.y - 45, bl.bbox_px.width + 140,
                             bl.bbox_px.height + 90);
        in_box = in_box || grown.contains({x, y});
      }
      if (in_box || d.left_unknown || d.right_unknown) continue;
      ++compared;
      if (view.at<cv::Vec3b>(y, x) != jet.at<cv::Vec3b>(y, x)) ++differ;
    }
  }
  CHECK(compared > 1000);
  CHECK(differ == 0);
}

TEST_CASE("drive session: simulated boards come up, odometry follows the rover, log is readable",
          "[drive]") {
  const std::string dir = temp_dir("session_log");
  DriveStats stats;
  {
    Manifest m;
    RunLogWriterParams lp;
    lp.block_when_full = true;  // simulated time: wait for the encoder rather than drop frames
    RunLogWriter log(dir, m, lp);
    test::SimRobot robot("corridor", test::simulated_boards(), &log);
    REQUIRE(robot.drive(8.0) == LoopEnd::Duration);
    stats = robot.session.stats();
    CHECK(robot.sim.distance_travelled_m() > 0.5);  // it drove off
    CHECK(robot.session.odometry().distance_m() ==
          Approx(robot.sim.distance_travelled_m()).epsilon(0.05));
    CHECK(link_state(&robot.link) == "up");
    CHECK(link_errors(robot.link) == 0);
    CHECK(robot.link.command().action == proto::kActionStop);  // the loop's shutdown
    log.close();
  }
  // Frames start once both boards are up (under a second), then 10 per second.
  CHECK(stats.frames >= 70);
  CHECK(stats.frames <= 80);
  CHECK(stats.status_messages >= 8 * 20 - 5);
  CHECK(stats.odometry_messages >= 8 * 50 - 5);
  CHECK(stats.decisions[static_cast<int>(Action::Forward)] > 0);
  CHECK(stats.latency_ms.size() == static_cast<std::size_t>(stats.frames));

  RunLogReader reader(dir);
  RunLogRecord rec;
  int frames = 0, odometry = 0, status = 0, events = 0;
  bool images = false;
  while (reader.next(rec)) {
    if (const auto* f = std::get_if<FrameRecord>(&rec)) {
      ++frames;
      images = images || (f->disparity_px16.type() == CV_16SC1 && f->left.type() == CV_8UC3);
      CHECK(f->pose_covariance.has_value());
    }
    odometry += std::holds_alternative<OdometryRecord>(rec);
    status += std::holds_alternative<StatusRecord>(rec);
    events += std::holds_alternative<EventRecord>(rec);
  }
  CHECK(reader.stats().closed_cleanly);
  CHECK(frames == stats.frames);
  CHECK(stats.log_frames_dropped == 0);
  CHECK(images);
  CHECK(odometry >= 8 * 50 - 5);
  CHECK(status >= 8 * 20 - 5);
  CHECK(events >= 4);  // session start/stop, two HELLOs, port events
}

TEST_CASE("paced clock: simulated time keeps wall-clock pace, a late loop restarts the pace",
          "[drive][paced]") {
  int64_t sim_ns = 0;
  auto inner =
      std::make_unique<SimulatedDriveClock>([&] { return sim_ns; }, [&](int64_t t) { sim_ns = t; });
  PacedDriveClock clock(std::move(inner), 2.0);
  CHECK(clock.simulated());
  const auto wall = [] { return std::chrono::steady_clock::now(); };
  const auto ms_since = [&](auto t0) {
    return std::chrono::duration<double, std::milli>(wall() - t0).count();
  };
  const auto t0 = wall();
  for (int i = 1; i <= 20; ++i) clock.wait_until(i * 10'000'000);  // 200 ms simulated
  CHECK(clock.now_ns() == 200'000'000);
  CHECK(ms_since(t0) >= 99.0);  // at rate 2: at least 100 ms of wall time
  CHECK(clock.waits() == 20);
  // A loop 150 ms late (beyond kMaxCatchUpNs) does not get to run flat out afterwards: the next
  // 100 simulated ms take their 50 ms of wall time again.
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  clock.wait_until(210'000'000);
  CHECK(clock.max_lag_ns() >= 100'000'000);
  CHECK(clock.late_waits() >= 1);
  const auto t1 = wall();
  clock.wait_until(310'000'000);
  CHECK(ms_since(t1) >= 49.0);

  CHECK_THROWS_AS(PacedDriveClock(nullptr), Error);
  CHECK_THROWS_AS(PacedDriveClock(std::make_unique<SteadyDriveClock>()), Error);
  CHECK_THROWS_AS(
      PacedDriveClock(
          std::make_unique<SimulatedDriveClock>([] { return int64_t{0}; }, [](int64_t) {}), 0.0),
      Error);
}

TEST_CASE("drive session: without a link it decides from vision alone", "[drive]") {
  sim::Simulator sim(sim::resolve_world("office"));
  sim::SimStereoSourceParams cp;
  cp.max_frames = 6;
  sim::SimStereoSource camera(sim, cp);
  DriveSession session(sim.rig(), nullptr, nullptr);
  SteadyDriveClock clock;
  DriveLoopParams lp;
  lp.duration_ns = 0;  // until the source ends
  DriveLoop loop(session, camera, clock, nullptr, lp);
  CHECK(loop.run(nullptr) == LoopEnd::SourceEnded);
  CHECK(session.stats().frames == 6);
  CHECK(session.sensors().link_up);
  // Startup: stopped until clear_frames clear frames, then forward (nothing near the start).
  CHECK(session.stats().decisions[static_cast<int>(Action::Forward)] >= 1);
}

TEST_CASE("drive session: an operator hold stops the rover, a release resumes, both logged",
          "[drive][hold]") {
  const std::string dir = temp_dir("session_hold");
  Manifest m;
  RunLogWriterParams lp;
  lp.block_when_full = true;
  RunLogWriter log(dir, m, lp);
  test::SimRobot robot("corridor", test::simulated_boards(), &log);
  int frame = 0, held_frames = 0, stop_commands_held = 0;
  double moved_while_held = 0.0, moved_after = 0.0;
  Pose2D at_hold, at_release;
  // 6.5 s after the release: under `real` the corridor is driven blind (reduced speed, 0.1 m/s)
  // with a look turn of about 1 s after every blind_leg_m.
  robot.drive(12.0, [&](const FrameResult& r, const StereoFrame&) {
    ++frame;
    if (robot.session.held()) {
      ++held_frames;
      stop_commands_held += r.command.action == proto::kActionStop;
      CHECK(r.source == CommandSource::Operator);
      CHECK(r.reason.rfind("operator_stop (test pause)", 0) == 0);
      CHECK(r.decision.action == Action::Stop);
    }
    if (frame == 30) {
      robot.session.set_hold(true, "test pause");
      at_hold = robot.sim.true_pose();
    }
    if (frame == 55) {  // 2.5 s held: anything it was doing has stopped by now
      moved_while_held = std::hypot(robot.sim.true_pose().x_m - at_hold.x_m,
                                    robot.sim.true_pose().y_m - at_hold.y_m);
      robot.session.set_hold(false, "test resume");
      at_release = robot.sim.true_pose();
    }
  });
  moved_after = std::hypot(robot.sim.true_pose().x_m - at_release.x_m,
                           robot.sim.true_pose().y_m - at_release.y_m);
  log.close();
  CHECK(held_frames == 25);
  CHECK(stop_commands_held == 25);
  CHECK(robot.session.stats().operator_stops == 1);
  CHECK(robot.session.stats().operator_hold_frames == 25);
  // The rover coasts a little after the STOP reaches it (one frame of latency), then stands.
  CHECK(moved_while_held < 0.15);
  CHECK(moved_after > 0.3);  // driving again after the release
  RunLogReader reader(dir);
  RunLogRecord rec;
  int holds = 0, releases = 0, operator_frames = 0;
  while (reader.next(rec)) {
    if (const auto* e = std::get_if<EventRecord>(&rec)) {
      holds += e->name == "operator.hold" && e->text == "test pause";
      releases += e->name == "operator.release";
      CHECK(e->code != 0);
    }
    if (const auto* f = std::get_if<FrameRecord>(&rec)) {
      operator_frames += f->decision_reason.rfind("operator_stop", 0) == 0;
    }
  }
  CHECK(holds == 1);
  CHECK(releases == 1);
  CHECK(operator_frames == 25);
}

TEST_CASE(
    "drive session: a goal set at runtime plans on the online map; cancel returns to "
    "the reactive drive",
    "[drive][goal]") {
  test::SimRobot robot("corridor", test::simulated_boards());
  CHECK(robot.session.planning_map() == nullptr);  // planning is off by default
  CHECK(robot.session.nav_status() == NavStatus::Idle);
  CHECK(robot.session.planned_path_m().empty());
  CHECK_THROWS_AS(robot.session.set_goal(Eigen::Vector2d(std::nan(""), 0.0)), Error);
  int frame = 0;
  std::size_t path_points = 0;
  int path_frames = 0, reactive_after_cancel = 0, after_cancel = 0;
  bool cancelled = false;
  double true_distance_at_reach = -1.0;
  const Eigen::Vector2d goal(2.0, 0.9);  // 1.2 m east along the corridor's axis
  robot.drive(30.0, [&](const FrameResult& r, const StereoFrame&) {
    ++frame;
    if (frame == 5) robot.session.set_goal(goal);
    if (frame > 5 && robot.session.goal()) {
      path_frames += r.source == CommandSource::Path;
      path_points = std::max(path_points, robot.session.planned_path_m().size());
    }
    if (cancelled) {
      ++after_cancel;
      reactive_after_cancel += r.source == CommandSource::Reactive;
    }
    if (frame > 5 && robot.session.nav_status() == NavStatus::Reached && robot.session.goal()) {
      robot.session.set_goal(std::nullopt);
      cancelled = true;
      const Pose2D t = robot.sim.true_pose();
      true_distance_at_reach = std::hypot(t.x_m - goal.x(), t.y_m - goal.y());
    }
  });
  REQUIRE(robot.session.planning_map() != nullptr);
  const PlanningGrid* grid = robot.session.planning_grid();
  REQUIRE(grid != nullptr);
  CHECK(grid->cell_at(goal).has_value());                 // the region covers the goal
  CHECK(robot.session.occupancy_grid()->readings() > 0);  // sonar went into the online map
  CHECK(path_points >= 2);
  CHECK(path_frames > 20);
  // It reached the goal, then the cancel handed the rover back to the reactive policy.
  CHECK(after_cancel > 0);
  CHECK(reactive_after_cancel == after_cancel);
  CHECK(robot.session.stats().goals_set == 1);
  CHECK(robot.session.nav_status() == NavStatus::Idle);
  CHECK(robot.session.planned_path_m().empty());
  // Reached by the odometry within the 0.3 m tolerance; the truth within that and the drift.
  CHECK(true_distance_at_reach >= 0.0);
  CHECK(true_distance_at_reach < 0.45);
}

TEST_CASE("map snapshots: encode and decode give the same planning grid; bad text is refused",
          "[drive][snapshot]") {
  PlanningGrid g;
  g.resolution_m = 0.05;
  g.origin_m = {-1.25, 0.5};
  g.cells.create(7, 9, CV_8UC1);
  for (int r = 0; r < 7; ++r)
    for (int c = 0; c < 9; ++c)
      g.cells.at<uint8_t>(r, c) = static_cast<uint8_t>((r * 3 + c / 2) % 4);
  const std::string text = encode_map_snapshot(g, 123456789);
  int64_t stamp = 0;
  const PlanningGrid back = decode_map_snapshot(text, &stamp);
  CHECK(stamp == 123456789);
  CHECK(back.resolution_m == g.resolution_m);
  CHECK(back.origin_m == g.origin_m);
  REQUIRE(back.cells.size() == g.cells.size());
  CHECK(cv::countNonZero(back.cells != g.cells) == 0);
  CHECK_THROWS_WITH(decode_map_snapshot("{\"format\": \"other\"}"), Catch::Contains("format"));
  std::string short_text = text;
  short_text.replace(short_text.find("\"rows\":7"), 8, "\"rows\":8");
  CHECK_THROWS_WITH(decode_map_snapshot(short_text), Catch::Contains("fewer cells"));
  std::string bad_class = text;
  bad_class[bad_class.rfind('"') - 1] = 'x';
  CHECK_THROWS_AS(decode_map_snapshot(bad_class), Error);
}

TEST_CASE(
    "goal benchmark truth: optimal path on the floor plan, goals picked by path distance, "
    "coverage of an online map",
    "[drive][goal_truth]") {
  const sim::World corridor = sim::builtin_world("corridor");
  const sim::RoverParams rover;
  const DrivePlanningParams planning;
  const Eigen::Vector2d start(corridor.start.x_m, corridor.start.y_m);
  // Along the L: (0.8, 0.9) to the inflated inner corner (8.42, 1.58), 7.65 m, then to the
  // goal, 3.49 m, ending within half the 0.3 m tolerance: 10.99 m (grid: a few cm less).
  const sim::OptimalPathLength l =
      sim::optimal_path_length(corridor, rover, start, {9.1, 5.0}, planning);
  REQUIRE(l.status == PlanStatus::Ok);
  CHECK(l.length_m > 10.8);
  CHECK(l.length_m < 11.2);
  // Outside the room: blocked (the outside is not free space).
  CHECK(sim::optimal_path_length(corridor, rover, start, {5.0, 4.0}, planning).status !=
        PlanStatus::Ok);
  // Picked goals lie 5..6.5 m along the optimal path, and the same seed picks the same goal.
  const auto g1 = sim::pick_goal(corridor, rover, start, planning, 5.0, 7);
  REQUIRE(g1.has_value());
  CHECK(*g1 == *sim::pick_goal(corridor, rover, start, planning, 5.0, 7));
  const double d = sim::optimal_path_length(corridor, rover, start, *g1, planning).length_m;
  CHECK(d > 4.6);  // the waypoint length is a little shorter than the 8-connected cost
  CHECK(d < 6.6);
  CHECK_FALSE(sim::pick_goal(corridor, rover, start, planning, 50.0, 7).has_value());
  // Coverage: nothing observed scores 0; a map that has seen the whole corridor scores 1.
  OccupancyGrid online;
  CHECK(sim::exploration_coverage(corridor, rover, start, online, 0.22) == 0.0);
  std::vector<Eigen::Vector3f> floor;
  for (double x = -0.5; x <= 10.5; x += 0.02)
    for (double y = -0.5; y <= 6.5; y += 0.02) floor.emplace_back(x, y, 0.0f);
  online.integrate_points(floor);
  CHECK(sim::exploration_coverage(corridor, rover, start, online, 0.22) == Approx(1.0));
}
