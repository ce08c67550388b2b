// Trial-grouped cross-validation (grouped_folds.h), detector calibration on records
// (detector_calibration.h) and the recorded-data evaluation (recorded_eval.h) on synthetic trials
// whose answers are known by construction.
#include "pmon/eval/recorded_eval.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <sstream>

#include "pmon/eval/detector_calibration.h"
#include "pmon/eval/grouped_folds.h"
#include "pmon/framework/config.h"

namespace pmon::eval {
namespace {

TEST(GroupedFolds, NoGroupInTwoFoldsAndBalanced) {
  std::mt19937_64 rng(5);
  std::vector<std::string> groups;
  for (int g = 0; g < 23; ++g) {
    const int n = 1 + static_cast<int>(rng() % 7);
    for (int i = 0; i < n; ++i) groups.push_back("trial" + std::to_string(g));
  }
  std::shuffle(groups.begin(), groups.end(), rng);
  auto fold = GroupedFolds(groups, 5, 11);
  ASSERT_TRUE(fold.ok()) << fold.status();
  std::map<std::string, std::set<int>> folds_of;
  std::vector<std::set<std::string>> groups_in(5);
  for (std::size_t i = 0; i < groups.size(); ++i) {
    folds_of[groups[i]].insert((*fold)[i]);
    groups_in[(*fold)[i]].insert(groups[i]);
  }
  for (const auto& [g, f] : folds_of) EXPECT_EQ(f.size(), 1u) << g << " in two folds";
  for (const auto& s : groups_in) {
    EXPECT_GE(s.size(), 4u);  // 23 trials over 5 folds: 4 or 5 each
    EXPECT_LE(s.size(), 5u);
  }
  EXPECT_EQ(*fold, *GroupedFolds(groups, 5, 11));  // deterministic
  EXPECT_FALSE(GroupedFolds(groups, 24, 1).ok());
  EXPECT_FALSE(GroupedFolds(groups, 1, 1).ok());
}

// Records of `trials` trials: Gaussian noise (σ = 0.2 N) on fx, fy, and steps of ±4 N in fx at
// known samples (a change every 1.5 s), 500 Hz.
std::vector<pmon::v1::TrialRecord> StepRecords(int trials, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 0.2);
  std::vector<pmon::v1::TrialRecord> out;
  for (int t = 0; t < trials; ++t) {
    pmon::v1::TrialRecord r;
    r.set_trial("t" + std::to_string(t));
    const int n = 2500;
    std::vector<Sample> s(n);
    double level = 0;
    auto* first = r.add_labels();
    first->set_index(0);
    first->set_state("s0");
    int change = 0;
    for (int i = 0; i < n; ++i) {
      if (i > 0 && i % 750 == 0) {
        level = change % 2 ? 0.0 : 4.0;
        auto* l = r.add_labels();
        l->set_index(i);
        l->set_stamp_ns(i * 2'000'000LL);
        l->set_state(change % 2 ? "s0" : "s1");
        l->set_event(change % 2 ? "down" : "up");
        ++change;
      }
      s[i].stamp_ns = i * 2'000'000LL;
      s[i].wrench = {level + g(rng), g(rng), kNaN, kNaN, kNaN, kNaN};
    }
    AppendSamples(s, r.mutable_samples());
    out.push_back(r);
  }
  return out;
}

TEST(DetectorCalibration, FindsEveryStepWithoutFalseAlarmsCrossValidated) {
  const auto recs = StepRecords(10, 3);
  DetectorSearch s;
  s.sample_rate_hz = 500;
  auto r = CalibrateDetectorOnRecords(recs, s, 5, 7);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->cross_validated.total.labelled, 30);
  EXPECT_EQ(r->cross_validated.total.hits, 30);
  EXPECT_EQ(r->cross_validated.total.false_alarms, 0);
  EXPECT_EQ(r->cross_validated.trials.size(), 10u);
  EXPECT_EQ(r->cross_validated.per_event.at("up").hits, 20);
  EXPECT_EQ(r->folds.size(), 5u);
  // Only fx and fy are present: pairs (fx,fx), (fx,fy), (fy,fy) and the force norm × 6 ΔT × 16
  // thresholds × 3 hold-offs.
  EXPECT_EQ(r->candidates, 4 * 6 * 16 * 3);
  // The search's fast scan and the real detector agree on the chosen configuration.
  const DetectionReport real = ScoreDetector(r->detector, recs, s.tolerance_s);
  EXPECT_EQ(real.total.hits, r->all_train.hits);
  EXPECT_EQ(real.total.false_alarms, r->all_train.false_alarms);
  for (double lag : real.lags_s) EXPECT_LE(std::abs(lag), s.tolerance_s);
}

TEST(DetectorCalibration, SigmaRuleAndMatching) {
  const auto recs = StepRecords(4, 9);
  DetectorSearch s;
  s.sample_rate_hz = 500;
  s.rule = ThresholdRule::kSigmaRule;
  // White noise makes the paper's k = 3 trigger every few hundred samples; k = 30 puts ΔF at
  // ≈ 6.7 N/s, far above the noise (H ≈ 0.85 N/s per axis) and under the steps' 12 N/s.
  s.k_sigma = 30;
  s.channels = {{kFx, kFy}};
  s.delta_t_s = {1.0 / 3.0};
  s.holdoff_s = {0.5};
  auto r = CalibrateDetectorOnRecords(recs, s, 1, 7);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->candidates, 1);
  EXPECT_EQ(r->cross_validated.total.hits, 12);
  // The hold-off is written in samples at the records' rate; the JSON reads back.
  EXPECT_EQ(r->detector.holdoff_samples, 250);
  EXPECT_NE(DetectorJson(r->detector).find("\"channel_x\":\"fx\""), std::string::npos);
  EXPECT_EQ(r->cross_validated.total.false_alarms_before + r->cross_validated.total.false_alarms_after,
            r->cross_validated.total.false_alarms);
  // Each trigger hits at most one change, and only within the tolerance.
  const std::vector<std::int64_t> changes = {100, 110, 300};
  const std::vector<std::int64_t> triggers = {95, 250, 420};
  EXPECT_EQ(MatchChanges(changes, triggers, 50), (std::vector<int>{0, -1, 1}));
}

// Trials of two source states, 500 Hz, σ 0.05 N on fx, the commanded motion starting at sample
// 250 (the first label). State "slide": the motion's start steps fx by 4 N (not a contact
// change), the change at 700 by 2 N. State "lift": the change at 700 steps fx by 6 N, and an
// unlabelled bump of 3 N follows at 1200. One threshold without a blank cannot hit the slides'
// 2 N without firing on their motion start or on the lifts' bump; a blank after the motion start
// and a threshold per state can.
std::vector<pmon::v1::TrialRecord> TwoStateRecords(int trials, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 0.05);
  std::vector<pmon::v1::TrialRecord> out;
  for (int t = 0; t < trials; ++t) {
    const bool slide = t % 2 == 0;
    pmon::v1::TrialRecord r;
    r.set_trial("t" + std::to_string(t));
    auto* first = r.add_labels();
    first->set_index(250);
    first->set_state(slide ? "slide" : "lift");
    auto* change = r.add_labels();
    change->set_index(700);
    change->set_state(slide ? "slide2" : "free");
    change->set_event(slide ? "a" : "b");
    std::vector<Sample> s(3000);  // 6 s: the steps are under 5 % of the samples
    for (int i = 0; i < 3000; ++i) {
      double level = 0;
      if (slide) level = (i >= 250 ? 4.0 : 0.0) + (i >= 700 ? 2.0 : 0.0);
      if (!slide) level = (i >= 700 ? 6.0 : 0.0) + (i >= 1200 ? 3.0 : 0.0);
      s[i].stamp_ns = i * 2'000'000LL;
      s[i].wrench = {level + g(rng), kNaN, kNaN, kNaN, kNaN, kNaN};
    }
    AppendSamples(s, r.mutable_samples());
    out.push_back(r);
  }
  return out;
}

TEST(DetectorCalibration, MotionBlankAndThresholdPerStateFindWhatOneThresholdCannot) {
  const auto recs = TwoStateRecords(20, 5);
  DetectorSearch s;
  s.sample_rate_hz = 500;
  s.channels = {{kFx, kFx}};
  s.delta_t_s = {0.1};
  s.holdoff_s = {0.5};
  s.false_alarm_budget_per_min = 0;
  auto one = CalibrateDetectorOnRecords(recs, s, 5, 7);
  ASSERT_TRUE(one.ok()) << one.status();
  EXPECT_LT(one->cross_validated.total.F1(), 0.9);
  s.motion_blank_s = {0.0, 0.2};
  s.threshold_per_state = true;
  auto r = CalibrateDetectorOnRecords(recs, s, 5, 7);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->cross_validated.total.labelled, 20);
  EXPECT_EQ(r->cross_validated.total.hits, 20);
  EXPECT_EQ(r->cross_validated.total.false_alarms, 0);
  EXPECT_EQ(r->detector.motion_blank_samples, 100);
  ASSERT_EQ(r->detector.delta_f_by_state.size(), 2u);
  EXPECT_EQ(r->detector.delta_f_by_state[0].state, "lift");  // by name
  EXPECT_EQ(r->detector.delta_f_by_state[1].state, "slide");
  // H of a step of S N over ΔT 0.1 s is 10·S N/s (√2 · that for a pair of one axis): the slides'
  // threshold lies under their change, the lifts' between their bump and their change.
  EXPECT_LT(r->detector.delta_f_by_state[1].delta_f, 20 * std::sqrt(2.0));
  EXPECT_GT(r->detector.delta_f_by_state[0].delta_f, 30 * std::sqrt(2.0));
  EXPECT_LT(r->detector.delta_f_by_state[0].delta_f, 60 * std::sqrt(2.0));
  // The search's fast scan and the real detector agree; the JSON reads back to the same detector.
  const DetectionReport real = ScoreDetector(r->detector, recs, s.tolerance_s);
  EXPECT_EQ(real.total.hits, r->all_train.hits);
  EXPECT_EQ(real.total.false_alarms, r->all_train.false_alarms);
  auto back = ParseDetectorConfig(DetectorJson(r->detector), DetectorConfig{});
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->motion_blank_samples, 100);
  ASSERT_EQ(back->delta_f_by_state.size(), 2u);
  const DetectionReport again = ScoreDetector(*back, recs, s.tolerance_s);
  EXPECT_EQ(again.total.hits, 20);
  EXPECT_EQ(again.total.false_alarms, 0);
}

// Two event types that differ in sign of the step.
TaskModel StepTask() {
  auto task = TaskModel::FromText(R"pb(
    name: "steps"
    states { name: "s0" }
    states { name: "s1" }
    events { name: "up" from: "s0" to: "s1" }
    events { name: "down" from: "s1" to: "s0" }
    initial_state: "s0"
    goal_state: "s1")pb");
  EXPECT_TRUE(task.ok()) << task.status();
  return *std::move(task);
}

// Every labelled change of StepRecords as an event example (300 samples, onset at 100).
Dataset StepDataset(std::uint64_t seed) {
  Dataset d;
  d.header.set_sample_rate_hz(500);
  d.header.add_event_names("up");
  d.header.add_event_names("down");
  d.records = StepRecords(8, seed);
  for (const auto& r : d.records) {
    for (int k = 1; k < r.labels_size(); ++k) {
      pmon::v1::EventExample e;
      e.set_event(r.labels(k).event());
      e.set_from_state(r.labels(k - 1).state());
      e.set_to_state(r.labels(k).state());
      e.set_trial(r.trial());
      e.set_id(r.trial() + "#" + std::to_string(k));
      const int at = r.labels(k).index();
      pmon::v1::SensorBatch b;
      std::vector<Sample> all = ToSamples(r.samples());
      AppendSamples(std::span<const Sample>(all).subspan(at - 100, 300), e.mutable_samples());
      e.set_onset_index(100);
      d.examples.push_back(e);
    }
  }
  return d;
}

// Trial → fold, read back from a per-window CSV (window,trial,fold,…).
std::map<std::string, std::set<std::string>> FoldsOfTrials(const std::filesystem::path& csv,
                                                           int* rows) {
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "window,trial,fold,placement,truth,monitor,predicted,confidence,log_scores");
  std::map<std::string, std::set<std::string>> folds_of;
  *rows = 0;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string id, trial, fold;
    std::getline(ss, id, ',');
    std::getline(ss, trial, ',');
    std::getline(ss, fold, ',');
    folds_of[trial].insert(fold);
    ++*rows;
  }
  return folds_of;
}

RecordedEvalOptions CentroidOptions(const std::string& csv_name) {
  RecordedEvalOptions o;
  o.monitors = {"centroid"};
  o.plugin_dirs = {PMON_TEST_PLUGIN_DIR};
  o.config.plugin = "centroid";
  o.config.candidates = {
      Setting{R"({"type":"raw","mode":"samples","frames":8,"channels":["fx","fy"]})",
              Normalisation::kNone, "{}"}};
  o.folds = 4;
  o.per_window_csv = std::filesystem::path(::testing::TempDir()) / csv_name;
  return o;
}

// Two event types that differ in sign of the step; the centroid test plugin on raw features.
// Every window's trial sits in one fold only (read back from the per-window file), and the
// reported count of trials on both sides of a split is 0.
TEST(RecordedEval, FoldsNeverShareATrial) {
  const TaskModel task = StepTask();
  const Dataset d = StepDataset(21);
  RecordedEvalOptions o = CentroidOptions("per_window.csv");
  DetectorConfig det;
  det.delta_t_s = 0.1;
  det.delta_f = 15;
  o.detector = det;
  auto r = EvaluateRecorded(d, task, o);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->windows, 24);
  EXPECT_EQ(r->trials, 8);
  EXPECT_EQ(r->trials_in_train_and_test, 0);
  ASSERT_EQ(r->monitors.size(), 1u);
  EXPECT_TRUE(r->monitors[0].runnable);
  EXPECT_EQ(r->monitors[0].at_onset.accuracy, 1.0);  // the sign of a 4 N step is no puzzle
  EXPECT_EQ(r->nearest_centroid.accuracy, 1.0);
  EXPECT_EQ(r->changes, 24);
  EXPECT_EQ(r->detected, 24);
  int rows = 0;
  const auto folds_of = FoldsOfTrials(o.per_window_csv, &rows);
  EXPECT_EQ(rows, 24 * 3);  // onset, detector and end-to-end windows
  EXPECT_EQ(folds_of.size(), 8u);
  for (const auto& [t, f] : folds_of) EXPECT_EQ(f.size(), 1u) << t;
  ASSERT_EQ(r->fold_detectors.size(), 4u);  // the given detector in every fold
  EXPECT_TRUE(r->calibration_trials.empty());
}

// The detector calibrated inside each outer fold: each calibration sees exactly the training
// trials of its fold (the folds read back from the per-window file), never a test trial, and
// its detector finds every step of the test trials.
TEST(RecordedEval, DetectorCalibratedInsideEachFoldNeverSeesItsTestTrials) {
  const TaskModel task = StepTask();
  const Dataset d = StepDataset(33);
  RecordedEvalOptions o = CentroidOptions("per_window_calibrated.csv");
  DetectorSearch search;
  search.delta_t_s = {0.05, 0.1};  // a small grid keeps the test fast
  search.holdoff_s = {0.5};
  o.calibrate_detector = search;
  auto r = EvaluateRecorded(d, task, o);
  ASSERT_TRUE(r.ok()) << r.status();
  int rows = 0;
  const auto folds_of = FoldsOfTrials(o.per_window_csv, &rows);
  ASSERT_EQ(folds_of.size(), 8u);
  ASSERT_EQ(r->calibration_trials.size(), 4u);
  ASSERT_EQ(r->fold_detectors.size(), 4u);
  EXPECT_EQ(r->calibration_saw_test_trials, 0);
  for (int f = 0; f < 4; ++f) {
    std::set<std::string> expected;
    for (const auto& [t, folds] : folds_of) {
      ASSERT_EQ(folds.size(), 1u) << t;
      if (*folds.begin() != std::to_string(f)) expected.insert(t);
    }
    const std::set<std::string> seen(r->calibration_trials[f].begin(),
                                     r->calibration_trials[f].end());
    EXPECT_EQ(seen, expected) << "fold " << f;
    EXPECT_EQ(seen.size(), r->calibration_trials[f].size()) << "a trial given twice";
  }
  EXPECT_EQ(r->changes, 24);
  EXPECT_EQ(r->detected, 24);
  EXPECT_EQ(r->false_alarms, 0);
  EXPECT_EQ(r->monitors[0].end_to_end_recognised, 24);
  EXPECT_EQ(rows, 24 * 3);
  // Giving both a detector and a search is refused.
  o.detector = r->fold_detectors[0];
  EXPECT_EQ(EvaluateRecorded(d, task, o).status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace pmon::eval
