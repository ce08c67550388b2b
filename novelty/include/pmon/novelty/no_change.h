#pragma once
// The no-change model: how likely a trigger's window is under "no change" (the detector fired on
// no contact change: a transfer's press, a change of command) rather than under "one of the
// events of the state it was scored in", from the window's shortfall z in that state
// (MonitorNovelty::Shortfall: how far, in calibration σ, the best admissible event's score falls
// below its own events' median; the novelty is F(z)). It is what the belief filter
// (belief/window_belief.h) uses for L_none, the false-alarm branch's likelihood, instead of a
// constant.
//
// The model is two histograms of z over the fixed bins kEdges (wide in the tail, where
// the novelty is already 1 and yet on-line event windows and no-change windows still differ):
// g_event from windows of true events scored in their source state, g_none from windows of
// triggers with no change near them scored in the true state, both from calibration data
// (`pmon eval` takes them from whole simulated trials of the calibration seed,
// eval/src/sim_eval_standalone.cc). With n_b windows of N in bin b and add-half smoothing,
//
//   g(b) = (n_b + ½) / (N + ½·B),        LogRatio(z) = log g_none(b(z)) − log g_event(b(z)),
//
// the bins' widths cancel: the calibrated likelihood ratio of the two hypotheses for one window,
// on the statistic the event likelihoods already read.
//
// Threading: immutable after Fit; share it. Allocation: Fit allocates; LogRatio allocates
// nothing and does not throw.
//
//   auto nc = NoChangeModel::Fit(none_shortfalls, event_shortfalls);   // calibration windows
//   double z = novelty.Shortfall(verdict.monitors, task.Admissible(verdict.from_state));
//   double log_l0 = std::log(novelty.Evidence(u)) + nc->LogRatio(z);

#include <array>
#include <limits>
#include <span>
#include <string>

#include "absl/status/statusor.h"

namespace pmon::novelty {

class NoChangeModel {
 public:
  // Bin b holds kEdges[b] <= z < kEdges[b + 1] (σ units); +inf (no calibrated event) is in the
  // last bin.
  static constexpr double kInf = std::numeric_limits<double>::infinity();
  static constexpr std::array<double, 13> kEdges = {-kInf, 1,  2,  3,   5,   8,   13,
                                                    20,    35, 60, 100, 200, kInf};
  static constexpr int kBins = static_cast<int>(kEdges.size()) - 1;
  // Windows each histogram needs at least (fewer leave the ratio to the smoothing).
  static constexpr int kMinWindows = 10;

  // `none` and `event`: shortfalls (NaN values are skipped, −inf is not a shortfall).
  // INVALID_ARGUMENT for −inf or when either set has fewer than kMinWindows values.
  static absl::StatusOr<NoChangeModel> Fit(std::span<const double> none,
                                           std::span<const double> event);

  // log g_none(z) − log g_event(z); 0 for NaN (no evidence either way).
  double LogRatio(double shortfall) const;

  int none_windows() const { return none_n_; }
  int event_windows() const { return event_n_; }
  // "no-change model (120 no-change, 70 event windows): log ratio per z bin <1 −3.10, <2 …"
  std::string Describe() const;

 private:
  NoChangeModel() = default;
  static int Bin(double z);
  std::array<double, kBins> log_ratio_{};
  int none_n_ = 0, event_n_ = 0;
};

}  // namespace pmon::novelty
