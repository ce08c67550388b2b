#include "pmon/framework/dataset.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace pmon {
namespace {
namespace fs = std::filesystem;

fs::path TempDir() {
  fs::path d = fs::temp_directory_path() /
               ("pmon_dataset_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
                "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
  fs::create_directories(d);
  return d;
}

Dataset Small() {
  Dataset d;
  d.header.set_sample_rate_hz(500);
  d.header.set_task("mini");
  d.header.add_event_names("a");
  d.header.add_event_names("b");
  for (int k = 0; k < 3; ++k) {
    pmon::v1::EventExample e;
    e.set_event(k == 2 ? "b" : "a");
    e.set_id("ex" + std::to_string(k));
    e.set_onset_index(1);
    std::vector<Sample> s(4);
    for (int i = 0; i < 4; ++i) {
      s[i].stamp_ns = i * 2'000'000;
      s[i].wrench = {double(i), double(k), 0, 0, 0, 0.5};
    }
    AppendSamples(s, e.mutable_samples());
    d.examples.push_back(e);
  }
  return d;
}

TEST(DatasetTest, WriteReadRoundTrip) {
  const fs::path f = TempDir() / "small.pmds";
  ASSERT_TRUE(WriteDataset(f, Small()).ok());
  EXPECT_FALSE(fs::exists(f.string() + ".tmp"));
  auto d = ReadDataset(f);
  ASSERT_TRUE(d.ok()) << d.status();
  EXPECT_EQ(d->header.format(), kDatasetFormat);
  ASSERT_EQ(d->examples.size(), 3u);
  const auto s = ToSamples(d->examples[2].samples());
  EXPECT_EQ(s[3].wrench[kFx], 3.0);
  EXPECT_EQ(s[3].wrench[kFy], 2.0);
  EXPECT_FALSE(s[3].has_motion());
  const auto counts = CountPerEvent(*d);
  EXPECT_EQ(counts[0], (std::pair<std::string, int>{"a", 2}));
  EXPECT_EQ(counts[1], (std::pair<std::string, int>{"b", 1}));
}

TEST(DatasetTest, TruncatedFileIsDataLoss) {
  const fs::path f = TempDir() / "t.pmds";
  ASSERT_TRUE(WriteDataset(f, Small()).ok());
  fs::resize_file(f, fs::file_size(f) - 5);
  auto d = ReadDataset(f);
  ASSERT_FALSE(d.ok());
  EXPECT_EQ(d.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_NE(d.status().message().find("example 2"), std::string::npos);
}

TEST(DatasetTest, ForeignFileIsRejected) {
  const fs::path f = TempDir() / "x.pmds";
  std::ofstream(f) << "hello, world";
  EXPECT_EQ(ReadDataset(f).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ReadDataset(TempDir() / "nope.pmds").status().code(), absl::StatusCode::kNotFound);
}

TEST(DatasetTest, BadExamplesNameTheField) {
  Dataset d = Small();
  d.examples[1].set_event("zzz");
  EXPECT_NE(ValidateExample(d.examples[1], d.header).message().find("event = 'zzz'"),
            std::string::npos);
  pmon::v1::SensorBatch b = Small().examples[0].samples();
  b.set_fy(2, std::numeric_limits<double>::infinity());
  auto s = ValidateBatch(b);
  EXPECT_NE(s.message().find("sample 2: fy = inf"), std::string::npos) << s.message();
  b = Small().examples[0].samples();
  b.set_stamp_ns(3, 0);
  EXPECT_NE(ValidateBatch(b).message().find("sample 3: stamp_ns"), std::string::npos);
  b = Small().examples[0].samples();
  b.mutable_tz()->RemoveLast();
  EXPECT_NE(ValidateBatch(b).message().find("batch.tz has 3 values for 4 stamps"),
            std::string::npos);
}

TEST(DatasetTest, MotionStartAfterTheOnsetIsRejected) {
  Dataset d = Small();
  d.examples[0].set_motion_start_index(2);  // onset_index is 1
  const auto s = ValidateExample(d.examples[0], d.header);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("motion_start_index = 2"), std::string::npos) << s.message();
  d.examples[0].set_motion_start_index(1);
  EXPECT_TRUE(ValidateExample(d.examples[0], d.header).ok());
}

// An example with two force steps in Fy: one during the hold (k = 100, before the motion starts at
// 300) and one at the "event" (k = 400, onset 405).
pmon::v1::EventExample TwoSteps(int motion_start) {
  pmon::v1::EventExample e;
  e.set_event("a");
  e.set_onset_index(405);
  e.set_motion_start_index(motion_start);
  std::vector<Sample> s(800);
  for (int i = 0; i < 800; ++i) {
    s[i].stamp_ns = i * 2'000'000LL;
    s[i].wrench = {0, (i >= 100 ? 10.0 : 0.0) + (i >= 400 ? 10.0 : 0.0), 0, 0, 0, 0};
  }
  AppendSamples(s, e.mutable_samples());
  return e;
}

TEST(DatasetTest, PlaceWindowIgnoresTriggersBeforeTheMotion) {
  DetectorConfig c;
  c.delta_t_s = 0.02;  // 10 samples
  c.delta_f = 100.0;   // a 10 N step is 500 N/s
  c.holdoff_samples = 500;
  EventDetector d(c);
  WindowPlacement p{&c, 250, 100};
  // Motion starts at 300: the hold's step (k = 100) is ignored and its hold-off (to 600) ends at
  // the motion's start, so the event's step triggers at its first sample.
  pmon::v1::EventExample e = TwoSteps(300);
  std::vector<Sample> s = ToSamples(e.samples());
  EXPECT_EQ(PlaceWindow(e, s, d, p, 256), 400);
  // Without a motion start the hold's step is the first trigger, but it is earlier than
  // onset − 250 and its hold-off swallows the event's step: no trigger in range.
  e.set_motion_start_index(0);
  EXPECT_EQ(PlaceWindow(e, s, d, p, 256), -1);
  // A wider range takes the hold's step.
  WindowPlacement wide{&c, 350, 100};
  EXPECT_EQ(PlaceWindow(e, s, d, wide, 256), 100);
  // The feature stage's length bounds late triggers: 800 − 450 = 350 < 400.
  e.set_motion_start_index(300);
  EXPECT_EQ(PlaceWindow(e, s, d, p, 450), -1);
}

TEST(DatasetTest, CsvRoundTripAndErrors) {
  const fs::path dir = TempDir();
  SignalRecord rec;
  rec.sample_rate_hz = 500;
  for (int i = 0; i < 5; ++i) {
    Sample s;
    s.stamp_ns = i * 2'000'000;
    s.wrench = {0.1 * i, -1.0, 2.0, 0, 0, 1.0 / 3};
    rec.samples.push_back(s);
  }
  ASSERT_TRUE(WriteCsv(dir / "a.csv", rec).ok());
  auto back = ReadCsv(dir / "a.csv", 500);
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->samples.size(), 5u);
  EXPECT_EQ(back->samples[4].wrench[kTz], 1.0 / 3);  // 17 digits round-trip exactly
  std::ofstream(dir / "b.csv") << "stamp_ns,fx,fy,fz,tx,ty,tz\n0,1,2,3,4,5,x\n";
  auto bad = ReadCsv(dir / "b.csv", 500);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("row 2: tz = 'x'"), std::string::npos);
  std::ofstream(dir / "c.csv") << "stamp_ns,fx,fy,fz,tx,ty\n";
  EXPECT_NE(ReadCsv(dir / "c.csv", 500).status().message().find("missing column tz"),
            std::string::npos);
}

// Issue 17: values a log cannot hold are refused naming the row, the column and the rule.
TEST(DatasetTest, CsvRefusesNanInfinityOverflowAndTrailingText) {
  const fs::path dir = TempDir();
  const std::pair<const char*, const char*> bad[] = {
      {"0,nan,0,0,0,0,0", "row 2: fx = 'nan'. Violated constraint: finite"},
      {"0,0,1e400,0,0,0,0", "row 2: fy = '1e400'. Violated constraint: finite"},
      {"0,0,0,-inf,0,0,0", "row 2: fz = '-inf'. Violated constraint: finite"},
      {"0,0,0,0,1.5abc,0,0", "row 2: tx = '1.5abc' is not a number"},
      {"99999999999999999999,0,0,0,0,0,0",
       "row 2: stamp_ns = '99999999999999999999'. Violated constraint: an integer in int64"},
      {"12x,0,0,0,0,0,0", "row 2: stamp_ns = '12x'. Violated constraint: an integer in int64"},
  };
  for (const auto& [row, message] : bad) {
    std::ofstream(dir / "bad.csv") << "stamp_ns,fx,fy,fz,tx,ty,tz\n" << row << "\n";
    const auto r = ReadCsv(dir / "bad.csv", 500);
    ASSERT_FALSE(r.ok()) << row;
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument) << row;
    EXPECT_EQ(std::string(r.status().message()), (dir / "bad.csv").string() + ": " + message);
  }
  // nan in a motion column is "not recorded"; inf is not.
  std::ofstream(dir / "m.csv") << "stamp_ns,fx,fy,fz,tx,ty,tz,x\n0,1,2,3,4,5,6,nan\n2000000,1,2,3,4,5,6,inf\n";
  const auto m = ReadCsv(dir / "m.csv", 500);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("row 3: x = 'inf'. Violated constraint: finite, or nan"),
            std::string::npos)
      << m.status();
}

}  // namespace
}  // namespace pmon
