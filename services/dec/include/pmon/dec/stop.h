#pragma once
// Why a trial stopped, as a typed code (not a string prefix), and what it means for the step and
// the task outcome reported on the wire (proto/pmon/v1/controller.proto).
//
//   const Stop s{StopCode::kEventTimeout, "timeout: no event within 7.5 s of e1's primitive"};
//   StepOutcomeFor(s.code);  // STEP_OUTCOME_TIMEOUT
//   TaskOutcomeFor(s.code);  // TASK_OUTCOME_SAFE_STOP

#include <string>
#include <string_view>

#include "pmon/v1/controller.pb.h"

namespace pmon::dec {

enum class StopCode {
  kNone = 0,           // not stopped (the goal was reached)
  kAbortRequested,     // Controller::Abort
  kClientCancelled,    // the RunTask client went away (emit returned false)
  kDriverRpc,          // a unary driver call failed (GetState, ServoOn, Home, ResetScenario, …)
  kHomingFailed,       // homing did not finish
  kDriverStream,       // the driver's StreamSensors failed
  kDriverFault,        // the driver reported FAULT in a batch
  kMonitorClosed,      // the trial's Monitor stream closed or ended
  kTransferTimeout,    // a transfer did not reach its start pose in transfer.timeout_s
  kEventTimeout,       // no trigger within event_timeout_factor × primitive.timeout_s
  kVerdictTimeout,     // no verdict within the observation window + kVerdictGraceS
  kLowConfidence,      // the re-check with the plan prior stayed below min_confidence
  kMismatchLimit,      // more mismatches than max_replans
  kNoPath,             // no path in the contact network from the recognised state to the goal
};

// A stop: its code and a message for people (names the event, the limit, the RPC's error).
struct Stop {
  StopCode code = StopCode::kNone;
  std::string reason;
};

// "abort_requested", "event_timeout", … (stable; for logs and tests).
std::string_view StopCodeName(StopCode code);

// The step outcome of a step that ended with `code` (UNSPECIFIED for kNone and the abort codes,
// which end no step).
pmon::v1::StepOutcome StepOutcomeFor(StopCode code);

// The task outcome: REACHED_GOAL for kNone, ABORTED_BY_USER for an abort or a cancelled client,
// SAFE_STOP for everything else.
pmon::v1::TaskOutcome TaskOutcomeFor(StopCode code);

}  // namespace pmon::dec
