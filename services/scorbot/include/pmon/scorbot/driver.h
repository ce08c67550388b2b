#pragma once
// The Scorbot driver: the state machine (state_machine.h), the command watchdog, point moves,
// safety stops, sensor fault injection and the simulation clock, around one Backend. The gRPC
// service (server.h) is a thin edge over this class; tests drive it directly and step its clock.
//
// Clock: the driver owns the simulation clock. It advances only in Step(), one sensor period
// (2 ms, 500 Hz) per sample; sample k after a reset is stamped k · 2 ms. Who calls Step and how
// fast (real time or back to back) is the caller's business (server.h's CellClock).
//
// Watchdog: a velocity motion stops (MOVING → READY, STOP_REASON_WATCHDOG, watchdog_trips + 1)
// when the newest command is older than DriverOptions::watchdog_timeout_s on the simulation
// clock. In real time that clock runs with the wall clock, so this is the usual watchdog.
// A point move started for a client (MoveTo with a client id, as the service does with each
// caller's connection) is leased the same way: it stops (STOP_REASON_WATCHDOG) when that client
// has not been Heard() for DriverOptions::move_lease_s — any call of its connection counts, and
// the service hears an open sensor stream at every batch — so a move whose client vanished ends
// within the lease. MoveTo without a client id (tests, in-process callers) has no lease.
//
// Safety stops (back ends whose motion changes the signal): a force above force_limit_n or a
// measured pose outside the workspace during a motion enters FAULT.
//
// Validation and errors: every command is validated before it changes anything; errors are
// absl::Status with canonical codes and messages naming the field and value (proto/pmon/v1/
// scorbot.proto lists them). A refused command changes nothing, except that a bad velocity
// command from the stream that owns the motion also stops the arm (STOP_REASON_BAD_COMMAND).
//
// Threading: every public method locks one mutex, so any thread may call any method.
// Allocation: Step does not allocate (unless a fault message is made); the others may.

#include <cstdint>
#include <memory>
#include <mutex>
#include <span>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "pmon/scorbot/backend.h"
#include "pmon/scorbot/fault_injector.h"
#include "pmon/scorbot/state_machine.h"
#include "pmon/v1/scorbot.pb.h"

namespace pmon::scorbot {

struct DriverOptions {
  double watchdog_timeout_s = 0.1;
  // Limits of the commanded twist. The Scorbot ER-V plus moves its tool at up to ~0.6 m/s; a
  // workpiece in contact is driven far slower, so the driver keeps commands under these.
  double max_linear_speed = 0.25;      // m/s
  double max_angular_speed = 1.0;      // rad/s
  double force_limit_n = 250.0;        // protective stop on |(fx, fy, fz)|, N
  double default_angular_speed = 0.5;  // rad/s, point moves that leave it 0
  double move_lease_s = 1.0;           // a point move's client must be heard this often, s

  // INVALID_ARGUMENT naming the option when one is not finite and > 0.
  absl::Status Validate() const;
};

// One step of the cell: the (fault-injected) sample, the ground-truth contact state (task state
// index or −1), and the driver's state after it.
struct StepRecord {
  Sample sample;
  int contact_state = -1;
  State state = State::kBoot;
  pmon::v1::MotionMode mode = pmon::v1::MOTION_MODE_NONE;
};

// A twist a caller holds for the duration of a Step call (lock-step velocity control): each
// sample counts as a fresh command from `owner`.
struct HeldTwist {
  std::uint64_t owner = 0;
};

class Driver {
 public:
  // Point-move arrival: within kArrivalPosition of the target position and kArrivalAngle of its
  // angle (0.5 mm and 0.3°: under the Scorbot's repeatability of ±0.5 mm at the tool).
  static constexpr double kArrivalPosition = 0.5e-3;  // m
  static constexpr double kArrivalAngle = 5e-3;       // rad
  // Proportional gain of the point-move loop on the pose error, saturated at the move's speed.
  static constexpr double kMoveGain = 8.0;  // 1/s

  Driver(std::unique_ptr<Backend> backend, DriverOptions options);

  // BOOT → UNHOMED after the back end starts a nominal episode; → FAULT if that fails (returned).
  absl::Status Boot();

  absl::Status ServoOn();
  absl::Status ServoOff();
  absl::Status Home();
  absl::Status Abort();
  absl::Status ClearFault();

  // Velocity streaming from `owner` (any id unique per stream, > 0). Starts a velocity motion
  // (READY → MOVING) or updates the owner's setpoint; refreshes the watchdog.
  absl::Status SetVelocity(std::uint64_t owner, const pmon::v1::Twist2& twist);
  // The owner's stream ended: stops its motion, if it still has one, with `reason`.
  void ReleaseVelocity(std::uint64_t owner, pmon::v1::StopReason reason);

  // The longest MoveToRequest.timeout_s accepted (an hour: far beyond any move in the cell, and
  // far inside the int64 nanosecond clock).
  static constexpr double kMaxMoveTimeoutS = 3600.0;
  // A point move; `client` (> 0: the caller's id, e.g. a hash of its connection) leases it, 0 does
  // not. A new move replaces the lease.
  absl::Status MoveTo(const pmon::v1::MoveToRequest& request, std::uint64_t client = 0);
  // `client` is alive: refreshes the lease of its point move, if it has one.
  void Heard(std::uint64_t client);
  absl::Status Reset(const pmon::v1::ResetScenarioRequest& request);
  absl::Status InjectFault(const pmon::v1::InjectFaultRequest& request);
  void ClearInjectedFaults();

  static constexpr std::uint64_t kAnyEpisode = UINT64_MAX;
  // Advances the clock by up to out.size() samples and records them. Returns how many were made:
  // fewer only when the back end ran out (a replay's end; exhausted() then turns true), none
  // when `episode` is given and a reset has started another one (a stream must not run on into
  // the next episode).
  int Step(std::span<StepRecord> out, const HeldTwist* hold = nullptr,
           std::uint64_t episode = kAnyEpisode);

  pmon::v1::RobotState GetState() const;
  State state() const;
  bool exhausted() const;
  std::int64_t now_ns() const;
  std::uint64_t episode() const;                              // + 1 at each successful Reset
  const TaskModel& task() const { return backend_->task(); }  // immutable
  std::string_view backend_name() const { return backend_->name(); }
  std::int64_t sample_period_ns() const { return backend_->sample_period_ns(); }  // immutable
  const DriverOptions& options() const { return options_; }

 private:
  absl::Status Apply(Trigger t);           // the transition, or its error
  void Stop(pmon::v1::StopReason reason);  // zero twist, mode NONE, MOVING → READY
  void EnterFault(std::string why);
  absl::Status ValidateTwist(const pmon::v1::Twist2& t, const std::string& what) const;

  mutable std::mutex mu_;
  std::unique_ptr<Backend> backend_;
  const DriverOptions options_;
  const std::int64_t watchdog_ns_;

  State state_ = State::kBoot;
  bool servo_on_ = false;
  bool homed_ = false;
  pmon::v1::MotionMode mode_ = pmon::v1::MOTION_MODE_NONE;
  pmon::v1::StopReason last_stop_ = pmon::v1::STOP_REASON_NONE;
  std::string fault_;
  Twist setpoint_;
  std::uint64_t velocity_owner_ = 0;
  std::int64_t last_command_ns_ = 0;
  // Point move.
  Pose target_;
  double move_speed_ = 0.0, move_angular_speed_ = 0.0;
  std::int64_t move_deadline_ns_ = 0;
  std::uint64_t move_client_ = 0;  // 0: no lease
  std::int64_t move_heard_ns_ = 0;
  const std::int64_t move_lease_ns_;

  FaultInjector faults_;
  std::uint64_t samples_ = 0;               // since the last reset
  std::int64_t now_ns_ = -backend_->sample_period_ns();  // stamp of the newest sample; none yet
  std::uint64_t watchdog_trips_ = 0;
  std::uint64_t velocity_commands_ = 0;
  std::uint64_t episode_ = 0;
  bool exhausted_ = false;
  int contact_state_ = -1;
};

pmon::v1::DriverState ToProto(State s);

}  // namespace pmon::scorbot
