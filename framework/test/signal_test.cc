#include "pmon/framework/signal.h"

#include <gtest/gtest.h>

#include <limits>

namespace pmon {
namespace {

constexpr std::int64_t kPeriod = 2'000'000;  // 500 Hz

Sample At(std::int64_t stamp, double fx = 0) {
  Sample s;
  s.stamp_ns = stamp;
  s.wrench[kFx] = fx;
  return s;
}

TEST(SampleRingTest, AcceptsRegularStream) {
  SampleRing ring(4, kPeriod);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(ring.Push(At(i * kPeriod, i)), PushResult::kOk);
  EXPECT_EQ(ring.size(), 3u);
  EXPECT_EQ(ring.back().wrench[kFx], 2);
  EXPECT_TRUE(std::isnan(ring.back().wrench[kFy]));  // missing axis stays NaN
  EXPECT_FALSE(ring.back().has_motion());
}

TEST(SampleRingTest, DetectsGapDuplicateAndOutOfOrder) {
  SampleRing ring(8, kPeriod);
  ASSERT_EQ(ring.Push(At(0)), PushResult::kOk);
  ASSERT_EQ(ring.Push(At(kPeriod)), PushResult::kOk);
  EXPECT_EQ(ring.Push(At(kPeriod)), PushResult::kDuplicate);
  EXPECT_EQ(ring.Push(At(kPeriod / 2)), PushResult::kOutOfOrder);
  // Stamps 2 and 3 missing: the next is 4 periods on.
  EXPECT_EQ(ring.Push(At(4 * kPeriod)), PushResult::kGap);
  EXPECT_EQ(ring.last_gap(), 2);
  EXPECT_EQ(ring.missing_samples(), 2);
  // Jitter of 0.4 of a period is not a gap.
  EXPECT_EQ(ring.Push(At(5 * kPeriod + 4 * kPeriod / 10)), PushResult::kOk);
  EXPECT_EQ(ring.size(), 4u);  // rejected samples are not stored
  EXPECT_EQ(ring.duplicates(), 1);
  EXPECT_EQ(ring.out_of_order(), 1);
  EXPECT_EQ(ring.gaps(), 1);
}

TEST(SampleRingTest, WrapsAndCopiesNewestOldestFirst) {
  SampleRing ring(3, kPeriod);
  for (int i = 0; i < 7; ++i) ring.Push(At(i * kPeriod, i));
  EXPECT_EQ(ring.size(), 3u);
  EXPECT_EQ(ring.at(0).wrench[kFx], 4);
  std::vector<Sample> out(2);
  ASSERT_TRUE(ring.CopyLatest(out));
  EXPECT_EQ(out[0].wrench[kFx], 5);
  EXPECT_EQ(out[1].wrench[kFx], 6);
  std::vector<Sample> too_many(4);
  EXPECT_FALSE(ring.CopyLatest(too_many));
}

// Stamps at the int64 extremes (issue 17): the step between them is 2^64 - 1 ns, which does not
// fit an int64; the count is exact in unsigned arithmetic and saturates instead of wrapping.
TEST(SampleRingTest, StampsAtTheInt64ExtremesDoNotOverflowTheMissingCount) {
  constexpr std::int64_t kMin = std::numeric_limits<std::int64_t>::min();
  constexpr std::int64_t kMax = std::numeric_limits<std::int64_t>::max();
  SampleRing ring(4, kPeriod);
  ASSERT_EQ(ring.Push(At(kMin)), PushResult::kOk);
  ASSERT_EQ(ring.Push(At(kMax)), PushResult::kGap);
  // (2^64 - 1) / 2e6 = 9223372036854.78 periods, rounded to 9223372036855: that many minus one
  // samples are missing.
  EXPECT_EQ(ring.last_gap(), 9223372036854);
  EXPECT_EQ(ring.missing_samples(), 9223372036854);
  EXPECT_EQ(ring.gaps(), 1);

  SampleRing ns(4, 1);  // a 1 ns period: 2^63 missing samples do not fit; the count saturates
  ASSERT_EQ(ns.Push(At(kMin)), PushResult::kOk);
  ASSERT_EQ(ns.Push(At(0)), PushResult::kGap);
  EXPECT_EQ(ns.missing_samples(), kMax);
  ASSERT_EQ(ns.Push(At(kMax)), PushResult::kGap);
  EXPECT_EQ(ns.missing_samples(), kMax);
  EXPECT_EQ(ns.gaps(), 2);
}

}  // namespace
}  // namespace pmon
