#include "pmon/scorbot/replay_backend.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "pmon/framework/dataset.h"
#include "pmon/scorbot/driver.h"

namespace pmon::scorbot {
namespace {

TaskModel LoadTask() {
  auto t = TaskModel::FromTextFile("tasks/l_shape_planar.textproto");
  EXPECT_TRUE(t.ok()) << t.status();
  return *std::move(t);
}

std::vector<Sample> RandomSamples(int n, bool motion, std::uint32_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 5.0);
  std::vector<Sample> s(n);
  for (int i = 0; i < n; ++i) {
    s[i].stamp_ns = 1'000'000'000 + i * 2'000'000;
    for (double& v : s[i].wrench) v = g(rng);
    if (motion) {
      for (double& v : s[i].motion) v = g(rng) * 1e-3;
    }
  }
  return s;
}

TEST(ScorbotReplayBackendTest, CsvLogIsReproducedExactly) {
  const auto path = std::filesystem::path(::testing::TempDir()) / "scorbot_replay.csv";
  SignalRecord rec;
  rec.sample_rate_hz = kSampleRateHz;
  rec.samples = RandomSamples(300, /*motion=*/true, 17);
  // (A lone nan in a wrench column is refused naming row and axis: DatasetTest.CsvRefuses….)
  ASSERT_TRUE(WriteCsv(path, rec).ok());
  auto b = ReplayBackend::Open(path, LoadTask());
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_FALSE((*b)->motion_changes_signal());
  Sample s;
  int state = 0;
  for (int i = 0; i < 300; ++i) {
    ASSERT_TRUE((*b)->Step(&s, &state));
    for (int a = 0; a < kWrenchAxes; ++a) {
      ASSERT_EQ(s.wrench[a], rec.samples[i].wrench[a]) << "sample " << i << " axis " << a;
    }
    for (int a = 0; a < kMotionAxes; ++a) ASSERT_EQ(s.motion[a], rec.samples[i].motion[a]);
    EXPECT_EQ(state, -1);  // a CSV log has no ground truth
  }
  EXPECT_EQ((*b)->pose().x, rec.samples[299].motion[kPx]);
  EXPECT_FALSE((*b)->Step(&s, &state));
}

TEST(ScorbotReplayBackendTest, DatasetGivesTheLabelledContactStatePerSample) {
  TaskModel task = LoadTask();
  Dataset ds;
  ds.header.set_format(kDatasetFormat);
  ds.header.set_version(1);
  ds.header.set_sample_rate_hz(kSampleRateHz);
  ds.header.set_task(task.name());
  for (int k = 0; k < task.num_events(); ++k) ds.header.add_event_names(task.event(k).name());
  const int e1 = 0, e5 = 4;  // g1 → g2, g2 → g3
  for (int k : {e1, e5}) {
    auto* ex = &ds.examples.emplace_back();
    ex->set_event(task.event(k).name());
    ex->set_from_state(task.event(k).from());
    ex->set_to_state(task.event(k).to());
    ex->set_onset_index(4);
    ex->set_id("ex" + std::to_string(k));
    AppendSamples(RandomSamples(10, false, 100 + k), ex->mutable_samples());
  }
  const auto path = std::filesystem::path(::testing::TempDir()) / "scorbot_replay.pmds";
  ASSERT_TRUE(WriteDataset(path, ds).ok());
  auto b = ReplayBackend::Open(path, task);
  ASSERT_TRUE(b.ok()) << b.status();
  ASSERT_EQ((*b)->samples().size(), 20u);
  const int g1 = task.StateIndex("g1"), g2 = task.StateIndex("g2"), g3 = task.StateIndex("g3");
  const std::vector<int> expected = {g1, g1, g1, g1, g2, g2, g2, g2, g2, g2,
                                     g2, g2, g2, g2, g3, g3, g3, g3, g3, g3};
  EXPECT_EQ((*b)->contact_states(), expected);
  Sample s;
  int state = -1;
  for (int i = 0; i < 15; ++i) ASSERT_TRUE((*b)->Step(&s, &state));
  EXPECT_EQ(state, g3);
  EXPECT_EQ(s.wrench[kFx], ds.examples[1].samples().fx(4));
  EXPECT_EQ((*b)->contacts(), task.ContactKeys(g3));
}

TEST(ScorbotReplayBackendTest, BadSourcesAreClearErrors) {
  auto missing = ReplayBackend::Open("/nonexistent/log.csv", LoadTask());
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(std::string(missing.status().message()),
            "--replay = /nonexistent/log.csv: no such file");
  const auto path = std::filesystem::path(::testing::TempDir()) / "scorbot_empty.csv";
  SignalRecord empty;
  ASSERT_TRUE(WriteCsv(path, empty).ok());
  auto none = ReplayBackend::Open(path, LoadTask());
  EXPECT_EQ(none.status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(ScorbotReplayBackendTest, ScenarioChangesAreRefused) {
  auto b = ReplayBackend::FromSamples(LoadTask(), RandomSamples(5, false, 1), {});
  ASSERT_TRUE(b.ok());
  Episode e;
  e.has_scenario = true;
  e.scenario.set_friction(0.5);
  absl::Status st = (*b)->Reset(e);
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(st.message()),
            "scenario.friction = 0.5. Violated constraint: unset: a replay cannot change a "
            "recorded signal");
}

// A 200 Hz log plays at 200 Hz: the back end reports the log's period, and the driver stamps the
// stream with it (before this, every sample was re-stamped 2 ms after the previous one).
TEST(ScorbotReplayBackendTest, CsvLogPlaysAtItsOwnRate) {
  const auto path = std::filesystem::path(::testing::TempDir()) / "scorbot_replay_200hz.csv";
  SignalRecord rec;
  rec.samples = RandomSamples(50, false, 3);
  for (int i = 0; i < 50; ++i) rec.samples[i].stamp_ns = 7'000'000'000 + i * 5'000'000LL;
  ASSERT_TRUE(WriteCsv(path, rec).ok());
  auto b = ReplayBackend::Open(path, LoadTask());
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_EQ((*b)->sample_period_ns(), 5'000'000);
  Driver d(*std::move(b), DriverOptions{});
  EXPECT_EQ(d.sample_period_ns(), 5'000'000);
  std::vector<StepRecord> out(4);
  ASSERT_EQ(d.Step(out), 4);
  EXPECT_EQ(out[0].sample.stamp_ns, 0);
  EXPECT_EQ(out[3].sample.stamp_ns, 3 * 5'000'000);
  EXPECT_EQ(out[3].sample.wrench[kFx], rec.samples[3].wrench[kFx]);
}

// A dataset with whole-trial records (pmon log import) plays its records at the header's rate,
// the contact state following the label stamps.
TEST(ScorbotReplayBackendTest, DatasetRecordsPlayAtTheDatasetRate) {
  TaskModel task = LoadTask();
  Dataset ds;
  ds.header.set_sample_rate_hz(250.0);
  ds.header.add_event_names("e1");
  pmon::v1::TrialRecord r;
  r.set_trial("t1");
  std::vector<Sample> s = RandomSamples(12, false, 9);
  for (int i = 0; i < 12; ++i) s[i].stamp_ns = i * 4'000'000LL;
  AppendSamples(s, r.mutable_samples());
  auto* a = r.add_labels();
  a->set_index(0);
  a->set_state("g1");
  auto* b = r.add_labels();
  b->set_index(7);
  b->set_stamp_ns(28'000'000);
  b->set_state("g2");
  b->set_event("e1");
  ds.records.push_back(r);
  const auto path = std::filesystem::path(::testing::TempDir()) / "scorbot_replay_records.pmds";
  ASSERT_TRUE(WriteDataset(path, ds).ok());
  auto back = ReplayBackend::Open(path, task);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ((*back)->sample_period_ns(), 4'000'000);
  ASSERT_EQ((*back)->samples().size(), 12u);
  const int g1 = task.StateIndex("g1"), g2 = task.StateIndex("g2");
  EXPECT_EQ((*back)->contact_states()[6], g1);
  EXPECT_EQ((*back)->contact_states()[7], g2);
  EXPECT_EQ((*back)->contact_states()[11], g2);
}

}  // namespace
}  // namespace pmon::scorbot
