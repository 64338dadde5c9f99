// The simulation: a world, the rover in it, its sensors and camera, advancing in fixed physics
// steps. Deterministic: the same world, parameters and seed give the same run, whatever the
// order and rate at which sensors are read (each sensor draws from its own random stream).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <utility>
#include <vector>

#include "svnav/sim/camera_model.hpp"
#include "svnav/sim/ground_truth.hpp"
#include "svnav/sim/realism.hpp"
#include "svnav/sim/renderer.hpp"
#include "svnav/sim/rover.hpp"
#include "svnav/sim/sensors.hpp"
#include "svnav/sim/world.hpp"

namespace svnav::sim {

/// Everything about the simulated robot (the world file describes only the environment).
/// A default-constructed SimParams is the `real` profile: the plain fields below plus the
/// effects of `real` (see realism.hpp); set realism = Realism::kIdeal for exact truth.
struct SimParams {
  Realism realism = Realism::kReal;     ///< profile: kReal adds `real`'s effects, kIdeal not
  RealismParams real;                   ///< magnitudes of the real profile (used under kReal)
  SimCameraParams camera;               ///< stereo rig
  RoverParams rover;                    ///< drive and footprint
  SonarParams sonar;                    ///< ultrasound sensors
  CliffParams cliff;                    ///< IR cliff sensors
  CompassParams compass;                ///< magnetometer
  EncoderParams encoders;               ///< free-wheel encoders
  int64_t physics_step_ns = 1'000'000;  ///< fixed physics time step, 0.1..10 ms
  uint64_t seed = 1;                    ///< seeds every random stream (noise, slip, camera)

  /// Throws Error naming the first field that breaks its rule (also of the nested structs).
  void validate() const;
};

/// The camera the simulation renders with: params.camera, and under the `real` profile (with
/// RealismParams::camera) the robot's own camera imperfections drawn from params.seed on top.
SimCameraParams effective_camera(const SimParams& params);

/// One simulated run. Not thread-safe.
class Simulator {
 public:
  /// Called after every physics step (for models that run at the physics rate, e.g. a
  /// firmware bridge exchanging pin levels).
  using StepHook = std::function<void(Simulator&)>;

  /// Throws Error when the world or parameters are invalid or the start pose collides.
  Simulator(World world, SimParams params = {});
  ~Simulator();
  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;

  const World& world() const;
  const SimParams& params() const;

  // ---- time ----
  /// Simulated time since the start, nanoseconds (a multiple of physics_step_ns).
  int64_t time_ns() const;
  /// Advances one physics step.
  void step();
  /// Steps until time_ns() >= t_ns (no-op when already there).
  void advance_to(int64_t t_ns);
  /// Advances by `duration_ns` (rounded up to whole steps).
  void advance(int64_t duration_ns);
  /// Installs (or clears, with an empty function) the hook called after every step.
  void set_step_hook(StepHook hook);

  // ---- rover ----
  /// Motor driver inputs, held until changed (as the driver's pins are).
  void set_motor_inputs(const MotorDriverInput& left, const MotorDriverInput& right);
  /// The inputs currently applied.
  std::pair<MotorDriverInput, MotorDriverInput> motor_inputs() const;
  /// True rover state.
  const RoverState& rover() const;
  /// True pose (rover().T_world_robot).
  const Pose2D& true_pose() const;
  /// Puts the rover at `pose` at rest (for tests and frame sampling); clears contact and fall
  /// state but not the counters. Throws Error when the pose collides or is over a ledge.
  void teleport(const Pose2D& pose);
  /// Whether the rover could stand at `pose` (inside the room, touching nothing, no wheel over
  /// a ledge; people at their current positions).
  bool pose_is_free(const Pose2D& pose) const;
  /// `count` poses where the rover could stand, uniformly spread over the room with uniform
  /// headings (deterministic for a seed): scenes for rendering-based tests and scoring. Fewer
  /// only when 1000 * count random tries found fewer; throws Error when none is found.
  std::vector<Pose2D> random_free_poses(int count, uint64_t seed) const;
  /// Collisions so far: steps in which the rover's own motion was blocked while not already in
  /// contact (RoverState::in_contact). The rover driving into a person counts; a person who does
  /// not yield (Person::yield false) and walks into the rover does not (person_contacts), and
  /// neither does the rover pushing against such a person while the person presses on it.
  int collisions() const;
  /// Times a person who does not yield walked into the rover (its next step was blocked by the
  /// rover's footprint after a free step): contacts that are not the rover's collisions.
  int person_contacts() const;
  /// The true encoder wheels (per-robot errors of the `real` profile drawn from the seed).
  const EncoderTruth& encoder_truth() const;
  /// Falls over a ledge so far (0 or 1: a fallen rover stays down). See RoverState::fallen.
  int falls() const;
  /// Times a wheel went over a drop-off edge (more wheels over a ledge than the step before),
  /// whether or not the rover tipped: near misses at an edge.
  int wheel_drops() const;
  /// Path length travelled by the robot origin, metres.
  double distance_travelled_m() const;

  // ---- people ----
  /// Where each World::people entry is now.
  const std::vector<PersonPose>& people() const;

  // ---- sensors (each call draws fresh noise) ----
  /// Ultrasound sensor `index` (order of SonarParams::mounts) at the current instant.
  SonarReading sonar(int index);
  /// Cliff sensor `index` (order of CliffParams::mounts).
  CliffReading cliff(int index);
  /// Compass at the current instant.
  CompassReading compass();
  /// Encoder state after the last step.
  const EncoderState& encoders() const;
  /// Enables recording of every encoder edge (off by default; the record grows until drained).
  void set_record_encoder_edges(bool on);
  /// Moves the recorded edges (in time order) into `edges` (cleared first).
  void take_encoder_edges(std::vector<EncoderEdge>& edges);

  // ---- camera and ground truth ----
  /// Renders the stereo pair at the current state (the renderer is created on first use).
  void render(StereoRender& out, const RenderRequest& request = {});
  /// The renderer (created on first use).
  StereoRenderer& renderer();
  /// True calibration of the simulated rig (true_rig(effective_camera(params()))).
  const StereoRig& rig() const;
  /// Ground truth of the static world.
  const GroundTruth& ground_truth() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace svnav::sim
