#include "pmon/eval/recorded_eval.h"

#include <chrono>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include "pmon/eval/baselines.h"
#include "pmon/eval/detector_calibration.h"
#include "pmon/eval/grouped_folds.h"
#include "pmon/eval/standardiser.h"
#include "pmon/framework/plugin_loader.h"
#include "pmon/framework/status.h"
#include "pmon/logs/log_import.h"

namespace pmon::eval {
namespace {

using Clock = std::chrono::steady_clock;

// One candidate setting's windows: at the onset, and detector-placed (one set per outer fold's
// detector, or one for all folds when the detector is given).
struct Prepared {
  Setting setting;
  std::unique_ptr<FeatureStage> stage;
  WindowSet onset;
  std::vector<WindowSet> placed;
  const WindowSet& Placed(int fold) const { return placed.size() == 1 ? placed[0] : placed[fold]; }
};

// A test window of any placement, ready to score.
struct TestWindow {
  std::string id, trial, placement;  // placement: onset, detector, end_to_end
  int truth = -1, state = -1, fold = -1;
  EventWindow window;
  const FeatureMatrix* features = nullptr;
};

void Finish(ClassFigures& c, const std::vector<int>& truth, const std::vector<int>& pred, int k) {
  c.confusion = Confuse(truth, pred, k);
  std::vector<int> hits(k, 0), n(k, 0);
  int all = 0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    ++n[truth[i]];
    if (pred[i] == truth[i]) {
      ++hits[truth[i]];
      ++all;
    }
  }
  c.accuracy = truth.empty() ? 0.0 : static_cast<double>(all) / truth.size();
  c.per_class.assign(k, std::numeric_limits<double>::quiet_NaN());
  for (int e = 0; e < k; ++e) {
    if (n[e] > 0) c.per_class[e] = static_cast<double>(hits[e]) / n[e];
  }
}

int StateOf(const TaskModel& task, const std::string& from, int event) {
  const int s = task.StateIndex(from);
  return s >= 0 ? s : task.event_from(event);
}

class Runner {
 public:
  Runner(const TaskModel& task, std::vector<Prepared>& prepared, std::ofstream* csv)
      : task_(task), prepared_(prepared), csv_(csv) {}

  // Trains `m` with candidate `c` (config `cfg`) on the onset windows `train`; returns the
  // standardiser used (identity when the setting does not normalise).
  absl::StatusOr<std::optional<Standardiser>> Fit(GuardedMonitor& m, int c, const std::string& cfg,
                                                  const std::vector<int>& train,
                                                  std::vector<FeatureMatrix>& normed) {
    Prepared& p = prepared_[c];
    std::optional<Standardiser> z;
    std::vector<LabelledWindow> set;
    if (p.setting.normalisation != Normalisation::kNone) {
      std::vector<const FeatureMatrix*> fs;
      for (int i : train) fs.push_back(&p.onset.features[i]);
      z.emplace();
      z->Fit(fs);
      normed.clear();
      normed.reserve(train.size());
      for (int i : train) normed.push_back(z->Apply(p.onset.features[i]));
    }
    for (std::size_t k = 0; k < train.size(); ++k) {
      LabelledWindow lw = p.onset.windows[train[k]];
      if (z) lw.window.features = normed[k].view();
      set.push_back(lw);
    }
    PMON_RETURN_IF_ERROR(m.Configure(cfg, task_));
    auto rep = m.Train(TrainingSet{set});
    if (!rep.ok()) {
      return absl::Status(rep.status().code(), "plugin '" + m.info().name + "' Train (config " +
                                                   cfg + ", features " + p.setting.features_json +
                                                   "): " + std::string(rep.status().message()));
    }
    return z;
  }

  // The monitor's event for one window (−1: no answer), written to the per-window CSV.
  int Predict(GuardedMonitor& m, const std::optional<Standardiser>& z, const TestWindow& t,
              std::int64_t* failures) {
    FeatureMatrix normed;
    EventWindow w = t.window;
    if (z) {
      normed = z->Apply(*t.features);
      w.features = normed.view();
    } else {
      w.features = t.features->view();
    }
    const auto adm = task_.Admissible(t.state);
    scores_.assign(adm.size(), 0.0);
    Recognition out;
    out.log_scores = scores_;
    const RecognizeCode code = m.Recognize(w, adm, out);
    int best = -1;
    if (code == RecognizeCode::kOk && out.best >= 0 && out.best < static_cast<int>(adm.size())) {
      best = adm[out.best];
    } else {
      ++*failures;
    }
    if (csv_ && t.placement != "inner") {
      *csv_ << t.id << ',' << t.trial << ',' << t.fold << ',' << t.placement << ','
            << task_.event(t.truth).name() << ',' << m.info().name << ','
            << (best >= 0 ? task_.event(best).name() : "") << ',' << out.confidence << ',';
      for (std::size_t a = 0; a < adm.size(); ++a) {
        *csv_ << (a ? ";" : "") << task_.event(adm[a]).name() << '=' << scores_[a];
      }
      *csv_ << '\n';
    }
    return best;
  }

 private:
  const TaskModel& task_;
  std::vector<Prepared>& prepared_;
  std::ofstream* csv_;
  std::vector<double> scores_;
};

}  // namespace

absl::StatusOr<RecordedEvalResult> EvaluateRecorded(const Dataset& d, const TaskModel& task,
                                                    const RecordedEvalOptions& o) {
  const auto t0 = Clock::now();
  const int k = task.num_events();
  const double rate = d.header.sample_rate_hz();
  if (d.examples.empty()) return absl::InvalidArgumentError("the dataset holds no event examples");
  if (o.config.candidates.empty()) return InvalidField("config.candidates", 0, "at least one");
  RecordedEvalResult r;
  for (int e = 0; e < k; ++e) r.classes.push_back(task.event(e).name());

  if (o.detector && o.calibrate_detector) {
    return absl::InvalidArgumentError("give a detector or calibrate one per fold, not both");
  }
  const bool det = o.detector || o.calibrate_detector;
  const std::vector<std::string> trials = TrialsOf(d.examples);
  PMON_ASSIGN_OR_RETURN(std::vector<int> fold, GroupedFolds(trials, o.folds, o.seed));
  r.folds = o.folds;
  std::map<std::string, int> fold_of_trial;
  for (std::size_t i = 0; i < trials.size(); ++i) fold_of_trial[trials[i]] = fold[i];
  r.trials = static_cast<int>(fold_of_trial.size());
  const std::vector<pmon::v1::TrialRecord> records = logs::RecordsOf(d);

  // The detector of each fold: given, or calibrated on the records of its training trials only.
  if (o.detector) r.fold_detectors.assign(o.folds, *o.detector);
  if (o.calibrate_detector) {
    DetectorSearch search = *o.calibrate_detector;
    search.sample_rate_hz = rate;
    for (int f = 0; f < o.folds; ++f) {
      std::vector<pmon::v1::TrialRecord> train;
      std::vector<std::string> seen;
      for (const auto& rec : records) {
        auto it = fold_of_trial.find(rec.trial());
        if (it == fold_of_trial.end() || it->second == f) continue;
        train.push_back(rec);
        seen.push_back(rec.trial());
      }
      for (const auto& t : seen) r.calibration_saw_test_trials += fold_of_trial.at(t) == f;
      auto cal = CalibrateDetectorOnRecords(train, search, 1, o.seed);
      if (!cal.ok()) {
        return absl::Status(cal.status().code(), "detector calibration on fold " +
                                                     std::to_string(f + 1) + "'s training trials: " +
                                                     std::string(cal.status().message()));
      }
      r.fold_detectors.push_back(cal->detector);
      r.calibration_trials.push_back(std::move(seen));
      if (o.progress) {
        o.progress("detector of fold " + std::to_string(f + 1) + ": " + DetectorJson(cal->detector));
      }
    }
  }
  std::vector<WindowPlacement> placements;
  for (const DetectorConfig& dc : r.fold_detectors) {
    WindowPlacement placement;
    placement.detector = &dc;
    placement.max_early_samples = static_cast<int>(std::lround(o.max_early_s * rate));
    placement.max_late_samples = static_cast<int>(std::lround(o.max_late_s * rate));
    placements.push_back(placement);
    if (o.detector) break;  // one for every fold
  }
  const int pretrigger = static_cast<int>(std::lround(o.pretrigger_s * rate));
  std::vector<Prepared> prepared;
  for (const Setting& s : o.config.candidates) {
    Prepared p;
    p.setting = s;
    PMON_ASSIGN_OR_RETURN(p.stage, MakeFeatureStage(s.features_json, rate));
    PMON_ASSIGN_OR_RETURN(p.onset, BuildWindows(d, task, *p.stage, pretrigger));
    for (std::size_t f = 0; f < placements.size(); ++f) {
      int at_onset = 0;
      PMON_ASSIGN_OR_RETURN(WindowSet placed,
                            BuildWindows(d, task, *p.stage, pretrigger, placements[f], &at_onset));
      if (prepared.empty() && placements.size() == 1) r.detector_at_onset = at_onset;
      if (prepared.empty() && placements.size() > 1) {
        // Each example counted with its own fold's detector.
        EventDetector detector(*placements[f].detector);
        for (std::size_t i = 0; i < d.examples.size(); ++i) {
          if (fold[i] != static_cast<int>(f)) continue;
          r.detector_at_onset += PlaceWindow(d.examples[i], ToSamples(d.examples[i].samples()),
                                             detector, placements[f],
                                             p.stage->samples_needed()) < 0;
        }
      }
      p.placed.push_back(std::move(placed));
    }
    r.settings.push_back(s.Describe());
    prepared.push_back(std::move(p));
  }
  const WindowSet& ws = prepared.front().onset;
  r.windows = static_cast<int>(ws.windows.size());
  std::vector<int> labels(r.windows), states(r.windows);
  for (int i = 0; i < r.windows; ++i) {
    labels[i] = ws.windows[i].event;
    states[i] = StateOf(task, d.examples[i].from_state(), labels[i]);
  }
  r.class_counts.assign(k, 0);
  for (int l : labels) ++r.class_counts[l];
  // The guarantee, checked: no trial on both sides of any split.
  for (int f = 0; f < o.folds; ++f) {
    std::set<std::string> train, test;
    for (int i = 0; i < r.windows; ++i) (fold[i] == f ? test : train).insert(trials[i]);
    for (const auto& t : test) r.trials_in_train_and_test += static_cast<int>(train.count(t));
  }

  // Baselines.
  std::vector<int> present;
  for (int a = 0; a < kWrenchAxes; ++a) {
    if (!std::isnan(ws.samples.front()[ws.windows.front().window.onset_index].wrench[a])) {
      present.push_back(a);
    }
  }
  const int length = prepared.front().stage->samples_needed();
  std::vector<std::vector<double>> means(r.windows), means_placed(r.windows);
  for (int i = 0; i < r.windows; ++i) {
    means[i] = MeanWrench(ws.windows[i].window, 0, length, present);
    if (det) {
      means_placed[i] =
          MeanWrench(prepared.front().Placed(fold[i]).windows[i].window, 0, length, present);
    }
  }
  std::vector<int> pred_maj(r.windows), pred_nc(r.windows), pred_nc_placed(r.windows, -1);
  for (int f = 0; f < o.folds; ++f) {
    std::vector<std::vector<double>> x;
    std::vector<int> y;
    for (int i = 0; i < r.windows; ++i) {
      if (fold[i] == f) continue;
      x.push_back(means[i]);
      y.push_back(labels[i]);
    }
    // Per source state: the training folds' most frequent of the events admissible there.
    std::vector<int> count(k, 0);
    for (int l : y) ++count[l];
    NearestCentroid nc;
    nc.Fit(x, y, k);
    for (int i = 0; i < r.windows; ++i) {
      if (fold[i] != f) continue;
      int maj = -1;
      for (int e : task.Admissible(states[i])) {
        if (maj < 0 || count[e] > count[maj]) maj = e;
      }
      pred_maj[i] = maj;
      pred_nc[i] = nc.Predict(means[i], task.Admissible(states[i]));
      if (det) pred_nc_placed[i] = nc.Predict(means_placed[i], task.Admissible(states[i]));
    }
  }
  Finish(r.majority, labels, pred_maj, k);
  Finish(r.nearest_centroid, labels, pred_nc, k);
  if (det) Finish(r.nearest_centroid_at_detector, labels, pred_nc_placed, k);

  // End-to-end windows: the test fold's detector over each test trial's record.
  struct E2E {
    std::vector<Sample> samples;
    int from = 0;  // samples before the trigger
    FeatureMatrix features;
    TestWindow t;
  };
  std::vector<E2E> e2e;
  if (det) {
    const int need = prepared.front().stage->samples_needed();
    int before = 0;  // the most any candidate's stage reads before the trigger
    for (const auto& p : prepared) before = std::max(before, p.stage->samples_before());
    const std::int64_t tol = std::llround(o.tolerance_s * rate);
    for (const auto& rec : records) {
      auto it = fold_of_trial.find(rec.trial());
      if (it == fold_of_trial.end()) continue;
      std::vector<std::int64_t> at;
      std::vector<int> truth, state;
      std::string prev;
      for (const auto& l : rec.labels()) {
        const int e = l.event().empty() ? -1 : task.EventIndex(l.event());
        if (e >= 0) {
          at.push_back(l.index());
          truth.push_back(e);
          state.push_back(StateOf(task, task.StateIndex("any") >= 0 ? "any" : prev, e));
        }
        if (!l.state().empty()) prev = l.state();
      }
      const std::vector<std::int64_t> trig = Triggers(r.fold_detectors[it->second], rec);
      const std::vector<int> hit = MatchChanges(at, trig, tol);
      r.changes += static_cast<int>(at.size());
      int hits = 0;
      const std::vector<Sample> all = ToSamples(rec.samples());
      for (std::size_t c = 0; c < at.size(); ++c) {
        if (hit[c] < 0) continue;
        ++hits;
        const std::int64_t s = trig[hit[c]];
        if (s + need > static_cast<std::int64_t>(all.size())) continue;  // the record ends first
        if (s < before) continue;  // the record starts too late for the stage's pre-trigger
        E2E w;
        w.from = static_cast<int>(std::min<std::int64_t>(s, std::max(pretrigger, before)));
        w.samples.assign(all.begin() + s - w.from, all.begin() + s + need);
        w.t = TestWindow{rec.trial() + "@" + std::to_string(s),
                         rec.trial(),
                         "end_to_end",
                         truth[c],
                         state[c],
                         it->second};
        e2e.push_back(std::move(w));
      }
      r.detected += hits;
      r.false_alarms += static_cast<int>(trig.size()) - hits;
    }
  }

  std::ofstream csv;
  if (!o.per_window_csv.empty()) {
    csv.open(o.per_window_csv);
    if (!csv) return absl::PermissionDeniedError("cannot write " + o.per_window_csv.string());
    csv << "window,trial,fold,placement,truth,monitor,predicted,confidence,log_scores\n";
  }
  Runner runner(task, prepared, csv.is_open() ? &csv : nullptr);
  std::vector<std::string> names = o.monitors;
  if (names.empty()) names.push_back(o.config.plugin);
  PluginLoader loader(o.plugin_dirs);
  bool has_motion = false;
  for (const auto& e : d.examples) has_motion = has_motion || e.samples().x_size() > 0;
  const bool geometric = task.proto().has_workpiece();
  for (const std::string& name : names) {
    MonitorFigures mf;
    mf.name = name;
    auto loaded = loader.LoadByName(name);
    if (!loaded.ok()) return loaded.status();
    GuardedMonitor m(loaded->plugin);
    if ((m.info().needs & kNeedsMotion) && !has_motion) {
      mf.runnable = false;
      mf.reason = "needs the workpiece pose and twist; the data has none";
    } else if ((m.info().needs & kNeedsGeometry) && !geometric) {
      mf.runnable = false;
      mf.reason = "needs the task's geometry; task '" + task.name() + "' has none";
    }
    if (!mf.runnable) {
      r.monitors.push_back(std::move(mf));
      continue;
    }
    // The grid belongs to the configuration's plugin; others: their defaults, first features.
    const bool tuned = name == o.config.plugin;
    const int nc = tuned ? static_cast<int>(prepared.size()) : 1;
    mf.selected.assign(nc, 0);
    std::vector<int> pred_on(r.windows, -1), pred_det(r.windows, -1);
    for (int f = 0; f < o.folds; ++f) {
      std::vector<int> train, test;
      for (int i = 0; i < r.windows; ++i) (fold[i] == f ? test : train).push_back(i);
      int chosen = 0;
      if (nc > 1) {
        // Inner grouped CV on the training trials only.
        std::vector<std::string> tr_trials;
        for (int i : train) tr_trials.push_back(trials[i]);
        const int inner = std::min<int>(
            o.config.inner_folds, std::set<std::string>(tr_trials.begin(), tr_trials.end()).size());
        PMON_ASSIGN_OR_RETURN(auto ifold, GroupedFolds(tr_trials, inner, o.seed + 1000 + f));
        std::int64_t best_hits = -1;
        for (int c = 0; c < nc; ++c) {
          std::int64_t hits = 0;
          bool ok = true;
          for (int g = 0; g < inner && ok; ++g) {
            std::vector<int> itr, ite;
            for (std::size_t q = 0; q < train.size(); ++q)
              (ifold[q] == g ? ite : itr).push_back(train[q]);
            std::vector<FeatureMatrix> normed;
            auto z = runner.Fit(m, c, prepared[c].setting.plugin_config, itr, normed);
            if (!z.ok()) {
              if (m.faulted()) return z.status();
              ok = false;
              break;
            }
            for (int i : ite) {
              TestWindow t{"",
                           trials[i],
                           "inner",
                           labels[i],
                           states[i],
                           f,
                           prepared[c].onset.windows[i].window,
                           &prepared[c].onset.features[i]};
              hits += runner.Predict(m, *z, t, &mf.failed_recognitions) == labels[i];
            }
          }
          if (ok && hits > best_hits) {
            best_hits = hits;
            chosen = c;
          }
        }
      }
      ++mf.selected[chosen];
      Prepared& p = prepared[chosen];
      std::vector<FeatureMatrix> normed;
      PMON_ASSIGN_OR_RETURN(
          auto z, runner.Fit(m, chosen, tuned ? p.setting.plugin_config : "{}", train, normed));
      for (int i : test) {
        TestWindow t{ws.ids[i],
                     trials[i],
                     "onset",
                     labels[i],
                     states[i],
                     f,
                     p.onset.windows[i].window,
                     &p.onset.features[i]};
        pred_on[i] = runner.Predict(m, z, t, &mf.failed_recognitions);
        if (det) {
          TestWindow td{ws.ids[i],
                        trials[i],
                        "detector",
                        labels[i],
                        states[i],
                        f,
                        p.Placed(f).windows[i].window,
                        &p.Placed(f).features[i]};
          pred_det[i] = runner.Predict(m, z, td, &mf.failed_recognitions);
        }
      }
      for (E2E& w : e2e) {
        if (w.t.fold != f) continue;
        w.features = FeatureMatrix(p.stage->frames(), p.stage->dim());
        p.stage->Compute(
            std::span<const Sample>(w.samples).subspan(w.from - p.stage->samples_before()),
            w.features.values);
        w.t.window.samples = w.samples;
        w.t.window.onset_index = w.from;
        w.t.window.sample_rate_hz = rate;
        w.t.features = &w.features;
        mf.end_to_end_recognised += runner.Predict(m, z, w.t, &mf.failed_recognitions) == w.t.truth;
      }
      if (o.progress) {
        o.progress(name + ": fold " + std::to_string(f + 1) + "/" + std::to_string(o.folds));
      }
    }
    Finish(mf.at_onset, labels, pred_on, k);
    if (det) Finish(mf.at_detector, labels, pred_det, k);
    r.monitors.push_back(std::move(mf));
  }
  r.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return r;
}

}  // namespace pmon::eval
