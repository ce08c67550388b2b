#pragma once
// An oracle run of a whole plan in the cell, with transfers between the primitives.
//
// The transfer (the compliant move to each primitive's start pose, then a hold) is pure geometry
// and lives in pmon/geometry/transfer.h, so that the DEC (services/dec) and this oracle use the
// same law. RunChain runs a plan in a Cell with the oracle's trigger — MuJoCo's labelled event, not
// a detector — to check that the plan is physically feasible with transfers; the closed loop with
// the monitor's verdicts is the DEC's job.
//
//   auto r = RunChain(cell, plan, geometry::PrimitiveStartPose(task, plan.front()), params, {});
//
// Threading: the functions are reentrant; RunChain uses the Cell it is given (not thread-safe).

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/framework/event_detector.h"
#include "pmon/framework/task_model.h"
#include "pmon/sim/cell.h"
#include "pmon/geometry/transfer.h"

namespace pmon::sim {

struct ChainOptions {
  geometry::TransferOptions transfer;
  // After the (oracle) trigger: keep the primitive's translation for this long (the DEC waits for
  // the verdict: the observation window), then stop.
  double after_trigger_s = 0.512;
  bool keep_rotation = false;   // true: the whole primitive after the trigger (DEC "continue")
  double timeout_factor = 1.5;  // × the primitive's timeout_s
  // When set, the chain waits for a quiet detector before each primitive, as the DEC does
  // (dec::ControllerOptions::quiet_s, services/dec/src/trial.cc kTransfer): this detector runs on
  // every sample of the chain, and the hold at the start pose goes on (pressing) until `quiet_s`
  // have passed since its last trigger, so that a monitor streaming the record with the same
  // detector is armed (not in the hold-off of a trigger the transfer caused) when the primitive
  // starts. Unset (the default of `pmon simulate --chain`): the hold lasts transfer.hold_s.
  // The whole transfer, hold included, still fails after transfer.timeout_s.
  std::optional<DetectorConfig> quiet_detector;
  double quiet_s = 0.9;  // the DEC's default: > hold-off (0.68 s at 340 samples) + ΔT/2
  // When set: every sensor sample of the run, with the labelled contact state at that sample
  // (a recording of the whole trial, e.g. for streaming it through a monitor).
  std::function<void(const Sample&, int contact_state)> on_sample;
};

struct ChainStep {
  int desired = -1;     // event index commanded
  int from_state = -1;  // labelled state when the primitive started
  int event = -1;       // the labelled event the primitive provoked (-1: none)
  int to_state = -1;    // labelled state at the end of the step
  double transfer_s = 0, onset_s = 0;
  double primitive_start_s = -1;  // cell time when the primitive began (−1: it did not)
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
// INVALID_ARGUMENT for an invalid quiet_detector (ValidateDetectorConfig's message) or quiet_s < 0.
absl::StatusOr<ChainResult> RunChain(Cell& cell, const std::vector<int>& plan, const Pose& start,
                                     const pmon::v1::ScenarioParameters& params,
                                     const ChainOptions& options);

}  // namespace pmon::sim
