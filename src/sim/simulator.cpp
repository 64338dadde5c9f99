#include "svnav/sim/simulator.hpp"

#include <opencv2/core.hpp>

#include <algorithm>
#include <array>
#include <cmath>

#include "scene.hpp"
#include "svnav/error.hpp"
#include "util.hpp"

namespace svnav::sim {

namespace {

using detail::fmt;

/// Clearance that ends a contact (see RoverState::in_contact).
constexpr double kContactMargin = 0.005;

/// Walking state of one person.
struct Walker {
  std::size_t target = 0;  // index of the waypoint walked to
  int direction = 1;       // +1 / -1 along the path (back and forth when not looping)
  double pause_left_s = 0.0;
  bool pressing = false;  // a person who does not yield, held up against the rover last step
};

/// A draw of magnitude uniform in [max/2, max] with a random sign: the `real` profile's
/// systematic per-robot errors ("about 1-2 %" for max = 0.02).
double signed_error(double max, cv::RNG& rng) {
  const double magnitude = rng.uniform(0.5 * max, max);
  return rng.uniform(0, 2) == 0 ? -magnitude : magnitude;
}

/// Surfaces that reflect 40 kHz ultrasound specularly (roughness far below the 8.6 mm
/// wavelength): everything but woven cloth, carpet pile and brick with its mortar joints.
bool acoustically_smooth(const Surface& s) {
  return !(s.texture == TextureKind::kFabric || s.texture == TextureKind::kBrick ||
           s.name == "carpet");
}

/// Ornstein-Uhlenbeck step: a zero-mean process with standard deviation `sigma` and
/// correlation time `tau_s`, advanced by dt_s.
double ou_step(double x, double sigma, double tau_s, double dt_s, cv::RNG& rng) {
  if (sigma <= 0.0) return 0.0;
  const double a = std::exp(-dt_s / tau_s);
  return a * x + sigma * std::sqrt(1.0 - a * a) * rng.gaussian(1.0);
}

/// Phase of an encoder wheel in channel-A cycles.
double cycles(double angle_rad, int ppr) {
  return angle_rad * ppr / (2.0 * kPi);
}

bool level_a(double c) {
  return c - std::floor(c) < 0.5;
}

bool level_b(double c) {
  const double d = c - 0.25;
  return d - std::floor(d) < 0.5;
}

}  // namespace

struct Simulator::Impl {
  detail::Scene scene;
  SimParams params;
  StereoRig rig;
  GroundTruth truth;
  std::unique_ptr<StereoRenderer> renderer;

  int64_t t_ns = 0;
  MotorDriverInput in_left, in_right;
  RoverState rover;
  double motor_v[2] = {0, 0};  // motor (wheel surface) speeds, m/s
  double ground_noise[2] = {0, 0};
  double slip[2] = {0, 0};
  EncoderState enc;
  bool record_edges = false;
  std::vector<EncoderEdge> edges;
  int collisions = 0, falls = 0, wheel_drops = 0;
  double distance_m = 0.0;
  StepHook hook;

  std::vector<Walker> walkers;
  std::vector<PersonPose> people;
  std::vector<detail::Solid> people_solids;
  geom::Polygon fp_scratch;  // footprint polygon reused by the per-step checks

  cv::RNG rng_physics, rng_sonar, rng_cliff, rng_compass;

  // ---- the `real` profile (identity values under kIdeal) ----
  bool real = false;
  EncoderTruth encoder_truth;              // the free wheels as they are
  cv::RNG rng_sonar_real;                  // the profile's own sonar stream (ideal runs unchanged)
  std::vector<double> sonar_cos_glancing;  // per object id: cos of the largest echoing incidence
  int person_contacts = 0;
  std::vector<detail::Solid> part_scratch;  // one person's body parts (non-yielding walkers)

  Impl(World world, SimParams p)
      : scene(world),
        params(std::move(p)),
        rig(true_rig(effective_camera(params))),
        truth(scene.world()),
        rng_physics(detail::stream_seed(params.seed, 1)),
        rng_sonar(detail::stream_seed(params.seed, 2)),
        rng_cliff(detail::stream_seed(params.seed, 3)),
        rng_compass(detail::stream_seed(params.seed, 4)),
        rng_sonar_real(detail::stream_seed(params.seed, 21)) {
    params.validate();
    const World& w = scene.world();
    init_realism();
    for (const Person& q : w.people) {
      Walker k;
      k.target = q.path_m.size() > 1 ? 1 : 0;
      walkers.push_back(k);
      PersonPose pose;
      pose.position_m = q.path_m[0];
      if (q.path_m.size() > 1) {
        const Eigen::Vector2d d = q.path_m[1] - q.path_m[0];
        pose.heading_rad = std::atan2(d.y(), d.x());
      }
      people.push_back(pose);
    }
    update_people_solids();
    check_people_paths();
    const std::string why = pose_problem(w.start);
    require(why.empty(), "world '" + w.name + "': the start pose " + describe(w.start) + " " + why);
    rover.T_world_robot = w.start;
  }

  /// Draws the robot's systematic errors and tabulates the surfaces' sonar behaviour.
  void init_realism() {
    real = params.realism == Realism::kReal;
    const EncoderParams& ep = params.encoders;
    encoder_truth.wheel_diameter_m = {ep.wheel_diameter_m, ep.wheel_diameter_m};
    encoder_truth.track_m = ep.track_m;
    encoder_truth.turn_slip = 0.0;
    if (!real) return;
    const RealismParams& rp = params.real;
    cv::RNG rng(detail::stream_seed(params.seed, 20));
    for (double& d : encoder_truth.wheel_diameter_m)
      d *= 1.0 + signed_error(rp.wheel_diameter_error, rng);
    encoder_truth.track_m *= 1.0 + signed_error(rp.track_error, rng);
    encoder_truth.turn_slip =
        std::clamp(rp.turn_slip + rng.gaussian(1.0) * rp.turn_slip_sigma, 0.0, 0.3);
    // Sonar: smooth surfaces echo only near normal incidence.
    const World& w = scene.world();
    const detail::ObjectIds& ids = scene.ids();
    const double rough = std::cos(deg_to_rad(params.sonar.glancing_deg));
    const double smooth =
        std::cos(deg_to_rad(std::min(rp.sonar_smooth_glancing_deg, params.sonar.glancing_deg)));
    sonar_cos_glancing.assign(static_cast<std::size_t>(ids.count), rough);
    auto set = [&](int id, const Surface& sf) {
      sonar_cos_glancing[static_cast<std::size_t>(id)] = acoustically_smooth(sf) ? smooth : rough;
    };
    set(ids.floor, w.room.floor);
    set(ids.ceiling, w.room.ceiling);
    for (std::size_t i = 0; i < w.room.polygon_m.size(); ++i)
      set(ids.first_wall + static_cast<int>(i),
          i < w.room.walls.size() ? w.room.walls[i] : w.room.wall);
    for (std::size_t i = 0; i < w.boxes.size(); ++i)
      set(ids.first_box + static_cast<int>(i), w.boxes[i].surface);
    for (std::size_t i = 0; i < w.cylinders.size(); ++i)
      set(ids.first_cylinder + static_cast<int>(i), w.cylinders[i].surface);
    for (std::size_t i = 0; i < w.ledges.size(); ++i)
      set(ids.first_ledge + static_cast<int>(i), w.ledges[i].surface);
    // People (clothes) keep the rough limit.
  }

  /// People walk straight between waypoints and only avoid the rover: their paths must keep
  /// clear of the furniture and stay on the floor.
  void check_people_paths() const {
    const World& w = scene.world();
    const auto objects = world_objects(w);
    constexpr double kClearance = 0.15;  // half a person's width
    for (std::size_t i = 0; i < w.people.size(); ++i) {
      const Person& q = w.people[i];
      const std::size_t n = q.path_m.size();
      const std::size_t segments = n < 2 ? 0 : (q.loop && n > 2 ? n : n - 1);
      for (std::size_t k = 0; k < std::max<std::size_t>(segments, 1); ++k) {
        const geom::Vec2 a = q.path_m[k % n], b = q.path_m[(k + 1) % n];
        const std::string where = "world '" + w.name + "': people[" + std::to_string(i) + "]" +
                                  (q.name.empty() ? "" : " '" + q.name + "'") + " path from " +
                                  fmt(Eigen::Vector2d(a)) + " to " + fmt(Eigen::Vector2d(b));
        for (const detail::Solid& so : scene.solids()) {
          if (so.z0 >= q.height_m || so.z1 <= 0.02) continue;  // overhead, or flat on the floor
          double d = 0.0;
          if (so.shape == detail::Solid::Shape::kCircle) {
            d = geom::distance_point_segment(so.center, a, b) - so.radius;
          } else if (so.shape == detail::Solid::Shape::kSegment) {
            d = geom::distance_segment_segment(a, b, so.pts[0], so.pts[1]);
          } else {
            d = geom::polygon_segment_overlap(so.pts, a, b) ? 0.0 : 1e9;
            for (std::size_t e = 0; e < so.pts.size() && d > 0.0; ++e)
              d = std::min(d, geom::distance_segment_segment(a, b, so.pts[e],
                                                             so.pts[(e + 1) % so.pts.size()]));
          }
          require(d >= kClearance, where + " passes within " + fmt(kClearance) + " m of " +
                                       objects[static_cast<std::size_t>(so.object_id)].name);
        }
        for (const detail::LedgeRegion& l : scene.ledges())
          require(!geom::polygon_segment_overlap(l.poly, a, b),
                  where + " crosses " + objects[static_cast<std::size_t>(l.object_id)].name);
      }
    }
  }

  static std::string describe(const Pose2D& p) {
    return "(" + fmt(p.x_m) + ", " + fmt(p.y_m) + ", " + fmt(rad_to_deg(p.theta_rad)) + " deg)";
  }

  void update_people_solids() {
    people_solids.clear();
    scene.people_solids(people, people_solids);
  }

  /// The rover's footprint at `pose`, grown by `margin` on every side, written into `out`
  /// (resized to 4 corners; a member scratch polygon in the per-step paths).
  void footprint(const Pose2D& pose, double margin, geom::Polygon& out) const {
    const RoverParams& r = params.rover;
    const double hw = 0.5 * r.width_m + margin, front = r.front_m + margin,
                 rear = r.rear_m + margin;
    out.resize(4);
    out[0] = to_world(pose, -rear, -hw);
    out[1] = to_world(pose, front, -hw);
    out[2] = to_world(pose, front, hw);
    out[3] = to_world(pose, -rear, hw);
  }
  geom::Polygon footprint(const Pose2D& pose) const {
    geom::Polygon out;
    footprint(pose, 0.0, out);
    return out;
  }

  geom::Vec2 to_world(const Pose2D& pose, double x, double y) const {
    const double c = std::cos(pose.theta_rad), s = std::sin(pose.theta_rad);
    return {pose.x_m + c * x - s * y, pose.y_m + s * x + c * y};
  }

  /// Wheel contact points (world) of the rover at `pose`: front, middle, rear axle, left/right.
  std::array<geom::Vec2, 6> wheels(const Pose2D& pose) const {
    const RoverParams& r = params.rover;
    std::array<geom::Vec2, 6> out;
    std::size_t k = 0;
    for (double x : {0.5 * r.wheelbase_m, 0.0, -0.5 * r.wheelbase_m})
      for (double y : {0.5 * r.track_m, -0.5 * r.track_m}) out[k++] = to_world(pose, x, y);
    return out;
  }

  /// Number of wheels over a ledge.
  int wheels_over_ledge(const Pose2D& pose) const {
    if (scene.ledges().empty()) return 0;
    int n = 0;
    for (const auto& w : wheels(pose)) n += scene.ledge_at(w) >= 0;
    return n;
  }

  /// Whether the rover tips: its centre of mass is outside the convex hull of the wheels that
  /// still stand on the floor.
  bool tips_over(const Pose2D& pose) const {
    geom::Polygon support;
    for (const auto& w : wheels(pose))
      if (scene.ledge_at(w) < 0) support.push_back(w);
    if (support.size() == 6) return false;
    return !geom::inside_convex(to_world(pose, params.rover.com_x_m, 0.0),
                                geom::convex_hull(support));
  }

  /// Empty when the rover can stand at `pose`, else what is wrong.
  std::string pose_problem(const Pose2D& pose) const {
    const geom::Polygon fp = footprint(pose);
    for (const auto& p : fp) {
      if (!geom::point_in_polygon(p, scene.world().room.polygon_m))
        return "puts the rover outside the room";
    }
    const int hit = scene.footprint_hit(fp, params.rover.body_z_min_m, params.rover.body_z_max_m,
                                        people_solids);
    if (hit) {
      const auto objects = world_objects(scene.world());
      return "collides with " + objects[static_cast<std::size_t>(hit)].name;
    }
    if (wheels_over_ledge(pose) > 0) return "puts a wheel over a ledge";
    return "";
  }

  double motor_target(const MotorDriverInput& in, double gain) const {
    const RoverParams& r = params.rover;
    if (in.pwm <= r.pwm_deadband) return 0.0;
    const double duty = static_cast<double>(in.pwm - r.pwm_deadband) / (255.0 - r.pwm_deadband);
    return (in.reverse ? -1.0 : 1.0) * duty * r.top_speed_mps() * gain;
  }

  void step() {
    const double dt = static_cast<double>(params.physics_step_ns) * 1e-9;
    const RoverParams& rp = params.rover;
    const EncoderParams& ep = params.encoders;

    // Random processes advance every step, whatever the rover does, so runs stay aligned.
    for (int s = 0; s < 2; ++s) {
      ground_noise[s] = ou_step(ground_noise[s], rp.speed_noise, 1.0, dt, rng_physics);
      slip[s] = ou_step(slip[s], ep.slip_sigma, ep.slip_correlation_s, dt, rng_physics);
    }

    // Motors: first-order response of the wheel speed to the driver input.
    const double a = 1.0 - std::exp(-dt / rp.motor_time_constant_s);
    const double targets[2] = {motor_target(in_left, rp.left_gain),
                               motor_target(in_right, rp.right_gain)};
    for (int s = 0; s < 2; ++s) motor_v[s] += (targets[s] - motor_v[s]) * a;
    if (rover.fallen) motor_v[0] = motor_v[1] = 0.0;
    rover.v_left_mps = motor_v[0];
    rover.v_right_mps = motor_v[1];

    // Skid-steer body motion from the two sides' ground speeds, exact arc over the step.
    const double gl = motor_v[0] * (1.0 + ground_noise[0]);
    const double gr = motor_v[1] * (1.0 + ground_noise[1]);
    double v = 0.5 * (gl + gr);
    double w = (gr - gl) / (rp.track_m * rp.skid_factor);
    const Pose2D& p0 = rover.T_world_robot;
    Pose2D p1 = p0;
    if (std::abs(w) < 1e-9) {
      p1.x_m += v * dt * std::cos(p0.theta_rad);
      p1.y_m += v * dt * std::sin(p0.theta_rad);
    } else {
      const double th = p0.theta_rad + w * dt;
      p1.x_m += v / w * (std::sin(th) - std::sin(p0.theta_rad));
      p1.y_m -= v / w * (std::cos(th) - std::cos(p0.theta_rad));
      p1.theta_rad = wrap_angle(th);
    }
    if (v != 0.0 || w != 0.0) {
      footprint(p1, 0.0, fp_scratch);
      const int hit =
          scene.footprint_hit(fp_scratch, rp.body_z_min_m, rp.body_z_max_m, people_solids);
      if (hit) {
        // Blocked: the rover stops against the obstacle (the motors stall). A person who does
        // not yield and walked into the rover is not the rover's collision (person_contacts).
        if (!rover.in_contact && !pressed_by_person(hit)) ++collisions;
        rover.in_contact = true;
        motor_v[0] = motor_v[1] = 0.0;
        rover.v_left_mps = rover.v_right_mps = 0.0;
        v = w = 0.0;
      } else {
        // Contact ends once the rover is clear of the obstacle by a margin, so creeping along
        // it at the stall speed does not count as new collisions.
        if (rover.in_contact) {
          footprint(p1, kContactMargin, fp_scratch);
          rover.in_contact =
              scene.footprint_hit(fp_scratch, rp.body_z_min_m, rp.body_z_max_m, people_solids) != 0;
        }
        rover.T_world_robot = p1;
        const int over = wheels_over_ledge(p1);
        if (over > rover.wheels_over_ledge) ++wheel_drops;
        rover.wheels_over_ledge = over;
        if (over > 0 && tips_over(p1)) {
          rover.fallen = true;
          ++falls;
          motor_v[0] = motor_v[1] = 0.0;
        }
      }
    }
    rover.v_mps = v;
    rover.omega_radps = w;
    distance_m += std::abs(v) * dt;

    // Free wheels roll with the body (with slip; under `real` with their true diameters and
    // track and the skid-steer scrub of turns); encoder channels follow their rotation.
    const double t0_ns = static_cast<double>(t_ns);
    const std::size_t first_edge = edges.size();
    const double turning = std::abs(w) * 0.5 * encoder_truth.track_m;
    const double scrub =
        turning > 0.0 ? 1.0 - encoder_truth.turn_slip * turning / (std::abs(v) + turning) : 1.0;
    for (int s = 0; s < 2; ++s) {
      const auto si = static_cast<std::size_t>(s);
      const double side = s == 0 ? -1.0 : 1.0;
      const double ds = (v + side * w * 0.5 * encoder_truth.track_m) * dt;
      const double scale = (1.0 + slip[s]) * (1.0 + ep.scale_error[si]) * scrub;
      const double before = enc.wheel_angle_rad[si];
      const double after = before + ds * scale / (0.5 * encoder_truth.wheel_diameter_m[si]);
      enc.wheel_angle_rad[static_cast<std::size_t>(s)] = after;
      const double c0 = cycles(before, ep.pulses_per_rev), c1 = cycles(after, ep.pulses_per_rev);
      enc.ticks[static_cast<std::size_t>(s)] = static_cast<int64_t>(std::floor(c1));
      enc.a[static_cast<std::size_t>(s)] = level_a(c1);
      enc.b[static_cast<std::size_t>(s)] = level_b(c1);
      if (record_edges && c0 != c1) add_edges(s, c0, c1, t0_ns, dt * 1e9);
    }
    if (edges.size() - first_edge > 1)
      std::stable_sort(
          edges.begin() + static_cast<std::ptrdiff_t>(first_edge), edges.end(),
          [](const EncoderEdge& x, const EncoderEdge& y) { return x.stamp_ns < y.stamp_ns; });

    walk_people(dt);
    t_ns += params.physics_step_ns;
    if (hook) hook(*outer);
  }

  /// Edges of both channels of wheel `s` between phases c0 and c1 (in cycles).
  void add_edges(int s, double c0, double c1, double t0_ns, double dt_ns) {
    const double lo = std::min(c0, c1), hi = std::max(c0, c1);
    const double dir = c1 > c0 ? 1.0 : -1.0;
    for (int ch = 0; ch < 2; ++ch) {
      const double offset = ch == 0 ? 0.0 : 0.25;
      // Channel edges sit at offset + k / 2.
      for (double k = std::ceil((lo - offset) * 2.0); offset + k / 2.0 <= hi; k += 1.0) {
        const double ce = offset + k / 2.0;
        if (ce <= lo || ce > hi) continue;
        EncoderEdge e;
        e.stamp_ns = static_cast<int64_t>(std::llround(t0_ns + (ce - c0) / (c1 - c0) * dt_ns));
        e.wheel = s;
        e.channel = ch;
        const double after = ce + dir * 1e-9;
        e.level = ch == 0 ? level_a(after) : level_b(after);
        edges.push_back(e);
      }
    }
  }

  /// Whether object `id` is a person who walked into the rover (held up against it).
  bool pressed_by_person(int id) const {
    const int i = id - scene.ids().first_person;
    return i >= 0 && i < static_cast<int>(walkers.size()) &&
           walkers[static_cast<std::size_t>(i)].pressing;
  }

  void walk_people(double dt) {
    const World& w = scene.world();
    if (w.people.empty()) return;
    footprint(rover.T_world_robot, 0.0, fp_scratch);
    const geom::Polygon& fp = fp_scratch;
    bool moved = false;
    for (std::size_t i = 0; i < w.people.size(); ++i) {
      const Person& q = w.people[i];
      Walker& k = walkers[i];
      PersonPose& pose = people[i];
      if (q.path_m.size() < 2 || q.speed_mps <= 0.0) continue;
      if (k.pause_left_s > 0.0) {
        k.pause_left_s -= dt;
        continue;
      }
      const Eigen::Vector2d to = q.path_m[k.target] - pose.position_m;
      const double dist = to.norm();
      const double stride = q.speed_mps * dt;
      const bool arrive = dist <= stride;
      const Eigen::Vector2d next =
          arrive ? q.path_m[k.target] : Eigen::Vector2d(pose.position_m + to * (stride / dist));
      const double heading = dist > 0.0 ? std::atan2(to.y(), to.x()) : pose.heading_rad;
      const double phase =
          std::fmod(pose.gait_phase_rad + 2.0 * kPi * std::min(dist, stride) / 1.4, 2.0 * kPi);
      if (q.yield) {
        // A person keeps clear of the rover: wait while it is close to the next position.
        const double reach = std::max(q.radius_m, 0.26);
        if (geom::distance_to_region(next, fp) < reach + q.yield_distance_m) continue;
      } else {
        // A person who does not give way walks on until the next step would put a leg or the
        // body into the rover, and waits there (pressed against it) until the rover moves.
        part_scratch.clear();
        scene.person_solids(i, PersonPose{next, heading, phase}, part_scratch);
        const bool blocked = detail::Scene::parts_meet(part_scratch, fp, params.rover.body_z_min_m,
                                                       params.rover.body_z_max_m);
        if (blocked && !k.pressing) ++person_contacts;
        k.pressing = blocked;
        if (blocked) continue;
      }
      pose.heading_rad = heading;
      pose.gait_phase_rad = phase;
      pose.position_m = next;
      moved = true;
      if (arrive) {
        k.pause_left_s = q.pause_s;
        const std::size_t n = q.path_m.size();
        if (q.loop) {
          k.target = (k.target + 1) % n;
        } else {
          if ((k.direction > 0 && k.target + 1 == n) || (k.direction < 0 && k.target == 0))
            k.direction = -k.direction;
          k.target = static_cast<std::size_t>(static_cast<long>(k.target) + k.direction);
        }
      }
    }
    if (moved) update_people_solids();
  }

  SonarReading sonar(int index) {
    const SonarParams& sp = params.sonar;
    require(index >= 0 && index < static_cast<int>(sp.mounts.size()),
            "Simulator::sonar: no sensor " + std::to_string(index));
    const Pose2D& pose = rover.T_world_robot;
    const detail::SolidSets sets{&scene.solids(), &people_solids};
    double range = 0.0;
    SonarReading out;
    const double noise = rng_sonar.gaussian(1.0) * sp.noise_m;
    const bool dropout = rng_sonar.uniform(0.0, 1.0) < sp.dropout_probability;
    const std::vector<double>* limits = real ? &sonar_cos_glancing : nullptr;
    // The `real` profile's random effects (drawn every reading so the stream stays aligned).
    const RealismParams& rp = params.real;
    const double u_drop = real ? rng_sonar_real.uniform(0.0, 1.0) : 1.0;
    const double u_short = real ? rng_sonar_real.uniform(0.0, 1.0) : 1.0;
    const double u_cross = real ? rng_sonar_real.uniform(0.0, 1.0) : 1.0;
    const double u_value = real ? rng_sonar_real.uniform(0.0, 1.0) : 0.0;
    int source = index;  // whose echo this sensor hears
    if (u_cross < rp.sonar_crosstalk_probability && sp.mounts.size() > 1) {
      // Crosstalk: the echo of a neighbour's ping (the next sensor, or the previous at the end).
      const int last = static_cast<int>(sp.mounts.size()) - 1;
      const bool lower = u_cross < 0.5 * rp.sonar_crosstalk_probability;
      source = index == 0 ? 1 : index == last ? last - 1 : (lower ? index - 1 : index + 1);
    }
    const SonarMount& ms = sp.mounts[static_cast<std::size_t>(source)];
    const bool echo =
        !dropout && !(u_drop < rp.sonar_dropout_probability) &&
        detail::sonar_echo(sets, to_world(pose, ms.x_m, ms.y_m),
                           pose.theta_rad + deg_to_rad(ms.yaw_deg), ms.z_m, sp, range, limits);
    if (echo) {
      range = std::max(sp.min_range_m, range + noise);
      if (range <= sp.max_range_m) {
        out.echo = true;
        out.range_m = range;
      }
    }
    if (u_short < rp.sonar_false_short_probability) {
      // A false short reading (electrical noise, a spurious early echo): uniform between the
      // minimum range and the true range (or 0.5 m without an echo).
      const double top = out.echo ? std::min(out.range_m, 0.5) : 0.5;
      out.echo = true;
      out.range_m = sp.min_range_m + u_value * std::max(0.0, top - sp.min_range_m);
    }
    out.echo_pulse_us =
        out.echo ? 2.0 * out.range_m / sp.speed_of_sound_mps * 1e6 : sp.no_echo_pulse_us;
    return out;
  }

  CliffReading cliff(int index) {
    const CliffParams& cp = params.cliff;
    require(index >= 0 && index < static_cast<int>(cp.mounts.size()),
            "Simulator::cliff: no sensor " + std::to_string(index));
    const CliffMount& m = cp.mounts[static_cast<std::size_t>(index)];
    const double floor_z = scene.floor_height(to_world(rover.T_world_robot, m.x_m, m.y_m));
    CliffReading out;
    out.floor_distance_m =
        std::clamp(m.z_m - floor_z + rng_cliff.gaussian(1.0) * cp.noise_m, 0.0, cp.max_range_m);
    out.cliff = out.floor_distance_m > cp.threshold_m;
    return out;
  }

  CompassReading compass() {
    const CompassParams& cp = params.compass;
    const World& w = scene.world();
    const Pose2D& pose = rover.T_world_robot;
    Eigen::Vector3d field(w.field_horizontal_gauss * std::cos(w.magnetic_north_rad),
                          w.field_horizontal_gauss * std::sin(w.magnetic_north_rad),
                          -w.field_down_gauss);
    if (cp.disturbances) {
      const Eigen::Vector2d p(pose.x_m, pose.y_m);
      for (const MagneticDisturbance& d : w.magnetic_disturbances) {
        const double k = std::exp(-(p - d.center_m).squaredNorm() / (d.radius_m * d.radius_m));
        field.head<2>() += k * d.field_gauss;
      }
    }
    // Into the sensor frame (rotated by the heading plus the mounting bias).
    const double yaw = pose.theta_rad + deg_to_rad(cp.bias_deg);
    const Eigen::Matrix3d R_sensor_world =
        Eigen::AngleAxisd(-yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const double sigma = w.field_horizontal_gauss * deg_to_rad(cp.noise_deg);
    CompassReading out;
    out.field_gauss = R_sensor_world * field + cp.hard_iron_gauss;
    for (int i = 0; i < 3; ++i) out.field_gauss[i] += rng_compass.gaussian(1.0) * sigma;
    out.heading_rad =
        wrap_angle(w.magnetic_north_rad - std::atan2(out.field_gauss.y(), out.field_gauss.x()));
    for (int i = 0; i < 3; ++i) {
      const double c = std::round(out.field_gauss[i] * cp.gain_lsb_per_gauss);
      out.raw[static_cast<std::size_t>(i)] =
          (c < -2048.0 || c > 2047.0) ? int16_t{-4096} : static_cast<int16_t>(c);
    }
    return out;
  }

  Simulator* outer = nullptr;
};

Simulator::Simulator(World world, SimParams params)
    : impl_(std::make_unique<Impl>(std::move(world), std::move(params))) {
  impl_->outer = this;
}

Simulator::~Simulator() = default;

const World& Simulator::world() const {
  return impl_->scene.world();
}
const SimParams& Simulator::params() const {
  return impl_->params;
}
int64_t Simulator::time_ns() const {
  return impl_->t_ns;
}
void Simulator::step() {
  impl_->step();
}
void Simulator::advance_to(int64_t t_ns) {
  while (impl_->t_ns < t_ns) impl_->step();
}
void Simulator::advance(int64_t duration_ns) {
  advance_to(impl_->t_ns + duration_ns);
}
void Simulator::set_step_hook(StepHook hook) {
  impl_->hook = std::move(hook);
}
void Simulator::set_motor_inputs(const MotorDriverInput& left, const MotorDriverInput& right) {
  impl_->in_left = left;
  impl_->in_right = right;
}
std::pair<MotorDriverInput, MotorDriverInput> Simulator::motor_inputs() const {
  return {impl_->in_left, impl_->in_right};
}
const RoverState& Simulator::rover() const {
  return impl_->rover;
}
const Pose2D& Simulator::true_pose() const {
  return impl_->rover.T_world_robot;
}
void Simulator::teleport(const Pose2D& pose) {
  const std::string why = impl_->pose_problem(pose);
  require(why.empty(), "Simulator::teleport: the pose " + Impl::describe(pose) + " " + why);
  RoverState& r = impl_->rover;
  r.T_world_robot = pose;
  r.T_world_robot.theta_rad = wrap_angle(pose.theta_rad);
  r.v_left_mps = r.v_right_mps = r.v_mps = r.omega_radps = 0.0;
  r.in_contact = r.fallen = false;
  r.wheels_over_ledge = 0;
  impl_->motor_v[0] = impl_->motor_v[1] = 0.0;
}
bool Simulator::pose_is_free(const Pose2D& pose) const {
  return impl_->pose_problem(pose).empty();
}
std::vector<Pose2D> Simulator::random_free_poses(int count, uint64_t seed) const {
  require(count >= 1 && count <= 1'000'000, "Simulator::random_free_poses: count must be 1..1e6");
  const geom::Bounds b = geom::bounds(impl_->scene.world().room.polygon_m);
  cv::RNG rng(detail::stream_seed(seed, 13));
  std::vector<Pose2D> poses;
  for (int attempt = 0; attempt < 1000 * count && static_cast<int>(poses.size()) < count;
       ++attempt) {
    const Pose2D p{rng.uniform(b.x0, b.x1), rng.uniform(b.y0, b.y1), rng.uniform(-kPi, kPi)};
    if (pose_is_free(p)) poses.push_back(p);
  }
  require(!poses.empty(), "Simulator::random_free_poses: no free pose in world '" +
                              impl_->scene.world().name + "'");
  return poses;
}
int Simulator::collisions() const {
  return impl_->collisions;
}
int Simulator::person_contacts() const {
  return impl_->person_contacts;
}
const EncoderTruth& Simulator::encoder_truth() const {
  return impl_->encoder_truth;
}
int Simulator::falls() const {
  return impl_->falls;
}
int Simulator::wheel_drops() const {
  return impl_->wheel_drops;
}
double Simulator::distance_travelled_m() const {
  return impl_->distance_m;
}
const std::vector<PersonPose>& Simulator::people() const {
  return impl_->people;
}
SonarReading Simulator::sonar(int index) {
  return impl_->sonar(index);
}
CliffReading Simulator::cliff(int index) {
  return impl_->cliff(index);
}
CompassReading Simulator::compass() {
  return impl_->compass();
}
const EncoderState& Simulator::encoders() const {
  return impl_->enc;
}
void Simulator::set_record_encoder_edges(bool on) {
  impl_->record_edges = on;
  if (!on) impl_->edges.clear();
}
void Simulator::take_encoder_edges(std::vector<EncoderEdge>& edges) {
  edges.clear();
  edges.swap(impl_->edges);
}
StereoRenderer& Simulator::renderer() {
  if (!impl_->renderer)
    impl_->renderer =
        std::make_unique<StereoRenderer>(impl_->scene.world(), effective_camera(impl_->params),
                                         detail::stream_seed(impl_->params.seed, 5));
  return *impl_->renderer;
}
void Simulator::render(StereoRender& out, const RenderRequest& request) {
  renderer().render(impl_->rover.T_world_robot, impl_->people, impl_->t_ns, out, request);
}
const StereoRig& Simulator::rig() const {
  return impl_->rig;
}
const GroundTruth& Simulator::ground_truth() const {
  return impl_->truth;
}

}  // namespace svnav::sim
