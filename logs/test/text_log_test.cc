#include "pmon/logs/text_log.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

namespace pmon::logs {
namespace {
namespace fs = std::filesystem;

fs::path Write(const std::string& name, const std::string& text) {
  const fs::path p = fs::path(::testing::TempDir()) / name;
  std::ofstream(p) << text;
  return p;
}

TextLogOptions Columns(const char* list) {
  TextLogOptions o;
  o.columns = *ParseColumnList(list);
  return o;
}

// The error must name the file, the line and the column.
void ExpectError(const absl::StatusOr<TextLog>& r, const std::string& where,
                 const std::string& what) {
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find(where), std::string::npos) << r.status().message();
  EXPECT_NE(r.status().message().find(what), std::string::npos) << r.status().message();
}

TEST(TextLog, WhitespaceWithoutHeaderAtTheMeasuredRate) {
  const auto p = Write("ws.txt", "0.000 1 2 3 4 5 6\n0.005 1.5 2 3 4 5 6\n  0.010\t2 2 3 4 5 6\n");
  auto r = ReadTextLog(p, Columns("t,fx,fy,fz,tx,ty,tz"));
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_FALSE(r->had_header);
  ASSERT_EQ(r->trials.size(), 1u);
  const auto& t = r->trials[0];
  ASSERT_EQ(t.samples.size(), 3u);
  EXPECT_EQ(t.samples[1].stamp_ns, 5'000'000);
  EXPECT_EQ(t.rate.period_ns, 5'000'000);
  EXPECT_DOUBLE_EQ(t.rate.rate_hz, 200.0);
  EXPECT_EQ(t.samples[2].wrench[kFx], 2.0);
  EXPECT_EQ(t.lines[2], 3);
}

TEST(TextLog, HeaderCsvMissingAxesAreNaNAndUnitsConvert) {
  const auto p = Write("h.csv", "time,Fx,fy,mz\n0,1,2,3\n2,1,2,3\n4,1,2,3\n");
  TextLogOptions o;
  o.time_unit = TimeUnit::kMilliseconds;
  o.force_scale = *ForceScale("kN");
  o.torque_scale = *TorqueScale("Nmm");
  auto r = ReadTextLog(p, o);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_TRUE(r->had_header);
  const Sample& s = r->trials[0].samples[1];
  EXPECT_EQ(s.stamp_ns, 2'000'000);
  EXPECT_DOUBLE_EQ(s.wrench[kFx], 1000.0);
  EXPECT_DOUBLE_EQ(s.wrench[kTz], 3e-3);
  EXPECT_TRUE(std::isnan(s.wrench[kFz]));
  EXPECT_TRUE(std::isnan(s.wrench[kTx]));
  EXPECT_DOUBLE_EQ(r->trials[0].rate.rate_hz, 500.0);
}

TEST(TextLog, SecondsReadBackExactly) {
  EXPECT_EQ(FormatStamp(1'234'567'891, TimeUnit::kSeconds), "1.234567891");
  EXPECT_EQ(FormatStamp(-5, TimeUnit::kSeconds), "-0.000000005");
  EXPECT_EQ(FormatStamp(2'500'000, TimeUnit::kMilliseconds), "2.500000");
  const auto p = Write("exact.csv", "t,fx\n1.234567891,0\n1.236567891,0\n1.2385678915,0\n");
  auto r = ReadTextLog(p, TextLogOptions{});
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->trials[0].samples[0].stamp_ns, 1'234'567'891);
  EXPECT_EQ(r->trials[0].samples[2].stamp_ns, 1'238'567'892);  // the 10th decimal rounds up
}

TEST(TextLog, GapsAreReportedAndKept) {
  const auto p = Write("gap.csv", "t,fx\n0,0\n0.01,0\n0.02,0\n0.05,0\n0.06,0\n");
  auto r = ReadTextLog(p, TextLogOptions{});
  ASSERT_TRUE(r.ok()) << r.status();
  const auto& t = r->trials[0];
  EXPECT_EQ(t.samples.size(), 5u);
  EXPECT_EQ(t.rate.gaps, 1);
  EXPECT_EQ(t.rate.missing, 2);
  EXPECT_EQ(t.rate.max_gap_line, 5);
}

TEST(TextLog, TrialColumnSplitsTrials) {
  const auto p = Write("multi.csv", "trial,t,fx\na,0,1\na,0.1,1\nb,5,2\nb,5.1,2\nb,5.2,2\n");
  auto r = ReadTextLog(p, TextLogOptions{});
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->trials.size(), 2u);
  EXPECT_EQ(r->trials[0].trial, "a");
  EXPECT_EQ(r->trials[1].samples.size(), 3u);
}

TEST(TextLogErrors, BadNumber) {
  const auto p = Write("bad.csv", "t,fx,fy\n0,1,2\n0.01,1,x2\n");
  ExpectError(ReadTextLog(p, TextLogOptions{}), "bad.csv:3:3 (fy)", "'x2' is not a number");
}

TEST(TextLogErrors, NaNValue) {
  const auto p = Write("nan.csv", "t,fx,fy\n0,1,2\n0.01,nan,2\n");
  ExpectError(ReadTextLog(p, TextLogOptions{}), "nan.csv:3:2 (fx)", "finite");
}

TEST(TextLogErrors, MissingColumn) {
  const auto p = Write("short.csv", "t,fx,fy\n0,1,2\n0.01,1\n");
  ExpectError(ReadTextLog(p, TextLogOptions{}), "short.csv:3:3", "a missing column");
}

TEST(TextLogErrors, NonMonotoneTime) {
  const auto p = Write("order.txt", "0 1\n0.01 1\n0.005 1\n");
  ExpectError(ReadTextLog(p, Columns("t,fx")), "order.txt:3:1 (t)", "is not after");
}

TEST(TextLogErrors, RateJitter) {
  const auto p = Write("jit.csv", "t,fx\n0,0\n0.01,0\n0.02,0\n0.0345,0\n0.0445,0\n0.0545,0\n");
  ExpectError(ReadTextLog(p, TextLogOptions{}), "jit.csv:5:1 (t)", "1.45 periods");
}

// A stamp whose nanoseconds do not fit (found by text_log_fuzzer) is an error, not an overflow.
TEST(TextLogErrors, StampOutOfRange) {
  const auto p = Write("huge.csv", "t,fx\n0,1\n011111111111111,1\n");
  ExpectError(ReadTextLog(p, TextLogOptions{}), "huge.csv:3:1 (t)", "within ±4e18 ns");
  const auto q = Write("hugee.csv", "t,fx\n0,1\n1e300,1\n");
  ExpectError(ReadTextLog(q, TextLogOptions{}), "hugee.csv:3:1 (t)", "is not a time");
  const auto r = Write("neg.csv", "t,fx\n-99999999999,1\n0,1\n");
  ExpectError(ReadTextLog(r, TextLogOptions{}), "neg.csv:2:1 (t)", "is not a time");
}

TEST(TextLogErrors, EmptyTrial) {
  const auto p = Write("empty.csv", "t,fx,fy\n\n");
  ExpectError(ReadTextLog(p, TextLogOptions{}), "empty.csv", "no samples");
  const auto q = Write("nothing.csv", "");
  ExpectError(ReadTextLog(q, TextLogOptions{}), "nothing.csv", "no samples");
}

TEST(TextLogErrors, HeaderlessWithoutColumnsAndUnknownColumn) {
  ExpectError(ReadTextLog(Write("nohead.csv", "0,1\n1,1\n"), TextLogOptions{}), "nohead.csv:1",
              "--columns");
  ExpectError(ReadTextLog(Write("unk.csv", "t,force\n0,1\n1,1\n"), TextLogOptions{}), "unk.csv:1",
              "'force' is not known");
  EXPECT_FALSE(ParseColumnList("fx,fy").ok());
  EXPECT_FALSE(ParseColumnList("t,fx,fx").ok());
  EXPECT_FALSE(ParseTimeUnit("min").ok());
  EXPECT_FALSE(ForceScale("kgf").ok());
}

TEST(Labels, StatesAndEvents) {
  auto s = ReadLabels(Write("l.csv", "time,state\n0,free\n1.5,touch\n"), TimeUnit::kSeconds);
  ASSERT_TRUE(s.ok()) << s.status();
  ASSERT_EQ(s->size(), 2u);
  EXPECT_EQ((*s)[1].stamp_ns, 1'500'000'000);
  EXPECT_EQ((*s)[1].state, "touch");
  EXPECT_EQ((*s)[1].line, 3);
  auto e = ReadLabels(Write("e.csv", "time,event\n10,grasp\n"), TimeUnit::kMilliseconds);
  ASSERT_TRUE(e.ok());
  EXPECT_EQ((*e)[0].event, "grasp");
  auto bad = ReadLabels(Write("lb.csv", "time,state\n1,a\n0.5,b\n"), TimeUnit::kSeconds);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("lb.csv:3:1"), std::string::npos) << bad.status();
  auto head = ReadLabels(Write("lh.csv", "when,state\n1,a\n"), TimeUnit::kSeconds);
  ASSERT_FALSE(head.ok());
  EXPECT_NE(head.status().message().find("lh.csv:1:1"), std::string::npos) << head.status();
}

}  // namespace
}  // namespace pmon::logs
