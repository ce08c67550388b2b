#include "pmon/eval/evaluator.h"

#include <chrono>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "pmon/eval/baselines.h"
#include "pmon/eval/cross_validation.h"
#include "pmon/eval/naive_bayes.h"
#include "pmon/eval/standardiser.h"
#include "pmon/framework/config.h"
#include "pmon/framework/status.h"

namespace pmon::eval {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// One candidate setting prepared on the dataset: its windows (features computed once; the
// signed-log map, being fixed, applied once) and a buffer for the fold's normalised features.
struct Prepared {
  Setting setting;
  WindowSet ws;
  std::vector<FeatureMatrix> normed;
};

// Everything one evaluation shares: the prepared settings, raw rows and the plugin.
class Runner {
 public:
  Runner(const TaskModel& task, GuardedMonitor& monitor, const EvalConfig& config,
         std::vector<Prepared> prepared, std::vector<std::vector<double>> raw_rows)
      : task_(task),
        monitor_(monitor),
        config_(config),
        prepared_(std::move(prepared)),
        raw_rows_(std::move(raw_rows)) {
    const auto adm = task_.Admissible(task_.initial_state());
    admissible_.assign(adm.begin(), adm.end());
    scores_.resize(admissible_.size());
  }

  int classes() const { return task_.num_events(); }

  // The plugin with candidate `c` trained on `train` (labels from `labels`), predicting `test`.
  absl::StatusOr<std::vector<int>> PluginPredict(int c, const std::vector<int>& train,
                                                 const std::vector<int>& test,
                                                 std::span<const int> labels, EvalResult& stats) {
    Prepared& p = prepared_[c];
    Normalise(p, train, test);
    std::vector<LabelledWindow> examples;
    examples.reserve(train.size());
    for (int i : train) {
      LabelledWindow lw = p.ws.windows[i];
      lw.window.features = Features(p, i);
      lw.event = labels[i];
      examples.push_back(lw);
    }
    PMON_RETURN_IF_ERROR(monitor_.Configure(p.setting.plugin_config, task_));
    const auto t0 = Clock::now();
    auto report = monitor_.Train(TrainingSet{examples});
    stats.train_seconds += SecondsSince(t0);
    if (!report.ok()) {
      return absl::Status(report.status().code(),
                          "plugin '" + monitor_.info().name + "' Train on " +
                              std::to_string(train.size()) + " windows (" + p.setting.Describe() +
                              "): " + std::string(report.status().message()));
    }
    std::vector<int> pred;
    pred.reserve(test.size());
    for (int i : test) {
      EventWindow w = p.ws.windows[i].window;
      w.features = Features(p, i);
      Recognition out;
      out.log_scores = scores_;
      const RecognizeCode code = monitor_.Recognize(w, admissible_, out);
      if (code != RecognizeCode::kOk || out.best < 0 ||
          out.best >= static_cast<int>(admissible_.size())) {
        ++stats.failed_recognitions;
        if (stats.first_failure.empty()) {
          stats.first_failure = p.ws.ids[i] + ": " + RecognizeCodeName(code) +
                                (monitor_.faulted() ? " (" + monitor_.fault() + ")" : "");
        }
        if (monitor_.faulted()) {
          return absl::InternalError("plugin '" + monitor_.info().name +
                                     "' faulted in Recognize: " + monitor_.fault());
        }
        pred.push_back(-1);
        continue;
      }
      pred.push_back(admissible_[out.best]);
    }
    return pred;
  }

  // Index of the best candidate by inner CV on `train` alone.
  absl::StatusOr<int> Select(const std::vector<int>& train, std::span<const int> labels,
                             std::uint64_t seed, EvalResult& stats) {
    const int nc = static_cast<int>(prepared_.size());
    if (nc == 1) return 0;
    std::vector<int> sub(train.size());
    for (std::size_t k = 0; k < train.size(); ++k) sub[k] = labels[train[k]];
    PMON_ASSIGN_OR_RETURN(auto fold, StratifiedFolds(sub, classes(), config_.inner_folds, seed));
    int best = -1;
    std::int64_t best_hits = -1;
    absl::Status last_error;
    for (int c = 0; c < nc; ++c) {
      std::int64_t hits = 0;
      bool trained = true;
      for (int f = 0; f < config_.inner_folds && trained; ++f) {
        std::vector<int> tr, te;
        for (std::size_t k = 0; k < train.size(); ++k) (fold[k] == f ? te : tr).push_back(train[k]);
        auto pred = PluginPredict(c, tr, te, labels, stats);
        if (!pred.ok()) {
          // A setting that cannot be trained on an inner training fold (e.g. a singular full
          // covariance) is out of this choice; a plugin fault is not a setting's failure.
          if (monitor_.faulted()) return pred.status();
          ++stats.disqualified;
          last_error = pred.status();
          trained = false;
          break;
        }
        for (std::size_t k = 0; k < te.size(); ++k) hits += ((*pred)[k] == labels[te[k]]);
      }
      if (trained && hits > best_hits) {
        best_hits = hits;
        best = c;
      }
    }
    if (best < 0) {
      return absl::Status(last_error.code(),
                          "no candidate setting could be trained in the inner CV; last: " +
                              std::string(last_error.message()));
    }
    return best;
  }

  // The baselines of baselines.h on the same folds: nearest centroid on each window's mean
  // wrench (all six axes over the feature stage's samples), k-NN on the first setting's features.
  std::vector<int> CentroidPredict(const std::vector<int>& train, const std::vector<int>& test,
                                   std::span<const int> labels) {
    NearestCentroid nc;
    std::vector<std::vector<double>> rows;
    std::vector<int> y;
    for (int i : train) {
      rows.push_back(MeanForces(i));
      y.push_back(labels[i]);
    }
    nc.Fit(rows, y, classes());
    std::vector<int> pred;
    for (int i : test) pred.push_back(nc.Predict(MeanForces(i), admissible_));
    return pred;
  }

  std::vector<int> KnnPredict(const std::vector<int>& train, const std::vector<int>& test,
                              std::span<const int> labels) {
    const Prepared& p = prepared_.front();
    KNearestNeighbours knn;
    std::vector<std::vector<double>> rows;
    std::vector<int> y;
    for (int i : train) {
      rows.push_back(FlatFeatures(p.ws.features[i].view()));
      y.push_back(labels[i]);
    }
    knn.Fit(rows, y, classes());
    knn.ChooseK(kKnnCandidates, [&](int) { return std::span<const int>(admissible_); });
    std::vector<int> pred;
    for (int i : test)
      pred.push_back(knn.Predict(FlatFeatures(p.ws.features[i].view()), admissible_));
    return pred;
  }

  std::vector<int> NaiveBayesPredict(const std::vector<int>& train, const std::vector<int>& test,
                                     std::span<const int> labels, absl::Status& status) {
    GaussianNaiveBayes nb(config_.nb_var_smoothing);
    std::vector<std::vector<double>> rows;
    std::vector<int> y;
    for (int i : train) {
      rows.push_back(raw_rows_[i]);
      y.push_back(labels[i]);
    }
    status = nb.Fit(rows, y, classes());
    std::vector<int> pred;
    for (int i : test) pred.push_back(status.ok() ? nb.Predict(raw_rows_[i]) : -1);
    return pred;
  }

 private:
  std::vector<double> MeanForces(int i) const {
    static constexpr int kAxes[] = {kFx, kFy, kFz, kTx, kTy, kTz};
    const EventWindow& w = prepared_.front().ws.windows[i].window;
    return MeanWrench(w, 0, static_cast<int>(w.samples.size()) - w.onset_index, kAxes);
  }

  static FeatureView Features(const Prepared& p, int i) {
    return p.setting.normalisation == Normalisation::kNone ? p.ws.features[i].view()
                                                           : p.normed[i].view();
  }

  // z-scores every feature column with the mean and sd of the training windows' frames.
  static void Normalise(Prepared& p, const std::vector<int>& train, const std::vector<int>& test) {
    if (p.setting.normalisation == Normalisation::kNone) return;
    const auto& feats = p.ws.features;
    std::vector<const FeatureMatrix*> fit;
    fit.reserve(train.size());
    for (int i : train) fit.push_back(&feats[i]);
    Standardiser z;
    z.Fit(fit);
    auto apply = [&](int i) { p.normed[i] = z.Apply(feats[i]); };
    for (int i : train) apply(i);
    for (int i : test) apply(i);
  }

  const TaskModel& task_;
  GuardedMonitor& monitor_;
  const EvalConfig& config_;
  std::vector<Prepared> prepared_;
  std::vector<std::vector<double>> raw_rows_;
  std::vector<int> admissible_;
  std::vector<double> scores_;
};

void Score(std::span<const int> truth, std::span<const int> pred, int k, MethodResult& m) {
  const ConfusionMatrix c = Confuse(truth, pred, k);
  // Accuracy over every instance: an unanswered one (−1) counts as wrong.
  std::int64_t hits = 0;
  for (std::size_t i = 0; i < truth.size(); ++i) hits += (pred[i] == truth[i]);
  m.accuracy.push_back(static_cast<double>(hits) / static_cast<double>(truth.size()));
  m.macro_f1.push_back(MacroF1(c));
  if (m.confusion.classes == 0) m.confusion = ConfusionMatrix(k);
  m.confusion.Add(c);
}

}  // namespace

const char* NormalisationName(Normalisation n) {
  switch (n) {
    case Normalisation::kNone:
      return "none";
    case Normalisation::kZscore:
      return "zscore";
    case Normalisation::kSignedLogZscore:
      return "signed_log_zscore";
  }
  return "?";
}

std::string Setting::Describe() const {
  return "features " + features_json + ", normalise " + NormalisationName(normalisation) +
         ", config " + plugin_config;
}

namespace {

absl::StatusOr<Normalisation> ParseNormalisation(const std::string& v, const std::string& field) {
  if (v == "zscore") return Normalisation::kZscore;
  if (v == "signed_log_zscore") return Normalisation::kSignedLogZscore;
  if (v == "none") return Normalisation::kNone;
  return InvalidOption("config", field, "\"" + v + "\"",
                       "\"zscore\", \"signed_log_zscore\" or \"none\"");
}

}  // namespace

absl::StatusOr<EvalConfig> ParseEvalConfig(std::string_view text) {
  v1::UciEvalConfig m;
  PMON_RETURN_IF_ERROR(ParseJsonMessage(text, "config", &m));
  EvalConfig c;
  if (!m.has_folds()) m.set_folds(c.folds);
  if (!m.has_repeats()) m.set_repeats(c.repeats);
  if (!m.monitor().has_inner_folds()) m.mutable_monitor()->set_inner_folds(c.inner_folds);
  if (!m.naive_bayes().has_var_smoothing())
    m.mutable_naive_bayes()->set_var_smoothing(c.nb_var_smoothing);
  static const OptionTable rules = {PMON_OPTION_GE(folds, 2), PMON_OPTION_GE(repeats, 1)};
  PMON_RETURN_IF_ERROR(CheckOptions(m, "config", rules));
  PMON_RETURN_IF_ERROR(
      CheckOptions(m.monitor(), "config.monitor", {PMON_OPTION_GE(inner_folds, 2)}));
  PMON_RETURN_IF_ERROR(
      CheckOptions(m.naive_bayes(), "config.naive_bayes", {PMON_OPTION_GT(var_smoothing, 0)}));
  if (m.has_permutation_repeats() && m.permutation_repeats() < 0) {
    return InvalidOption("config", "permutation_repeats", std::to_string(m.permutation_repeats()),
                         "permutation_repeats >= 0");
  }
  Setting base;
  if (m.has_features()) base.features_json = MessageToJson(m.features());
  if (m.has_normalise()) {
    PMON_ASSIGN_OR_RETURN(base.normalisation, ParseNormalisation(m.normalise(), "normalise"));
  }
  const v1::UciEvalConfig::Monitor& mon = m.monitor();
  if (mon.has_plugin()) {
    if (mon.plugin().empty())
      return InvalidOption("config", "monitor.plugin", "\"\"", "a plugin name");
    c.plugin = mon.plugin();
  }
  std::vector<std::string> feature_grid = {base.features_json};
  if (mon.feature_grid_size() > 0) {
    feature_grid.clear();
    for (const auto& f : mon.feature_grid()) feature_grid.push_back(MessageToJson(f));
  }
  std::vector<Normalisation> normalise_grid = {base.normalisation};
  if (mon.normalise_grid_size() > 0) {
    normalise_grid.clear();
    for (int i = 0; i < mon.normalise_grid_size(); ++i) {
      PMON_ASSIGN_OR_RETURN(
          Normalisation n, ParseNormalisation(mon.normalise_grid(i),
                                              "monitor.normalise_grid[" + std::to_string(i) + "]"));
      normalise_grid.push_back(n);
    }
  }
  c.inner_folds = mon.inner_folds();
  // The plugin configurations of the grid: keys in name order, the last key fastest.
  std::vector<std::string> keys;
  for (const auto& [k, values] : mon.grid()) {
    if (values.values_size() == 0)
      return InvalidOption("config", "monitor.grid." + k, "[]", "a non-empty list");
    keys.push_back(k);
  }
  std::sort(keys.begin(), keys.end());
  std::vector<google::protobuf::Struct> configs = {mon.config()};
  for (const std::string& k : keys) {
    std::vector<google::protobuf::Struct> next;
    for (const auto& cfg : configs) {
      for (const auto& v : mon.grid().at(k).values()) {
        google::protobuf::Struct x = cfg;
        (*x.mutable_fields())[k] = v;
        next.push_back(std::move(x));
      }
    }
    configs = std::move(next);
  }
  c.candidates.clear();
  for (const auto& f : feature_grid) {
    for (Normalisation n : normalise_grid) {
      for (const auto& cfg : configs) c.candidates.push_back(Setting{f, n, MessageToJson(cfg)});
    }
  }
  c.nb_var_smoothing = m.naive_bayes().var_smoothing();
  c.folds = m.folds();
  c.repeats = m.repeats();
  if (m.has_permutation_repeats()) c.permutation_repeats = m.permutation_repeats();
  if (m.has_seed()) c.seed = m.seed();
  return c;
}

absl::StatusOr<EvalConfig> LoadEvalConfig(const std::string& path) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError("cannot open eval config " + path);
  std::stringstream ss;
  ss << in.rdbuf();
  auto c = ParseEvalConfig(ss.str());
  if (!c.ok())
    return absl::Status(c.status().code(), path + ": " + std::string(c.status().message()));
  c->source = path;
  return c;
}

absl::StatusOr<EvalResult> Evaluate(const Dataset& dataset, const TaskModel& task,
                                    GuardedMonitor& monitor, const EvalConfig& config,
                                    const Progress& progress) {
  const auto t_start = Clock::now();
  const int k = task.num_events();
  if (k < 2) return InvalidField("task.events", k, "at least two classes");
  for (int e = 0; e < k; ++e) {
    if (task.event_from(e) != task.initial_state()) {
      return absl::InvalidArgumentError(
          "task '" + task.name() + "': event '" + task.event(e).name() +
          "' does not leave the initial state; not a classification task");
    }
  }
  if (config.permutation_repeats < -1) {
    return InvalidField("config.permutation_repeats", config.permutation_repeats, ">= 0");
  }
  if (config.candidates.empty()) return InvalidField("config.candidates", 0, "at least one");
  std::vector<Prepared> prepared;
  for (const Setting& s : config.candidates) {
    PMON_ASSIGN_OR_RETURN(auto stage,
                          MakeFeatureStage(s.features_json, dataset.header.sample_rate_hz()));
    PMON_ASSIGN_OR_RETURN(WindowSet ws, BuildWindows(dataset, task, *stage));
    if (s.normalisation == Normalisation::kSignedLogZscore) {
      for (auto& f : ws.features) {
        for (double& v : f.values) v = std::copysign(std::log1p(std::abs(v)), v);
      }
    }
    std::vector<FeatureMatrix> normed(ws.features.size());
    prepared.push_back(Prepared{s, std::move(ws), std::move(normed)});
  }
  // The labels and n (the same for every candidate); `ws` is not used once `prepared` moves.
  const WindowSet& ws = prepared.front().ws;

  EvalResult r;
  r.n = static_cast<int>(ws.windows.size());
  r.plugin = monitor.info().name;
  r.plugin_version = monitor.info().version;
  std::vector<int> labels(r.n);
  for (int i = 0; i < r.n; ++i) labels[i] = ws.windows[i].event;
  for (int e = 0; e < k; ++e) r.classes.push_back(task.event(e).name());
  r.class_counts.assign(k, 0);
  for (int l : labels) ++r.class_counts[l];
  r.majority_baseline = MajorityAccuracy(labels, k);
  r.chance = ChanceAccuracy(labels, k);
  r.selected.assign(config.candidates.size(), 0);
  if (config.folds > r.n)
    return InvalidField("folds", config.folds, "at most n = " + std::to_string(r.n));

  // The baseline's input: every sample of every channel, as given.
  std::vector<std::vector<double>> raw_rows;
  for (const auto& e : dataset.examples) {
    std::vector<double> row;
    for (const Sample& s : ToSamples(e.samples()))
      row.insert(row.end(), s.wrench.begin(), s.wrench.end());
    raw_rows.push_back(std::move(row));
  }
  Runner runner(task, monitor, config, std::move(prepared), std::move(raw_rows));

  // One CV pass with `y` as the labels; fills the given methods (null to skip).
  auto cv_pass = [&](std::span<const int> y, std::uint64_t fold_seed, int repeat, MethodResult* mon,
                     MethodResult* nb, MethodResult* maj, MethodResult* nc,
                     MethodResult* knn) -> absl::Status {
    PMON_ASSIGN_OR_RETURN(auto fold, StratifiedFolds(y, k, config.folds, fold_seed));
    std::vector<int> pred_mon(r.n, -1), pred_nb(r.n, -1), pred_maj(r.n, -1), pred_nc(r.n, -1),
        pred_knn(r.n, -1);
    for (int f = 0; f < config.folds; ++f) {
      std::vector<int> train, test;
      for (int i = 0; i < r.n; ++i) (fold[i] == f ? test : train).push_back(i);
      if (mon) {
        PMON_ASSIGN_OR_RETURN(
            int chosen,
            runner.Select(train, y, config.seed + kInnerSeedOffset + 100 * repeat + f, r));
        ++r.selected[chosen];
        PMON_ASSIGN_OR_RETURN(auto p, runner.PluginPredict(chosen, train, test, y, r));
        for (std::size_t t = 0; t < test.size(); ++t) pred_mon[test[t]] = p[t];
      }
      if (nb) {
        absl::Status s;
        auto p = runner.NaiveBayesPredict(train, test, y, s);
        PMON_RETURN_IF_ERROR(s);
        for (std::size_t t = 0; t < test.size(); ++t) pred_nb[test[t]] = p[t];
      }
      if (maj) {
        std::vector<int> ytr;
        for (int i : train) ytr.push_back(y[i]);
        const int m = MajorityClass(ytr, k);
        for (int i : test) pred_maj[i] = m;
      }
      if (nc) {
        auto p = runner.CentroidPredict(train, test, y);
        for (std::size_t t = 0; t < test.size(); ++t) pred_nc[test[t]] = p[t];
      }
      if (knn) {
        auto p = runner.KnnPredict(train, test, y);
        for (std::size_t t = 0; t < test.size(); ++t) pred_knn[test[t]] = p[t];
      }
    }
    if (mon) Score(y, pred_mon, k, *mon);
    if (nb) Score(y, pred_nb, k, *nb);
    if (maj) Score(y, pred_maj, k, *maj);
    if (nc) Score(y, pred_nc, k, *nc);
    if (knn) Score(y, pred_knn, k, *knn);
    return absl::OkStatus();
  };

  for (int rep = 0; rep < config.repeats; ++rep) {
    PMON_RETURN_IF_ERROR(cv_pass(labels, config.seed + rep, rep, &r.monitor, &r.naive_bayes,
                                 &r.majority_cv, &r.nearest_centroid, &r.knn));
    if (progress) {
      std::ostringstream os;
      os << "repeat " << rep + 1 << "/" << config.repeats << ": " << r.plugin << " accuracy "
         << r.monitor.accuracy.back() << ", naive Bayes " << r.naive_bayes.accuracy.back() << " ("
         << SecondsSince(t_start) << " s)";
      progress(os.str());
    }
  }
  const int perms = config.permutation_repeats < 0 ? config.repeats : config.permutation_repeats;
  for (int rep = 0; rep < perms; ++rep) {
    const std::uint64_t s = config.seed + kPermutationSeedOffset + rep;
    const std::vector<int> y = PermutedLabels(labels, s);
    PMON_RETURN_IF_ERROR(cv_pass(y, s, config.repeats + rep, &r.permuted, &r.permuted_nb, nullptr,
                                 nullptr, nullptr));
    if (progress) {
      std::ostringstream os;
      os << "permutation " << rep + 1 << "/" << perms << ": " << r.plugin << " accuracy "
         << r.permuted.accuracy.back() << " (" << SecondsSince(t_start) << " s)";
      progress(os.str());
    }
  }
  r.seconds = SecondsSince(t_start);
  return r;
}

}  // namespace pmon::eval
