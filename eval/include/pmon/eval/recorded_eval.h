#pragma once
// Evaluation on recorded data (`pmon eval --data D.pmds --task T.textproto`): k-fold CV with the
// folds grouped by trial (grouped_folds.h: no trial has windows on both sides of a split), every
// monitor plugin beside two baselines fitted on the same training folds:
//   - majority: the training folds' most frequent event among those admissible from the
//     window's source state (for a classification task, simply the most frequent event);
//   - nearest centroid: each window's mean wrench (every axis present, over the feature stage's
//     samples from the onset), z-scored with the training folds' statistics, assigned to the
//     nearest class mean. A monitor that does not beat it has learned nothing the mean forces do
//     not already say.
// Windows: at the labelled onset (monitors train on these), and — with a detector — placed where
// that detector triggers (dataset.h WindowPlacement; test windows only). End to end, with a
// detector: the detector runs over each test trial's whole record (records, or one per example,
// log_import.h RecordsOf); a labelled change counts when a trigger hits it within ±tolerance_s
// (detector_calibration.h MatchChanges) and the monitor, given the window at that trigger and the
// events admissible from the change's source state, names the labelled event.
//
// The detector: given (`detector`, one for every fold), or calibrated inside each outer fold
// (`calibrate_detector`): detector_calibration.h's search over the whole records of that fold's
// training trials only — never a test-fold trial (the trials each calibration saw are returned
// in `calibration_trials` and checked against the test folds: `calibration_saw_test_trials`) —
// and that fold's detector places its test windows and runs the end-to-end figure.
//
// Nested selection: when the configuration lists several candidate settings (EvalConfig, as for
// `pmon eval --uci`: feature_grid × normalise_grid × grid), each outer training fold chooses one by
// an inner grouped CV on its own trials (never the test fold); the grid applies to the
// configuration's plugin, other monitors run with their defaults and the first setting's features.
//
// A monitor that cannot run on the data says so (`runnable` false and `reason`): one that needs
// pose and twist on data without them, or geometry on a task without it — instead of 0 %.
//
// Threading: single-threaded. Allocation: windows and features of every candidate in memory.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/eval/detector_calibration.h"
#include "pmon/eval/evaluator.h"
#include "pmon/eval/metrics.h"
#include "pmon/framework/dataset.h"
#include "pmon/framework/event_detector.h"
#include "pmon/framework/task_model.h"

namespace pmon::eval {

struct RecordedEvalOptions {
  std::vector<std::string> monitors;  // plugin names; empty: the configuration's plugin
  std::vector<std::filesystem::path> plugin_dirs;
  EvalConfig config;  // settings, inner_folds, seed (its folds/repeats are not used)
  int folds = 5;
  std::uint64_t seed = 20261217;
  std::optional<DetectorConfig> detector;  // detector-placed windows and the end-to-end figure
  // Instead of `detector`: calibrate one on each outer fold's training trials (sample_rate_hz
  // is set from the data).
  std::optional<DetectorSearch> calibrate_detector;
  double tolerance_s = 0.1;
  double max_early_s = 0.5, max_late_s = 0.3;  // detector placement range around the onset
  // Samples before the onset (or trigger) each window carries (the qualitative monitor compares
  // before with after); 0.3 s = sim_default.json's 150 samples at 500 Hz.
  double pretrigger_s = 0.3;
  std::filesystem::path per_window_csv;  // every window's scores from every monitor
  Progress progress;
};

struct ClassFigures {
  double accuracy = 0;            // over the windows of every test fold
  std::vector<double> per_class;  // accuracy per event (NaN where the event has no window)
  ConfusionMatrix confusion;
};

struct MonitorFigures {
  std::string name;
  bool runnable = true;
  std::string reason;  // why not, when !runnable
  ClassFigures at_onset;
  ClassFigures at_detector;  // detector-placed windows (with a detector)
  int end_to_end_recognised = 0;
  std::vector<int> selected;  // how often each candidate setting was chosen
  std::int64_t failed_recognitions = 0;
};

struct RecordedEvalResult {
  std::vector<std::string> classes;
  std::vector<int> class_counts;
  int windows = 0, trials = 0, folds = 0;
  int trials_in_train_and_test = 0;  // over every split: must be 0 (checked, reported)
  ClassFigures majority, nearest_centroid;
  ClassFigures nearest_centroid_at_detector;
  std::vector<MonitorFigures> monitors;
  // End to end (with a detector): labelled changes in the test trials, those hit by a trigger.
  int changes = 0, detected = 0, false_alarms = 0;
  int detector_at_onset = 0;          // examples whose detector window fell back to the onset
  // The detector of each outer fold (all equal to `detector` when one was given) and, when
  // calibrated, the trials its calibration saw and how many of them were in that fold's test set
  // (must be 0: checked, reported).
  std::vector<DetectorConfig> fold_detectors;
  std::vector<std::vector<std::string>> calibration_trials;
  int calibration_saw_test_trials = 0;
  std::vector<std::string> settings;  // Describe() of each candidate
  double seconds = 0;
};

absl::StatusOr<RecordedEvalResult> EvaluateRecorded(const Dataset& dataset, const TaskModel& task,
                                                    const RecordedEvalOptions& options);

}  // namespace pmon::eval
