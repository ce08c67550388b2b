// The DEC's decision after a verdict (match, mismatch → replan, low confidence → re-check with
// the plan prior, limits) on the real L-shaped task file.
#include <cmath>

#include "gtest/gtest.h"
#include "pmon/dec/decide.h"

namespace pmon::dec {
namespace {

namespace v1 = pmon::v1;

class DecideTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto t = TaskModel::FromTextFile("tasks/l_shape_planar.textproto");
    ASSERT_TRUE(t.ok()) << t.status();
    task_ = std::make_unique<TaskModel>(std::move(*t));
  }
  int S(const char* n) const { return task_->StateIndex(n); }
  int E(const char* n) const { return task_->EventIndex(n); }
  std::unique_ptr<TaskModel> task_;
};

TEST_F(DecideTest, MatchAdvances) {
  Decision d = Decide(*task_, S("g1"), E("e1"), S("g10"), E("e1"), 0.99, {}, {}, 0, 4, 0.6);
  EXPECT_EQ(d.outcome, v1::STEP_OUTCOME_MATCH);
  EXPECT_EQ(d.new_state, S("g2"));
  EXPECT_FALSE(d.stop);
}

TEST_F(DecideTest, MismatchReplansShortestPath) {
  // Desired e1 (g1 → g2) but the monitor recognised e3 (g1 → g6): replan from g6 to g10.
  Decision d = Decide(*task_, S("g1"), E("e1"), S("g10"), E("e3"), 0.95, {}, {}, 0, 4, 0.6);
  EXPECT_EQ(d.outcome, v1::STEP_OUTCOME_MISMATCH);
  EXPECT_EQ(d.new_state, S("g6"));
  ASSERT_FALSE(d.stop);
  auto expected = task_->ShortestPath(S("g6"), S("g10"));
  ASSERT_TRUE(expected.ok());
  EXPECT_EQ(d.plan, *expected);
  ASSERT_FALSE(d.plan.empty());
  EXPECT_EQ(task_->event_from(d.plan.front()), S("g6"));
  EXPECT_EQ(task_->event_to(d.plan.back()), S("g10"));
}

TEST_F(DecideTest, MismatchLimitStops) {
  Decision d = Decide(*task_, S("g1"), E("e1"), S("g10"), E("e3"), 0.95, {}, {}, 4, 4, 0.6);
  EXPECT_TRUE(d.stop);
  EXPECT_NE(d.reason.find("mismatch limit"), std::string::npos) << d.reason;
}

TEST_F(DecideTest, LowConfidenceRecheckWithPlanPrior) {
  // From g1 the admissible events are e1, e2, e3. A verdict of e1 at 0.5 (e2 0.3, e3 0.2): with
  // the plan prior 0.7 on e1 the re-checked posterior is 0.35 / (0.35 + 0.045 + 0.03) = 0.8235.
  std::vector<int> adm = {E("e1"), E("e2"), E("e3")};
  std::vector<double> lp = {std::log(0.5), std::log(0.3), std::log(0.2)};
  Decision d = Decide(*task_, S("g1"), E("e1"), S("g10"), E("e1"), 0.5, adm, lp, 0, 4, 0.6);
  EXPECT_EQ(d.outcome, v1::STEP_OUTCOME_LOW_CONFIDENCE);
  EXPECT_FALSE(d.stop);
  EXPECT_EQ(d.new_state, S("g2"));
  EXPECT_NEAR(d.confidence, 0.35 / (0.35 + 0.045 + 0.03), 1e-12);
}

TEST_F(DecideTest, LowConfidenceRecheckFailsSafeStop) {
  // The monitor is confident in neither: e2 0.34, e3 0.33 and e1 0.33; with the prior e1 gets
  // 0.231 / (0.231 + 0.051 + 0.0495) = 0.697 ≥ 0.6 → accepted; at a threshold 0.9 → safe stop.
  std::vector<int> adm = {E("e1"), E("e2"), E("e3")};
  std::vector<double> lp = {std::log(0.33), std::log(0.34), std::log(0.33)};
  Decision d = Decide(*task_, S("g1"), E("e1"), S("g10"), E("e2"), 0.34, adm, lp, 0, 4, 0.9);
  EXPECT_TRUE(d.stop);
  EXPECT_NE(d.reason.find("low confidence"), std::string::npos) << d.reason;
  EXPECT_EQ(d.new_state, S("g1"));
}

TEST_F(DecideTest, TheRecheckHasItsOwnThreshold) {
  // The same verdict (0.697 after the plan prior): min_confidence 0.9 sends a verdict of 0.75 to
  // the re-check; the re-check accepts at recheck_min_confidence 0.6 and stops at 0.7; -1 uses
  // min_confidence (0.9: a stop, as above).
  std::vector<int> adm = {E("e1"), E("e2"), E("e3")};
  std::vector<double> lp = {std::log(0.33), std::log(0.34), std::log(0.33)};
  Decision d = Decide(*task_, S("g1"), E("e1"), S("g10"), E("e2"), 0.75, adm, lp, 0, 4, 0.9, {},
                      0.6);
  EXPECT_EQ(d.outcome, v1::STEP_OUTCOME_LOW_CONFIDENCE);
  EXPECT_FALSE(d.stop) << d.reason;
  EXPECT_EQ(d.new_state, S("g2"));
  d = Decide(*task_, S("g1"), E("e1"), S("g10"), E("e2"), 0.75, adm, lp, 0, 4, 0.9, {}, 0.7);
  EXPECT_TRUE(d.stop);
  EXPECT_NE(d.reason.find("< 0.7"), std::string::npos) << d.reason;
  d = Decide(*task_, S("g1"), E("e1"), S("g10"), E("e2"), 0.75, adm, lp, 0, 4, 0.9, {}, -1);
  EXPECT_TRUE(d.stop);
  EXPECT_NE(d.reason.find("< 0.9"), std::string::npos) << d.reason;
}

TEST_F(DecideTest, NoVerdictEventWithoutPosteriorStops) {
  Decision d = Decide(*task_, S("g1"), E("e1"), S("g10"), -1, 0.0, {}, {}, 0, 4, 0.6);
  EXPECT_TRUE(d.stop);
}

}  // namespace
}  // namespace pmon::dec
