#pragma once
// Classification metrics over integer class labels 0 … K−1. Pure functions; thread-safe.

#include <cstdint>
#include <random>
#include <span>
#include <vector>

namespace pmon::eval {

// K × K counts, rows the true class, columns the predicted class.
struct ConfusionMatrix {
  int classes = 0;
  std::vector<std::int64_t> counts;  // row-major

  explicit ConfusionMatrix(int k = 0) : classes(k), counts(static_cast<std::size_t>(k) * k, 0) {}
  std::int64_t& at(int truth, int predicted) { return counts[truth * classes + predicted]; }
  std::int64_t at(int truth, int predicted) const { return counts[truth * classes + predicted]; }
  void Add(int truth, int predicted) { ++at(truth, predicted); }
  void Add(const ConfusionMatrix& other);  // same size
  std::int64_t total() const;
};

// Builds the matrix; a prediction of −1 (no answer) is counted as wrong and left out of the
// matrix (so total() may be less than truth.size()). Labels must lie in [−1, k).
ConfusionMatrix Confuse(std::span<const int> truth, std::span<const int> predicted, int k);

// Fraction of the diagonal over every counted prediction; 0 for an empty matrix.
double Accuracy(const ConfusionMatrix& m);
// Mean over the classes that occur in the truth of F1 = 2·TP / (2·TP + FP + FN); a class that
// occurs but is never predicted has F1 0. Classes absent from the truth are left out.
double MacroF1(const ConfusionMatrix& m);

struct MeanSd {
  double mean = 0.0;
  double sd = 0.0;  // sample standard deviation (n − 1); 0 for fewer than two values
  int n = 0;
};
MeanSd Summarise(std::span<const double> values);

// The q-quantile (q in [0, 1]; 0.5 the median, 0.99 the p99) of `values`: the one percentile of
// pmon, used by every figure it prints (demo latencies, trigger offsets, the benchmarks).
// Definition: linear interpolation between the closest ranks — Hyndman & Fan type 7, the
// default of R's quantile(), numpy.percentile and Excel's PERCENTILE.INC. With the n values
// sorted, v(0) ≤ … ≤ v(n−1), and h = q·(n − 1):
//   Percentile = v(⌊h⌋) + (h − ⌊h⌋)·(v(⌊h⌋ + 1) − v(⌊h⌋)).
// Why this one: it is continuous in q and in the data (nearest-rank jumps by a whole sample
// between neighbouring q, so a p50 of two values would be one of them), its p0 and p1 are the
// minimum and maximum, and a reader of pmon's JSON in Python or R gets the same number with the
// defaults. NaN for an empty set or q outside [0, 1]; `values` must hold no NaN.
//   const double p99 = eval::Percentile({3.0, 1.0, 2.0, 4.0}, 0.99);  // 3.97
// Percentile copies and sorts (O(n log n)); PercentileOfSorted reads an ascending span, for
// several quantiles of one set.
double Percentile(std::vector<double> values, double q);
double PercentileOfSorted(std::span<const double> sorted, double q);

// Index of the most frequent label (ties: the lowest index) among `labels`, in [0, k).
int MajorityClass(std::span<const int> labels, int k);
// The accuracy of always answering the majority class of `labels`.
double MajorityAccuracy(std::span<const int> labels, int k);
// Expected accuracy of guessing at random with the label frequencies: Σ p_k².
double ChanceAccuracy(std::span<const int> labels, int k);

// A uniform draw in [0, n) from the engine's raw output by rejection, so results are the same
// on every standard library (std::uniform_int_distribution is implementation-defined).
std::uint64_t UniformBelow(std::mt19937_64& rng, std::uint64_t n);
// Fisher–Yates with UniformBelow.
void Shuffle(std::span<int> v, std::mt19937_64& rng);

}  // namespace pmon::eval
