#pragma once
// The DEC's decision after a verdict: pure logic on the task's contact network, testable without
// servers (test/decide_test.cc). The state machine (trial.h) calls it in its Verdict and Recheck
// states.
//
//   * recognised state = desired target  → MATCH: next event of the plan;
//   * another state                      → MISMATCH: replan TaskModel::ShortestPath(recognised,
//                                          goal), at most `max_replans` times;
//   * confidence < min_confidence (or no event) → LOW_CONFIDENCE: the re-check combines the
//     verdict's fused posterior with the plan's prior (kPlanPrior on the desired event, the rest
//     spread evenly over the other admissible events); the re-checked best event is accepted when
//     its posterior reaches recheck_min_confidence (< 0: min_confidence; then as above: match or
//     mismatch), else a safe stop;
//   * an `unknown` verdict (the monitor's novelty passed its threshold: none of the events it
//     knows) is treated like low confidence — hold, re-check, then safe stop — with one more rule:
//     the re-check accepts it only as the planned event (the plan prior is the DEC's own
//     evidence), never as another one to replan from; otherwise kLowConfidence, the reason
//     naming the novelty and its threshold.
//
//   Decision d = Decide(task, belief, desired, goal, recognised, verdict.confidence(), admissible,
//                       log_posterior, mismatches, max_replans, min_confidence);
//   if (d.stop) … safe stop with d.code and d.reason …

#include <string>
#include <vector>

#include "pmon/dec/stop.h"
#include "pmon/framework/task_model.h"
#include "pmon/v1/controller.pb.h"

namespace pmon::dec {

// Prior probability the re-check gives the planned event (the DEC commanded its primitive).
inline constexpr double kPlanPrior = 0.7;

struct Decision {
  pmon::v1::StepOutcome outcome = pmon::v1::STEP_OUTCOME_UNSPECIFIED;
  int new_state = -1;       // belief after the step
  std::vector<int> plan;    // after a mismatch: the replanned events (else empty: plan unchanged)
  double confidence = 0.0;  // after a re-check, the re-checked posterior
  std::string note;
  bool stop = false;  // safe stop
  StopCode code = StopCode::kNone;  // when stop: kLowConfidence, kMismatchLimit or kNoPath
  std::string reason;
};

// Decides after a verdict in state `from` for desired event `desired` toward `goal`.
// `recognised` is the verdict's event index (-1 none), `confidence` its fused confidence,
// `admissible`/`log_posterior` the verdict's fused result (may be empty), `mismatches` the count
// before this step. Deterministic; no allocation beyond the returned vectors and strings.
// `unknown`: the verdict's novelty (in [0, 1]) and threshold when it came out unknown (see top).
struct Unknown {
  bool unknown = false;
  double novelty = 0.0, threshold = 1.0;
};
Decision Decide(const TaskModel& task, int from, int desired, int goal, int recognised,
                double confidence, const std::vector<int>& admissible,
                const std::vector<double>& log_posterior, int mismatches, int max_replans,
                double min_confidence, const Unknown& unknown = {},
                double recheck_min_confidence = -1.0);

// Names for messages ("" for -1).
std::string EventName(const TaskModel& task, int event);
std::string StateName(const TaskModel& task, int state);

}  // namespace pmon::dec
