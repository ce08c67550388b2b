#include "pmon/belief/belief_tracker.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

namespace pmon::belief {
namespace {

constexpr double kTol = 1e-12;  // hand-derived values below are exact rationals; only rounding
constexpr double kNegInf = -std::numeric_limits<double>::infinity();

// A: e1 → B, B: e2 → A. No geometry (a class-only task, as the UCI import makes).
TaskModel TwoStates() {
  auto t = TaskModel::FromText(R"(name: "two"
states { name: "A" } states { name: "B" }
events { name: "e1" from: "A" to: "B" } events { name: "e2" from: "B" to: "A" }
initial_state: "A" goal_state: "B")");
  EXPECT_TRUE(t.ok()) << t.status();
  return *t;
}

// The paper's L-shaped task (11 states, 25 events).
TaskModel LShape() {
  auto t = TaskModel::FromTextFile(std::string(PMON_SOURCE_DIR) + "/tasks/l_shape_planar.textproto");
  EXPECT_TRUE(t.ok()) << t.status();
  return *t;
}

TEST(BeliefTrackerTest, TwoStateUpdateMatchesHandDerivation) {
  const TaskModel task = TwoStates();
  auto t = BeliefTracker::Create(task, {.p_false_alarm = 0.1, .p_missed = 0.05, .floor = 0.0});
  ASSERT_TRUE(t.ok()) << t.status();
  ASSERT_EQ(t->HardState(), 0);
  // Start certain in A. Candidates: e1 (from A) and e2 (from B, reachable by a missed change).
  EXPECT_EQ(t->Candidates().size(), 2u);
  // L(e1) = 0.8, L(e2) = 0.3, L_none = 0.2. By hand:
  //   one change:  B: 0.85 · 1 · 1 · 0.8       = 0.68
  //   false alarm: A: 0.10 · 1 · 0.2           = 0.02
  //   missed:      Q(B) = 1; A: 0.05 · 1 · 0.3 = 0.015
  //   P(A) = 0.035 / 0.715, P(B) = 0.68 / 0.715.
  const std::vector<double> ll = {std::log(0.8), std::log(0.3)};
  ASSERT_TRUE(t->Update(ll, std::log(0.2)));
  EXPECT_NEAR(t->probabilities()[0], 0.035 / 0.715, kTol);
  EXPECT_NEAR(t->probabilities()[1], 0.68 / 0.715, kTol);
  EXPECT_EQ(t->HardState(), 1);
  EXPECT_EQ(t->last_branch(), 0);
  const double pa = 0.035 / 0.715, pb = 0.68 / 0.715;
  EXPECT_NEAR(t->EntropyBits(), -pa * std::log2(pa) - pb * std::log2(pb), kTol);

  // Second update from (pa, pb): Q = (pb, pa) (one change swaps the two states).
  //   one:  A: 0.85 · pb · 0.3,  B: 0.85 · pa · 0.8
  //   fa:   A: 0.1 · pa · 0.2,   B: 0.1 · pb · 0.2
  //   miss: A: 0.05 · Q(B) · 0.3 = 0.05 · pa · 0.3,  B: 0.05 · Q(A) · 0.8 = 0.05 · pb · 0.8
  const double a = 0.85 * pb * 0.3 + 0.1 * pa * 0.2 + 0.05 * pa * 0.3;
  const double b = 0.85 * pa * 0.8 + 0.1 * pb * 0.2 + 0.05 * pb * 0.8;
  ASSERT_TRUE(t->Update(ll, std::log(0.2)));
  EXPECT_NEAR(t->probabilities()[0], a / (a + b), kTol);
  EXPECT_NEAR(t->probabilities()[1], b / (a + b), kTol);
}

TEST(BeliefTrackerTest, CommonOffsetOfLogLikelihoodsCancels) {
  const TaskModel task = TwoStates();
  auto t1 = BeliefTracker::Create(task, {.p_false_alarm = 0.1, .p_missed = 0.05});
  auto t2 = BeliefTracker::Create(task, {.p_false_alarm = 0.1, .p_missed = 0.05});
  ASSERT_TRUE(t1.ok() && t2.ok());
  // HMM log-likelihoods of 30-vectors are in the hundreds: exp would overflow without the shift.
  ASSERT_TRUE(t1->Update(std::vector<double>{-1.0, -2.0}, -3.0));
  ASSERT_TRUE(t2->Update(std::vector<double>{-1001.0, -1002.0}, -1003.0));
  EXPECT_NEAR(t1->probabilities()[0], t2->probabilities()[0], kTol);
}

TEST(BeliefTrackerTest, FalseAlarmWinsWhenEveryEventIsUnlikely) {
  const TaskModel task = TwoStates();
  auto t = BeliefTracker::Create(task, {.p_false_alarm = 0.1, .p_missed = 0.05, .floor = 0.0});
  ASSERT_TRUE(t.ok());
  ASSERT_TRUE(t->Update(std::vector<double>{-20.0, -20.0}, 0.0));
  EXPECT_EQ(t->last_branch(), 1);
  EXPECT_EQ(t->HardState(), 0);
}

TEST(BeliefTrackerTest, MissedEventMovesTwoSteps) {
  // On the L-shape: from g1, the window says e5 (g2 → g3) while e1 (g1 → g2) went undetected.
  const TaskModel task = LShape();
  auto t = BeliefTracker::Create(task, {.p_false_alarm = 0.02, .p_missed = 0.05});
  ASSERT_TRUE(t.ok());
  std::vector<double> ll(task.num_events(), -30.0);
  const int e5 = task.EventIndex("e5");
  bool scored = false;
  for (int e : t->Candidates()) scored |= e == e5;
  ASSERT_TRUE(scored) << "e5 leaves g2, one missed change from g1: it must be a candidate";
  ll[e5] = 0.0;
  ASSERT_TRUE(t->Update(ll, -30.0));
  EXPECT_EQ(t->HardState(), task.event_to(e5));
  EXPECT_EQ(t->last_branch(), 2);
}

TEST(BeliefTrackerTest, SetCertainAndTopK) {
  const TaskModel task = LShape();
  auto t = BeliefTracker::Create(task, {});
  ASSERT_TRUE(t.ok());
  EXPECT_FALSE(t->SetCertain(-1));
  EXPECT_FALSE(t->SetCertain(task.num_states()));
  const int g4 = task.StateIndex("g4");
  ASSERT_TRUE(t->SetCertain(g4));
  EXPECT_EQ(t->HardState(), g4);
  EXPECT_DOUBLE_EQ(t->EntropyBits(), 0.0);
  // g4's admissible events e9 (→g3), e10 (→g5), e11 (→g6): likelihoods 0.2, 0.5, 0.3.
  std::vector<double> ll(task.num_events(), kNegInf);
  ll[task.EventIndex("e9")] = std::log(0.2);
  ll[task.EventIndex("e10")] = std::log(0.5);
  ll[task.EventIndex("e11")] = std::log(0.3);
  ASSERT_TRUE(t->Update(ll));
  StateProbability top[3];
  ASSERT_EQ(t->TopK(top), 3u);
  EXPECT_EQ(top[0].state, task.StateIndex("g5"));
  EXPECT_EQ(top[1].state, task.StateIndex("g6"));
  EXPECT_EQ(top[2].state, task.StateIndex("g3"));
  EXPECT_GT(top[0].probability, top[1].probability);
  EXPECT_GT(top[1].probability, top[2].probability);
  double sum = 0;
  for (double p : t->probabilities()) sum += p;
  EXPECT_NEAR(sum, 1.0, 1e-12);
}

TEST(BeliefTrackerTest, RecoversFromOneWrongLikelihood) {
  // The paper's run g1→g2→g3→g4→g5→g7→g9→g10 (e1 e5 e8 e10 e14 e19 e22). Every window favours
  // the true event by a factor 100 over the other events (a calibrated monitor at ~99 %), except
  // the third (e8, g3 → g4), whose likelihood favours e7 (g3 → g2) by a factor 10 over e8: the
  // hard state goes wrong once. The next true event (e10 leaves g4; the wrong branch g2 cannot
  // explain it) must bring it back, and the run must then stay right.
  const TaskModel task = LShape();
  auto t = BeliefTracker::Create(task, {.p_false_alarm = 0.02, .p_missed = 0.02});
  ASSERT_TRUE(t.ok());
  const char* run[] = {"e1", "e5", "e8", "e10", "e14", "e19", "e22"};
  std::vector<int> hard;
  for (int i = 0; i < 7; ++i) {
    const int truth = task.EventIndex(run[i]);
    std::vector<double> ll(task.num_events(), std::log(0.01));
    ll[truth] = 0.0;
    if (i == 2) {
      ll[truth] = std::log(0.1);
      ll[task.EventIndex("e7")] = 0.0;
    }
    ASSERT_TRUE(t->Update(ll, std::log(0.05)));
    hard.push_back(t->HardState());
  }
  EXPECT_EQ(hard[1], task.StateIndex("g3"));
  EXPECT_NE(hard[2], task.StateIndex("g4"));  // the wrong one
  EXPECT_EQ(hard[3], task.StateIndex("g5"));  // recovered at the next event
  EXPECT_EQ(hard[4], task.StateIndex("g7"));
  EXPECT_EQ(hard[5], task.StateIndex("g9"));
  EXPECT_EQ(hard[6], task.StateIndex("g10"));
}

TEST(BeliefTrackerTest, RejectsBadOptionsAndInput) {
  const TaskModel task = TwoStates();
  auto bad = BeliefTracker::Create(task, {.p_false_alarm = 0.6, .p_missed = 0.5});
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("p_false_alarm + p_missed"), std::string::npos);
  EXPECT_FALSE(BeliefTracker::Create(task, {.floor = 0.7}).ok());
  auto t = BeliefTracker::Create(task, {.p_false_alarm = 0.0, .p_missed = 0.0});
  ASSERT_TRUE(t.ok());
  EXPECT_FALSE(t->Update(std::vector<double>{0.0}));  // wrong size
  EXPECT_FALSE(t->Update(std::vector<double>{kNegInf, kNegInf}));  // no branch has mass
  EXPECT_EQ(t->HardState(), 0);
}

}  // namespace
}  // namespace pmon::belief
