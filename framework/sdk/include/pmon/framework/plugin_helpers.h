#pragma once
// The boilerplate every monitor plugin repeats, once (monitor_plugin.h is the contract).
//
//   RecognizeCode Recognize(const EventWindow& w, std::span<const int> admissible,
//                           Recognition& out) const override {
//     const auto t0 = std::chrono::steady_clock::now();
//     if (RecognizeCode c = CheckRecognizeInput(w, admissible, out, num_events_, dim_);
//         c != RecognizeCode::kOk)
//       return c;
//     for (std::size_t i = 0; i < admissible.size(); ++i) out.log_scores[i] = Score(...);
//     return FinishRecognition(admissible, t0, out);
//   }
//
// Both are allocation-free and re-entrant, as Recognize must be.

#include <chrono>
#include <span>

#include "pmon/framework/monitor_plugin.h"

namespace pmon {

// kBadInput unless out.log_scores holds admissible.size() scores, every admissible index is in
// [0, num_events), and — when `feature_dim` >= 0 — the window's features are T >= 1 frames of
// `feature_dim` finite values.
RecognizeCode CheckRecognizeInput(const EventWindow& window, std::span<const int> admissible,
                                  const Recognition& out, int num_events, int feature_dim);

// The end of Recognize: best and confidence (eq. 18) over the first admissible.size() scores, and
// the compute time since t0. Returns kOk.
RecognizeCode FinishRecognition(std::span<const int> admissible,
                                std::chrono::steady_clock::time_point t0, Recognition& out);

}  // namespace pmon
