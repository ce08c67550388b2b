#pragma once
// The feature stage's output as a plugin sees it: a T × D matrix of observations x_0 … x_{T-1},
// row-major (row t is x_t). The host computes it once per window (features.h in the engine) and
// hands every monitor a read-only view of it (EventWindow::features).

#include <cstddef>
#include <vector>

namespace pmon {

// A read-only T × D matrix of observations, row-major (row t is x_t). Does not own its data.
struct FeatureView {
  const double* data = nullptr;
  int frames = 0;
  int dim = 0;
  const double* row(int t) const { return data + static_cast<std::ptrdiff_t>(t) * dim; }
  bool empty() const { return frames == 0; }
};

// An owning T × D matrix, row-major.
struct FeatureMatrix {
  int frames = 0;
  int dim = 0;
  std::vector<double> values;
  FeatureMatrix() = default;
  FeatureMatrix(int t, int d) : frames(t), dim(d), values(static_cast<std::size_t>(t) * d) {}
  double* row(int t) { return values.data() + static_cast<std::ptrdiff_t>(t) * dim; }
  const double* row(int t) const { return values.data() + static_cast<std::ptrdiff_t>(t) * dim; }
  FeatureView view() const { return {values.data(), frames, dim}; }
};

}  // namespace pmon
