#pragma once
// "None of these": a calibrated novelty score per event window, from what a recogniser already
// returns (its per-event log-scores, e.g. the HMM's log-likelihoods log P(Y | λ_e)).
//
// Calibration (offline, on held-out windows whose true event is known): per event e, the scores
// the true event's model gave its own windows, summarised by a robust location and scale
// (median m_e, MAD σ_e · 1.4826, floored at kMinScale). Every calibration window then gives a
// standardised shortfall z = (m_e − s) / σ_e, and the pooled z of all events form one empirical
// distribution F (pooling gives the tail the resolution of the whole calibration set — 1 in 500
// with 20 windows of 25 events — rather than 1 in 20 per event).
//
// Score of a new window: take the best admissible event k* (highest log-score); its shortfall
// z = (m_k* − s_k*) / σ_k*; novelty = F(z), the fraction of calibration windows whose own true
// event fitted them better than k* fits this one (mid-rank on ties), in [0, 1]. A window that
// no admissible event explains as well as nearly every calibration window explained its own has
// novelty near 1. No admissible event, or a best event without calibration, is novelty 1.
//
// Threshold: `unknown` when novelty > τ, with τ chosen on the calibration windows so that at most
// the stated false-alarm rate α of them would be flagged (τ = their (1 − α) empirical quantile).
// Measured on test seeds (bench/novelty_measure.cc, docs/standalone.md).
//
// Threading: a NoveltyModel is immutable after Fit; share it freely. Allocation: Fit allocates;
// Score and IsUnknown allocate nothing (a binary search) and do not throw.
//
//   auto model = pmon::novelty::NoveltyModel::Fit(calib_events, calib_true_scores,
//                                                 task.num_events(), {.false_alarm_rate = 0.01});
//   double nov = model->Score(admissible, recognition.log_scores);   // per window
//   bool unknown = model->IsUnknown(nov);

#include <span>
#include <vector>

#include "absl/status/statusor.h"

namespace pmon::novelty {

// Scores of a well-fitting model spread by at least this (nats): guards σ_e = 0 when all
// calibration windows of an event scored alike (a degenerate, e.g. quantised, recogniser).
inline constexpr double kMinScale = 1e-3;

struct NoveltyOptions {
  double false_alarm_rate = 0.01;  // α, in (0, 0.5): fraction of good windows flagged unknown
  int min_windows_per_event = 3;   // an event with calibration windows needs at least this many
};

class NoveltyModel {
 public:
  // true_event[i] is window i's event index (0 ≤ · < num_events), true_score[i] the log-score its
  // true event's model gave it (finite). Events with no calibration window stay uncalibrated
  // (a model not trained, e.g. the left-out event); an event with 1 … min_windows_per_event − 1
  // is an INVALID_ARGUMENT naming it, as are sizes that differ, bad indices and non-finite scores.
  static absl::StatusOr<NoveltyModel> Fit(std::span<const int> true_event,
                                          std::span<const double> true_score, int num_events,
                                          const NoveltyOptions& options = {});

  // Novelty of a window given the best admissible event and its log-score.
  double Score(int best_event, double best_score) const;
  // The same from a recogniser's output: scores[i] belongs to admissible[i] (−inf: impossible).
  double Score(std::span<const int> admissible, std::span<const double> scores) const;
  bool IsUnknown(double novelty) const { return novelty > threshold_; }
  // The standardised shortfall z = (m_k* − s_k*)/σ_k* of the best admissible event k*, before
  // the calibration CDF (Score = F(z)): unbounded, so it still tells windows apart where the
  // novelty is 1 (beyond every calibration window). +inf where Score gives 1 for want of a
  // calibrated best event.
  double Shortfall(std::span<const int> admissible, std::span<const double> scores) const;

  double threshold() const { return threshold_; }
  double false_alarm_rate() const { return options_.false_alarm_rate; }
  bool calibrated(int event) const;
  int calibration_windows() const { return static_cast<int>(pooled_.size()); }

 private:
  NoveltyModel() = default;
  double Cdf(double z) const;

  NoveltyOptions options_;
  std::vector<double> location_, scale_;  // per event; scale 0 = uncalibrated
  std::vector<double> pooled_;            // sorted shortfalls of the calibration windows
  double threshold_ = 1.0;
};

// The threshold τ that flags at most a fraction `alpha` of `good` scores (score > τ): their
// (1 − α) empirical quantile. For combining several novelty scores (e.g. the max over monitors)
// on calibration windows. NaN when `good` is empty.
double ThresholdForFalseAlarm(std::span<const double> good, double alpha);

// Area under the ROC curve of `novel` scores against `good` scores (the probability that a novel
// window scores above a good one, ties counting half): the Mann–Whitney U statistic / (n1·n0).
// NaN when either set is empty.
double RocAuc(std::span<const double> good, std::span<const double> novel);

}  // namespace pmon::novelty
