#pragma once
// Per-column z-scoring of feature frames, fitted on training windows only (never on a test fold):
// every frame of every training window counts once; mean and population standard deviation per
// column (two passes, the figures in docs/uci.md were computed this way). A column whose training
// spread is under kZscoreMinSd is centred but not scaled (constant in the training folds;
// dividing by ~0 would blow test values up). Plain value type; Apply allocates its result.
//
//   eval::Standardiser z;
//   z.Fit(train_windows);                  // std::vector<const FeatureMatrix*>, non-empty
//   FeatureMatrix x = z.Apply(test_window);

#include <vector>

#include "pmon/framework/features.h"

namespace pmon::eval {

inline constexpr double kZscoreMinSd = 1e-9;

struct Standardiser {
  std::vector<double> mean, scale;
  void Fit(const std::vector<const FeatureMatrix*>& train);
  FeatureMatrix Apply(const FeatureMatrix& f) const;
};

}  // namespace pmon::eval
