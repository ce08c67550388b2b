#include "pmon/demo/score.h"

#include <gtest/gtest.h>

#include <cmath>

namespace pmon::demo {
namespace {

constexpr double kExact = 1e-12;

v1::StepProgress Step(const std::string& truth, const std::string& verdict, double latency_ms,
                      double server_ms, std::int64_t trigger_ns = 1) {
  v1::StepProgress s;
  s.set_trigger_ns(trigger_ns);
  s.set_truth_event(truth);
  s.set_recognised_event(verdict);
  s.mutable_timings()->set_latency_ms(latency_ms);
  s.mutable_timings()->set_server_ms(server_ms);
  return s;
}

TrialResult Trial(v1::TaskOutcome outcome, const std::string& final_truth, int recoveries,
                  std::vector<v1::StepProgress> steps) {
  TrialResult t;
  t.steps = std::move(steps);
  t.final_msg.set_outcome(outcome);
  t.final_msg.set_final_truth_state(final_truth);
  t.final_msg.set_recoveries(recoveries);
  return t;
}

TEST(DemoScore, CountsVerdictsTrialsAndLatencies) {
  std::vector<TrialResult> trials;
  // Nominal 1: reached g10 in MuJoCo, three verdicts (one wrong), one step without a trigger.
  trials.push_back(Trial(v1::TASK_OUTCOME_REACHED_GOAL, "g10", 1,
                         {Step("e1", "e1", 500, 1.0), Step("e5", "e7", 510, 2.0),
                          Step("e5", "e5", 505, 3.0), Step("e9", "", 0, 0, /*trigger_ns=*/0)}));
  // Nominal 2: the DEC believes the goal, MuJoCo disagrees; a verdict with no truth event.
  trials.push_back(Trial(v1::TASK_OUTCOME_REACHED_GOAL, "g9", 0, {Step("", "e3", 520, 4.0)}));
  // Disturbed: reached g10 (not nominal), then a safe stop trial.
  trials.push_back(Trial(v1::TASK_OUTCOME_REACHED_GOAL, "g10", 2, {}));
  trials.push_back(Trial(v1::TASK_OUTCOME_SAFE_STOP, "g4", 0, {}));
  const DemoScore s = Score(trials, 2, "g10");
  EXPECT_EQ(s.events, 4);
  EXPECT_EQ(s.correct, 2);
  EXPECT_NEAR(s.rate, 0.5, kExact);
  EXPECT_EQ(s.per_event.at("e1").correct, 1);
  EXPECT_EQ(s.per_event.at("e1").total, 1);
  EXPECT_EQ(s.per_event.at("e5").correct, 1);
  EXPECT_EQ(s.per_event.at("e5").total, 2);
  EXPECT_EQ(s.per_event.at("none").correct, 0);
  EXPECT_EQ(s.per_event.at("none").total, 1);
  EXPECT_EQ(s.per_event.count("e9"), 0u);
  EXPECT_EQ(s.reached, 2);
  EXPECT_EQ(s.nominal_reached, 1);
  EXPECT_EQ(s.dec_reached, 3);
  EXPECT_EQ(s.safe_stops, 1);
  EXPECT_EQ(s.recoveries, 3);
  // Latencies {500, 505, 510, 520}: p50 h = 1.5 → 507.5; p99 h = 2.97 → 510 + 0.97·10 = 519.7.
  EXPECT_NEAR(s.latency_ms_p50, 507.5, kExact);
  EXPECT_NEAR(s.latency_ms_p99, 519.7, 1e-9);
  // Server {1, 2, 3, 4}: 2.5 and 3.97.
  EXPECT_NEAR(s.server_ms_p50, 2.5, kExact);
  EXPECT_NEAR(s.server_ms_p99, 3.97, kExact);
  EXPECT_TRUE(s.all_finished);
}

TEST(DemoScore, ProvisionalVerdictsTheirFinalsAndTransferEvents) {
  // Acted on at 130 ms: right and agreed; wrong and contradicted (then its re-check, no trigger);
  // a final at 515 ms; a transfer event (no truth: wrong).
  std::vector<v1::StepProgress> steps = {Step("e1", "e1", 130, 1), Step("e5", "e7", 140, 1),
                                         Step("", "", 0, 0, 0), Step("e8", "e8", 515, 1),
                                         Step("", "e9", 520, 1)};
  for (int i : {0, 1}) {
    steps[i].set_provisional(true);
    steps[i].mutable_timings()->set_final_latency_ms(513 + i);
  }
  steps[0].set_final_agrees(true);
  steps[2].set_kind("recheck");
  steps[3].set_final_agrees(true);
  steps[3].mutable_timings()->set_final_latency_ms(515);
  steps[4].set_kind("transfer");
  steps[4].mutable_timings()->set_final_latency_ms(520);
  const DemoScore s =
      Score({Trial(v1::TASK_OUTCOME_REACHED_GOAL, "g10", 1, std::move(steps))}, 1, "g10");
  EXPECT_EQ(s.events, 4);
  EXPECT_EQ(s.correct, 2);
  EXPECT_EQ(s.provisional, 2);
  EXPECT_EQ(s.provisional_agree, 1);
  EXPECT_EQ(s.provisional_correct, 1);
  EXPECT_EQ(s.rechecks, 1);
  EXPECT_EQ(s.transfer_events, 1);
  // Acted on {130, 140, 515, 520}: p50 327.5; finals {513, 514, 515, 520}: p50 514.5.
  EXPECT_NEAR(s.latency_ms_p50, 327.5, kExact);
  EXPECT_NEAR(s.final_latency_ms_p50, 514.5, kExact);
  ASSERT_EQ(s.latency_ms_quantiles.size(), 5u);
  EXPECT_NEAR(s.latency_ms_quantiles[2], s.latency_ms_p50, kExact);
  EXPECT_NEAR(s.latency_ms_quantiles[0], 133.0, kExact);  // h = 0.3: 130 + 0.3·10
}

TEST(DemoScore, AFailedOrUnfinishedTrialIsNotFinished) {
  std::vector<TrialResult> trials;
  trials.push_back(Trial(v1::TASK_OUTCOME_RUNNING, "", 0, {}));
  EXPECT_FALSE(Score(trials, 1, "g10").all_finished);
  trials[0].final_msg.set_outcome(v1::TASK_OUTCOME_REACHED_GOAL);
  EXPECT_TRUE(Score(trials, 1, "g10").all_finished);
  trials[0].status = absl::UnavailableError("pmon-dec was killed by signal 9");
  EXPECT_FALSE(Score(trials, 1, "g10").all_finished);
}

TEST(DemoScore, NoVerdictsNoRateAndNaNLatency) {
  const DemoScore s = Score({}, 0, "g10");
  EXPECT_EQ(s.events, 0);
  EXPECT_EQ(s.rate, 0.0);
  EXPECT_TRUE(std::isnan(s.latency_ms_p50));
}

}  // namespace
}  // namespace pmon::demo
