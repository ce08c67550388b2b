#include "pmon/framework/early_verdict.h"

#include <gtest/gtest.h>

#include <cmath>

#include "pmon/framework/pipeline.h"

namespace pmon {
namespace {

// Margins are differences of two exp() of normalised logs: exact to a few ulps.
constexpr double kTol = 1e-12;

FusedVerdict Posterior(std::vector<double> p) {
  FusedVerdict f;
  double top = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    f.log_posterior.push_back(std::log(p[i]));
    if (p[i] > top) top = p[i], f.best = static_cast<int>(i);
  }
  return f;
}

TEST(EarlyMarginTest, BestMinusRunnerUp) {
  EXPECT_NEAR(Margin(Posterior({0.2, 0.7, 0.1})), 0.5, kTol);
  EXPECT_NEAR(Margin(Posterior({0.45, 0.1, 0.45})), 0.0, kTol);
  EXPECT_NEAR(Margin(Posterior({1.0})), 1.0, kTol);  // one admissible event
  FusedVerdict none;
  none.log_posterior = {0.0, 0.0};
  EXPECT_EQ(Margin(none), -1.0);  // no best: never fires
}

// Ten windows at one checkpoint, margins 1.0, 0.9, …, 0.1, the 4th (0.7) and the 9th (0.2)
// wrong. Precision of the top n: 1, 1, 1, 3/4, 4/5, 5/6, 6/7, 7/8, 7/9, 8/10.
std::vector<PrefixOutcome> TenWindows() {
  std::vector<PrefixOutcome> w;
  for (int i = 0; i < 10; ++i) w.push_back({1.0 - 0.1 * i, i != 3 && i != 8, true});
  return w;
}

TEST(StoppingRuleTest, LowestMarginWhoseTopSetMeetsThePrecision) {
  const std::vector<std::vector<PrefixOutcome>> at = {TenWindows()};
  const int samples[] = {64};
  // 0.85: the largest top set with ≥ 85 % right is the top 8 (7/8 = 0.875; 6/7 = 0.857 too, but
  // it is smaller); 7/9 and 8/10 are not.
  auto rule = FitStoppingRule(samples, at, {.target_precision = 0.85, .min_fired = 1});
  ASSERT_TRUE(rule.ok()) << rule.status();
  ASSERT_EQ(rule->checkpoints.size(), 1u);
  EXPECT_NEAR(rule->checkpoints[0].min_margin, 0.3, kTol);
  EXPECT_EQ(rule->checkpoints[0].fired, 8);
  EXPECT_EQ(rule->checkpoints[0].right, 7);
  EXPECT_TRUE(rule->Fires(0, 0.3 + 1e-9));
  EXPECT_FALSE(rule->Fires(0, 0.25));
  EXPECT_FALSE(rule->Fires(1, 1.0));  // no such checkpoint
  // 0.99: only the top 3 are all right.
  rule = FitStoppingRule(samples, at, {.target_precision = 0.99, .min_fired = 1});
  ASSERT_TRUE(rule.ok());
  EXPECT_NEAR(rule->checkpoints[0].min_margin, 0.8, kTol);
  EXPECT_EQ(rule->checkpoints[0].fired, 3);
  // Too few fire: the checkpoint is off.
  rule = FitStoppingRule(samples, at, {.target_precision = 0.99, .min_fired = 4});
  ASSERT_TRUE(rule.ok());
  EXPECT_EQ(rule->checkpoints[0].min_margin, kNeverMargin);
  EXPECT_EQ(rule->checkpoints[0].fired, 0);
  EXPECT_FALSE(rule->Fires(0, 1.0));
}

TEST(StoppingRuleTest, LaterCheckpointsSeeOnlyTheWindowsNotYetFired) {
  // Checkpoint 0 fires on the top 3 (all right at 0.99). At checkpoint 1 those three are wrong,
  // but they are gone: the other seven, now all right, fire down to the lowest margin.
  std::vector<std::vector<PrefixOutcome>> at = {TenWindows(), TenWindows()};
  for (int i = 0; i < 10; ++i) at[1][i].correct = i >= 3;
  const int samples[] = {64, 128};
  auto rule = FitStoppingRule(samples, at, {.target_precision = 0.99, .min_fired = 1});
  ASSERT_TRUE(rule.ok()) << rule.status();
  EXPECT_EQ(rule->checkpoints[0].fired, 3);
  EXPECT_EQ(rule->checkpoints[1].fired, 7);
  EXPECT_EQ(rule->checkpoints[1].right, 7);
  EXPECT_NEAR(rule->checkpoints[1].min_margin, 0.1, kTol);
  EXPECT_NE(rule->Describe(500).find("256 ms at margin >= 0.100 (7/7 right)"), std::string::npos)
      << rule->Describe(500);
}

TEST(StoppingRuleTest, IneligibleWindowsAndTiesNeverFire) {
  std::vector<PrefixOutcome> w(6, {0.9, true, true});
  w[5] = {0.9, false, true};  // a wrong one tied at the top: the tie cannot be split
  w[0].eligible = false;
  const std::vector<std::vector<PrefixOutcome>> at = {w};
  const int samples[] = {64};
  auto rule = FitStoppingRule(samples, at, {.target_precision = 0.9, .min_fired = 1});
  ASSERT_TRUE(rule.ok());
  EXPECT_EQ(rule->checkpoints[0].min_margin, kNeverMargin);  // 4/5 right < 0.9
}

TEST(StoppingRuleTest, BadInputNamesTheField) {
  const std::vector<std::vector<PrefixOutcome>> at = {TenWindows(), TenWindows()};
  const int descending[] = {128, 64};
  auto r = FitStoppingRule(descending, at);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("early.checkpoints[1] = 64"), std::string::npos)
      << r.status();
  const int one[] = {64};
  EXPECT_NE(FitStoppingRule(one, at).status().message().find("early.checkpoints"),
            std::string::npos);
  const int two[] = {64, 128};
  EXPECT_NE(FitStoppingRule(two, at, {.target_precision = 0.0})
                .status()
                .message()
                .find("early.target_precision = 0"),
            std::string::npos);
}

}  // namespace
}  // namespace pmon
