// closed_loop_probe: one closed-loop run (sim::run_closed_loop, as svnav-bench closed-loop) with
// a per-frame trace, to find out why a run collides: for every collision it prints the frames
// before it (true pose, decision, sonars) and what the footprint touched (object, its height
// range, where on the footprint). A developer tool, built on demand only:
//   cmake --build build --target closed_loop_probe
//   build/tests/navigation/closed_loop_probe --kind plain --world-seed 3 --sim-seed 1
#include <Eigen/Geometry>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <limits>
#include <string>

#include "svnav/sim/closed_loop.hpp"
#include "svnav/sim/world_generator.hpp"

namespace {

using svnav::Pose2D;
using svnav::sim::World;

Eigen::Vector2d to_world(const Pose2D& p, double x, double y) {
  const double c = std::cos(p.theta_rad), s = std::sin(p.theta_rad);
  return {p.x_m + c * x - s * y, p.y_m + s * x + c * y};
}

Eigen::Vector2d to_robot(const Pose2D& p, const Eigen::Vector2d& w) {
  const double c = std::cos(p.theta_rad), s = std::sin(p.theta_rad);
  const Eigen::Vector2d d = w - Eigen::Vector2d(p.x_m, p.y_m);
  return {c * d.x() + s * d.y(), -s * d.x() + c * d.y()};
}

double seg_dist(const Eigen::Vector2d& q, const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                Eigen::Vector2d& foot) {
  const Eigen::Vector2d e = b - a;
  const double u = std::clamp((q - a).dot(e) / e.squaredNorm(), 0.0, 1.0);
  foot = a + u * e;
  return (q - foot).norm();
}

struct Nearest {
  double d = std::numeric_limits<double>::infinity();
  std::string what;
  Eigen::Vector2d at_robot{0, 0};  // nearest obstacle point in the robot frame
};

// Nearest obstacle point (walls, boxes and cylinders of the body's height range) to the
// footprint outline, by sampling the outline.
Nearest nearest_obstacle(const World& w, const Pose2D& p, const svnav::sim::RoverParams& r) {
  Nearest best;
  std::vector<Eigen::Vector2d> outline;
  for (double x = -r.rear_m; x <= r.front_m + 1e-9; x += 0.005) {
    outline.emplace_back(x, 0.5 * r.width_m);
    outline.emplace_back(x, -0.5 * r.width_m);
  }
  for (double y = -0.5 * r.width_m; y <= 0.5 * r.width_m + 1e-9; y += 0.005) {
    outline.emplace_back(r.front_m, y);
    outline.emplace_back(-r.rear_m, y);
  }
  const auto consider = [&](const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                            const std::string& what) {
    for (const Eigen::Vector2d& q : outline) {
      Eigen::Vector2d foot;
      const double d = seg_dist(to_world(p, q.x(), q.y()), a, b, foot);
      if (d < best.d) best = {d, what, to_robot(p, foot)};
    }
  };
  const auto& poly = w.room.polygon_m;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const std::string s = w.room.walls.size() > i ? w.room.walls[i].name : w.room.wall.name;
    consider(poly[i], poly[(i + 1) % poly.size()], "wall[" + std::to_string(i) + "] " + s);
  }
  for (std::size_t i = 0; i < w.boxes.size(); ++i) {
    const auto& b = w.boxes[i];
    if (b.z_min_m > r.body_z_max_m || b.z_min_m + b.size_m.z() < r.body_z_min_m) continue;
    const Eigen::Rotation2Dd R(b.yaw_rad);
    const Eigen::Vector2d hx = R * Eigen::Vector2d(0.5 * b.size_m.x(), 0);
    const Eigen::Vector2d hy = R * Eigen::Vector2d(0, 0.5 * b.size_m.y());
    const Eigen::Vector2d c[4] = {b.center_m + hx + hy, b.center_m - hx + hy, b.center_m - hx - hy,
                                  b.center_m + hx - hy};
    char buf[200];
    std::snprintf(buf, sizeof buf, "box[%zu] %s z %.2f..%.2f %s", i, b.name.c_str(), b.z_min_m,
                  b.z_min_m + b.size_m.z(), b.surface.name.c_str());
    for (int k = 0; k < 4; ++k) consider(c[k], c[(k + 1) % 4], buf);
  }
  for (std::size_t i = 0; i < w.cylinders.size(); ++i) {
    const auto& c = w.cylinders[i];
    if (c.z_min_m > r.body_z_max_m || c.z_min_m + c.height_m < r.body_z_min_m) continue;
    char buf[200];
    std::snprintf(buf, sizeof buf, "cyl[%zu] %s r %.3f z %.2f..%.2f %s", i, c.name.c_str(),
                  c.radius_m, c.z_min_m, c.z_min_m + c.height_m, c.surface.name.c_str());
    for (const Eigen::Vector2d& q : outline) {
      const Eigen::Vector2d qw = to_world(p, q.x(), q.y());
      const double d = (qw - c.center_m).norm() - c.radius_m;
      if (d < best.d) {
        best = {d, buf, to_robot(p, c.center_m + c.radius_m * (qw - c.center_m).normalized())};
      }
    }
  }
  return best;
}

}  // namespace

int main(int argc, char** argv) {
  std::string kind = "plain";
  uint64_t world_seed = 1, sim_seed = 1;
  double duration = 240.0;
  bool trace = false;
  int context = 30;
  std::string realism = "real";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto next = [&] {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", a.c_str());
        std::exit(2);
      }
      return std::string(argv[++i]);
    };
    if (a == "--kind")
      kind = next();
    else if (a == "--world-seed")
      world_seed = std::stoull(next());
    else if (a == "--sim-seed")
      sim_seed = std::stoull(next());
    else if (a == "--duration")
      duration = std::stod(next());
    else if (a == "--context")
      context = std::stoi(next());
    else if (a == "--realism")
      realism = next();
    else if (a == "--trace")
      trace = true;
    else {
      std::fprintf(stderr,
                   "usage: closed_loop_probe [--kind K] [--world-seed N] [--sim-seed S] "
                   "[--duration S] [--context FRAMES] [--trace] [--realism real|ideal]\n");
      return 2;
    }
  }
  try {
    svnav::sim::World world;
    if (kind == "shipped") {
      std::fprintf(stderr, "use --kind NAME of a built-in world instead\n");
      return 2;
    }
    bool builtin = false;
    for (const auto& n : svnav::sim::builtin_world_names()) builtin |= n == kind;
    if (builtin) {
      world = svnav::sim::builtin_world(kind);
    } else {
      svnav::sim::WorldGeneratorParams gp;
      gp.kind = svnav::sim::parse_world_kind(kind);
      gp.seed = world_seed;
      world = svnav::sim::generate_world(gp).world;
    }
    svnav::sim::ClosedLoopParams p;
    p.sim.seed = sim_seed;
    p.sim.realism = svnav::sim::parse_realism(realism);
    p.duration_s = duration;
    std::deque<std::string> recent;
    int collisions = 0;
    const svnav::sim::RoverParams rover = p.sim.rover;
    const auto r = svnav::sim::run_closed_loop(
        world, p, nullptr, [&](const svnav::sim::Simulator& sim, const svnav::FrameResult& f) {
          const Pose2D& t = sim.true_pose();
          const Nearest n = nearest_obstacle(sim.world(), t, rover);
          char line[700];
          std::snprintf(
              line, sizeof line,
              "t %7.2f true %6.3f %6.3f %7.1f odo %6.3f %6.3f  v %.3f  sonar %5d %5d %5d  "
              "near %.3f at "
              "(%.3f %.3f) %s | %s",
              sim.time_ns() * 1e-9, t.x_m, t.y_m, t.theta_rad * 180 / M_PI, f.T_world_robot.x_m,
              f.T_world_robot.y_m, sim.rover().v_mps, f.sensors.sonar_mm[0], f.sensors.sonar_mm[1],
              f.sensors.sonar_mm[2], n.d, n.at_robot.x(), n.at_robot.y(), n.what.c_str(),
              svnav::describe(f.decision).c_str());
          if (trace) std::printf("%s\n", line);
          recent.emplace_back(line);
          if (static_cast<int>(recent.size()) > context) recent.pop_front();
          if (sim.collisions() != collisions) {
            collisions = sim.collisions();
            std::printf("==== collision %d at t %.2f: touching %s at robot (%.3f, %.3f)\n",
                        collisions, sim.time_ns() * 1e-9, n.what.c_str(), n.at_robot.x(),
                        n.at_robot.y());
            if (!trace)
              for (const auto& l : recent) std::printf("  %s\n", l.c_str());
          }
        });
    std::printf(
        "%s seed %llu: dist %.2f m, collisions %d, falls %d, stall %.1f s, blind %.3f, "
        "clear %.3f, escapes %lld, estops %lld\n",
        world.name.c_str(), static_cast<unsigned long long>(sim_seed), r.distance_m, r.collisions,
        r.falls, r.longest_stall_s, r.blind_fraction, r.min_clearance_m,
        static_cast<long long>(r.stats.escapes), static_cast<long long>(r.stats.estop_events));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "closed_loop_probe: %s\n", e.what());
    return 1;
  }
  return 0;
}
