#include "pmon/novelty/novelty.h"
#include "pmon/novelty/no_change.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

namespace pmon::novelty {
namespace {

constexpr double kTol = 1e-12;
constexpr double kSigma = 1.4826;  // MAD 1 → σ

TEST(NoveltyTest, HandDerivedQuantiles) {
  // Event 0: scores −10 … −14: median −12, |deviations| 2 1 0 1 2 → MAD 1 → σ = 1.4826.
  // Shortfalls z = (−12 − s)/σ = −2/σ, −1/σ, 0, 1/σ, 2/σ.
  const std::vector<int> ev = {0, 0, 0, 0, 0};
  const std::vector<double> sc = {-10, -11, -12, -13, -14};
  auto m = NoveltyModel::Fit(ev, sc, 2, {.false_alarm_rate = 0.2});
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_NEAR(m->Score(0, -12.0), 2.5 / 5, kTol);  // 2 below, 1 tie
  EXPECT_NEAR(m->Score(0, -12.5), 3.0 / 5, kTol);  // z = 0.5/σ: between 0 and 1/σ
  EXPECT_NEAR(m->Score(0, -100.0), 1.0, kTol);
  EXPECT_NEAR(m->Score(0, 0.0), 0.0, kTol);
  EXPECT_NEAR(m->Score(1, 0.0), 1.0, kTol);  // event 1 has no calibration: unknown to us
  // α = 0.2 of 5 windows: τ = the 4th smallest calibration novelty = (3 + 0.5)/5.
  EXPECT_NEAR(m->threshold(), 3.5 / 5, kTol);
  int flagged = 0;
  for (double s : sc) flagged += m->IsUnknown(m->Score(0, s));
  EXPECT_EQ(flagged, 1);
}

TEST(NoveltyTest, EventsArePooledOnTheirOwnScale) {
  // Event 1 scores 100× wider around −500: its shortfall of one σ equals event 0's.
  const std::vector<int> ev = {0, 0, 0, 0, 0, 1, 1, 1, 1, 1};
  const std::vector<double> sc = {-10, -11, -12, -13, -14, -300, -400, -500, -600, -700};
  auto m = NoveltyModel::Fit(ev, sc, 2);
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_NEAR(m->Score(0, -12 - kSigma), m->Score(1, -500 - 100 * kSigma), kTol);
  // From a recogniser's output: the best admissible event decides.
  const std::vector<int> adm = {0, 1};
  const std::vector<double> out = {-13.0, -2000.0};
  EXPECT_NEAR(m->Score(adm, out), m->Score(0, -13.0), kTol);
  EXPECT_NEAR(m->Score(std::span<const int>{}, std::span<const double>{}), 1.0, kTol);
  const double ninf = -std::numeric_limits<double>::infinity();
  EXPECT_NEAR(m->Score(adm, std::vector<double>{ninf, ninf}), 1.0, kTol);
}

TEST(NoveltyTest, RejectsBadCalibration) {
  auto few = NoveltyModel::Fit(std::vector<int>{0, 0}, std::vector<double>{1, 2}, 1);
  ASSERT_FALSE(few.ok());
  EXPECT_EQ(few.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(few.status().message().find("event 0"), std::string::npos) << few.status();
  EXPECT_FALSE(NoveltyModel::Fit(std::vector<int>{3}, std::vector<double>{1}, 2).ok());
  EXPECT_FALSE(NoveltyModel::Fit(std::vector<int>{0, 0, 0}, std::vector<double>{1, NAN, 2}, 1).ok());
  EXPECT_FALSE(NoveltyModel::Fit(std::vector<int>{0}, std::vector<double>{1, 2}, 1).ok());
  EXPECT_FALSE(NoveltyModel::Fit(std::vector<int>{0, 0, 0}, std::vector<double>{1, 2, 3}, 1,
                                 {.false_alarm_rate = 0.0})
                   .ok());
}

TEST(NoveltyTest, ThresholdFlagsAtMostAlpha) {
  // 10 scores 0.1 … 1.0: α = 0.2 → keep ceil(8) = 8 → τ = 0.8 (0.9 and 1.0 flagged).
  std::vector<double> g;
  for (int i = 10; i >= 1; --i) g.push_back(0.1 * i);
  EXPECT_NEAR(ThresholdForFalseAlarm(g, 0.2), 0.8, kTol);
  EXPECT_NEAR(ThresholdForFalseAlarm(g, 0.01), 1.0, kTol);  // 1 % of 10: nothing flagged
  EXPECT_TRUE(std::isnan(ThresholdForFalseAlarm(std::vector<double>{}, 0.1)));
}

TEST(NoveltyTest, RocAucIsMannWhitney) {
  // Pairs (novel, good): 0.2>0.1 (1), 0.2=0.2 (½), 0.9>both (2) → 3.5 / 4.
  EXPECT_NEAR(RocAuc(std::vector<double>{0.1, 0.2}, std::vector<double>{0.2, 0.9}), 0.875, kTol);
  EXPECT_NEAR(RocAuc(std::vector<double>{0.5}, std::vector<double>{0.1}), 0.0, kTol);
  EXPECT_TRUE(std::isnan(RocAuc(std::vector<double>{}, std::vector<double>{0.1})));
}

TEST(NoveltyTest, ShortfallIsTheStandardisedDistanceBeforeTheCdf) {
  // Event 0 as in HandDerivedQuantiles: median −12, σ = 1.4826; event 1 uncalibrated.
  const std::vector<int> ev = {0, 0, 0, 0, 0};
  const std::vector<double> sc = {-10, -11, -12, -13, -14};
  auto m = NoveltyModel::Fit(ev, sc, 2);
  ASSERT_TRUE(m.ok()) << m.status();
  const std::vector<int> adm = {0, 1};
  EXPECT_NEAR(m->Shortfall(adm, std::vector<double>{-100.0, -200.0}), 88.0 / kSigma, kTol);
  EXPECT_NEAR(m->Shortfall(adm, std::vector<double>{-12.0, -200.0}), 0.0, kTol);
  // Beyond every calibration window the novelty is 1 for both; the shortfall still differs.
  EXPECT_NEAR(m->Score(adm, std::vector<double>{-100.0, -200.0}),
              m->Score(adm, std::vector<double>{-1000.0, -2000.0}), kTol);
  EXPECT_LT(m->Shortfall(adm, std::vector<double>{-100.0, -200.0}),
            m->Shortfall(adm, std::vector<double>{-1000.0, -2000.0}));
  // The best is the uncalibrated event 1: +inf (novelty 1).
  EXPECT_EQ(m->Shortfall(adm, std::vector<double>{-100.0, -1.0}),
            std::numeric_limits<double>::infinity());
}

TEST(NoChangeModelTest, HandDerivedLogRatios) {
  // 10 no-change windows at z = 50 (bin [35, 60)), 10 event windows at z = 0 (bin (−inf, 1)).
  // 12 bins, add-half: each histogram's total is 10 + 6 = 16, so the ratio of a bin is
  // (n_none + ½)/(n_event + ½): 0.5/10.5 at z < 1, 10.5/0.5 in [35, 60), 1 elsewhere.
  const std::vector<double> none(10, 50.0), event(10, 0.0);
  auto m = NoChangeModel::Fit(none, event);
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ(m->none_windows(), 10);
  EXPECT_EQ(m->event_windows(), 10);
  EXPECT_NEAR(m->LogRatio(0.0), std::log(0.5 / 10.5), kTol);
  EXPECT_NEAR(m->LogRatio(-30.0), std::log(0.5 / 10.5), kTol);
  EXPECT_NEAR(m->LogRatio(35.0), std::log(10.5 / 0.5), kTol);  // a bin holds its lower edge
  EXPECT_NEAR(m->LogRatio(59.9), std::log(10.5 / 0.5), kTol);
  EXPECT_NEAR(m->LogRatio(60.0), 0.0, kTol);
  EXPECT_NEAR(m->LogRatio(1.0), 0.0, kTol);
  EXPECT_NEAR(m->LogRatio(std::numeric_limits<double>::infinity()), 0.0, kTol);
  EXPECT_NEAR(m->LogRatio(std::numeric_limits<double>::quiet_NaN()), 0.0, kTol);
}

TEST(NoChangeModelTest, RejectsTooFewWindowsAndMinusInfinity) {
  const std::vector<double> ten(10, 3.0), nine(9, 3.0);
  EXPECT_EQ(NoChangeModel::Fit(nine, ten).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(NoChangeModel::Fit(ten, nine).status().code(), absl::StatusCode::kInvalidArgument);
  std::vector<double> bad = ten;
  bad[4] = -std::numeric_limits<double>::infinity();
  const auto s = NoChangeModel::Fit(bad, ten).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("none[4]"), std::string::npos) << s.message();
  // NaN values are skipped, not counted.
  std::vector<double> with_nan = nine;
  with_nan.push_back(std::numeric_limits<double>::quiet_NaN());
  EXPECT_FALSE(NoChangeModel::Fit(with_nan, ten).ok());
}

}  // namespace
}  // namespace pmon::novelty
