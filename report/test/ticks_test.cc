#include "pmon/report/ticks.h"

#include <gtest/gtest.h>

namespace pmon::report {
namespace {

std::vector<std::string> Labels(const std::vector<Tick>& t) {
  std::vector<std::string> l;
  for (const auto& x : t)
    if (!x.label.empty()) l.push_back(x.label);
  return l;
}

std::vector<double> Values(const std::vector<Tick>& t) {
  std::vector<double> v;
  for (const auto& x : t) v.push_back(x.value);
  return v;
}

TEST(TicksTest, LinearStepsAreOneTwoOrFiveTimesAPowerOfTen) {
  EXPECT_EQ(Labels(LinearTicks(0, 100, 5)),
            (std::vector<std::string>{"0", "20", "40", "60", "80", "100"}));
  // 0.1 steps print as the decimals, not 0.30000000000000004.
  EXPECT_EQ(Labels(LinearTicks(0, 0.5, 5)),
            (std::vector<std::string>{"0", "0.1", "0.2", "0.3", "0.4", "0.5"}));
  EXPECT_EQ(Labels(LinearTicks(-3.2, 7.9, 4)),
            (std::vector<std::string>{"-2", "0", "2", "4", "6"}));
  EXPECT_EQ(Labels(LinearTicks(81.5, 100, 4)),
            (std::vector<std::string>{"85", "90", "95", "100"}));
}

// The trade-off plot's range (2 µs qualitative … 175 µs fused): two decades, 1-2-5 labelled.
TEST(TicksTest, LogTicksAreValuesNotExponents) {
  const auto t = LogTicks(2.0, 175.0);
  EXPECT_EQ(Labels(t), (std::vector<std::string>{"2", "5", "10", "20", "50", "100"}));
  EXPECT_EQ(Values(t), (std::vector<double>{2, 3, 4, 5, 6, 7, 8, 9, 10, 20, 30, 40, 50, 60, 70,
                                            80, 90, 100}));
  // Five decades: only the decades are labelled, the digits between them are minor ticks.
  const auto wide = LogTicks(0.01, 1000.0);
  EXPECT_EQ(Labels(wide), (std::vector<std::string>{"0.01", "0.1", "1", "10", "100", "1000"}));
  EXPECT_EQ(wide.size(), 5u * 9 + 1);
  EXPECT_DOUBLE_EQ(wide[9].value, 0.1);
}

TEST(TicksTest, LogTicksWithinADecadeLabelEveryDigitOrFallBackToLinear) {
  EXPECT_EQ(Labels(LogTicks(60, 180)), (std::vector<std::string>{"60", "70", "80", "90", "100"}));
  // No two digits × 10^k inside [62, 68]: linear ticks of the values.
  EXPECT_EQ(Labels(LogTicks(62, 68)), (std::vector<std::string>{"62", "64", "66", "68"}));
  EXPECT_TRUE(LogTicks(0, 10).empty());
  EXPECT_TRUE(LogTicks(10, 1).empty());
}

TEST(TicksTest, LabelsUseExponentsOnlyFarFromOne) {
  EXPECT_EQ(TickLabel(0.001), "0.001");
  EXPECT_EQ(TickLabel(250000), "250000");
  EXPECT_EQ(TickLabel(1e6), "1e+06");
  EXPECT_EQ(TickLabel(0), "0");
}

}  // namespace
}  // namespace pmon::report
