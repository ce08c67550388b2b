#pragma once
// Cross-validated evaluation of a monitor plugin on a labelled classification dataset (the UCI
// protocol of ../shared/data/uci-robot-execution-failures/README.md): stratified k-fold CV
// repeated with fixed seeds; per repeat the out-of-fold predictions of every instance give one
// accuracy and one macro-F1 (mean ± sd over repeats); confusion matrices are summed over repeats.
// Beside the monitor it runs, on the same folds: the majority class of the training folds, the
// Gaussian naive Bayes baseline on the raw samples (all 15 × 6 values), the nearest centroid on the
// window's mean wrench and k-NN on the first setting's features (baselines.h; k chosen by
// leave-one-out on the training folds), and a label-permutation
// run of the monitor (labels shuffled over the whole file, then the same CV), which must fall to
// chance.
//
// Everything fitted is fitted inside the training folds: the z-scoring of the features (per
// feature column, over every frame of the training windows), the plugin's models (Configure then
// Train on the training windows only), the naive Bayes statistics, and — when the configuration
// lists candidate plugin configurations — the choice among them, by an inner stratified CV on the
// training folds alone.
//
// Seeds: repeat r uses folds from seed + r; permutation run r shuffles labels with
// seed + kPermutationSeedOffset + r and takes folds from the same value; the inner CV of outer
// fold f in repeat r uses seed + kInnerSeedOffset + 100·r + f.
//
// Threading: single-threaded; the plugin is driven through the host's GuardedMonitor.

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/eval/metrics.h"
#include "pmon/framework/dataset.h"
#include "pmon/framework/guarded_monitor.h"
#include "pmon/framework/task_model.h"

namespace pmon::eval {

inline constexpr std::uint64_t kPermutationSeedOffset = 1'000'000;
inline constexpr std::uint64_t kInnerSeedOffset = 2'000'000;
// kZscore: per feature column, (x − mean) / sd with the training folds' statistics.
// kSignedLogZscore: first the fixed (unfitted) map x → sign(x)·log(1 + |x|), which compresses the
// raw counts' large collision transients, then kZscore.
enum class Normalisation { kNone, kZscore, kSignedLogZscore };
const char* NormalisationName(Normalisation n);  // "none", "zscore", "signed_log_zscore"

// One way of running the monitor: its feature stage, the normalisation before the plugin, and
// the plugin's configuration.
struct Setting {
  std::string features_json = R"({"type":"raw","mode":"samples","frames":15})";
  Normalisation normalisation = Normalisation::kZscore;
  std::string plugin_config = "{}";  // JSON object text
  std::string Describe() const;      // one line: features, normalisation, config
};

struct EvalConfig {
  std::string plugin = "hmm";
  // One setting, or several candidates of which an inner stratified CV (`inner_folds` folds) on
  // each outer training fold chooses one (highest inner accuracy; ties: the first listed; a setting
  // whose Train fails on an inner training fold is left out of that fold's choice).
  std::vector<Setting> candidates = {Setting{}};
  int inner_folds = 3;
  double nb_var_smoothing = 1e-9;
  int folds = 5;
  int repeats = 10;
  std::uint64_t seed = 20261214;
  int permutation_repeats = -1;  // −1: as many as repeats; 0: no permutation run
  std::string source;            // where the configuration came from (file path or "built-in")
};

// The configuration file (pmon.v1.UciEvalConfig, docs/config.md):
// {"features":{…}, "normalise":"zscore"|"signed_log_zscore"|"none",
//  "monitor":{"plugin":"hmm", "config":{…},
//             "grid":{"states":[1,3,5], "covariance":["diagonal","shrinkage"], …},
//             "feature_grid":[{…},…], "normalise_grid":["zscore",…], "inner_folds":3},
//  "naive_bayes":{"var_smoothing":1e-9},
//  "folds":5, "repeats":10, "seed":…, "permutation_repeats":…}
// The candidates are the Cartesian product of feature_grid (default: [features]), normalise_grid
// (default: [normalise]) and grid (each key's values override that key of "config"), in that
// nesting order, grid keys in name order with the last varying fastest. Every key is optional
// (defaults above); unknown keys and wrong types are INVALID_ARGUMENT naming them; "comment" keys
// are ignored.
absl::StatusOr<EvalConfig> ParseEvalConfig(std::string_view json);
absl::StatusOr<EvalConfig> LoadEvalConfig(const std::string& path);

// Accuracy and macro-F1 of one method, one value per repeat, and its confusion summed over them.
struct MethodResult {
  std::vector<double> accuracy, macro_f1;
  ConfusionMatrix confusion;
  MeanSd Accuracy() const { return Summarise(accuracy); }
  MeanSd MacroF1() const { return Summarise(macro_f1); }
};

struct EvalResult {
  std::vector<std::string> classes;  // header order; class c is task event c
  std::vector<int> class_counts;
  int n = 0;
  std::string plugin, plugin_version;
  MethodResult monitor;          // the plugin
  MethodResult naive_bayes;      // Gaussian NB on the raw samples
  MethodResult majority_cv;      // training-fold majority class
  MethodResult nearest_centroid;  // baselines.h: nearest centroid on the mean wrench
  MethodResult knn;               // baselines.h: k-NN on the first setting's features
  MethodResult permuted;         // the plugin on permuted labels
  MethodResult permuted_nb;      // naive Bayes on the same permuted labels
  double majority_baseline = 0;  // share of the largest class in the file
  double chance = 0;             // Σ p_c², expected accuracy of a prior-matched random guess
  std::int64_t failed_recognitions = 0;  // Recognize calls that did not return kOk
  std::string first_failure;
  std::vector<int> selected;  // how often each candidate setting was chosen (per outer fold)
  // Inner-CV fits that failed (Train returned an error), each removing its setting from that
  // fold's choice.
  std::int64_t disqualified = 0;
  double train_seconds = 0;  // total plugin Train time
  double seconds = 0;        // wall time of the evaluation
};

using Progress = std::function<void(std::string_view)>;

// Runs the protocol. `task` must be ClassificationTask(dataset.header) or equivalent: events in
// header order, all leaving task.initial_state(). `monitor` is (re)configured for every fit.
absl::StatusOr<EvalResult> Evaluate(const Dataset& dataset, const TaskModel& task,
                                    GuardedMonitor& monitor, const EvalConfig& config,
                                    const Progress& progress = nullptr);

}  // namespace pmon::eval
