#pragma once
// Scoring of the demo's trials against MuJoCo's ground truth. Pure (thread-safe, no I/O).
//
//   pmon::demo::DemoScore s = pmon::demo::Score(run.trials, /*nominal_trials=*/10, "g10");
//   // s.rate = s.correct / s.events; s.latency_ms_p99 per eval::Percentile
//
// Rules: every step with a trigger (trigger_ns ≠ 0) is one scored verdict; it is correct when the
// recognised event is the step's ground-truth event, and a verdict in a step with no ground-truth
// change (a trigger on the commanded motion's start or a transient) is wrong and counted under
// "none". A trial reached the goal when the DEC says so and MuJoCo's final contact state is the
// goal state; `dec_reached` counts the DEC's belief alone. Latencies are the DEC's trigger →
// verdict time (real-time equivalent) and the server's batch → verdict time, in ms, as
// percentiles of eval::Percentile (linear interpolation; NaN without verdicts).
//
// Early verdicts: the latency and the recognition are those of the verdict the DEC acted on
// (provisional or final); `final_latency_ms_*` are the finals' (for a step decided on its final:
// the same). Of the steps that acted on a provisional verdict: how many, how many their final
// agreed with, how many were right against MuJoCo; `rechecks` counts the contradicted ones'
// re-checks and `transfer_events` the events the DEC acted on during its transfers (those are
// scored verdicts too).

#include <map>
#include <string>
#include <vector>

#include "pmon/demo/run.h"

namespace pmon::demo {

struct EventTally {
  int correct = 0, total = 0;
};

struct DemoScore {
  std::map<std::string, EventTally> per_event;  // ground-truth event (or "none") → tally
  int events = 0, correct = 0;
  int reached = 0, nominal_reached = 0, dec_reached = 0;
  int safe_stops = 0, recoveries = 0;
  double rate = 0;  // correct / events; 0 without events
  double latency_ms_p50 = 0, latency_ms_p99 = 0;
  double server_ms_p50 = 0, server_ms_p99 = 0;
  double final_latency_ms_p50 = 0, final_latency_ms_p99 = 0;
  // The acted-on verdicts' latency distribution: p10, p25, p50, p75, p90 (ms).
  std::vector<double> latency_ms_quantiles;
  int provisional = 0, provisional_agree = 0, provisional_correct = 0;
  int rechecks = 0, transfer_events = 0;
  // Every trial's RunTask succeeded and ended (no trial left RUNNING).
  bool all_finished = true;
};

// `trials` in the plan's order: the first `nominal_trials` are the nominal ones.
DemoScore Score(const std::vector<TrialResult>& trials, int nominal_trials,
                const std::string& goal_state);

}  // namespace pmon::demo
