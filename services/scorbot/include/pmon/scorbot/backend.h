#pragma once
// The one C++ interface behind which the Scorbot driver's back ends sit: the MuJoCo simulated
// cell (sim_backend.h) and the replay of a recorded log (replay_backend.h). The real Eshed ACL
// controller (ASCII over RS-232) has no back end: it could not be tested here (docs/scorbot.md).
//
// Frames and units: poses and twists are the workpiece's (its body frame at the grasp point), in
// the task frame of the task file (x right, y up), in m, rad, m/s, rad/s. Wrenches in N and N·m.
//
// Threading: a back end is used by one thread at a time (the Driver serialises every call under
// its mutex). Allocation: SetTwist, Step, pose and contact_state are the hot path and must not
// allocate; Reset, CheckWorkspace and contacts may.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "pmon/framework/signal.h"
#include "pmon/framework/task_model.h"
#include "pmon/geometry/planar.h"
#include "pmon/v1/dataset.pb.h"

namespace pmon::scorbot {

inline constexpr double kSampleRateHz = 500.0;
inline constexpr std::int64_t kSamplePeriodNs = 2'000'000;

// The planar pose and twist are pmon::geometry's (pmon/geometry/planar.h): here the workpiece's
// pose and the twist of its grasp point.
using geometry::Pose;
using geometry::Twist;

// A new episode, validated by the driver for finiteness; the back end checks the rest.
struct Episode {
  bool has_initial_pose = false;
  Pose initial_pose;  // when has_initial_pose; else the task's initial_pose
  bool has_scenario = false;
  pmon::v1::ScenarioParameters scenario;  // when has_scenario; else the nominal scenario
  std::uint64_t seed = 0;
  std::uint64_t replay_start = 0;
};

class Backend {
 public:
  virtual ~Backend() = default;

  virtual std::string_view name() const = 0;  // "sim", "replay"
  // False when commands are acknowledged but do not change the signal (replay).
  virtual bool motion_changes_signal() const = 0;
  virtual const TaskModel& task() const = 0;
  // The sensor period of the stream, ns: the simulation's 2 ms; a replay's log's own.
  virtual std::int64_t sample_period_ns() const { return kSamplePeriodNs; }

  // Starts a new episode. INVALID_ARGUMENT names a scenario field the back end does not know or
  // cannot honour, with its value. The back end's own clock restarts.
  virtual absl::Status Reset(const Episode& episode) = 0;
  // OK when the workpiece may be driven to `p`; OUT_OF_RANGE naming the coordinate otherwise.
  virtual absl::Status CheckWorkspace(const Pose& p) const = 0;

  // Homing: BeginHoming starts it; HomingComplete turns true once the arm is at its home pose
  // (checked after each Step).
  virtual void BeginHoming() = 0;
  virtual bool HomingComplete() const = 0;

  // The Cartesian velocity setpoint, held until the next call (zero stops the arm).
  virtual void SetTwist(const Twist& twist) = 0;
  // Advances one sensor period and writes the new sample (wrench; pose/twist or NaN) and the
  // ground-truth contact state (a task state index, −1 when the contacts match no state or are
  // unknown). Returns false, writing nothing, when there are no more samples (a replay's end).
  virtual bool Step(Sample* out, int* contact_state) = 0;
  // The measured pose now (NaN members when unmeasured).
  virtual Pose pose() const = 0;
  // Ground truth now: "edge/surface" keys, sorted (empty when unknown or in free space).
  virtual std::vector<std::string> contacts() const = 0;
};

}  // namespace pmon::scorbot
