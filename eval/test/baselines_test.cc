#include "pmon/eval/baselines.h"

#include <gtest/gtest.h>

#include <vector>

namespace pmon::eval {
namespace {

// Two classes on a line: class 0 around 0, class 1 around 10, and one class-1 outlier at 1.
const std::vector<std::vector<double>> kRows = {{0.0}, {0.5}, {-0.5}, {10.0}, {10.5}, {9.5}, {1.0}};
const std::vector<int> kLabels = {0, 0, 0, 1, 1, 1, 1};
const std::vector<int> kBoth = {0, 1};

TEST(NearestCentroid, NearestAdmissibleMean) {
  NearestCentroid nc;
  nc.Fit(kRows, kLabels, 3);
  const std::vector<double> near1 = {1.2};
  EXPECT_EQ(nc.Predict(near1, kBoth), 0);  // centroid 1 is (10+10.5+9.5+1)/4 = 7.75
  const std::vector<double> at7 = {7.0};
  EXPECT_EQ(nc.Predict(at7, kBoth), 1);
  const std::vector<int> only1 = {1};
  EXPECT_EQ(nc.Predict(near1, only1), 1);
  const std::vector<int> only2 = {2};  // no training rows of class 2
  EXPECT_EQ(nc.Predict(near1, only2), -1);
}

TEST(KNearestNeighbours, MajorityOfTheK) {
  KNearestNeighbours knn;
  knn.Fit(kRows, kLabels, 2);
  const std::vector<double> x = {1.1};
  knn.set_k(1);
  EXPECT_EQ(knn.Predict(x, kBoth), 1);  // the outlier at 1.0
  knn.set_k(3);
  EXPECT_EQ(knn.Predict(x, kBoth), 0);  // 1.0 (1), 0.5 (0), 0.0 (0)
  knn.set_k(2);
  EXPECT_EQ(knn.Predict(x, kBoth), 1);  // a 1–1 tie goes to the nearest
  const std::vector<int> only0 = {0};
  knn.set_k(1);
  EXPECT_EQ(knn.Predict(x, only0), 0);
}

TEST(KNearestNeighbours, LeaveOneOutChoosesK) {
  KNearestNeighbours knn;
  knn.Fit(kRows, kLabels, 2);
  // Leave-one-out hits: k = 1 misses the outlier (its nearest is 0.5) → 6/7; k = 3 also 6/7;
  // k = 7 (all six others): the outlier sees 3 vs 3 → nearest (0.5, class 0), a miss, and each
  // class-0 row sees 2 vs 4 → misses: 3/7. The tie between 1 and 3 goes to the smaller.
  const int candidates[] = {7, 3, 1};
  EXPECT_EQ(knn.ChooseK(candidates, [](int) { return std::span<const int>(kBoth); }), 1);
  EXPECT_EQ(knn.k(), 1);
  const int without_one[] = {7, 3};
  EXPECT_EQ(knn.ChooseK(without_one, [](int) { return std::span<const int>(kBoth); }), 3);
}

TEST(Baselines, MajorityAmongAndMeanWrench) {
  const std::vector<int> counts = {5, 9, 9, 1};
  const std::vector<int> adm = {0, 2, 1};
  EXPECT_EQ(MajorityAmong(counts, adm), 2);  // ties: the first listed
  EXPECT_EQ(MajorityAmong(counts, {}), -1);
  std::vector<Sample> s(6);
  for (int i = 0; i < 6; ++i) s[i].wrench[kFx] = i;
  EventWindow w;
  w.samples = s;
  w.onset_index = 2;
  const int axes[] = {kFx};
  EXPECT_DOUBLE_EQ(MeanWrench(w, -2, 2, axes)[0], 0.5);
  EXPECT_DOUBLE_EQ(MeanWrench(w, 0, 10, axes)[0], 3.5);  // clipped to samples 2..5
}

}  // namespace
}  // namespace pmon::eval
