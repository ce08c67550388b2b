#include "pmon/eval/metrics.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <numeric>

namespace pmon::eval {

void ConfusionMatrix::Add(const ConfusionMatrix& other) {
  assert(other.classes == classes);
  for (std::size_t i = 0; i < counts.size(); ++i) counts[i] += other.counts[i];
}

std::int64_t ConfusionMatrix::total() const {
  return std::accumulate(counts.begin(), counts.end(), std::int64_t{0});
}

ConfusionMatrix Confuse(std::span<const int> truth, std::span<const int> predicted, int k) {
  assert(truth.size() == predicted.size());
  ConfusionMatrix m(k);
  for (std::size_t i = 0; i < truth.size(); ++i) {
    if (predicted[i] >= 0) m.Add(truth[i], predicted[i]);
  }
  return m;
}

double Accuracy(const ConfusionMatrix& m) {
  const std::int64_t total = m.total();
  if (total == 0) return 0.0;
  std::int64_t diag = 0;
  for (int c = 0; c < m.classes; ++c) diag += m.at(c, c);
  return static_cast<double>(diag) / static_cast<double>(total);
}

double MacroF1(const ConfusionMatrix& m) {
  double sum = 0.0;
  int present = 0;
  for (int c = 0; c < m.classes; ++c) {
    std::int64_t tp = m.at(c, c), fn = 0, fp = 0;
    for (int o = 0; o < m.classes; ++o) {
      if (o == c) continue;
      fn += m.at(c, o);
      fp += m.at(o, c);
    }
    if (tp + fn == 0) continue;  // class not in the truth
    ++present;
    sum += 2.0 * tp / static_cast<double>(2 * tp + fp + fn);
  }
  return present == 0 ? 0.0 : sum / present;
}

MeanSd Summarise(std::span<const double> values) {
  MeanSd r;
  r.n = static_cast<int>(values.size());
  if (values.empty()) return r;
  r.mean = std::accumulate(values.begin(), values.end(), 0.0) / r.n;
  if (r.n > 1) {
    double ss = 0.0;
    for (double v : values) ss += (v - r.mean) * (v - r.mean);
    r.sd = std::sqrt(ss / (r.n - 1));
  }
  return r;
}

double PercentileOfSorted(std::span<const double> sorted, double q) {
  if (sorted.empty() || !(q >= 0.0 && q <= 1.0)) return std::numeric_limits<double>::quiet_NaN();
  const double h = q * static_cast<double>(sorted.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(h));
  const std::size_t hi = std::min(lo + 1, sorted.size() - 1);
  return sorted[lo] + (h - static_cast<double>(lo)) * (sorted[hi] - sorted[lo]);
}

double Percentile(std::vector<double> values, double q) {
  std::sort(values.begin(), values.end());
  return PercentileOfSorted(values, q);
}

int MajorityClass(std::span<const int> labels, int k) {
  std::vector<int> count(k, 0);
  for (int l : labels) ++count[l];
  int best = 0;
  for (int c = 1; c < k; ++c) {
    if (count[c] > count[best]) best = c;
  }
  return best;
}

double MajorityAccuracy(std::span<const int> labels, int k) {
  if (labels.empty()) return 0.0;
  const int m = MajorityClass(labels, k);
  int hit = 0;
  for (int l : labels) hit += (l == m);
  return static_cast<double>(hit) / labels.size();
}

double ChanceAccuracy(std::span<const int> labels, int k) {
  if (labels.empty()) return 0.0;
  std::vector<int> count(k, 0);
  for (int l : labels) ++count[l];
  double s = 0.0;
  for (int c : count)
    s += (static_cast<double>(c) / labels.size()) * (static_cast<double>(c) / labels.size());
  return s;
}

std::uint64_t UniformBelow(std::mt19937_64& rng, std::uint64_t n) {
  assert(n > 0);
  // Reject the top partial block so every residue is equally likely.
  const std::uint64_t limit =
      std::numeric_limits<std::uint64_t>::max() - std::numeric_limits<std::uint64_t>::max() % n;
  std::uint64_t x;
  do {
    x = rng();
  } while (x >= limit);
  return x % n;
}

void Shuffle(std::span<int> v, std::mt19937_64& rng) {
  for (std::size_t i = v.size(); i > 1; --i) {
    const std::size_t j = UniformBelow(rng, i);
    std::swap(v[i - 1], v[j]);
  }
}

}  // namespace pmon::eval
