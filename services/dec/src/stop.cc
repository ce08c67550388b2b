#include "pmon/dec/stop.h"

namespace pmon::dec {

namespace v1 = pmon::v1;

std::string_view StopCodeName(StopCode code) {
  switch (code) {
    case StopCode::kNone: return "none";
    case StopCode::kAbortRequested: return "abort_requested";
    case StopCode::kClientCancelled: return "client_cancelled";
    case StopCode::kDriverRpc: return "driver_rpc";
    case StopCode::kHomingFailed: return "homing_failed";
    case StopCode::kDriverStream: return "driver_stream";
    case StopCode::kDriverFault: return "driver_fault";
    case StopCode::kMonitorClosed: return "monitor_closed";
    case StopCode::kTransferTimeout: return "transfer_timeout";
    case StopCode::kEventTimeout: return "event_timeout";
    case StopCode::kVerdictTimeout: return "verdict_timeout";
    case StopCode::kLowConfidence: return "low_confidence";
    case StopCode::kMismatchLimit: return "mismatch_limit";
    case StopCode::kNoPath: return "no_path";
  }
  return "unknown";
}

v1::StepOutcome StepOutcomeFor(StopCode code) {
  switch (code) {
    case StopCode::kTransferTimeout:
    case StopCode::kEventTimeout:
    case StopCode::kVerdictTimeout:
      return v1::STEP_OUTCOME_TIMEOUT;
    case StopCode::kDriverRpc:
    case StopCode::kHomingFailed:
    case StopCode::kDriverStream:
    case StopCode::kDriverFault:
    case StopCode::kMonitorClosed:
      return v1::STEP_OUTCOME_FAULT;
    case StopCode::kLowConfidence:
      return v1::STEP_OUTCOME_LOW_CONFIDENCE;
    case StopCode::kMismatchLimit:
    case StopCode::kNoPath:
      return v1::STEP_OUTCOME_MISMATCH;
    case StopCode::kNone:
    case StopCode::kAbortRequested:
    case StopCode::kClientCancelled:
      return v1::STEP_OUTCOME_UNSPECIFIED;
  }
  return v1::STEP_OUTCOME_UNSPECIFIED;
}

v1::TaskOutcome TaskOutcomeFor(StopCode code) {
  switch (code) {
    case StopCode::kNone: return v1::TASK_OUTCOME_REACHED_GOAL;
    case StopCode::kAbortRequested:
    case StopCode::kClientCancelled: return v1::TASK_OUTCOME_ABORTED_BY_USER;
    default: return v1::TASK_OUTCOME_SAFE_STOP;
  }
}

}  // namespace pmon::dec
