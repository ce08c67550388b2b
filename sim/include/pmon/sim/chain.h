#pragma once
// Chaining motion primitives: how a controller gets from where one event left the workpiece to
// where the next event's primitive starts, and an oracle run of a whole plan in the cell.
//
// The training examples of event e (generator.h) start at e's `start_pose`, pressed into the
// source state's contacts for hold_s. A controller that runs e1, e5, e8, … one after the other
// does not find the part there: the motion after one event's trigger carries it on. So before each
// primitive a controller makes a **transfer**: a slow compliant move of the workpiece, in its
// current contact state, to the primitive's start pose, pressing into that state's contacts, then
// a hold at the start pose (as the generator's hold). The transfer is a proportional pose servo
// on the measured workpiece pose (the sensor stream carries it) plus the press; the cell's
// accommodation (v_c = v_cmd + A·W) keeps the contact force bounded where the straight-line
// servo path would cut into a corner (|v_n|/A: 5 mm/s → 10 N).
//
// TransferTwist is pure geometry (no physics) so that the DEC (services/dec) and the oracle use
// the same law. RunChain runs a plan in a Cell with the oracle's trigger — MuJoCo's labelled
// event, not a detector — to check that the plan is physically feasible with transfers; the
// closed loop with the monitor's verdicts is the DEC's job.
//
// Threading: the functions are reentrant; RunChain uses the Cell it is given (not thread-safe).

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/framework/task_model.h"
#include "pmon/sim/cell.h"
#include "pmon/sim/contact_map.h"

namespace pmon::sim {

struct TransferOptions {
  double gain = 4.0;            // 1/s: pose error → velocity of the body origin
  double max_speed = 0.01;      // m/s, of the body origin (slow: contact forces stay ≤ ~|v|/A)
  double max_rate = 0.3;        // rad/s
  double press = 0.008;         // m/s along the state's contact normals (the generator's hold)
  double tolerance_m = 3e-4;    // arrived: |position error| below this…
  double tolerance_rad = 5e-3;  // …and |angle error| below this
  double timeout_s = 6.0;       // a transfer that does not arrive is a failure
  double hold_s = 0.7;          // pressed, at the start pose, after arriving (generator hold_s)
};

// Twist at the grasp point (task frame) that moves the workpiece from `now` toward `target`
// (poses of its body frame), pressing into the contacts of `state` (PressDirection at `now`).
// Saturated at max_speed / max_rate. Allocates (PressDirection's world vertices); call once per
// control period, not per physics step.
Twist2 TransferTwist(const ContactMapper& mapper, const TaskModel& task, int state,
                     const Pose2& now, const Pose2& target, const TransferOptions& options);

// True when `now` is within the tolerances of `target`.
bool TransferArrived(const Pose2& now, const Pose2& target, const TransferOptions& options);

// The pose where event `event`'s primitive starts (its start_pose, else the task's initial pose).
Pose2 PrimitiveStartPose(const TaskModel& task, int event);

struct ChainOptions {
  TransferOptions transfer;
  // After the (oracle) trigger: keep the primitive's translation for this long (the DEC waits for
  // the verdict: the observation window), then stop.
  double after_trigger_s = 0.512;
  bool keep_rotation = false;   // true: the whole primitive after the trigger (DEC "continue")
  double timeout_factor = 1.5;  // × the primitive's timeout_s
};

struct ChainStep {
  int desired = -1;     // event index commanded
  int from_state = -1;  // labelled state when the primitive started
  int event = -1;       // the labelled event the primitive provoked (-1: none)
  int to_state = -1;    // labelled state at the end of the step
  double transfer_s = 0, onset_s = 0;
  std::vector<std::string> transfer_changes;  // labelled changes during the transfer + hold
  std::string failure;                        // empty: the step went as planned
};

struct ChainResult {
  std::vector<ChainStep> steps;
  int final_state = -1;
  bool reached = false;  // every step provoked its desired event
  double simulated_s = 0;
};

// Runs `plan` (event indices, a path in the contact network) from a reset at `start`, oracle
// triggers. Stops at the first step that fails (wrong event, none, a failed transfer).
absl::StatusOr<ChainResult> RunChain(Cell& cell, const std::vector<int>& plan, const Pose2& start,
                                     const pmon::v1::ScenarioParameters& params,
                                     const ChainOptions& options);

}  // namespace pmon::sim
