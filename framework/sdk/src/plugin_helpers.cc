#include "pmon/framework/plugin_helpers.h"

#include <cmath>

namespace pmon {

RecognizeCode CheckRecognizeInput(const EventWindow& window, std::span<const int> admissible,
                                  const Recognition& out, int num_events, int feature_dim) {
  if (out.log_scores.size() < admissible.size()) return RecognizeCode::kBadInput;
  for (int e : admissible) {
    if (e < 0 || e >= num_events) return RecognizeCode::kBadInput;
  }
  if (feature_dim < 0) return RecognizeCode::kOk;
  const FeatureView& f = window.features;
  if (f.data == nullptr || f.frames < 1 || f.dim != feature_dim) return RecognizeCode::kBadInput;
  for (int k = 0; k < f.frames * f.dim; ++k) {
    if (!std::isfinite(f.data[k])) return RecognizeCode::kBadInput;
  }
  return RecognizeCode::kOk;
}

RecognizeCode FinishRecognition(std::span<const int> admissible,
                                std::chrono::steady_clock::time_point t0, Recognition& out) {
  out.best = ArgmaxConfidence(out.log_scores.first(admissible.size()), &out.confidence);
  out.compute_ns =
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t0)
          .count();
  return RecognizeCode::kOk;
}

}  // namespace pmon
