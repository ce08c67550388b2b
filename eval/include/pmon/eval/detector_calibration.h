#pragma once
// Choosing the event detector (framework/include/pmon/framework/event_detector.h) from continuous
// labelled records (`pmon detector calibrate`), cross-validated by trial.
//
// Scoring a detector on records: it runs over each whole record from its first sample (as an
// on-line monitor would), giving trigger samples. The labelled span starts at the record's first
// label: triggers before it are not counted and its hold-off ends there (a simulated record's
// hold before the commanded motion — RecordsOf puts the first label at motion_start_index — is
// history for the detector, as in dataset.h PlaceWindow; an imported log's first label is
// usually at its start). A labelled change (a label with an event) is
// *hit* when a trigger lies within ±tolerance_s of it; each trigger hits at most one change (the
// changes in time order, each taking the earliest free trigger in its tolerance). Every trigger
// that hits nothing is a *false alarm*. The lag of a hit is trigger time − label time.
//
// The criterion: F1 = 2·hits / (labelled + hits + false alarms), among the detectors whose false
// alarms per minute of record stay within `false_alarm_budget_per_min`; when none does, the one
// with the fewest false alarms per minute (ties: higher F1). Minutes are the records' durations
// from the first label on (in pmon simulate --record-hold records: the commanded contact motion
// and 0.7 s after the event; a real log's idle stretches make this conservative).
//
// Search (on the training trials of each fold only): channel sets — every pair (x, y) of the
// axes present in the records (an axis NaN throughout is absent), x = y giving a single axis
// (H² = 2·H_x², so ΔF carries a factor √2), and the force norm ‖(fx, fy, fz)‖ when a force axis
// is present — × delta_t_s × holdoff_s × a threshold. Thresholds:
//   kF1Search: 16 geometric steps of ΔF between the 95th percentile of √(H_x²+H_y²) over the
//     training samples and its maximum;
//   kSigmaRule: the paper's ΔF² = mean + k·σ of H² over "quiet" samples — those farther than
//     quiet_margin_s from every labelled change, and (exclude_after_last_label) not after the
//     last label + quiet_margin_s, where a log often holds unlabelled activity.
// Among thresholds that score equally (same channel set, ΔT and hold-off), the middle one of the
// tied range is taken: the widest margin to the noise below and the events above.
// Two inputs the controller has (event_detector.h), searched when asked:
//   motion_blank_s: the record's first label is the commanded motion's start (NotifyMotionStart);
//     each candidate blank (0: none) is tried with every combination above;
//   threshold_per_state: the believed contact state (SetContactState) is the first label's from
//     that label, each later label's from 0.5 s after it (the monitor tracks the state right, and
//     names a change about one observation window after detecting it). Per (channel set, ΔT, hold-off,
//     blank), each source state's training trials are scored at every candidate threshold; for a
//     price λ ∈ {0, 0.1, …, 10⁶} hits per false alarm each state takes the threshold maximising
//     hits − λ·false alarms, the λ best by the criterion (summed counts) is scored exactly, and
//     it competes with the single threshold (per channel set, ΔT, hold-off and blank; with
//     channels_per_state each state also picks its channel set among those of one ΔT). States no
//     training trial starts in get the best single threshold's channels and ΔF.
// Each fold's chosen detector is then run (the real EventDetector) on its test trials; the
// reported hits, misses, false alarms and lags are those test-fold figures. The detector written
// out is the one the same search chooses on every trial.
//
// Scoring (ScoreDetector, Triggers) always notifies the motion start at the first label and sets
// each label's state, so a detector with a blank or per-state thresholds is scored as searched.
// Cost: H² of every sample is computed once per (channel set, ΔT) with the real detector; a
// search step scans only the samples above the 90th percentile of that series (label-free
// storage cutoff), so the grid costs little more than one pass per candidate channel set and ΔT.
// Threading: single-threaded, reentrant.

#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/framework/event_detector.h"
#include "pmon/v1/dataset.pb.h"

namespace pmon::eval {

enum class ThresholdRule { kF1Search, kSigmaRule };

// What a detector watches: a pair of wrench axes (x == y: that axis alone), or the force norm.
struct ChannelSet {
  int x = kFx, y = kFy;
  bool force_norm = false;  // ‖(fx, fy, fz)‖ (x, y unused)
};

struct DetectorSearch {
  double sample_rate_hz = 0;  // the records' (dataset header)
  std::vector<double> delta_t_s = {0.01, 0.02, 0.05, 0.1, 0.2, 1.0 / 3.0};
  std::vector<double> holdoff_s = {0.25, 0.5, 1.0};
  // Blanks after the commanded motion start (event_detector.h motion_blank_samples), s; 0: none.
  std::vector<double> motion_blank_s = {0.0};
  // Also search a threshold per source state (DetectorConfig::delta_f_by_state), see above.
  bool threshold_per_state = false;
  // With threshold_per_state: also a channel set per state (DetectorConfig channels_by_state),
  // chosen across the channel sets of one ΔT.
  bool channels_per_state = false;
  // Channel sets; empty: every pair of the axes present and the force norm.
  std::vector<ChannelSet> channels;
  ThresholdRule rule = ThresholdRule::kF1Search;
  double k_sigma = 3.0;
  double quiet_margin_s = 0.5;
  bool exclude_after_last_label = false;
  double tolerance_s = 0.1;
  double false_alarm_budget_per_min = 0.5;
  int pretrigger_samples = 0;  // copied into the chosen config
};

struct DetectionCounts {
  int labelled = 0, hits = 0, false_alarms = 0;
  // Where the false alarms are (per_event: in the trials of that event): before a labelled change
  // (between the previous change, or the labelled span's start, and this change's tolerance), and
  // after the record's last change. false_alarms = before + after.
  int false_alarms_before = 0, false_alarms_after = 0;
  double minutes = 0;
  double F1() const;
  double FalseAlarmsPerMinute() const { return minutes > 0 ? false_alarms / minutes : 0; }
  void Add(const DetectionCounts& o);
};

struct TrialDetection {
  std::string trial;
  DetectionCounts counts;
  std::vector<double> lags_s;  // per hit
};

struct DetectionReport {
  DetectionCounts total;
  std::vector<TrialDetection> trials;
  // Per event type: labelled, hits, false alarms before it / after it as the last change.
  std::map<std::string, DetectionCounts> per_event;
  std::map<std::string, std::vector<double>> lags_per_event;
  std::vector<double> lags_s;
};

// The trigger that hits each change (an index into `triggers`, −1 for a miss), by the rule above.
// `changes` and `triggers` are sample indices in increasing order; `tolerance` in samples.
std::vector<int> MatchChanges(std::span<const std::int64_t> changes,
                              std::span<const std::int64_t> triggers, std::int64_t tolerance);

// "fx+fy", "fz" (a pair of one axis) or "norm"; ParseChannelSet reads these back (INVALID_ARGUMENT
// naming the text otherwise).
std::string ChannelSetName(const ChannelSet& c);
absl::StatusOr<ChannelSet> ParseChannelSet(std::string_view text);

// Runs `config` over `records` and scores it (see above).
DetectionReport ScoreDetector(const DetectorConfig& config,
                              std::span<const pmon::v1::TrialRecord> records, double tolerance_s);

// The triggers of `config` over one record, as sample indices (the real EventDetector), from the
// record's first label on (see above).
std::vector<std::int64_t> Triggers(const DetectorConfig& config,
                                   const pmon::v1::TrialRecord& record);

struct FoldChoice {
  DetectorConfig detector;
  DetectionCounts train;  // its training-trial score
};

struct CalibrationResult {
  DetectorConfig detector;          // chosen on every trial
  DetectionCounts all_train;        // its score on every trial (in-sample)
  DetectionReport cross_validated;  // test folds, each with its fold's choice
  std::vector<FoldChoice> folds;
  int candidates = 0;  // detectors compared per search
};

// Cross-validates the search with folds by trial (grouped_folds.h, `seed`); folds ≤ 1 means no
// cross-validation (cross_validated then scores the final choice in-sample).
absl::StatusOr<CalibrationResult> CalibrateDetectorOnRecords(
    std::span<const pmon::v1::TrialRecord> records, const DetectorSearch& search, int folds,
    std::uint64_t seed);

// The pipeline's detector JSON (pipeline.h ParseDetectorConfig reads it back):
// {"sample_rate_hz":…,"delta_t_s":…,"delta_f":…,"holdoff_samples":…,"pretrigger_samples":…,
//  "channel_x":"fx","channel_y":"fy"} (force norm: "force_norm":true instead of the channels)
std::string DetectorJson(const DetectorConfig& config);

}  // namespace pmon::eval
