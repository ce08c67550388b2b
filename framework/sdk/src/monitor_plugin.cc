#include "pmon/framework/monitor_plugin.h"

#include <cmath>
#include <limits>

namespace pmon {

const char* RecognizeCodeName(RecognizeCode c) {
  switch (c) {
    case RecognizeCode::kOk: return "ok";
    case RecognizeCode::kNotTrained: return "not_trained";
    case RecognizeCode::kBadInput: return "bad_input";
    case RecognizeCode::kInternal: return "internal";
    case RecognizeCode::kUnavailable: return "unavailable";
    case RecognizeCode::kDeadlineExceeded: return "deadline_exceeded";
  }
  return "unknown";
}

int ArgmaxConfidence(std::span<const double> log_scores, double* confidence) {
  int best = -1;
  double top = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < log_scores.size(); ++i) {
    if (log_scores[i] > top) {
      top = log_scores[i];
      best = static_cast<int>(i);
    }
  }
  if (best < 0 || !std::isfinite(top)) {  // every score −inf (or NaN): no verdict
    if (confidence) *confidence = 0.0;
    return -1;
  }
  double sum = 0.0;  // Σ exp(s_i − s_best) ≥ 1
  for (double s : log_scores) sum += std::exp(s - top);
  if (confidence) *confidence = 1.0 / sum;
  return best;
}

}  // namespace pmon
