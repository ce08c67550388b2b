#include "pmon/framework/observation_length.h"

#include <cmath>

#include "pmon/framework/status.h"

namespace pmon {

// Below this norm x_{t−1} is treated as zero and the example is left out of c(t): a relative
// change is undefined there.
constexpr double kZeroNorm = 1e-12;

absl::StatusOr<ObservationLengthReport> SelectObservationLength(
    std::span<const FeatureMatrix> sequences, double delta_x) {
  if (!(delta_x > 0)) return InvalidField("delta_x", delta_x, "delta_x > 0");
  if (sequences.empty()) return absl::InvalidArgumentError("no training sequences");
  int max_frames = 0;
  const int dim = sequences[0].dim;
  for (std::size_t i = 0; i < sequences.size(); ++i) {
    if (sequences[i].dim != dim) {
      return InvalidField("sequences[" + std::to_string(i) + "].dim", sequences[i].dim,
                          "the same dim as sequences[0] (" + std::to_string(dim) + ")");
    }
    max_frames = std::max(max_frames, sequences[i].frames);
  }
  if (max_frames < 2) return absl::InvalidArgumentError("every sequence has fewer than 2 frames");
  ObservationLengthReport report;
  report.frames = max_frames;
  for (int t = 1; t < max_frames; ++t) {
    double sum = 0;
    int n = 0;
    for (const FeatureMatrix& s : sequences) {
      if (s.frames <= t) continue;
      double diff2 = 0, prev2 = 0;
      for (int d = 0; d < dim; ++d) {
        const double a = s.row(t)[d], b = s.row(t - 1)[d];
        diff2 += (a - b) * (a - b);
        prev2 += b * b;
      }
      if (std::sqrt(prev2) < kZeroNorm) continue;
      sum += std::sqrt(diff2) / std::sqrt(prev2);
      ++n;
    }
    const double c = n > 0 ? sum / n : 0.0;
    report.mean_change.push_back(c);
    if (!report.reached_threshold && c <= delta_x) {
      report.reached_threshold = true;
      report.frames = t + 1;
    }
  }
  return report;
}

}  // namespace pmon
