#pragma once
// Training-set augmentation by noise injection (#16): for each scale s > 1 of `scales`, one copy
// of every training window with white noise of σ_a·sqrt(s² − 1) added to each wrench axis a, so
// that the copy carries s times the sensor noise of the original; its features are recomputed
// by `stage`. σ_a is the sensor's own noise, estimated from the windows themselves: the median
// over windows of the standard deviation of first differences over the pre-trigger samples,
// divided by √2 (white noise of σ has first differences of σ√2; the quasi-static signal before
// an event barely changes sample to sample).
//
//   PMON_ASSIGN_OR_RETURN(eval::AugmentedWindows aug,
//                         eval::AugmentWithNoise(train_windows, *stage, {2.0, 3.0}, seed));
//   train_windows.insert(train_windows.end(), aug.windows.begin(), aug.windows.end());
//
// The copies' samples and features are owned by the returned object (stable addresses: the
// LabelledWindows point into it); keep it alive while the windows are used. Deterministic for a
// seed. Allocates.

#include <array>
#include <cstdint>
#include <deque>
#include <span>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/framework/features.h"
#include "pmon/framework/monitor_plugin.h"

namespace pmon::eval {

struct AugmentedWindows {
  std::deque<std::vector<Sample>> samples;
  std::deque<FeatureMatrix> features;
  std::vector<LabelledWindow> windows;
  std::array<double, kWrenchAxes> noise_sd{};  // the estimated σ_a
};

// The σ_a estimate above; NaN for an axis no window has two pre-trigger samples of.
std::array<double, kWrenchAxes> EstimateSensorNoise(std::span<const LabelledWindow> windows);

// INVALID_ARGUMENT for a scale that is not finite or is ≤ 1, or a window with fewer samples
// before its onset than the stage reads.
absl::StatusOr<AugmentedWindows> AugmentWithNoise(std::span<const LabelledWindow> windows,
                                                  FeatureStage& stage,
                                                  std::span<const double> scales,
                                                  std::uint64_t seed);

}  // namespace pmon::eval
