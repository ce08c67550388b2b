#pragma once
// Recorded logs → a pmon dataset (`pmon log import`), and back to text (`pmon log export`).
//
// A manifest (CSV, header `trial,log,labels`, optionally `outcome`; paths relative to the
// manifest) lists one log per trial, or logs holding several trials in a `trial` column (their
// labels file then has a `trial` column too). Each log is read with ReadTextLog (text_log.h), each
// labels file with ReadLabels. The dataset gets
//   - one TrialRecord per trial: every sample, and the label stamps at the sample where each
//     labelled state begins (the first sample at or after the label's time, within half a
//     period) — for detector calibration and streaming evaluation;
//   - one EventExample per labelled change: the samples from window_before_s before to
//     window_after_s after it (clipped to the trial, and reported when clipped), onset_index at
//     the change, from/to states, `trial` set; when the window holds samples before the trial's
//     first label, motion_start_index marks that label (the samples before it are history for
//     a detector, as in pmon simulate --record-hold's examples).
// Events come from consecutive states (`time,state` files: the first label is the state the
// trial starts in) or are given (`time,event` files). With a task file (`task`), an event is the
// task's event between the two states (an unknown state or pair is an error naming the labels
// file and line); without one, the event of s → t is named "s->t" and GeneratedTask() holds the
// states and events seen. With any_source, or with `time,event` labels, the generated task has one
// source state "any" from which every event is admissible (state "<event>" after each): the
// monitor then scores every event wherever it is recognised.
//
// Checked and reported (ImportResult::notes and each TrialReport), never silently fixed: gaps
// (kept; rate.h's measure), a phase of one sample, two changes closer than min_label_gap_s,
// windows clipped at a trial's ends, repeated labels of the same state (dropped, said so).
// Errors (INVALID_ARGUMENT naming file, line and column): everything ReadTextLog and ReadLabels
// refuse, a label outside its log, a trial without samples, trials at different rates (more than
// max_rate_mismatch apart, naming both), duplicate trial names, a missing manifest column.
//
// Threading: reentrant. Allocation: the whole dataset is built in memory.
//
//   logs::ImportOptions o;
//   o.log.columns = *logs::ParseColumnList("t,fx,fy,fz,tx,ty,tz");
//   auto r = logs::ImportManifest("logs/manifest.csv", o);
//   if (r.ok()) WriteDataset("logs.pmds", r->dataset);

#include <filesystem>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/framework/dataset.h"
#include "pmon/framework/task_model.h"
#include "pmon/logs/text_log.h"
#include "pmon/v1/task.pb.h"

namespace pmon::logs {

struct ImportOptions {
  TextLogOptions log;
  std::string frame = "sensor";  // the wrench's frame: sensor, tool or base
  double window_before_s = 0.6;  // an example's samples before its change…
  double window_after_s = 0.7;  // …and after it (≥ 256 samples at 500 Hz for the paper's window)
  double min_label_gap_s = 0.512;   // two changes closer than this (the observation window): a note
  double max_rate_mismatch = 0.01;  // relative difference of two trials' rates that is an error
  const TaskModel* task = nullptr;  // not owned; event names from its network
  bool any_source = false;
  std::string task_name = "recorded";
};

struct TrialReport {
  std::string trial, log, labels;
  RateReport rate;
  std::int64_t samples = 0;
  int label_count = 0, events = 0, clipped = 0;
  std::vector<std::string> notes;
};

struct ImportResult {
  Dataset dataset;
  pmon::v1::Task task;  // the generated task (no geometry); empty when ImportOptions::task is set
  std::vector<TrialReport> trials;
  std::vector<std::string> notes;  // every trial's notes, prefixed with the trial
};

absl::StatusOr<ImportResult> ImportManifest(const std::filesystem::path& manifest,
                                            const ImportOptions& options);

struct ExportOptions {
  TimeUnit time_unit = TimeUnit::kSeconds;
  char delimiter = ',';  // ',' '\t' or ' '
  bool header = true;    // false: no header line (import with --columns)
};

struct ExportReport {
  int trials = 0;
  std::int64_t samples = 0;
  std::filesystem::path manifest;
};

// Writes `dir`/manifest.csv, one log `<trial>.csv` (or .tsv/.txt) and one `<trial>.labels.csv`
// per trial: the dataset's records, or — for a dataset without records, such as pmon simulate's
// — each example as a trial (its from_state at the first sample, its to_state at the onset).
// Columns: t, the wrench axes that are not NaN throughout, and the pose/twist when recorded;
// values in the shortest form that reads back to the same double. Creates `dir`.
absl::StatusOr<ExportReport> ExportDataset(const Dataset& dataset, const std::filesystem::path& dir,
                                           const ExportOptions& options);

// The continuous records of a dataset: its records, or for a dataset without records one per
// example (labels: from_state at its motion_start_index — 0 unless pmon simulate --record-hold
// marked the commanded motion's start —, the event and to_state at the onset) — so that
// detector calibration and streaming evaluation run on pmon simulate's output too.
std::vector<pmon::v1::TrialRecord> RecordsOf(const Dataset& dataset);

}  // namespace pmon::logs
