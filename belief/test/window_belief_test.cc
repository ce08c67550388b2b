// WindowBelief: the filter's likelihoods assembled from fused verdicts and the novelty evidence
// (hand-derived), `unknown`, the anomaly summary, and the allocation-free hot path (counted
// exactly with the replaced operator new of services/scorbot/test/alloc_counter.cc).
#include "pmon/belief/window_belief.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "alloc_counter.h"

namespace pmon::belief {
namespace {

constexpr double kTol = 1e-12;  // the values below are exact rationals; only rounding differs

TaskModel Task(const char* text) {
  auto t = TaskModel::FromText(text);
  EXPECT_TRUE(t.ok()) << t.status();
  return *t;
}

// S0 --a--> S1, S0 --b--> S2, S1 --c--> S0; S2 has no way out.
const char* kThree = R"(name: "three"
states { name: "S0" } states { name: "S1" } states { name: "S2" }
events { name: "a" from: "S0" to: "S1" } events { name: "b" from: "S0" to: "S2" }
events { name: "c" from: "S1" to: "S0" }
initial_state: "S0" goal_state: "S2")";

MonitorAnswer Answer(const char* name, std::vector<double> scores) {
  MonitorAnswer a;
  a.name = name;
  a.code = RecognizeCode::kOk;
  a.log_scores = std::move(scores);
  a.best = 0;
  for (std::size_t i = 1; i < a.log_scores.size(); ++i)
    if (a.log_scores[i] > a.log_scores[a.best]) a.best = static_cast<int>(i);
  a.confidence = 1.0;
  return a;
}

PipelineVerdict Scored(const TaskModel& task, int state, std::vector<double> posterior,
                       std::vector<MonitorAnswer> answers) {
  PipelineVerdict v;
  v.from_state = state;
  const auto adm = task.Admissible(state);
  v.admissible.assign(adm.begin(), adm.end());
  v.fused.log_posterior.clear();
  for (double p : posterior) v.fused.log_posterior.push_back(std::log(p));
  v.fused.best = 0;
  v.monitors = std::move(answers);
  return v;
}

// Monitor "m": 5 calibration windows per event whose true event scores −10 … −14 (median −12,
// MAD 1, σ = 1.4826); the other admissible event 5 lower. Pooled shortfalls: 3 each of
// {−2, −1, 0, 1, 2}/σ, so novelty(score −12) = (6 + 1.5)/15 = 0.5, novelty(−100) = 1; the
// calibration windows' own novelty is 0.1, 0.3, 0.5, 0.7, 0.9 (3 each) and τ at α = 0.2 is the
// 12th smallest: 0.7.
std::shared_ptr<const novelty::MonitorNovelty> Calibrated(const TaskModel& task) {
  std::vector<int> state, event;
  std::vector<std::vector<MonitorAnswer>> answers(1);
  for (const char* e : {"a", "b", "c"}) {
    const int k = task.EventIndex(e);
    const int s = task.event_from(k);
    const auto adm = task.Admissible(s);
    for (int i = 0; i < 5; ++i) {
      std::vector<double> sc;
      for (int x : adm) sc.push_back(x == k ? -10.0 - i : -15.0 - i);
      answers[0].push_back(Answer("m", sc));
      state.push_back(s);
      event.push_back(k);
    }
  }
  const std::vector<std::string> names = {"m"};
  auto n =
      novelty::MonitorNovelty::Fit(task, names, answers, state, event, {.false_alarm_rate = 0.2});
  EXPECT_TRUE(n.ok()) << n.status();
  return std::make_shared<const novelty::MonitorNovelty>(*std::move(n));
}

TEST(WindowBeliefTest, WithoutNoveltyEachStateKeepsItsMassSplitByTheFusion) {
  // A ⇄ B. From A (certain): the window scored in A (e1 only, posterior 1) and in B (the missed
  // change's state, e2 posterior 1); L(e1) = L(e2) = 1·1·1, L_none = e^0 = 1. By hand with
  // p_fa 0.1, p_miss 0.05: B = 0.85, A = 0.1 (false alarm) + 0.05 (missed: A→B undetected, e2).
  const TaskModel task = Task(R"(name: "two" states { name: "A" } states { name: "B" }
events { name: "e1" from: "A" to: "B" } events { name: "e2" from: "B" to: "A" }
initial_state: "A" goal_state: "B")");
  auto wb = WindowBelief::Create(task, {.p_false_alarm = 0.1, .p_missed = 0.05, .floor = 0.0});
  ASSERT_TRUE(wb.ok()) << wb.status();
  const auto extra_states = wb->ExtraStates(0);
  ASSERT_EQ(extra_states.size(), 1u);
  EXPECT_EQ(extra_states[0], 1);
  PipelineVerdict v = Scored(task, 0, {1.0}, {});
  const std::vector<PipelineVerdict> extra = {Scored(task, 1, {1.0}, {})};
  EXPECT_EQ(wb->Update(v, extra), 1);
  const BeliefSummary& b = v.belief;
  EXPECT_TRUE(b.tracked);
  EXPECT_EQ(b.state, 1);
  ASSERT_EQ(b.top_count, 2);
  EXPECT_EQ(b.top[0].state, 1);
  EXPECT_NEAR(b.top[0].probability, 0.85, kTol);
  EXPECT_NEAR(b.top[1].probability, 0.15, kTol);
  EXPECT_NEAR(b.entropy_bits, -(0.85 * std::log2(0.85) + 0.15 * std::log2(0.15)), kTol);
  EXPECT_FALSE(b.novelty_calibrated);
  EXPECT_FALSE(b.unknown);
}

// One change per primitive (after_change_none_evidence): a second trigger after the same
// primitive start (or during the transfer after it) needs that much more evidence; the next
// primitive's first trigger does not. Without the rule the second trigger moves the state back.
TEST(WindowBeliefTest, ASecondTriggerOfOnePrimitiveKeepsTheStateUnderTheRule) {
  const TaskModel task = Task(R"(name: "two" states { name: "A" } states { name: "B" }
events { name: "e1" from: "A" to: "B" } events { name: "e2" from: "B" to: "A" }
initial_state: "A" goal_state: "B")");
  // The window of a trigger at `t_ns`, scored in `state` (its one event, posterior 1) and in the
  // other state (the tracker's extra state): both changes explained equally well.
  auto update = [&](WindowBelief& wb, int state, std::int64_t t_ns) {
    PipelineVerdict v = Scored(task, state, {1.0}, {});
    v.trigger_stamp_ns = t_ns;
    const std::vector<PipelineVerdict> extra = {Scored(task, 1 - state, {1.0}, {})};
    return wb.Update(v, extra);
  };
  for (const double after : {0.0, 100.0}) {
    auto wb = WindowBelief::Create(task, {.p_false_alarm = 0.1, .p_missed = 0.05, .floor = 0.0},
                                   {.after_change_none_evidence = after});
    ASSERT_TRUE(wb.ok()) << wb.status();
    SCOPED_TRACE(after);
    wb->MotionStarted(1'000, /*primitive=*/true);
    EXPECT_EQ(update(*wb, 0, 2'000), 1);  // the primitive's change: A → B
    const int second = update(*wb, 1, 3'000);
    wb->MotionStarted(3'500, /*primitive=*/false);  // a transfer: still the same primitive's
    const int in_transfer = update(*wb, second, 4'000);
    if (after > 0) {
      EXPECT_EQ(second, 1);  // kept in B
      EXPECT_EQ(in_transfer, 1);
    } else {
      EXPECT_EQ(second, 0);  // back to A
      EXPECT_EQ(in_transfer, 1);
    }
    wb->MotionStarted(5'000, /*primitive=*/true);
    EXPECT_EQ(update(*wb, in_transfer, 6'000), 1 - in_transfer);  // the next primitive's change
  }
  EXPECT_FALSE(WindowBelief::Create(task, {}, {.after_change_none_evidence = -1}).ok());
}

TEST(WindowBeliefTest, NoveltyWeighsTheStatesAndFlagsUnknown) {
  const TaskModel task = Task(kThree);
  auto wb = WindowBelief::Create(task, {.p_false_alarm = 0.1, .p_missed = 0.05, .floor = 0.0});
  ASSERT_TRUE(wb.ok());
  wb->SetNovelty(Calibrated(task));
  ASSERT_NEAR(wb->novelty()->threshold(), 0.7, kTol);
  MonitorSet set;
  set.monitors = {{"x", nullptr}, {"m", nullptr}};
  EXPECT_EQ(wb->AlwaysRun(set), 0b10u);
  // From S0: extra states = S1 (after a missed a); S2 has no events.
  const auto es = wb->ExtraStates(0);
  ASSERT_EQ(es.size(), 1u);
  EXPECT_EQ(es[0], 1);
  // Window in S0: m scores a at −12 (novelty 0.5, E = 0.5), fused a 0.8 / b 0.2. In S1: m scores c
  // at −100 (novelty 1, E = the floor 0.5/15 = 1/30). L_none = 1 − τ = 0.3.
  //   one change:  S1 = 0.85 · 1 · ½ · (2 · 0.8 · 0.5) = 0.34,  S2 = 0.85 · ½ · (2 · 0.2 · 0.5) =
  //   0.085 false alarm: S0 = 0.1 · 0.3 = 0.03 missed:      S0 += 0.05 · Q(S1) ½ · 1 · (1 · 1 ·
  //   1/30) = 0.025/30
  PipelineVerdict v = Scored(task, 0, {0.8, 0.2}, {Answer("m", {-12.0, -17.0})});
  std::vector<PipelineVerdict> extra = {Scored(task, 1, {1.0}, {Answer("m", {-100.0})})};
  EXPECT_EQ(wb->Update(v, extra), 1);
  const double total = 0.34 + 0.085 + 0.03 + 0.025 / 30;
  ASSERT_EQ(v.belief.top_count, 3);
  EXPECT_EQ(v.belief.top[0].state, 1);
  EXPECT_NEAR(v.belief.top[0].probability, 0.34 / total, kTol);
  EXPECT_EQ(v.belief.top[1].state, 2);
  EXPECT_NEAR(v.belief.top[1].probability, 0.085 / total, kTol);
  EXPECT_NEAR(v.belief.top[2].probability, (0.03 + 0.025 / 30) / total, kTol);
  EXPECT_TRUE(v.belief.novelty_calibrated);
  EXPECT_NEAR(v.belief.novelty, 0.5, kTol);
  EXPECT_NEAR(v.belief.novelty_threshold, 0.7, kTol);
  EXPECT_FALSE(v.belief.unknown);
  EXPECT_EQ(wb->unknown_count(), 0u);

  // A window none of S0's events explains: novelty 1 > τ, unknown, counted.
  wb->SetCertain(0);
  PipelineVerdict u = Scored(task, 0, {0.6, 0.4}, {Answer("m", {-100.0, -105.0})});
  wb->ExtraStates(0);
  wb->Update(u, extra);
  EXPECT_NEAR(u.belief.novelty, 1.0, kTol);
  EXPECT_TRUE(u.belief.unknown);
  EXPECT_EQ(wb->unknown_count(), 1u);
  EXPECT_NEAR(wb->worst_novelty(), 1.0, kTol);
}

TEST(WindowBeliefTest, TheHotPathDoesNotAllocate) {
  const TaskModel task = Task(kThree);
  auto wb = WindowBelief::Create(task, {});
  ASSERT_TRUE(wb.ok());
  wb->SetNovelty(Calibrated(task));
  MonitorSet set;
  set.monitors = {{"m", nullptr}};
  PipelineVerdict v = Scored(task, 0, {0.8, 0.2}, {Answer("m", {-12.0, -17.0})});
  std::vector<PipelineVerdict> extra = {Scored(task, 1, {1.0}, {Answer("m", {-11.0})})};
  std::uint32_t mask = 0;
  int state = -1;
  {
    scorbot::testing::ScopedAllocCount count;
    for (int i = 0; i < 10; ++i) {
      mask |= wb->AlwaysRun(set);
      (void)wb->ExtraStates(0);
      state = wb->Update(v, extra);
      wb->SetCertain(0);
    }
    EXPECT_EQ(count.count(), 0);
  }
  EXPECT_EQ(mask, 1u);
  EXPECT_EQ(state, 1);
}

TEST(WindowBeliefTest, NoChangeModelGivesTheFalseAlarmItsLikelihood) {
  // The window of NoveltyWeighsTheStatesAndFlagsUnknown, with a no-change model: in S0 the
  // window's shortfall is z = 0 (a scores −12, the calibration median), where the model (10
  // no-change windows at z = 50, 10 event windows at z = 0) gives g_none/g_event = 0.5/10.5
  // (novelty_test.cc, HandDerivedLogRatios). L_none = E(0.5) · 0.5/10.5 = 0.5/21 instead of
  // 1 − τ = 0.3; every other branch as there.
  const TaskModel task = Task(kThree);
  auto wb = WindowBelief::Create(task, {.p_false_alarm = 0.1, .p_missed = 0.05, .floor = 0.0});
  ASSERT_TRUE(wb.ok());
  wb->SetNovelty(Calibrated(task));
  auto nc =
      novelty::NoChangeModel::Fit(std::vector<double>(10, 50.0), std::vector<double>(10, 0.0));
  ASSERT_TRUE(nc.ok()) << nc.status();
  wb->SetNoChange(std::make_shared<const novelty::NoChangeModel>(*std::move(nc)));
  wb->ExtraStates(0);
  PipelineVerdict v = Scored(task, 0, {0.8, 0.2}, {Answer("m", {-12.0, -17.0})});
  std::vector<PipelineVerdict> extra = {Scored(task, 1, {1.0}, {Answer("m", {-100.0})})};
  {
    scorbot::testing::ScopedAllocCount count;
    EXPECT_EQ(wb->Update(v, extra), 1);
    EXPECT_EQ(count.count(), 0);
  }
  const double fa = 0.1 * 0.5 / 21;
  const double total = 0.34 + 0.085 + fa + 0.025 / 30;
  ASSERT_EQ(v.belief.top_count, 3);
  EXPECT_NEAR(v.belief.top[0].probability, 0.34 / total, kTol);
  EXPECT_NEAR(v.belief.top[1].probability, 0.085 / total, kTol);
  EXPECT_EQ(v.belief.top[2].state, 0);
  EXPECT_NEAR(v.belief.top[2].probability, (fa + 0.025 / 30) / total, kTol);
  // Null model: back to the constant level 1 − τ.
  wb->SetNoChange(nullptr);
  wb->SetCertain(0);
  wb->ExtraStates(0);
  PipelineVerdict w = Scored(task, 0, {0.8, 0.2}, {Answer("m", {-12.0, -17.0})});
  wb->Update(w, extra);
  EXPECT_NEAR(w.belief.top[2].probability, (0.03 + 0.025 / 30) / (0.34 + 0.085 + 0.03 + 0.025 / 30),
              kTol);
}

}  // namespace
}  // namespace pmon::belief
