// Novelty ("none of these") measured offline with the HMM plugin (docs/standalone.md):
//   1. the HMM plugin (loaded through the real loader, the eval config's options) is trained on
//      --train; the novelty model (novelty/) is fitted on --calibration (the true event's log-score
//      of every window) with the threshold for false-alarm rate --alpha;
//   2. good windows of --test: the fraction flagged unknown;
//   3. each --fault KIND=FILE (pmon simulate --fault KIND): ROC AUC of novelty, faulty against the
//      good test windows, and the detection rate at the threshold;
//   4. leave-one-event-out: for each event k, train on the other 24, calibrate without k; the test
//      windows of k (scored against their source state's admissible events but k) against the
//      other test windows (admissible sets without k): AUC, detection rate, false alarms.
// Only --calibration chooses anything (the threshold). Prints a table, or JSON with --json;
// --pictures DIR writes the SVGs of docs/standalone.md (F/T of example --picture-example, default
// e8-0, nominal and faulty).
//
//   build/bin/novelty_measure --task tasks/l_shape_planar.textproto \
//     --config eval/configs/sim_default.json --train A.pmds --calibration B.pmds --test C.pmds \
//     --fault jam=J.pmds --fault slip=S.pmds --plugin-dir build/plugins [--alpha 0.01] [--json]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pmon/eval/sim_eval.h"
#include "pmon/framework/dataset.h"
#include "pmon/framework/features.h"
#include "pmon/framework/monitor_plugin.h"
#include "pmon/framework/plugin_loader.h"
#include "pmon/framework/status.h"
#include "pmon/novelty/novelty.h"
#include "pmon/report/plot.h"

namespace pmon {
namespace {

struct Args {
  std::string task, config, train, calibration, test, plugin_dir, pictures;
  std::string picture_example = "e8-0";  // the example id drawn nominal vs faulty
  std::vector<std::pair<std::string, std::string>> faults;  // kind, file
  std::vector<std::string> monitors = {"hmm"};  // first: the one left-one-event-out runs on
  double alpha = 0.01;
  bool json = false;
};

struct Set {
  Dataset data;
  WindowSet windows;
};

absl::StatusOr<Set> Load(const std::string& path, const TaskModel& task, FeatureStage& stage,
                         int pretrigger) {
  Set s;
  PMON_ASSIGN_OR_RETURN(s.data, ReadDataset(path));
  PMON_ASSIGN_OR_RETURN(s.windows, BuildWindows(s.data, task, stage, pretrigger));
  return s;
}

// Admissible events of window w's (believed) source state, without `left_out` (-1: none).
std::vector<int> Admissible(const TaskModel& task, int event, int left_out) {
  std::vector<int> a;
  for (int e : task.Admissible(task.event_from(event)))
    if (e != left_out) a.push_back(e);
  return a;
}

// The novelty of every window of `set` (admissible sets without `left_out`); -1 where the plugin
// gave no answer (counted as an error by the caller).
std::vector<double> Novelty(GuardedMonitor& mon, const TaskModel& task, const Set& set,
                            const novelty::NoveltyModel& model, int left_out, int only = -2) {
  std::vector<double> out;
  std::vector<double> scores;
  for (const auto& lw : set.windows.windows) {
    if (only >= -1 && (only >= 0 ? lw.event != only : lw.event == left_out)) continue;
    const auto adm = Admissible(task, lw.event, left_out);
    scores.assign(adm.size(), 0.0);
    Recognition r;
    r.log_scores = scores;
    if (adm.empty()) {
      out.push_back(1.0);  // no admissible event: nothing explains the window
      continue;
    }
    if (mon.Recognize(lw.window, adm, r) != RecognizeCode::kOk) {
      out.push_back(-1.0);
      continue;
    }
    out.push_back(model.Score(adm, scores));
  }
  return out;
}

absl::StatusOr<novelty::NoveltyModel> Calibrate(GuardedMonitor& mon, const TaskModel& task,
                                                const Set& calib, int left_out, double alpha) {
  std::vector<int> ev;
  std::vector<double> sc;
  for (const auto& lw : calib.windows.windows) {
    if (lw.event == left_out) continue;
    const int e = lw.event;
    double s = 0;
    Recognition r;
    r.log_scores = std::span<double>(&s, 1);
    if (mon.Recognize(lw.window, std::span<const int>(&e, 1), r) != RecognizeCode::kOk)
      return absl::InternalError("hmm could not score a calibration window");
    if (!std::isfinite(s)) continue;  // −inf: the true model finds it impossible (counted below)
    ev.push_back(e);
    sc.push_back(s);
  }
  return novelty::NoveltyModel::Fit(ev, sc, task.num_events(), {.false_alarm_rate = alpha});
}

absl::Status Train(GuardedMonitor& mon, const TaskModel& task, const std::string& conf,
                   const Set& train, int left_out) {
  std::vector<LabelledWindow> ex;
  for (const auto& lw : train.windows.windows)
    if (lw.event != left_out) ex.push_back(lw);
  PMON_RETURN_IF_ERROR(mon.Configure(conf, task));
  return mon.Train(TrainingSet{ex}).status();
}

double Rate(const std::vector<double>& nov, const novelty::NoveltyModel& m) {
  if (nov.empty()) return NAN;
  int n = 0;
  for (double v : nov) n += m.IsUnknown(v);
  return static_cast<double>(n) / nov.size();
}

// The empirical CDF of novelty scores as a line (for the pictures).
report::Series Cdf(std::vector<double> v, const std::string& label) {
  std::sort(v.begin(), v.end());
  report::Series s;
  s.label = label;
  for (std::size_t i = 0; i < v.size(); ++i) {
    s.x.push_back(v[i]);
    s.y.push_back((i + 1.0) / v.size());
  }
  return s;
}

// F/T (Fx, Fy) of a nominal and a faulty example of the same scenario (same seed, event, index).
absl::Status FtPicture(const Set& good, const Set& bad, const std::string& kind,
                       const std::string& id, const std::filesystem::path& path) {
  for (const auto& bx : bad.data.examples) {
    for (const auto& gx : good.data.examples) {
      if (gx.id() != bx.id() || gx.id() != id || gx.scenario().seed() != bx.scenario().seed())
        continue;
      report::Figure f;
      f.title = kind + ": " + bx.id() + " (" + bx.event() + " planned from " + bx.from_state() +
                "), nominal vs faulty, same scenario";
      for (int axis : {kFx, kFy}) {
        report::LinePanel p;
        p.title = axis == kFx ? "Fx" : "Fy";
        p.xlabel = "time from the onset (s)";
        p.ylabel = "N";
        const double rate = good.data.header.sample_rate_hz();
        for (const auto* ex : {&gx, &bx}) {
          report::Series s;
          s.label = ex == &gx ? "nominal" : kind;
          const auto smp = ToSamples(ex->samples());
          for (std::size_t i = 0; i < smp.size(); ++i) {
            s.x.push_back((static_cast<double>(i) - ex->onset_index()) / rate);
            s.y.push_back(smp[i].wrench[axis]);
          }
          p.series.push_back(std::move(s));
        }
        p.vlines.push_back({0.0, "onset (each run's own)"});
        f.panels.push_back(std::move(p));
      }
      return report::WriteSvg(path, f);
    }
  }
  return absl::NotFoundError("no nominal example " + id + " with the same scenario as the " + kind +
                             " one (simulate both with the same --seed)");
}

int Run(const Args& a) {
  auto task = TaskModel::FromTextFile(a.task);
  auto cfg = eval::LoadSimEvalConfig(a.config);
  if (!task.ok() || !cfg.ok()) {
    std::fprintf(stderr, "novelty_measure: %s\n",
                 std::string((!task.ok() ? task.status() : cfg.status()).message()).c_str());
    return 2;
  }
  auto stage = MakeFeatureStage(cfg->features_json, 500.0);
  if (!stage.ok()) return 2;
  auto train = Load(a.train, *task, **stage, cfg->pretrigger);
  auto calib = Load(a.calibration, *task, **stage, cfg->pretrigger);
  auto test = Load(a.test, *task, **stage, cfg->pretrigger);
  for (const auto* s : {&train, &calib, &test}) {
    if (!s->ok()) {
      std::fprintf(stderr, "novelty_measure: %s\n", std::string(s->status().message()).c_str());
      return 2;
    }
  }
  std::vector<std::pair<std::string, Set>> faults;
  for (const auto& [kind, file] : a.faults) {
    auto s = Load(file, *task, **stage, cfg->pretrigger);
    if (!s.ok()) {
      std::fprintf(stderr, "novelty_measure: %s: %s\n", file.c_str(),
                   std::string(s.status().message()).c_str());
      return 2;
    }
    faults.emplace_back(kind, std::move(*s));
  }
  PluginLoader loader({a.plugin_dir});
  struct Mon {
    std::string name, conf;
    std::unique_ptr<GuardedMonitor> mon;
    std::optional<novelty::NoveltyModel> model;
  };
  std::vector<Mon> mons;
  for (const auto& name : a.monitors) {
    auto loaded = loader.LoadByName(name);
    if (!loaded.ok()) {
      std::fprintf(stderr, "novelty_measure: %s\n", std::string(loaded.status().message()).c_str());
      return 2;
    }
    Mon m{name, "{}", std::make_unique<GuardedMonitor>(loaded->plugin), std::nullopt};
    if (const auto it = cfg->monitor_config.find(name); it != cfg->monitor_config.end())
      m.conf = it->second;
    // All 25 events.
    if (auto st = Train(*m.mon, *task, m.conf, *train, -1); !st.ok()) {
      std::fprintf(stderr, "novelty_measure: train %s: %s\n", name.c_str(),
                   std::string(st.message()).c_str());
      return 1;
    }
    auto model = Calibrate(*m.mon, *task, *calib, -1, a.alpha);
    if (!model.ok()) {
      std::fprintf(stderr, "novelty_measure: %s: %s\n", name.c_str(),
                   std::string(model.status().message()).c_str());
      return 1;
    }
    m.model = std::move(*model);
    mons.push_back(std::move(m));
  }
  GuardedMonitor& mon = *mons[0].mon;
  const std::string conf = mons[0].conf;
  const novelty::NoveltyModel* model = &*mons[0].model;
  // Several monitors: novelty = the max over monitors, thresholded at the (1 − α) quantile of the
  // calibration windows' own max (scored as test windows are, best admissible event).
  auto combined = [&](const Set& set, int* errors) {
    std::vector<double> out;
    for (const auto& m : mons) {
      const auto v = Novelty(*m.mon, *task, set, *m.model, -1);
      *errors += static_cast<int>(std::count(v.begin(), v.end(), -1.0));
      if (out.empty()) out = v;
      for (std::size_t i = 0; i < v.size(); ++i) out[i] = std::max(out[i], v[i]);
    }
    return out;
  };
  int errors = 0;
  const auto calib_max = combined(*calib, &errors);
  const double tau = mons.size() == 1 ? model->threshold()
                                      : novelty::ThresholdForFalseAlarm(calib_max, a.alpha);
  auto rate = [&](const std::vector<double>& v) -> double {
    if (v.empty()) return NAN;
    int n = 0;
    for (double x : v) n += x > tau;
    return static_cast<double>(n) / v.size();
  };
  const auto good = combined(*test, &errors);
  const double fa = rate(good);
  struct FaultRow {
    std::string kind;
    int n;
    double auc, detected;
    std::vector<double> nov;
  };
  std::vector<FaultRow> rows;
  for (const auto& [kind, set] : faults) {
    FaultRow r{kind, 0, 0, 0, combined(set, &errors)};
    r.n = static_cast<int>(r.nov.size());
    r.auc = novelty::RocAuc(good, r.nov);
    r.detected = rate(r.nov);
    rows.push_back(std::move(r));
  }
  std::string names;
  for (const auto& m : mons) names += (names.empty() ? "" : "+") + m.name;
  // Leave one event out.
  std::vector<double> loo_auc, loo_det, loo_fa, loo_pooled_good, loo_pooled_novel;
  for (int k = 0; k < task->num_events(); ++k) {
    if (auto st = Train(mon, *task, conf, *train, k); !st.ok()) {
      std::fprintf(stderr, "novelty_measure: train without %s: %s\n",
                   task->event(k).name().c_str(), std::string(st.message()).c_str());
      return 1;
    }
    auto m = Calibrate(mon, *task, *calib, k, a.alpha);
    if (!m.ok()) return 1;
    const auto g = Novelty(mon, *task, *test, *m, k, -1);
    const auto n = Novelty(mon, *task, *test, *m, k, k);
    loo_auc.push_back(novelty::RocAuc(g, n));
    loo_det.push_back(Rate(n, *m));
    loo_fa.push_back(Rate(g, *m));
  }
  auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? NAN : s / v.size();
  };
  const double loo_min = loo_auc.empty() ? NAN : *std::min_element(loo_auc.begin(), loo_auc.end());
  if (a.json) {
    std::printf("{\"monitors\":\"%s\",\"alpha\":%g,\"threshold\":%.6f,\"calibration_windows\":%d,"
                "\"good_windows\":%zu,\"good_flagged\":%.6f,\"errors\":%d,\"faults\":{",
                names.c_str(), a.alpha, tau, model->calibration_windows(), good.size(), fa, errors);
    for (std::size_t i = 0; i < rows.size(); ++i)
      std::printf("%s\"%s\":{\"windows\":%d,\"auc\":%.6f,\"detected\":%.6f}", i ? "," : "",
                  rows[i].kind.c_str(), rows[i].n, rows[i].auc, rows[i].detected);
    std::printf("},\"left_out_event\":{\"auc_mean\":%.6f,\"auc_min\":%.6f,\"detected_mean\":%.6f,"
                "\"good_flagged_mean\":%.6f,\"per_event_auc\":[",
                mean(loo_auc), loo_min, mean(loo_det), mean(loo_fa));
    for (std::size_t k = 0; k < loo_auc.size(); ++k) std::printf("%s%.4f", k ? "," : "", loo_auc[k]);
    std::printf("]}}\n");
  } else {
    std::printf("novelty (%s log-score quantiles), alpha = %g: threshold %.4f from %d "
                "calibration windows\n", names.c_str(), a.alpha, tau, model->calibration_windows());
    std::printf("good test windows: %zu, flagged unknown %.2f %%\n", good.size(), 100 * fa);
    std::printf("%-12s %8s %8s %10s\n", "fault", "windows", "ROC AUC", "detected");
    for (const auto& r : rows)
      std::printf("%-12s %8d %8.4f %9.1f %%\n", r.kind.c_str(), r.n, r.auc, 100 * r.detected);
    std::printf("leave-one-event-out (%s alone): ROC AUC mean %.4f, min %.4f; detected %.1f %%; good flagged "
                "%.2f %%\n", mons[0].name.c_str(), mean(loo_auc), loo_min, 100 * mean(loo_det), 100 * mean(loo_fa));
    std::printf("per event AUC:");
    for (std::size_t k = 0; k < loo_auc.size(); ++k)
      std::printf(" %s %.3f", task->event(k).name().c_str(), loo_auc[k]);
    std::printf("\nplugin errors: %d\n", errors);
  }
  if (!a.pictures.empty()) {
    std::filesystem::create_directories(a.pictures);
    report::Figure f;
    f.title = "Novelty of good test windows and of faulty ones (empirical CDF)";
    report::LinePanel p;
    p.title = "novelty (" + names + "), threshold for alpha = " + std::to_string(a.alpha);
    p.xlabel = "novelty";
    p.ylabel = "fraction of windows ≤ x";
    p.series.push_back(Cdf(good, "good (test)"));
    for (const auto& r : rows) p.series.push_back(Cdf(r.nov, r.kind));
    p.vlines.push_back({tau, "unknown above"});
    f.panels.push_back(std::move(p));
    if (auto st = report::WriteSvg(std::filesystem::path(a.pictures) / "novelty_cdf.svg", f);
        !st.ok())
      std::fprintf(stderr, "novelty_measure: %s\n", std::string(st.message()).c_str());
    for (const auto& [kind, set] : faults) {
      auto st = FtPicture(*test, set, kind, a.picture_example,
                          std::filesystem::path(a.pictures) / ("ft_" + kind + ".svg"));
      if (!st.ok()) std::fprintf(stderr, "novelty_measure: %s\n", std::string(st.message()).c_str());
    }
  }
  return errors == 0 ? 0 : 1;
}

}  // namespace
}  // namespace pmon

int main(int argc, char** argv) {
  pmon::Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "novelty_measure: %s needs a value\n", k.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (k == "--task") a.task = next();
    else if (k == "--config") a.config = next();
    else if (k == "--train") a.train = next();
    else if (k == "--calibration") a.calibration = next();
    else if (k == "--test") a.test = next();
    else if (k == "--plugin-dir") a.plugin_dir = next();
    else if (k == "--pictures") a.pictures = next();
    else if (k == "--monitors") {
      a.monitors.clear();
      std::string v = next(), name;
      for (char ch : v + ",") {
        if (ch != ',') {
          name += ch;
        } else if (!name.empty()) {
          a.monitors.push_back(name);
          name.clear();
        }
      }
    } else if (k == "--picture-example") a.picture_example = next();
    else if (k == "--alpha") a.alpha = std::atof(next().c_str());
    else if (k == "--json") a.json = true;
    else if (k == "--fault") {
      const std::string v = next();
      const auto eq = v.find('=');
      if (eq == std::string::npos) {
        std::fprintf(stderr, "novelty_measure: --fault %s: expected KIND=FILE\n", v.c_str());
        return 2;
      }
      a.faults.emplace_back(v.substr(0, eq), v.substr(eq + 1));
    } else {
      std::fprintf(stderr, "novelty_measure: unknown argument %s\n", k.c_str());
      return 2;
    }
  }
  if (a.task.empty() || a.config.empty() || a.train.empty() || a.calibration.empty() ||
      a.test.empty() || a.plugin_dir.empty()) {
    std::fprintf(stderr, "novelty_measure: --task --config --train --calibration --test "
                         "--plugin-dir are required\n");
    return 2;
  }
  return pmon::Run(a);
}
