// NoveltyGate: per-monitor novelty models and thresholds, and which monitor a window leaves out
// of the fusion (hand-derived from the calibration of window_belief_test.cc).
#include "pmon/novelty/novelty_gate.h"

#include <gtest/gtest.h>

#include <limits>
#include <vector>

namespace pmon::novelty {
namespace {

// S0 --a--> S1, S0 --b--> S2, S1 --c--> S0.
TaskModel Task() {
  auto t = TaskModel::FromText(R"(name: "three"
states { name: "S0" } states { name: "S1" } states { name: "S2" }
events { name: "a" from: "S0" to: "S1" } events { name: "b" from: "S0" to: "S2" }
events { name: "c" from: "S1" to: "S0" }
initial_state: "S0" goal_state: "S2")");
  EXPECT_TRUE(t.ok()) << t.status();
  return *t;
}

MonitorAnswer Answer(std::vector<double> scores) {
  MonitorAnswer a;
  a.code = RecognizeCode::kOk;
  a.log_scores = std::move(scores);
  a.best = 0;
  for (std::size_t i = 1; i < a.log_scores.size(); ++i)
    if (a.log_scores[i] > a.log_scores[a.best]) a.best = static_cast<int>(i);
  a.confidence = 1.0;
  return a;
}

// Monitors "m1" and "m2": 5 calibration windows per event whose true event scores −10 … −14
// (median −12, MAD 1), the other admissible event 5 lower: novelty(−12) = 0.5, novelty(−100) = 1,
// τ at α = 0.2 is 0.7 (window_belief_test.cc derives it). Monitor "inf" gives its true event −inf
// on a calibration window: no model, never left out.
struct Calibration {
  std::vector<std::string> names = {"m1", "m2", "inf"};
  std::vector<std::vector<MonitorAnswer>> answers = std::vector<std::vector<MonitorAnswer>>(3);
  std::vector<int> state, event;
};

Calibration Calibrate(const TaskModel& task) {
  Calibration c;
  for (const char* e : {"a", "b", "c"}) {
    const int k = task.EventIndex(e);
    const int s = task.event_from(k);
    const auto adm = task.Admissible(s);
    for (int i = 0; i < 5; ++i) {
      std::vector<double> sc;
      for (int x : adm) sc.push_back(x == k ? -10.0 - i : -15.0 - i);
      c.answers[0].push_back(Answer(sc));
      c.answers[1].push_back(Answer(sc));
      if (i == 0) sc[0] = -std::numeric_limits<double>::infinity();
      c.answers[2].push_back(Answer(sc));
      c.state.push_back(s);
      c.event.push_back(k);
    }
  }
  return c;
}

TEST(NoveltyGateTest, ANovelMonitorIsLeftOutWhileAnotherIsOnFamiliarGround) {
  const TaskModel task = Task();
  const Calibration c = Calibrate(task);
  auto gate = NoveltyGate::Fit(task, c.names, c.answers, c.state, c.event,
                               {.false_alarm_rate = 0.2});
  ASSERT_TRUE(gate.ok()) << gate.status();
  EXPECT_NE(gate->Describe().find("m1 τ 0.700"), std::string::npos) << gate->Describe();
  EXPECT_NE(gate->Describe().find("inf: none"), std::string::npos) << gate->Describe();
  const auto adm = task.Admissible(task.StateIndex("S0"));  // a, b
  const MonitorAnswer novel = Answer({-100, -105}), familiar = Answer({-12, -17});
  MonitorAnswer failed;  // not usable (kNotTrained)
  EXPECT_TRUE(gate->OutOfDepth(0, novel, adm));
  EXPECT_FALSE(gate->OutOfDepth(0, familiar, adm));
  EXPECT_FALSE(gate->OutOfDepth(2, novel, adm));  // no model
  EXPECT_FALSE(gate->OutOfDepth(0, failed, adm));
  // m1 novel, m2 familiar: m1 is left out, m2 is not.
  std::vector<const MonitorAnswer*> w = {&novel, &familiar, nullptr};
  EXPECT_TRUE(gate->LeavesOut(0, w, adm));
  EXPECT_FALSE(gate->LeavesOut(1, w, adm));
  // Both novel: neither (a verdict from strangers beats none).
  w = {&novel, &novel, nullptr};
  EXPECT_FALSE(gate->LeavesOut(0, w, adm));
  EXPECT_FALSE(gate->LeavesOut(1, w, adm));
  // The other monitor has no usable answer, or only the ungated one is familiar.
  w = {&novel, &failed, nullptr};
  EXPECT_FALSE(gate->LeavesOut(0, w, adm));
  w = {&novel, &novel, &familiar};
  EXPECT_TRUE(gate->LeavesOut(0, w, adm));
  EXPECT_FALSE(gate->LeavesOut(2, w, adm));
}

TEST(NoveltyGateTest, SizesThatDisagreeAreInvalid) {
  const TaskModel task = Task();
  Calibration c = Calibrate(task);
  c.names.pop_back();
  EXPECT_EQ(NoveltyGate::Fit(task, c.names, c.answers, c.state, c.event).status().code(),
            absl::StatusCode::kInvalidArgument);
  c = Calibrate(task);
  c.state.pop_back();
  EXPECT_EQ(NoveltyGate::Fit(task, c.names, c.answers, c.state, c.event).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace pmon::novelty
