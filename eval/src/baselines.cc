#include "pmon/eval/baselines.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "pmon/eval/standardiser.h"

namespace pmon::eval {

std::vector<double> MeanWrench(const EventWindow& w, int from, int length,
                               std::span<const int> axes) {
  std::vector<double> m(axes.size(), 0.0);
  const int n = static_cast<int>(w.samples.size());
  const int begin = std::clamp(w.onset_index + from, 0, n);
  const int end = std::clamp(w.onset_index + from + length, begin, n);
  for (int i = begin; i < end; ++i) {
    for (std::size_t a = 0; a < axes.size(); ++a) m[a] += w.samples[i].wrench[axes[a]];
  }
  for (double& v : m) v /= std::max(1, end - begin);
  return m;
}

std::vector<double> FlatFeatures(const FeatureView& f) {
  return std::vector<double>(f.data, f.data + static_cast<std::ptrdiff_t>(f.frames) * f.dim);
}

int MajorityAmong(std::span<const int> counts, std::span<const int> admissible) {
  int best = -1;
  for (int e : admissible) {
    if (best < 0 || counts[e] > counts[best]) best = e;
  }
  return best;
}

void RowScaler::Fit(const std::vector<std::vector<double>>& rows) {
  const std::size_t d = rows.front().size();
  const double n = static_cast<double>(rows.size());
  mean.assign(d, 0.0);
  sd.assign(d, 0.0);
  for (const auto& r : rows) {
    for (std::size_t j = 0; j < d; ++j) mean[j] += r[j] / n;
  }
  for (const auto& r : rows) {
    for (std::size_t j = 0; j < d; ++j) sd[j] += (r[j] - mean[j]) * (r[j] - mean[j]) / n;
  }
  for (double& s : sd) s = std::sqrt(s) < kZscoreMinSd ? 1.0 : std::sqrt(s);
}

std::vector<double> RowScaler::Apply(std::span<const double> row) const {
  std::vector<double> z(row.size());
  for (std::size_t j = 0; j < row.size(); ++j) z[j] = (row[j] - mean[j]) / sd[j];
  return z;
}

void NearestCentroid::Fit(const std::vector<std::vector<double>>& rows, std::span<const int> labels,
                          int classes) {
  scale_.Fit(rows);
  const std::size_t d = rows.front().size();
  centroid_.assign(classes, std::vector<double>(d, 0.0));
  count_.assign(classes, 0);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    ++count_[labels[i]];
    const std::vector<double> z = scale_.Apply(rows[i]);
    for (std::size_t j = 0; j < d; ++j) centroid_[labels[i]][j] += z[j];
  }
  for (int c = 0; c < classes; ++c) {
    for (double& v : centroid_[c]) v /= std::max(1, count_[c]);
  }
}

int NearestCentroid::Predict(std::span<const double> row, std::span<const int> admissible) const {
  const std::vector<double> z = scale_.Apply(row);
  int best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  for (int c : admissible) {
    if (count_[c] == 0) continue;
    double d = 0;
    for (std::size_t j = 0; j < z.size(); ++j)
      d += (z[j] - centroid_[c][j]) * (z[j] - centroid_[c][j]);
    if (d < best_d) {
      best_d = d;
      best = c;
    }
  }
  return best;
}

void KNearestNeighbours::Fit(const std::vector<std::vector<double>>& rows,
                             std::span<const int> labels, int classes) {
  scale_.Fit(rows);
  rows_.clear();
  rows_.reserve(rows.size());
  for (const auto& r : rows) rows_.push_back(scale_.Apply(r));
  labels_.assign(labels.begin(), labels.end());
  classes_ = classes;
}

int KNearestNeighbours::ChooseK(std::span<const int> candidates,
                                const std::function<std::span<const int>(int)>& admissible_of) {
  int best_k = candidates.front();
  int best_hits = -1;
  for (int k : candidates) {
    k_ = k;
    int hits = 0;
    for (int i = 0; i < static_cast<int>(rows_.size()); ++i) {
      hits += PredictScaled(rows_[i], admissible_of(i), i) == labels_[i];
    }
    if (hits > best_hits || (hits == best_hits && k < best_k)) {
      best_hits = hits;
      best_k = k;
    }
  }
  k_ = best_k;
  return k_;
}

int KNearestNeighbours::Predict(std::span<const double> row, std::span<const int> admissible,
                                int exclude) const {
  return PredictScaled(scale_.Apply(row), admissible, exclude);
}

int KNearestNeighbours::PredictScaled(std::span<const double> z, std::span<const int> admissible,
                                      int exclude) const {
  std::vector<char> ok(classes_, 0);
  for (int c : admissible) ok[c] = 1;
  std::vector<std::pair<double, int>> near;  // (squared distance, row)
  for (int i = 0; i < static_cast<int>(rows_.size()); ++i) {
    if (i == exclude || !ok[labels_[i]]) continue;
    double d = 0;
    for (std::size_t j = 0; j < z.size(); ++j) d += (z[j] - rows_[i][j]) * (z[j] - rows_[i][j]);
    near.emplace_back(d, i);
  }
  if (near.empty()) return -1;
  const std::size_t k = std::min<std::size_t>(static_cast<std::size_t>(k_), near.size());
  std::partial_sort(near.begin(), near.begin() + k, near.end());
  std::vector<int> votes(classes_, 0);
  int top = 0;
  for (std::size_t n = 0; n < k; ++n) top = std::max(top, ++votes[labels_[near[n].second]]);
  for (std::size_t n = 0; n < k; ++n) {  // nearest first: the nearest of the tied classes
    if (votes[labels_[near[n].second]] == top) return labels_[near[n].second];
  }
  return -1;
}

BaselinePredictions PredictBaselines(const TaskModel& task, std::span<const LabelledWindow> train,
                                     std::span<const LabelledWindow> test, int length) {
  static constexpr int kAxes[] = {kFx, kFy, kFz, kTx, kTy, kTz};
  const int k = task.num_events();
  BaselinePredictions out;
  out.names = {"majority", "nearest_centroid", "knn"};
  out.predicted.assign(3, std::vector<int>(test.size(), -1));
  if (train.empty()) return out;
  std::vector<int> labels, counts(k, 0);
  std::vector<std::vector<double>> means, feats;
  for (const auto& w : train) {
    labels.push_back(w.event);
    ++counts[w.event];
    means.push_back(MeanWrench(w.window, 0, length, kAxes));
    feats.push_back(FlatFeatures(w.window.features));
  }
  NearestCentroid nc;
  nc.Fit(means, labels, k);
  KNearestNeighbours knn;
  knn.Fit(feats, labels, k);
  knn.ChooseK(kKnnCandidates, [&](int i) { return task.Admissible(task.event_from(labels[i])); });
  for (std::size_t i = 0; i < test.size(); ++i) {
    const auto adm = task.Admissible(task.event_from(test[i].event));
    out.predicted[0][i] = MajorityAmong(counts, adm);
    out.predicted[1][i] = nc.Predict(MeanWrench(test[i].window, 0, length, kAxes), adm);
    out.predicted[2][i] = knn.Predict(FlatFeatures(test[i].window.features), adm);
  }
  return out;
}

}  // namespace pmon::eval
