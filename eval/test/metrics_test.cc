#include "pmon/eval/metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace pmon::eval {
namespace {

constexpr double kExact = 1e-12;  // hand-computed ratios of small integers

TEST(Metrics, ConfusionAccuracyMacroF1) {
  // truth  0 0 0 1 1 2; predicted 0 0 1 1 2 2.
  const std::vector<int> truth = {0, 0, 0, 1, 1, 2}, pred = {0, 0, 1, 1, 2, 2};
  const ConfusionMatrix m = Confuse(truth, pred, 3);
  EXPECT_EQ(m.at(0, 0), 2);
  EXPECT_EQ(m.at(0, 1), 1);
  EXPECT_EQ(m.at(1, 1), 1);
  EXPECT_EQ(m.at(1, 2), 1);
  EXPECT_EQ(m.at(2, 2), 1);
  EXPECT_EQ(m.total(), 6);
  EXPECT_NEAR(Accuracy(m), 4.0 / 6.0, kExact);
  // F1: class 0 = 4/5, class 1 = 2/4, class 2 = 2/3.
  EXPECT_NEAR(MacroF1(m), (0.8 + 0.5 + 2.0 / 3.0) / 3.0, kExact);
}

TEST(Metrics, NeverPredictedClassHasZeroF1AndAbsentClassIsLeftOut) {
  const std::vector<int> truth = {0, 0, 1, 1}, pred = {0, 0, 0, 0};
  // Class 0: TP 2, FP 2 → 4/6; class 1 never predicted → 0; class 2 absent from the truth.
  EXPECT_NEAR(MacroF1(Confuse(truth, pred, 3)), (4.0 / 6.0 + 0.0) / 2.0, kExact);
}

TEST(Metrics, UnansweredIsLeftOutOfTheMatrix) {
  const std::vector<int> truth = {0, 1}, pred = {0, -1};
  EXPECT_EQ(Confuse(truth, pred, 2).total(), 1);
}

TEST(Metrics, SummariseUsesSampleSd) {
  const std::vector<double> v = {1.0, 2.0, 3.0, 4.0};
  const MeanSd s = Summarise(v);
  EXPECT_NEAR(s.mean, 2.5, kExact);
  EXPECT_NEAR(s.sd, std::sqrt(5.0 / 3.0), kExact);
  EXPECT_EQ(Summarise(std::vector<double>{7.0}).sd, 0.0);
}

TEST(Metrics, MajorityAndChance) {
  const std::vector<int> y = {2, 2, 2, 0, 1, 1};
  EXPECT_EQ(MajorityClass(y, 3), 2);
  EXPECT_NEAR(MajorityAccuracy(y, 3), 0.5, kExact);
  EXPECT_NEAR(ChanceAccuracy(y, 3), (9.0 + 1.0 + 4.0) / 36.0, kExact);
  EXPECT_EQ(MajorityClass(std::vector<int>{1, 0}, 2), 0);  // tie: lowest index
}

TEST(Metrics, UniformBelowStaysInRangeAndCoversIt) {
  std::mt19937_64 rng(3);
  std::vector<int> hist(7, 0);
  for (int i = 0; i < 7000; ++i) ++hist[UniformBelow(rng, 7)];
  for (int h : hist) EXPECT_GT(h, 800);  // 1000 expected per value; 800 is > 6 sd below
}

TEST(Metrics, ShuffleIsAPermutationAndSeeded) {
  std::vector<int> a(20), b(20);
  for (int i = 0; i < 20; ++i) a[i] = b[i] = i;
  std::mt19937_64 r1(11), r2(11);
  Shuffle(a, r1);
  Shuffle(b, r2);
  EXPECT_EQ(a, b);
  std::vector<int> sorted = a;
  std::sort(sorted.begin(), sorted.end());
  for (int i = 0; i < 20; ++i) EXPECT_EQ(sorted[i], i);
  std::vector<int> ident(20);
  for (int i = 0; i < 20; ++i) ident[i] = i;
  EXPECT_NE(a, ident);
}

TEST(Metrics, PercentileInterpolatesBetweenClosestRanks) {
  // Sorted {1, 2, 3, 4}, n = 4, h = q·3: q 0.5 → h 1.5 → 2 + 0.5·(3 − 2) = 2.5; q 0.99 → h 2.97
  // → 3 + 0.97·(4 − 3) = 3.97; q 0.1 → h 0.3 → 1.3; the ends are the minimum and maximum.
  const std::vector<double> v = {3.0, 1.0, 4.0, 2.0};
  EXPECT_NEAR(Percentile(v, 0.5), 2.5, kExact);
  EXPECT_NEAR(Percentile(v, 0.99), 3.97, kExact);
  EXPECT_NEAR(Percentile(v, 0.1), 1.3, kExact);
  EXPECT_EQ(Percentile(v, 0.0), 1.0);
  EXPECT_EQ(Percentile(v, 1.0), 4.0);
  // Two values: the median is their mean (nearest rank would give one of them).
  EXPECT_NEAR(Percentile({-40.0, -10.0}, 0.5), -25.0, kExact);
  // One value is every quantile; h = q·4 = 2 lands on a rank exactly: v(2) of {10, 20, 30, 40, 50}.
  EXPECT_EQ(Percentile({7.0}, 0.9), 7.0);
  EXPECT_EQ(Percentile({50.0, 10.0, 40.0, 20.0, 30.0}, 0.5), 30.0);
  const std::vector<double> sorted = {10.0, 20.0, 30.0, 40.0, 50.0};
  EXPECT_NEAR(PercentileOfSorted(sorted, 0.9), 46.0, kExact);  // h 3.6 → 40 + 0.6·10
}

TEST(Metrics, PercentileOfNothingOrOutsideZeroOneIsNaN) {
  EXPECT_TRUE(std::isnan(Percentile({}, 0.5)));
  EXPECT_TRUE(std::isnan(Percentile({1.0, 2.0}, -0.1)));
  EXPECT_TRUE(std::isnan(Percentile({1.0, 2.0}, 1.5)));
}

}  // namespace
}  // namespace pmon::eval
