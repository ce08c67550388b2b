#pragma once
// The simple classifiers printed beside every monitor's figure (`pmon eval` in all its modes):
// a monitor that does not beat them has learned nothing they do not already see.
//   - nearest centroid on the window's mean wrench (MeanWrench): z-scored with the training
//     rows' statistics, assigned to the nearest class mean among the admissible events;
//   - k nearest neighbours on the monitor's own features (flattened frames, z-scored with the
//     training rows' statistics; Euclidean distance), k chosen on the training rows alone by
//     leave-one-out (ChooseK), the majority among the k nearest admissible neighbours, a tie
//     going to the class of the nearest tied neighbour;
//   - the majority event (MajorityAmong) among the admissible ones, by training-set counts.
// A row is one example (a flat feature vector); every row of a fit has the same length. Labels
// are task event indices in [0, classes).
//
//   eval::KNearestNeighbours knn;
//   knn.Fit(train_rows, train_labels, task.num_events());
//   knn.ChooseK({1, 3, 5, 7, 9, 15}, [&](int i) { return task.Admissible(train_state[i]); });
//   int e = knn.Predict(test_row, task.Admissible(test_state));  // −1: no admissible neighbour
//
// Fit allocates (a copy of the z-scored rows); Predict allocates a small scratch vector (these
// run in the evaluation, never on the monitor's hot path). Not thread-safe to Fit; Predict is
// const.

#include <functional>
#include <span>
#include <string>
#include <vector>

#include "pmon/framework/dataset.h"
#include "pmon/framework/task_model.h"

namespace pmon::eval {

// Mean of each axis in `axes` over the samples [w.onset_index + from, w.onset_index + from +
// length) of the window (clipped to the samples it holds; `from` may be negative to read before
// the onset).
std::vector<double> MeanWrench(const EventWindow& w, int from, int length,
                               std::span<const int> axes);

// The flattened frames of a feature matrix (row-major), one baseline row.
std::vector<double> FlatFeatures(const FeatureView& f);

// The most frequent label of `counts` (training counts per event) among `admissible`; ties: the
// first listed. −1 when `admissible` is empty.
int MajorityAmong(std::span<const int> counts, std::span<const int> admissible);

// Per-column z-scoring of baseline rows (population sd; a column under kZscoreMinSd of spread is
// centred only, as Standardiser does for feature frames).
struct RowScaler {
  std::vector<double> mean, sd;
  void Fit(const std::vector<std::vector<double>>& rows);
  std::vector<double> Apply(std::span<const double> row) const;
};

class NearestCentroid {
 public:
  // rows non-empty, of equal length; labels in [0, classes).
  void Fit(const std::vector<std::vector<double>>& rows, std::span<const int> labels, int classes);
  // The admissible class with the nearest centroid (classes without training rows skipped); −1
  // when none has any.
  int Predict(std::span<const double> row, std::span<const int> admissible) const;

 private:
  RowScaler scale_;
  std::vector<std::vector<double>> centroid_;
  std::vector<int> count_;
};

class KNearestNeighbours {
 public:
  void Fit(const std::vector<std::vector<double>>& rows, std::span<const int> labels, int classes);
  // Chooses k among `candidates` by leave-one-out accuracy on the training rows (each row's own
  // admissible set from `admissible_of(i)`); ties: the smallest k. Returns the chosen k.
  int ChooseK(std::span<const int> candidates,
              const std::function<std::span<const int>(int)>& admissible_of);
  void set_k(int k) { k_ = k; }
  int k() const { return k_; }
  // The majority among the k nearest training rows whose label is admissible (`exclude`: a
  // training row index left out, for leave-one-out); −1 when none is admissible.
  int Predict(std::span<const double> row, std::span<const int> admissible, int exclude = -1) const;

 private:
  int PredictScaled(std::span<const double> z, std::span<const int> admissible, int exclude) const;
  RowScaler scale_;
  std::vector<std::vector<double>> rows_;  // z-scored
  std::vector<int> labels_;
  int classes_ = 0;
  int k_ = 1;
};

// The k candidates ChooseK tries in `pmon eval`.
inline constexpr int kKnnCandidates[] = {1, 3, 5, 7, 9, 15};

// The three baselines fitted on `train` and run on `test` over each window's admissible events
// (those leaving the true event's source state): "majority", "nearest_centroid" (mean of all six
// axes over `length` samples from the onset) and "knn" (on the windows' features). predicted[b][i]
// is baseline b's event for test window i (−1: no answer).
struct BaselinePredictions {
  std::vector<std::string> names;
  std::vector<std::vector<int>> predicted;
};
BaselinePredictions PredictBaselines(const TaskModel& task, std::span<const LabelledWindow> train,
                                     std::span<const LabelledWindow> test, int length);

}  // namespace pmon::eval
