#include "pmon/logs/log_import.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

namespace pmon::logs {
namespace {
namespace fs = std::filesystem;

fs::path Dir(const std::string& name) {
  const fs::path d = fs::path(::testing::TempDir()) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

void Write(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

// A 200 Hz whitespace log of `n` samples starting at t0 seconds, a step in fx at `step`.
std::string Log(int n, double t0, int step) {
  std::string s;
  char buf[128];
  for (int i = 0; i < n; ++i) {
    std::snprintf(buf, sizeof buf, "%.3f %g 0.5 -1 0.01 0.02 0.03\n", t0 + i * 0.005,
                  i < step ? 0.0 : 5.0);
    s += buf;
  }
  return s;
}

ImportOptions Opts() {
  ImportOptions o;
  o.log.columns = *ParseColumnList("t,fx,fy,fz,tx,ty,tz");
  o.window_before_s = 0.2;
  o.window_after_s = 0.3;
  return o;
}

TEST(LogImport, ManifestToExamplesRecordsAndTask) {
  const fs::path d = Dir("import_ok");
  Write(d / "a.txt", Log(400, 10.0, 200));
  Write(d / "a.lab", "time,state\n10.0,free\n11.0,touch\n11.5,pressed\n");
  Write(d / "b.txt", Log(300, 0.0, 100));
  Write(d / "b.lab", "time,state\n0,free\n0.5,touch\n");
  Write(d / "m.csv", "trial,log,labels\nA,a.txt,a.lab\nB,b.txt,b.lab\n");
  auto r = ImportManifest(d / "m.csv", Opts());
  ASSERT_TRUE(r.ok()) << r.status();
  const Dataset& ds = r->dataset;
  EXPECT_DOUBLE_EQ(ds.header.sample_rate_hz(), 200.0);
  ASSERT_EQ(ds.records.size(), 2u);
  ASSERT_EQ(ds.examples.size(), 3u);
  const auto& e0 = ds.examples[0];
  EXPECT_EQ(e0.event(), "free->touch");
  EXPECT_EQ(e0.trial(), "A");
  EXPECT_EQ(e0.from_state(), "free");
  EXPECT_EQ(e0.onset_index(), 40);  // 0.2 s before
  EXPECT_EQ(e0.samples().stamp_ns_size(), 40 + 60);
  EXPECT_EQ(e0.samples().stamp_ns(e0.onset_index()), 11'000'000'000);
  EXPECT_EQ(ds.examples[1].event(), "touch->pressed");
  // The record holds every sample and the three labels at their samples.
  const auto& rec = ds.records[0];
  EXPECT_EQ(rec.samples().stamp_ns_size(), 400);
  ASSERT_EQ(rec.labels_size(), 3);
  EXPECT_EQ(rec.labels(1).index(), 200);
  EXPECT_EQ(rec.labels(1).event(), "free->touch");
  EXPECT_EQ(rec.labels(0).event(), "");
  // The generated task is valid and holds the network seen.
  auto task = TaskModel::FromProto(r->task);
  ASSERT_TRUE(task.ok()) << task.status();
  EXPECT_EQ(task->num_states(), 3);
  EXPECT_EQ(task->num_events(), 2);
  EXPECT_EQ(task->state(task->initial_state()).name(), "free");
  // Written and read back, records and examples survive.
  ASSERT_TRUE(WriteDataset(d / "out.pmds", ds).ok());
  auto back = ReadDataset(d / "out.pmds");
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->examples.size(), 3u);
  ASSERT_EQ(back->records.size(), 2u);
  EXPECT_EQ(back->records[1].labels(1).stamp_ns(), 500'000'000);
}

TEST(LogImport, AnySourceTaskScoresEveryEventFromOneState) {
  const fs::path d = Dir("import_any");
  Write(d / "a.txt", Log(400, 0.0, 200));
  Write(d / "a.lab", "time,state\n0,free\n1.0,touch\n1.5,free\n");
  Write(d / "m.csv", "trial,log,labels\nA,a.txt,a.lab\n");
  ImportOptions o = Opts();
  o.any_source = true;
  auto r = ImportManifest(d / "m.csv", o);
  ASSERT_TRUE(r.ok()) << r.status();
  auto task = TaskModel::FromProto(r->task);
  ASSERT_TRUE(task.ok()) << task.status();
  EXPECT_EQ(task->Admissible(task->StateIndex("any")).size(), 2u);
  EXPECT_EQ(r->dataset.examples[1].from_state(), "any");
}

TEST(LogImport, OneSamplePhaseAndCloseLabelsAreReported) {
  const fs::path d = Dir("import_notes");
  Write(d / "a.txt", Log(400, 0.0, 200));
  Write(d / "a.lab", "time,state\n0,free\n1.0,touch\n1.005,slip\n1.2,stuck\n");
  Write(d / "m.csv", "trial,log,labels\nA,a.txt,a.lab\n");
  auto r = ImportManifest(d / "m.csv", Opts());
  ASSERT_TRUE(r.ok()) << r.status();
  std::string all;
  for (const auto& n : r->notes) all += n + "\n";
  EXPECT_NE(all.find("a.lab:4: the phase begun at line 3 ('touch') lasts 1 sample"),
            std::string::npos)
      << all;
  EXPECT_NE(all.find("a.lab:5: 0.195 s after the change of line 4, closer than the 0.512 s"),
            std::string::npos)
      << all;
}

TEST(LogImportErrors, LabelsOutsideTheLog) {
  const fs::path d = Dir("import_outside");
  Write(d / "a.txt", Log(100, 0.0, 50));
  Write(d / "a.lab", "time,state\n0,free\n0.7,touch\n");
  Write(d / "m.csv", "trial,log,labels\nA,a.txt,a.lab\n");
  auto r = ImportManifest(d / "m.csv", Opts());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("a.lab:3:1 (time): 0.700000000 is outside the log a.txt"),
            std::string::npos)
      << r.status();
}

TEST(LogImportErrors, TrialsAtDifferentRatesAndManifestColumns) {
  const fs::path d = Dir("import_rates");
  Write(d / "a.txt", Log(100, 0.0, 50));
  std::string slow;
  for (int i = 0; i < 100; ++i) slow += std::to_string(i * 0.002) + " 0 0 0 0 0 0\n";
  Write(d / "b.txt", slow);
  Write(d / "m.csv", "trial,log,labels\nA,a.txt,\nB,b.txt,\n");
  auto r = ImportManifest(d / "m.csv", Opts());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("trial 'B' is at 500 Hz, trial 'A' at 200 Hz"),
            std::string::npos)
      << r.status();
  Write(d / "m2.csv", "trial,file\nA,a.txt\n");
  auto m = ImportManifest(d / "m2.csv", Opts());
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("m2.csv:1:2: manifest column 'file'"), std::string::npos)
      << m.status();
  // An error inside a log names that log's file, line and column.
  Write(d / "c.txt", "0 0 0 0 0 0 0\n0.005 0 0 0 0 0 oops\n");
  Write(d / "m3.csv", "trial,log,labels\nC,c.txt,\n");
  auto c = ImportManifest(d / "m3.csv", Opts());
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("c.txt:2:7 (tz): 'oops' is not a number"), std::string::npos)
      << c.status();
}

// pmon simulate's shape: examples with their own records, states of a task, stamps in ns at
// 500 Hz, values of full double precision. Exported and re-imported with the task, every window
// is the same, sample for sample and bit for bit.
TEST(LogRoundTrip, ExportedExamplesReimportIdentically) {
  auto task = TaskModel::FromText(R"pb(
    name: "t"
    states { name: "g1" }
    states { name: "g2" }
    states { name: "g3" }
    events { name: "e1" from: "g1" to: "g2" }
    events { name: "e2" from: "g2" to: "g3" }
    initial_state: "g1"
    goal_state: "g3")pb");
  ASSERT_TRUE(task.ok()) << task.status();
  Dataset native;
  native.header.set_sample_rate_hz(500);
  native.header.add_event_names("e1");
  native.header.add_event_names("e2");
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0.0, 0.37);
  for (int k = 0; k < 4; ++k) {
    pmon::v1::EventExample e;
    e.set_event(k % 2 ? "e2" : "e1");
    e.set_from_state(k % 2 ? "g2" : "g1");
    e.set_to_state(k % 2 ? "g3" : "g2");
    e.set_id("ex-" + std::to_string(k));
    e.set_onset_index(300);
    std::vector<Sample> s(650);
    for (int i = 0; i < 650; ++i) {
      s[i].stamp_ns = 123'456'789 + 2'000'000LL * (i + 1000 * k);
      for (int a : {kFx, kFy, kTz}) s[i].wrench[a] = noise(rng) + (i >= 300 ? 3.0 : 0.0);
    }
    AppendSamples(s, e.mutable_samples());
    native.examples.push_back(e);
  }
  const fs::path d = Dir("round_trip");
  for (TimeUnit unit : {TimeUnit::kSeconds, TimeUnit::kNanoseconds}) {
    ExportOptions eo;
    eo.time_unit = unit;
    eo.delimiter = unit == TimeUnit::kSeconds ? ',' : ' ';
    eo.header = unit == TimeUnit::kSeconds;
    auto rep = ExportDataset(native, d / TimeUnitName(unit), eo);
    ASSERT_TRUE(rep.ok()) << rep.status();
    EXPECT_EQ(rep->trials, 4);
    ImportOptions o;
    o.log.time_unit = unit;
    if (!eo.header) o.log.columns = *ParseColumnList("t fx fy tz");
    o.task = &*task;
    auto r = ImportManifest(rep->manifest, o);
    ASSERT_TRUE(r.ok()) << r.status();
    ASSERT_EQ(r->dataset.examples.size(), native.examples.size());
    for (std::size_t k = 0; k < native.examples.size(); ++k) {
      const auto& a = native.examples[k];
      const auto& b = r->dataset.examples[k];
      EXPECT_EQ(b.event(), a.event());
      EXPECT_EQ(b.from_state(), a.from_state());
      EXPECT_EQ(b.onset_index(), a.onset_index());
      EXPECT_EQ(b.trial(), a.id());
      ASSERT_EQ(b.samples().stamp_ns_size(), a.samples().stamp_ns_size());
      for (int i = 0; i < a.samples().stamp_ns_size(); ++i) {
        ASSERT_EQ(b.samples().stamp_ns(i), a.samples().stamp_ns(i));
        ASSERT_EQ(b.samples().fx(i), a.samples().fx(i));
        ASSERT_EQ(b.samples().tz(i), a.samples().tz(i));
        ASSERT_TRUE(std::isnan(b.samples().fz(i)));  // never measured: NaN, not zero
      }
    }
  }
}

TEST(LogImport, RecordsOfADatasetWithoutRecords) {
  Dataset d;
  pmon::v1::EventExample e;
  e.set_event("e1");
  e.set_from_state("g1");
  e.set_to_state("g2");
  e.set_id("x");
  e.set_onset_index(2);
  std::vector<Sample> s(4);
  for (int i = 0; i < 4; ++i) s[i].stamp_ns = i * 10;
  AppendSamples(s, e.mutable_samples());
  d.examples.push_back(e);
  auto r = RecordsOf(d);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].trial(), "x");
  ASSERT_EQ(r[0].labels_size(), 2);
  EXPECT_EQ(r[0].labels(1).index(), 2);
  EXPECT_EQ(r[0].labels(1).event(), "e1");
  EXPECT_EQ(r[0].labels(1).stamp_ns(), 20);
}

}  // namespace
}  // namespace pmon::logs
