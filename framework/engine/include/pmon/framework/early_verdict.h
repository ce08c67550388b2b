#pragma once
// Early (provisional) verdicts (issue 15 item 4): the stopping rule that says when the verdict of
// a window's first n samples after the trigger may be handed out before the window is complete,
// and its fit on calibration windows.
//
// A checkpoint is a number of samples from the trigger on (the trigger is the first), fewer than
// the window's. At each checkpoint of an open window the pipeline scores the prefix
// (RecognizePrefix, pipeline.h) and asks its EarlyPolicy whether to hand that verdict out as
// provisional; at most one provisional per window, and the final verdict follows as before.
//
// The rule per checkpoint c: fire iff the fused posterior's margin p₁ − p₂ (best minus runner-up,
// in [0, 1]; 1 with one admissible event) reaches min_margin[c] and the caller's novelty test
// passes (the server's: the prefix is not `unknown` for a novelty calibrated on the same
// prefixes). Thresholds come from calibration windows, checkpoint by checkpoint in order, each
// over the windows no earlier checkpoint fired on (the rule as it runs): min_margin[c] is the
// lowest margin m such that the windows with margin ≥ m are right at least `target_precision`
// of the time, provided at least `min_fired` of them fire; otherwise the checkpoint never fires
// (kNeverMargin). "Right" is the prefix verdict's event equal to the window's true event.
//
// Threading: a StoppingRule is immutable after the fit. Allocation: Margin and Fires allocate
// nothing; the fit allocates.
//
//   std::vector<std::vector<PrefixOutcome>> at(checkpoints.size());  // per checkpoint, per window
//   … at[c][i] = {Margin(prefix_verdict.fused), prefix_event == true_event, novelty_ok};
//   absl::StatusOr<StoppingRule> rule = FitStoppingRule({64, 96, 128}, at, {});
//   if (rule->Fires(c, Margin(v.fused))) … hand v out as provisional …

#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace pmon {

struct FusedVerdict;

// A margin no posterior reaches: the checkpoint is off.
inline constexpr double kNeverMargin = 2.0;

// p₁ − p₂ of the fused posterior (normalised log domain); −1 without a best event.
double Margin(const FusedVerdict& fused);

// One calibration window at one checkpoint.
struct PrefixOutcome {
  double margin = -1.0;  // Margin of its prefix verdict
  bool correct = false;  // the prefix verdict's event is the window's true event
  bool eligible = true;  // the caller's other conditions hold (e.g. not unknown)
};

struct StoppingRuleOptions {
  double target_precision = 0.99;  // of the provisional verdicts, per checkpoint, in (0, 1]
  int min_fired = 20;              // windows a checkpoint must fire on to be used at all
};

struct StoppingRule {
  struct Checkpoint {
    int samples = 0;                   // from the trigger on
    double min_margin = kNeverMargin;  // fires at margin ≥ this
    // Measured on the calibration windows (the rule as it runs): fired here, right of those.
    int fired = 0, right = 0;
  };
  std::vector<Checkpoint> checkpoints;  // ascending samples
  int windows = 0;                      // calibration windows

  bool Fires(int checkpoint, double margin) const {
    return checkpoint >= 0 && checkpoint < static_cast<int>(checkpoints.size()) &&
           margin >= checkpoints[checkpoint].min_margin;
  }
  // "early: 64 samples margin ≥ 0.93 (412/416 right), 96 … off; 449 of 500 windows provisional"
  std::string Describe(double sample_rate_hz) const;
};

// `outcomes[c][i]`: window i at checkpoint c (every checkpoint the same windows). INVALID_ARGUMENT
// for checkpoints not strictly ascending and positive, sizes that disagree, or bad options
// (naming the field, value and rule).
absl::StatusOr<StoppingRule> FitStoppingRule(std::span<const int> checkpoint_samples,
                                             std::span<const std::vector<PrefixOutcome>> outcomes,
                                             const StoppingRuleOptions& options = {});

}  // namespace pmon
