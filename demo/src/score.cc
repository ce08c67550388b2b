#include "pmon/demo/score.h"

#include "pmon/eval/metrics.h"

namespace pmon::demo {
namespace {

bool ReachedGoal(const TrialResult& t, const std::string& goal) {
  return t.final_msg.outcome() == v1::TASK_OUTCOME_REACHED_GOAL &&
         t.final_msg.final_truth_state() == goal;
}

}  // namespace

DemoScore Score(const std::vector<TrialResult>& trials, int nominal_trials,
                const std::string& goal_state) {
  DemoScore r;
  std::vector<double> latency, server, final_latency;
  for (std::size_t i = 0; i < trials.size(); ++i) {
    const TrialResult& t = trials[i];
    for (const auto& s : t.steps) {
      if (s.kind() == "recheck") ++r.rechecks;
      if (s.trigger_ns() == 0) continue;
      if (s.kind() == "transfer") ++r.transfer_events;
      if (s.provisional()) {
        ++r.provisional;
        r.provisional_agree += s.final_agrees() ? 1 : 0;
        r.provisional_correct += s.recognised_event() == s.truth_event() ? 1 : 0;
      }
      if (s.timings().final_latency_ms() > 0)
        final_latency.push_back(s.timings().final_latency_ms());
      ++r.events;
      EventTally& pe = r.per_event[s.truth_event().empty() ? std::string("none") : s.truth_event()];
      ++pe.total;
      if (s.recognised_event() == s.truth_event()) ++r.correct, ++pe.correct;
      latency.push_back(s.timings().latency_ms());
      server.push_back(s.timings().server_ms());
    }
    if (t.final_msg.outcome() == v1::TASK_OUTCOME_REACHED_GOAL) ++r.dec_reached;
    if (ReachedGoal(t, goal_state)) {
      ++r.reached;
      if (static_cast<int>(i) < nominal_trials) ++r.nominal_reached;
    }
    if (t.final_msg.outcome() == v1::TASK_OUTCOME_SAFE_STOP) ++r.safe_stops;
    r.recoveries += t.final_msg.recoveries();
    if (!t.status.ok() || t.final_msg.outcome() == v1::TASK_OUTCOME_RUNNING) {
      r.all_finished = false;
    }
  }
  r.rate = r.events > 0 ? static_cast<double>(r.correct) / r.events : 0.0;
  for (double q : {0.1, 0.25, 0.5, 0.75, 0.9}) {
    r.latency_ms_quantiles.push_back(eval::Percentile(latency, q));
  }
  r.final_latency_ms_p50 = eval::Percentile(final_latency, 0.5);
  r.final_latency_ms_p99 = eval::Percentile(std::move(final_latency), 0.99);
  r.latency_ms_p50 = eval::Percentile(latency, 0.5);
  r.latency_ms_p99 = eval::Percentile(latency, 0.99);
  r.server_ms_p50 = eval::Percentile(server, 0.5);
  r.server_ms_p99 = eval::Percentile(std::move(server), 0.99);
  return r;
}

}  // namespace pmon::demo
