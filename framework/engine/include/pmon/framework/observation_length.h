#pragma once
// Observation-length selection, eq. 4 of Hovland & McCarragher: over the whole training set, the
// mean relative change of the observation vector from x_{t−1} to x_t,
//   c(t) = Σ_events Σ_examples |x_t − x_{t−1}| / |x_{t−1}|  /  (n_e · n_l),
// falls as the event's transient dies away; stop at the first t with c(t) ≤ Δx and use
// x_0 … x_t, i.e. T = t + 1 frames (the paper: Δx = 25 % gave T = 4). |·| is the Euclidean norm.

#include <span>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/framework/features.h"

namespace pmon {

struct ObservationLengthReport {
  int frames = 0;                    // the chosen T
  bool reached_threshold = false;    // false: no t met Δx, frames is the maximum available
  std::vector<double> mean_change;   // c(t) for t = 1 … max−1 (index t−1)
};

// `sequences` holds every training example's observation sequence (all events pooled), each with
// at least two frames and the same dim. Examples shorter than t are left out of c(t).
absl::StatusOr<ObservationLengthReport> SelectObservationLength(
    std::span<const FeatureMatrix> sequences, double delta_x);

}  // namespace pmon
