#include "svnav/sim/closed_loop.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>

#include "free_space.hpp"
#include "svnav/error.hpp"
#include "svnav/sim/ground_truth.hpp"
#include "svnav/sim/robot_backend.hpp"
#include "svnav/sim/stereo_source.hpp"
#include "util.hpp"

namespace svnav::sim {

namespace {

/// Distance of points to the static obstacles of the rover's height range: a distance transform
/// of the true occupancy grid (cv::distanceTransform, exact Euclidean for DIST_MASK_PRECISE).
class ClearanceField {
 public:
  ClearanceField(const World& world, const RoverParams& rover, double res) {
    const cv::Mat free = detail::body_free_cells(world, rover, res, grid_);
    cv::distanceTransform(free, dist_, cv::DIST_L2, cv::DIST_MASK_PRECISE);
    // Centre-to-centre distance in cells -> metres to the blocked cell's square (about).
    dist_ = (dist_ - 0.5) * res;
    cv::max(dist_, 0.0, dist_);
    // Footprint samples (robot frame): the outline every cell, the inside on a coarser grid (an
    // obstacle inside the footprint gives 0).
    const double step = res;
    const double x0 = -rover.rear_m, x1 = rover.front_m, y1 = 0.5 * rover.width_m;
    for (double x = x0; x <= x1 + 1e-9; x += step) {
      local_.emplace_back(x, -y1);
      local_.emplace_back(x, y1);
    }
    for (double y = -y1; y <= y1 + 1e-9; y += step) {
      local_.emplace_back(x0, y);
      local_.emplace_back(x1, y);
    }
    for (double x = x0; x <= x1; x += 2 * step)
      for (double y = -y1; y <= y1; y += 2 * step) local_.emplace_back(x, y);
  }

  double footprint_clearance(const Pose2D& p) const {
    const double c = std::cos(p.theta_rad), s = std::sin(p.theta_rad);
    float best = std::numeric_limits<float>::infinity();
    for (const Eigen::Vector2d& q : local_) {
      const Eigen::Vector2d w(p.x_m + c * q.x() - s * q.y(), p.y_m + s * q.x() + c * q.y());
      const cv::Point cell = grid_.cell_of(w);
      if (cell.x < 0 || cell.y < 0 || cell.x >= dist_.cols || cell.y >= dist_.rows) return 0.0;
      best = std::min(best, dist_.at<float>(cell));
    }
    return best;
  }

 private:
  OccupancyGrid grid_;
  cv::Mat dist_;  // CV_32F metres
  std::vector<Eigen::Vector2d> local_;
};

// True free cells of the rover body's height range at `res` (255 free) and the grid.
cv::Mat true_free(const World& world, const RoverParams& rover, double res, OccupancyGrid& grid) {
  return detail::body_free_cells(world, rover, res, grid);
}

}  // namespace

namespace {

PlanningGrid true_planning_grid(const World& world, const RoverParams& rover,
                                const DrivePlanningParams& planning) {
  OccupancyGrid truth;
  const double res = planning.map.grid.resolution_m;
  const cv::Mat free = true_free(world, rover, res, truth);
  const cv::Mat occupied = free == 0;
  const cv::Mat known(free.size(), CV_8UC1, cv::Scalar(255));
  return PlanningGrid::from_masks(occupied, known, res, truth.origin_m,
                                  planning.map.inflation_radius_m());
}

}  // namespace

std::optional<Eigen::Vector2d> pick_goal(const World& world, const RoverParams& rover,
                                         const Eigen::Vector2d& start_m,
                                         const DrivePlanningParams& planning, double min_path_m,
                                         uint64_t seed) {
  planning.validate();
  const PlanningGrid grid = true_planning_grid(world, rover, planning);
  GridPlanner planner(planning.navigator.planner);
  const cv::Mat& cost = planner.cost_to_all(grid, start_m);
  std::vector<cv::Point> candidates;
  for (int row = 0; row < cost.rows; ++row) {
    const float* c = cost.ptr<float>(row);
    for (int col = 0; col < cost.cols; ++col) {
      if (c[col] >= min_path_m && c[col] <= min_path_m + 1.5) candidates.emplace_back(col, row);
    }
  }
  if (candidates.empty()) return std::nullopt;
  // splitmix64 of the seed: a deterministic pick that does not depend on the standard library.
  uint64_t z = seed + 0x9e3779b97f4a7c15ull;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  z ^= z >> 31;
  return grid.cell_center(candidates[z % candidates.size()]);
}

PlanResult optimal_path(const World& world, const RoverParams& rover,
                        const Eigen::Vector2d& start_m, const Eigen::Vector2d& goal_m,
                        const DrivePlanningParams& planning) {
  planning.validate();
  const PlanningGrid grid = true_planning_grid(world, rover, planning);
  GridPlanner planner(planning.navigator.planner);
  return planner.plan(grid, start_m, goal_m, 0.5 * planning.navigator.follower.goal_tolerance_m);
}

OptimalPathLength optimal_path_length(const World& world, const RoverParams& rover,
                                      const Eigen::Vector2d& start_m, const Eigen::Vector2d& goal_m,
                                      const DrivePlanningParams& planning) {
  const PlanResult opt = optimal_path(world, rover, start_m, goal_m, planning);
  OptimalPathLength out;
  out.status = opt.status;
  for (std::size_t i = 1; opt.status == PlanStatus::Ok && i < opt.path.waypoints_m.size(); ++i) {
    out.length_m += (opt.path.waypoints_m[i] - opt.path.waypoints_m[i - 1]).norm();
  }
  return out;
}

double cruise_speed_mps(const RoverParams& rover, int forward_pwm) {
  return rover.top_speed_mps() * forward_pwm / 255.0;
}

double exploration_coverage(const World& world, const RoverParams& rover,
                            const Eigen::Vector2d& start_m, const svnav::OccupancyGrid& online,
                            double inflation_radius_m) {
  if (online.empty()) return 0.0;
  OccupancyGrid truth;
  const double res = online.resolution_m();
  const cv::Mat free = true_free(world, rover, res, truth);
  // Where the robot's centre can be: the free space eroded by the inflation radius, the part
  // connected to the start.
  const cv::Mat kernel = inflation_kernel(inflation_radius_m, res);
  cv::Mat centre;
  cv::erode(free, centre, kernel, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  const cv::Point s = truth.cell_of(start_m);
  if (s.x < 0 || s.y < 0 || s.x >= centre.cols || s.y >= centre.rows || !centre.at<uint8_t>(s)) {
    return 0.0;
  }
  cv::Mat mask = cv::Mat::zeros(centre.rows + 2, centre.cols + 2, CV_8UC1);
  cv::floodFill(centre, mask, s, cv::Scalar(128), nullptr, cv::Scalar(0), cv::Scalar(0),
                8 | cv::FLOODFILL_MASK_ONLY | (255 << 8));
  const cv::Mat reach_centre = mask(cv::Rect(1, 1, centre.cols, centre.rows));
  // The free space within the inflation radius of those positions: what the rover can get at.
  cv::Mat reachable;
  cv::dilate(reach_centre, reachable, kernel);
  reachable &= free;
  int64_t total = 0, seen = 0;
  for (int row = 0; row < reachable.rows; ++row) {
    const uint8_t* r = reachable.ptr<uint8_t>(row);
    for (int col = 0; col < reachable.cols; ++col) {
      if (!r[col]) continue;
      ++total;
      const auto c = online.cell_at(truth.cell_center({col, row}));
      if (c && (online.observed().at<uint8_t>(*c) || online.point_observed().at<uint8_t>(*c))) {
        ++seen;
      }
    }
  }
  return total > 0 ? static_cast<double>(seen) / static_cast<double>(total) : 0.0;
}

void ClosedLoopParams::validate() const {
  sim.validate();
  session.validate();
  loop.validate();
  const std::string w = "ClosedLoopParams.";
  require(std::isfinite(duration_s) && duration_s > 0.0,
          w + "duration_s must be > 0, got " + detail::fmt(duration_s));
  require(std::isfinite(frame_rate_hz) && frame_rate_hz > 0.0 && frame_rate_hz <= 120.0,
          w + "frame_rate_hz must be in (0, 120], got " + detail::fmt(frame_rate_hz));
  require(std::isfinite(progress_m) && progress_m > 0.0,
          w + "progress_m must be > 0, got " + detail::fmt(progress_m));
  require(clearance_resolution_m >= 0.005 && clearance_resolution_m <= 0.05,
          w + "clearance_resolution_m must be in 0.005..0.05, got " +
              detail::fmt(clearance_resolution_m));
  require(!goal_m || goal_m->allFinite(), w + "goal_m must be finite");
  require(!(goal_m && explore), w + "goal_m and explore exclude each other");
}

bool ClosedLoopResult::meets(const ClosedLoopTargets& t) const {
  return missed(t).empty();
}

std::string ClosedLoopResult::missed(const ClosedLoopTargets& t) const {
  require(t.reference_duration_s > 0.0, "ClosedLoopTargets.reference_duration_s must be > 0");
  if (collisions > t.max_collisions) return std::to_string(collisions) + " collisions";
  if (falls > t.max_falls) return std::to_string(falls) + " falls";
  const double need = t.min_distance_m * simulated_s / t.reference_duration_s;
  if (distance_m < need) return detail::fmt(distance_m) + " m < " + detail::fmt(need) + " m";
  if (longest_stall_s > t.max_stall_s)
    return "stall " + detail::fmt(longest_stall_s) + " s > " + detail::fmt(t.max_stall_s) + " s";
  return "";
}

double longest_stall_s(const std::vector<double>& t, const std::vector<Eigen::Vector2d>& p,
                       double progress_m, double end_s) {
  require(t.size() == p.size(), "longest_stall_s: times and positions differ in size");
  require(progress_m > 0.0, "longest_stall_s: progress_m must be > 0");
  double longest = 0.0;
  const double r2 = progress_m * progress_m;
  // O(n * window): each window scan stops at the first sample that got far enough.
  for (std::size_t i = 0; i < t.size(); ++i) {
    double until = end_s;
    for (std::size_t j = i + 1; j < t.size(); ++j) {
      if ((p[j] - p[i]).squaredNorm() >= r2) {
        until = t[j];
        break;
      }
    }
    longest = std::max(longest, until - t[i]);
    if (until == end_s) break;  // later windows end there too and are shorter
  }
  return longest;
}

ClosedLoopResult run_closed_loop(const World& world, const ClosedLoopParams& params,
                                 const std::atomic<bool>* stop,
                                 const ClosedLoopFrameCallback& on_frame) {
  params.validate();
  const auto wall0 = std::chrono::steady_clock::now();
  Simulator sim(world, params.sim);
  SimulatedBoards robot(sim);
  RobotLink link(robot.ports());
  SimStereoSourceParams cam;
  cam.frame_rate_hz = params.frame_rate_hz;
  cam.advance_time = false;  // the loop's clock moves the world (as svnav-drive --sim)
  SimStereoSource source(sim, cam);
  SimulatedDriveClock clock([&robot] { return robot.time_ns(); },
                            [&robot](int64_t t) { robot.advance_to(t); });
  DriveSessionParams sp = params.session;
  sp.initial_pose = sim.true_pose();
  ClosedLoopResult r;
  // As svnav-drive --sim: under `real` the calibration svnav computed from rendered chessboards.
  r.calibration = calibrate_sim_rig(params.sim, params.calibration_cache_dir);
  DriveSession session(r.calibration.rig, &link, nullptr, sp);
  if (params.goal_m) session.set_goal(*params.goal_m);
  if (params.explore) session.set_explore(true);
  DriveLoopParams lp = params.loop;
  lp.end_on_navigation = lp.end_on_navigation || params.goal_m || params.explore;
  if (params.sim.realism == Realism::kIdeal && params.ideal_without_latency) {
    lp.latency = DecisionLatency::kNone;
  }
  lp.duration_ns = static_cast<int64_t>(params.duration_s * 1e9);
  lp.frame_period_ns = static_cast<int64_t>(1e9 / params.frame_rate_hz + 0.5);
  DriveLoop loop(session, source, clock, &link, lp);

  const ClearanceField clearance(sim.world(), params.sim.rover, params.clearance_resolution_m);
  r.world = world.name;
  r.sim_seed = params.sim.seed;
  r.min_clearance_m = clearance.footprint_clearance(sim.true_pose());
  std::vector<double> times;
  std::vector<Eigen::Vector2d> positions;
  const auto sample = [&] {
    const Pose2D& p = sim.true_pose();
    times.push_back(sim.time_ns() * 1e-9);
    positions.emplace_back(p.x_m, p.y_m);
  };
  sample();
  int64_t halves = 0, blind_halves = 0;
  r.end = loop.run(stop, [&](const FrameResult& f, const StereoFrame&) {
    sample();
    halves += 2;
    blind_halves += int(f.decision.left_unknown) + int(f.decision.right_unknown);
    r.min_clearance_m = std::min(r.min_clearance_m, clearance.footprint_clearance(sim.true_pose()));
    if (on_frame) on_frame(sim, f);
  });
  // Driven time: the loop's final STOP flush (DriveLoopParams::shutdown_flush_ns) not counted.
  r.simulated_s = std::min((clock.now_ns() - loop.start_ns()) * 1e-9, params.duration_s);
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  r.stats = session.stats();
  r.frames = r.stats.frames;
  r.distance_m = sim.distance_travelled_m();
  r.collisions = sim.collisions();
  r.falls = sim.falls();
  r.wheel_drops = sim.wheel_drops();
  r.longest_stall_s = longest_stall_s(times, positions, params.progress_m, sim.time_ns() * 1e-9);
  r.person_contacts = sim.person_contacts();
  r.blind_fraction = halves > 0 ? static_cast<double>(blind_halves) / halves : 0.0;
  r.link_errors = svnav::link_errors(link);
  r.navigation_end = session.navigation_end();
  r.goal_reached = r.navigation_end == "goal_reached";
  r.time_to_goal_s = session.time_to_goal_s();
  const Eigen::Vector2d start(world.start.x_m, world.start.y_m);
  if (params.goal_m) {
    const OptimalPathLength opt =
        optimal_path_length(world, params.sim.rover, start, *params.goal_m, sp.planning);
    r.optimal_status = opt.status;
    r.optimal_path_length_m = opt.length_m;
  }
  if (params.explore && session.occupancy_grid()) {
    r.coverage = exploration_coverage(world, params.sim.rover, start, *session.occupancy_grid(),
                                      sp.planning.map.inflation_radius_m());
  }
  return r;
}

}  // namespace svnav::sim
