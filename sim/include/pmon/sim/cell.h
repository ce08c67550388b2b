#pragma once
// The simulated Scorbot cell: MuJoCo 2.2.2 physics of a planar 3R arm (the Scorbot ER-V plus in its
// vertical plane: shoulder, elbow, wrist pitch), a compliant wrist with a JR3-like F/T sensor, the
// gripped workpiece and the fixture of a task file (tasks/*.textproto), with friction.
//
// Frames and units (SI throughout). The task frame has x right, y up (gravity −y), z out of the
// plane; the MuJoCo world frame is the task frame. Workpiece poses are the pose of its body frame
// (the frame its vertices are written in) in the task frame: x, y in m, theta in rad (CCW).
// Cartesian velocity commands are the twist of the workpiece at its grasp point, task frame:
// vx, vy in m/s, wz in rad/s.
//
// Control (what a real ACL controller plus a host PC would do):
//   * closed-loop inverse kinematics (Chiacchio et al. 1991): q̇_d = J⁻¹(q)·(v_c + K·(x_d − x(q)))
//     with x_d the integral of v_c; x(q) is the rigid-arm forward kinematics of the grasp point
//     (the robot does not see the wrist's deflection);
//   * accommodation (damping control, Whitney 1977): v_c = v_cmd + A·W, W the gravity-compensated,
//     low-passed physical wrench at the grasp point, so that a commanded velocity into a surface
//     settles at a contact force |v_n|/A instead of growing without bound;
//   * PI joint velocity loops at the physics rate, torque-limited.
//
// Sensor. A MuJoCo force/torque sensor pair on a site at the flange measures the interaction force
// between the wrist and the compliant gripper subtree (gripper + workpiece); the compliance is a
// stiff spring–damper (two slides and a hinge) between flange and gripper, so impacts ring like a
// real wrist. Sampled at 500 Hz as the mean of the physics steps since the last sample
// (the ADC's averaging), then: tare at Reset (tool weight removed, as an operator biases a JR3),
// a per-reset random bias, white noise, quantisation to counts, saturation at full scale. The
// reported wrench is the force the environment exerts on the tool, in the task frame, moment about
// the sensor site (Fx, Fy, Mz carry the planar signal; Fz, Mx, My are ~0 plus noise).
//
// Ground truth. At every physics step MuJoCo's contact list is mapped to the task's (vertex,
// surface) pairs (contact_map.h) and the contact state is debounced (kDebounceS): an event is
// labelled when a new known state has held for kDebounceS; its onset is the first physics step at
// which the raw contact set left the previous state.
//
// Threading: a Cell is not thread-safe; use one per thread (each owns its mjModel and mjData).
// Allocation: Create and Reset allocate; SetCartesianVelocity does not; Step/StepToNextSample
// allocate only in the labeller (the contact keys: a few short strings per step while in contact).

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/framework/signal.h"
#include "pmon/framework/task_model.h"
#include "pmon/geometry/contact_map.h"
#include "pmon/geometry/planar.h"
#include "pmon/sim/physical_fault.h"
#include "pmon/v1/dataset.pb.h"

struct mjModel_;
struct mjData_;

namespace pmon::sim {

// The planar types and the contact mapper are pmon::geometry's (geometry/include/pmon/geometry/).
using geometry::ContactMapper;
using geometry::Pose;
using geometry::Twist;
using geometry::Vec2;

// Arm geometry and dynamics. Link lengths: Eshed Scorbot ER-V (plus) — docs/simulation.md names the
// source. The planar arm's shoulder sits at `base` in the task frame.
struct ArmParams {
  Vec2 base = {-0.30, 0.28};    // shoulder axis, task frame, m (0.33 m above the table)
  double upper_arm_m = 0.2211;  // shoulder → elbow
  double forearm_m = 0.2211;    // elbow → wrist pitch
  double tool_m = 0.1431;       // wrist pitch → grasp point (gripper)
  double flange_m = 0.06;       // wrist pitch → F/T sensor (flange)
  double upper_arm_kg = 2.0, forearm_kg = 1.5, wrist_kg = 0.4, gripper_kg = 0.3;
  double joint_damping = 0.3;                              // N·m·s/rad, gearbox viscous friction
  double armature = 0.02;                                  // kg·m², reflected rotor inertia
  std::array<double, 3> torque_limit = {40.0, 25.0, 8.0};  // N·m
  std::array<double, 3> kp = {40.0, 25.0, 6.0};            // N·m·s/rad
  std::array<double, 3> ki = {800.0, 500.0, 240.0};        // N·m/rad
  // Drive torque ripple (gear mesh / motor cogging of the geared DC motors): τ = a·sin(n·G·q + φ),
  // G the gear ratio, n ripple periods per motor turn, φ drawn at Reset. It makes the wrench
  // fluctuate while the arm moves (friction-like "texture" when sliding), as on the real arm.
  std::array<double, 3> gear_ratio = {127.1, 127.1, 65.5};
  int ripple_periods = 6;
  std::array<double, 3> ripple_nm = {0.25, 0.15, 0.03};
  std::array<double, 3> q_min = {-2.7, -2.3, -3.2};  // rad, Scorbot-like limits
  std::array<double, 3> q_max = {2.7, 2.3, 3.2};
};

// Compliant wrist (spring–damper between flange and gripper) and the contact model.
struct WristParams {
  double k_lin = 2.0e5;  // N/m   → ~100 Hz ringing with gripper + workpiece (0.45 kg)
  double c_lin = 60.0;   // N·s/m (damping ratio ≈ 0.1)
  double k_rot = 500.0;  // N·m/rad
  double c_rot = 0.25;   // N·m·s/rad (damping ratio ≈ 0.1)
};

struct ControlParams {
  double clik_gain = 40.0;         // K of the closed-loop IK, 1/s
  double accommodation = 5.0e-4;   // A, (m/s)/N
  double accommodation_rot = 0.0;  // (rad/s)/(N·m): 0 — orientation held (friction moments
                                   // would otherwise tilt a flat tip off the surface)
  double wrench_filter_hz = 30.0;  // low-pass on the wrench the controller uses
  double max_speed = 0.25;         // |v| limit, m/s
  double max_rate = 1.5;           // |wz| limit, rad/s
};

// JR3-like sensor model.
struct SensorParams {
  double noise_force_n = 0.08;     // σ of white noise, N (× ScenarioParameters.noise_scale)
  double noise_torque_nm = 0.004;  // σ, N·m
  double bias_force_n = 0.3;       // σ of the per-reset bias, N
  double bias_torque_nm = 0.01;
  // Thermal bias drift (off by default): per reset a drift rate of σ bias_drift_n_per_s (N/s;
  // moments at the bias_torque_nm / bias_force_n ratio of it) and the time since the last tare,
  // uniform in [0, kMaxTareAgeS]; the bias grows by rate × (tare age + time since the reset).
  double bias_drift_n_per_s = 0.0;
  double full_scale_force_n = 200.0;  // saturation, N
  double full_scale_torque_nm = 20.0;
  int bits = 14;  // counts over ±full scale
};

struct CellOptions {
  double physics_hz = 2000.0;
  double sensor_hz = 500.0;
  double contact_timeconst_s = 0.004;  // MuJoCo solref[0] at stiffness_scale 1 (÷ sqrt(scale))
  double contact_dampratio = 1.0;
  ArmParams arm;
  WristParams wrist;
  ControlParams control;
  SensorParams sensor;
  // A physical fault built into the model (physical_fault.h); its magnitudes come from the
  // scenario at each Reset.
  PhysicalFault fault = PhysicalFault::kNone;
};

inline constexpr double kMaxTareAgeS = 60.0;  // bias drift: the sensor was tared ≤ 1 min ago

inline constexpr double kDebounceS = 0.010;  // a contact set must hold 10 ms to count (chatter of
                                             // soft contacts at first touch lasts a few ms)

// A labelled change of the contact state.
struct LabelledEvent {
  int from = -1, to = -1;       // state indices (TaskModel)
  std::int64_t onset_step = 0;  // physics step of the onset since Reset
  double onset_s = 0.0;         // time since Reset
};

// Fault injection on the sensor output (for the driver service and robustness tests).
struct FaultConfig {
  std::int64_t dropout_samples = 0;  // the next n samples are NaN (sensor dropout)
  double spike_n = 0.0;              // add a spike of this size (N, on Fx/Fy) to the next sample
  bool saturate = false;             // clamp to ±saturate_at on every axis while set
  double saturate_at_n = 20.0;
};

class Cell {
 public:
  // Builds the MJCF model from the task's geometry (workpiece and fixture convex pieces must be
  // axis-aligned rectangles in their body frames: MuJoCo boxes give multi-point face contacts),
  // loads it and resets to the task's initial pose. INVALID_ARGUMENT names the field.
  static absl::StatusOr<std::unique_ptr<Cell>> Create(const TaskModel& task,
                                                      const pmon::v1::ScenarioParameters& params,
                                                      const CellOptions& options = {});
  ~Cell();
  Cell(const Cell&) = delete;
  Cell& operator=(const Cell&) = delete;

  // Puts the arm (by inverse kinematics, elbow up) where the workpiece is at `pose`, at rest, with
  // the scenario's friction, contact stiffness, noise scale and seed; zeroes time, the command,
  // the controller state and the labeller (whose state becomes the one at `pose`). OUT_OF_RANGE
  // if the pose is outside the workspace.
  absl::Status Reset(const Pose& pose, const pmon::v1::ScenarioParameters& params);
  // Reset to the task's initial pose (the Home position of the driver).
  absl::Status Home();

  // Commanded twist of the workpiece at the grasp point (task frame); held until changed.
  // INVALID_ARGUMENT on NaN/inf or beyond the speed limits.
  absl::Status SetCartesianVelocity(const Twist& v);

  // Advances the physics by n steps (1/physics_hz each).
  void Step(int n = 1);
  // Advances to the next sensor sample and returns it (stamp, wrench, motion).
  const Sample& StepToNextSample();

  const Sample& sample() const { return sample_; }
  std::int64_t sample_count() const { return sample_count_; }
  double time_s() const;
  std::int64_t step_count() const { return steps_; }

  // Joint positions and velocities (shoulder, elbow, wrist pitch), rad and rad/s.
  std::array<double, 3> joint_positions() const;
  std::array<double, 3> joint_velocities() const;
  // True workpiece pose (physics, includes the wrist's deflection).
  Pose workpiece_pose() const;
  // Noise-free physical wrench at the sensor (task frame, tare removed): Fx, Fy, Mz.
  std::array<double, 3> physical_wrench() const { return wrench_phys_; }

  // Ground truth: the contacts now (raw, every step) and the debounced state (-1 = a contact set
  // that is no state of the task). `TakeEvent` returns and clears the last labelled event.
  const std::vector<std::string>& raw_contacts() const { return raw_keys_; }
  int raw_state() const { return raw_state_; }
  int contact_state() const { return label_state_; }
  std::optional<LabelledEvent> TakeEvent();
  // Physics steps the raw set has been an unknown (non-task) set without interruption.
  std::int64_t unknown_steps() const { return unknown_run_; }

  // Workspace check: can the arm put the workpiece at `pose` within its joint limits?
  bool InWorkspace(const Pose& pose) const;

  // Collision fault: puts the unmodelled box's centre at `center` (task frame, m) until the next
  // Reset (which parks it out of reach). FAILED_PRECONDITION unless built with kCollision.
  absl::Status PlaceObstacle(const Vec2& center);
  // True while the part touches the unmodelled box (this physics step).
  bool obstacle_contact() const { return obstacle_contact_; }

  FaultConfig& faults() { return faults_; }
  const TaskModel& task() const { return task_; }
  const ContactMapper& mapper() const { return mapper_; }
  const CellOptions& options() const { return options_; }
  int steps_per_sample() const { return steps_per_sample_; }

 private:
  Cell(const TaskModel& task, const CellOptions& options);
  absl::Status Build();
  void ControlStep();
  void SenseStep();
  void LabelStep();
  void EmitSample();
  bool Ik(const Pose& pose, std::array<double, 3>* q) const;
  std::array<double, 3> GraspFk(const std::array<double, 3>& q) const;  // x, y, phi (tool angle)
  std::array<double, 6> RawWrenchTask() const;  // physics F/T (force env→tool), task frame
  std::array<double, 6> GravityWrench() const;  // the tool's weight as the sensor sees it

  TaskModel task_;
  CellOptions options_;
  ContactMapper mapper_;
  mjModel_* m_ = nullptr;
  mjData_* d_ = nullptr;
  pmon::v1::ScenarioParameters params_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> gauss_{0.0, 1.0};

  int steps_per_sample_ = 4;
  std::int64_t steps_ = 0, sample_count_ = 0;
  Twist cmd_;
  std::array<double, 3> x_des_{}, integ_{}, ripple_phase_{};
  std::array<double, 3> wrench_filt_{};  // Fx, Fy, Mz at the grasp point, for accommodation
  std::array<double, 3> wrench_phys_{};
  std::array<double, 6> accum_{};
  std::array<double, 6> tare_{}, bias_{}, drift_{};  // drift_: bias rate per axis, unit/s
  int accum_n_ = 0;
  Sample sample_;
  FaultConfig faults_;

  // Model indices.
  int jnt_q_[3] = {0, 0, 0}, dof_q_[3] = {0, 0, 0};
  int sens_force_adr_ = 0, sens_torque_adr_ = 0, site_ = 0, wp_body_ = 0, grip_body_ = 0;
  std::vector<int> wp_geoms_, fix_geoms_;
  double tool_mass_ = 0.0;
  // Physical faults: the workpiece's nominal placement in the gripper (misgrasp offsets it), the
  // slip joints' dofs, the obstacle's mocap index.
  double wp_pos0_[3] = {0, 0, 0}, wp_quat0_[4] = {1, 0, 0, 0};
  int slip_dof_[2] = {-1, -1}, obstacle_mocap_ = -1, obstacle_body_ = -1;
  bool obstacle_contact_ = false;

  // Labeller.
  std::vector<Vec2> points_;  // contact points, task frame
  std::vector<std::string> raw_keys_;
  int raw_state_ = -1, label_state_ = -1, cand_state_ = -2;
  std::int64_t cand_since_ = 0, left_at_ = -1, unknown_run_ = 0;
  std::optional<LabelledEvent> event_;
};

}  // namespace pmon::sim
