#include "pmon/eval/standardiser.h"

#include <cmath>
#include <cstdint>

namespace pmon::eval {

void Standardiser::Fit(const std::vector<const FeatureMatrix*>& train) {
  const int d = train.empty() ? 0 : train.front()->dim;
  mean.assign(d, 0.0);
  std::vector<double> var(d, 0.0);
  std::int64_t rows = 0;
  for (const FeatureMatrix* f : train) {
    for (int t = 0; t < f->frames; ++t) {
      for (int j = 0; j < d; ++j) mean[j] += f->row(t)[j];
    }
    rows += f->frames;
  }
  for (double& m : mean) m /= static_cast<double>(rows > 0 ? rows : 1);
  for (const FeatureMatrix* f : train) {
    for (int t = 0; t < f->frames; ++t) {
      for (int j = 0; j < d; ++j) var[j] += (f->row(t)[j] - mean[j]) * (f->row(t)[j] - mean[j]);
    }
  }
  scale.resize(d);
  for (int j = 0; j < d; ++j) {
    const double sd = std::sqrt(var[j] / static_cast<double>(rows > 0 ? rows : 1));
    scale[j] = sd < kZscoreMinSd ? 1.0 : 1.0 / sd;
  }
}

FeatureMatrix Standardiser::Apply(const FeatureMatrix& f) const {
  FeatureMatrix out(f.frames, f.dim);
  for (int t = 0; t < f.frames; ++t) {
    for (int j = 0; j < f.dim; ++j) out.row(t)[j] = (f.row(t)[j] - mean[j]) * scale[j];
  }
  return out;
}

}  // namespace pmon::eval
