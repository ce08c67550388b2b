// pmon eval --train/--test: the protocol (load, train, calibrate, score every method). Its
// writers (tables, JSON, CSV) are sim_eval_report.cc; the monitor-on-its-own parts and the
// pictures live in sim_eval_novelty.cc, sim_eval_standalone.cc and sim_eval_pictures.cc.
#include "pmon/eval/sim_eval.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <limits>
#include <memory>
#include <numeric>
#include <random>
#include <sstream>

#include "pmon/eval/augment.h"
#include "pmon/eval/baselines.h"
#include "pmon/framework/config.h"
#include "pmon/framework/dataset.h"
#include "pmon/framework/features.h"
#include "pmon/framework/fusion_calibration.h"
#include "pmon/framework/plugin_loader.h"
#include "pmon/framework/status.h"
#include "pmon/framework/task_model.h"
#include "pmon/novelty/novelty_gate.h"
#include "sim_eval_standalone.h"

namespace pmon::eval {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void Say(const SimEvalOptions& o, const std::string& line) {
  if (o.progress) o.progress(line);
}

std::vector<std::filesystem::path> PluginDirs(const SimEvalOptions& o) {
  if (!o.plugin_dirs.empty()) return o.plugin_dirs;
  if (const char* env = std::getenv("PMON_PLUGIN_DIR"); env && *env) return SplitPathList(env);
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return {"plugins"};
  return {exe.parent_path().parent_path() / "plugins"};
}

// The windows of one dataset, with the task's event index and source state of each.
struct Windows {
  Dataset data;
  WindowSet set;
  std::vector<int> event, state;
};

absl::StatusOr<Windows> LoadWindows(const std::filesystem::path& path, const TaskModel& task,
                                    const SimEvalConfig& cfg, double train_rate) {
  Windows w;
  PMON_ASSIGN_OR_RETURN(w.data, ReadDataset(path));
  const double rate = w.data.header.sample_rate_hz();
  PMON_ASSIGN_OR_RETURN(auto stage, MakeFeatureStage(cfg.features_json, rate));
  const int pretrigger = static_cast<int>(std::lround(cfg.pretrigger * rate / train_rate));
  for (int i = 0; i < w.data.header.event_names_size(); ++i) {
    if (task.EventIndex(w.data.header.event_names(i)) < 0)
      return absl::FailedPreconditionError(path.string() + ": event '" +
                                           w.data.header.event_names(i) + "' is not in task " +
                                           task.name());
  }
  // BuildWindows maps labels through the task; check the stream around every onset is long enough.
  PMON_ASSIGN_OR_RETURN(w.set, BuildWindows(w.data, task, *stage, pretrigger));
  for (const auto& lw : w.set.windows) {
    w.event.push_back(lw.event);
    w.state.push_back(task.event_from(lw.event));
  }
  return w;
}

struct Answers {
  std::vector<MonitorAnswer> a;  // per window
};

// Runs a trained monitor on the given windows (indices into w), timed in thread CPU time
// (fusion_calibration.h says why).
Answers RunMonitor(GuardedMonitor& mon, const TaskModel& task, const Windows& w,
                   const std::vector<int>& idx) {
  std::vector<LabelledWindow> windows;
  for (int i : idx) windows.push_back(w.set.windows[i]);
  return Answers{RecognizeEach(mon, task, windows)};
}

MethodStats NewStats(const std::string& name, int events) {
  MethodStats s;
  s.name = name;
  s.per_event_n.assign(events, 0);
  s.per_event_correct.assign(events, 0);
  s.confusion.assign(events, std::vector<int>(events + 1, 0));
  return s;
}

void Count(MethodStats& s, int truth, int predicted, double compute_us, int runs) {
  ++s.n;
  ++s.per_event_n[truth];
  if (predicted == truth) {
    ++s.correct;
    ++s.per_event_correct[truth];
  }
  const int col = predicted >= 0 ? predicted : static_cast<int>(s.confusion[truth].size()) - 1;
  ++s.confusion[truth][col];
  s.compute_us_sum += compute_us;
  s.mean_runs += (runs - s.mean_runs) / s.n;
}

TestResult Score(const std::string& file, const TaskModel& task, const Windows& w,
                 const std::vector<std::string>& names, const std::vector<Answers>& answers,
                 FusionModel& fusion, const std::vector<double>& sweep,
                 const BaselinePredictions& baselines, const novelty::NoveltyGate* gate) {
  TestResult t;
  t.file = file;
  const int n = static_cast<int>(w.event.size());
  const int events = task.num_events();
  for (std::size_t b = 0; b < baselines.names.size(); ++b) {
    MethodStats s = NewStats(baselines.names[b], events);
    for (int i = 0; i < n; ++i) Count(s, w.event[i], baselines.predicted[b][i], 0, 0);
    t.baselines.push_back(std::move(s));
  }
  for (std::size_t m = 0; m < names.size(); ++m) {
    MethodStats s = NewStats(names[m], events);
    for (int i = 0; i < n; ++i) {
      const auto adm = task.Admissible(w.state[i]);
      const auto& a = answers[m].a[i];
      Count(s, w.event[i], a.ok() ? adm[a.best] : -1, a.compute_us(), 1);
    }
    t.monitors.push_back(std::move(s));
  }
  // With `gated`, a monitor the novelty gate leaves out of a window reads as "no answer" (its
  // compute still counted: the gate needed its answer).
  std::vector<const MonitorAnswer*> window(names.size());
  std::vector<MonitorAnswer> none(names.size());
  auto run_policy = [&](const Policy& p, bool gated = false) {
    MethodStats s = NewStats(p.Name(fusion.monitors()) + (gated ? "+gate" : ""), events);
    for (int i = 0; i < n; ++i) {
      const auto adm = task.Admissible(w.state[i]);
      for (std::size_t m = 0; m < names.size(); ++m) window[m] = &answers[m].a[i];
      const Decision d = fusion.Decide(p, w.state[i], [&](int m) -> const MonitorAnswer& {
        if (!gated || !gate->LeavesOut(m, window, adm)) return *window[m];
        none[m].compute_ns = window[m]->compute_ns;
        return none[m];
      });
      Count(s, w.event[i], d.best >= 0 ? adm[d.best] : -1, d.compute_us, std::popcount(d.ran));
    }
    return s;
  };
  for (const Policy& p : fusion.Policies()) {
    if (p.kind == PolicyKind::kSingle) continue;
    t.fusion.push_back(run_policy(p));
  }
  if (gate != nullptr) {
    for (const Policy& p : fusion.Policies()) {
      if (p.kind == PolicyKind::kSingle) continue;
      t.fusion.push_back(run_policy(p, true));
    }
  }
  const double lambda = fusion.options().lambda_us;
  for (double l : sweep) {
    if (!fusion.SolvePolicy(l).ok()) continue;
    const MethodStats s = run_policy({PolicyKind::kController});
    t.sweep.push_back({l, s.accuracy(), s.mean_compute_us(), s.mean_runs});
  }
  (void)fusion.SolvePolicy(lambda);
  return t;
}

}  // namespace

absl::StatusOr<SimEvalConfig> ParseSimEvalConfig(std::string_view text) {
  static const OptionTable rules = {
      PMON_OPTION_GE(pretrigger, 0),
      PMON_OPTION_GT(calibration_fraction, 0),
      PMON_OPTION_LT(calibration_fraction, 1),
      PMON_OPTION_GT(lambda_sweep, 0),
  };
  SimEvalConfig c;
  v1::SimEvalConfig m;
  PMON_RETURN_IF_ERROR(ParseJsonMessage(text, "", &m));
  if (!m.has_pretrigger()) m.set_pretrigger(c.pretrigger);
  if (!m.has_calibration_fraction()) m.set_calibration_fraction(c.calibration_fraction);
  PMON_RETURN_IF_ERROR(CheckOptions(m, "", rules));
  if (m.has_features()) c.features_json = MessageToJson(m.features());
  c.pretrigger = m.pretrigger();
  c.calibration_fraction = m.calibration_fraction();
  if (m.has_seed()) c.seed = m.seed();
  for (const auto& [name, config] : m.monitors()) c.monitor_config[name] = MessageToJson(config);
  v1::FusionOptions fusion = m.fusion();
  fusion.clear_order();  // names, resolved against the monitors once they are known
  fusion.clear_cost_us();
  PMON_ASSIGN_OR_RETURN(c.fusion, FusionOptionsFromMessage(fusion, {}));
  for (const auto& [name, us] : m.fusion().cost_us()) {
    if (!(std::isfinite(us) && us > 0))
      return InvalidOption("", "fusion.cost_us[\"" + name + "\"]", std::to_string(us),
                           "finite and > 0 µs");
    c.fusion_cost_us[name] = us;
  }
  c.fusion_order.assign(m.fusion().order().begin(), m.fusion().order().end());
  c.augment_noise.assign(m.augment_noise().begin(), m.augment_noise().end());
  c.choose_lambda = m.choose_lambda();
  if (m.has_lambda_tolerance()) c.lambda_tolerance = m.lambda_tolerance();
  if (m.lambda_sweep_size() > 0)
    c.lambda_sweep.assign(m.lambda_sweep().begin(), m.lambda_sweep().end());
  return c;
}

absl::StatusOr<SimEvalConfig> LoadSimEvalConfig(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError("sim eval config: cannot open " + path.string());
  std::stringstream ss;
  ss << in.rdbuf();
  auto c = ParseSimEvalConfig(ss.str());
  if (!c.ok())
    return absl::Status(c.status().code(),
                        path.string() + ": " + std::string(c.status().message()));
  c->source = path.string();
  return c;
}

absl::StatusOr<SimEvalResult> SimEvaluate(const SimEvalOptions& o) {
  SimEvalResult r;
  if (!o.config.empty()) {
    PMON_ASSIGN_OR_RETURN(r.config, LoadSimEvalConfig(o.config));
  }
  const SimEvalConfig& cfg = r.config;
  if (o.train.empty()) return InvalidField("train", "\"\"", "a dataset file");
  if (o.test.empty()) return InvalidField("test", "\"\"", "a dataset file");
  if (o.curve && o.curve_max < 1) return InvalidField("curve_max", o.curve_max, ">= 1");
  PMON_ASSIGN_OR_RETURN(TaskModel task, TaskModel::FromTextFile(o.task));
  for (int e = 0; e < task.num_events(); ++e) r.events.push_back(task.event(e).name());

  PMON_ASSIGN_OR_RETURN(Dataset head, ReadDataset(o.train));
  const double rate = head.header.sample_rate_hz();
  PMON_ASSIGN_OR_RETURN(auto stage, MakeFeatureStage(cfg.features_json, rate));
  Say(o, "reading " + o.train.string());
  PMON_ASSIGN_OR_RETURN(Windows train, LoadWindows(o.train, task, cfg, rate));
  Say(o, "reading " + o.test.string());
  PMON_ASSIGN_OR_RETURN(Windows test, LoadWindows(o.test, task, cfg, rate));
  Windows calib_file, robust;
  if (!o.calibration.empty()) {
    Say(o, "reading " + o.calibration.string());
    PMON_ASSIGN_OR_RETURN(calib_file, LoadWindows(o.calibration, task, cfg, rate));
  }
  if (!o.robust_test.empty()) {
    Say(o, "reading " + o.robust_test.string());
    PMON_ASSIGN_OR_RETURN(robust, LoadWindows(o.robust_test, task, cfg, rate));
  }

  // Training and calibration indices.
  std::vector<int> train_idx, calib_idx;
  const Windows* calib = &calib_file;
  if (o.calibration.empty()) {
    calib = &train;
    std::mt19937_64 rng(cfg.seed);
    for (int e = 0; e < task.num_events(); ++e) {
      std::vector<int> of;
      for (int i = 0; i < static_cast<int>(train.event.size()); ++i)
        if (train.event[i] == e) of.push_back(i);
      std::vector<int> shuffled = of;
      std::shuffle(shuffled.begin(), shuffled.end(), rng);
      const int held =
          of.size() >= 2 ? std::max<int>(1, std::lround(cfg.calibration_fraction * of.size())) : 0;
      std::vector<char> is_held(train.event.size(), 0);
      for (int k = 0; k < held; ++k) is_held[shuffled[k]] = 1;
      for (int i : of) (is_held[i] ? calib_idx : train_idx).push_back(i);
    }
    std::sort(train_idx.begin(), train_idx.end());
    std::sort(calib_idx.begin(), calib_idx.end());
    r.calibration_source = "held-out " + std::to_string(cfg.calibration_fraction) + " of " +
                           o.train.string() + " per event (seed " + std::to_string(cfg.seed) + ")";
  } else {
    train_idx.resize(train.event.size());
    std::iota(train_idx.begin(), train_idx.end(), 0);
    calib_idx.resize(calib_file.event.size());
    std::iota(calib_idx.begin(), calib_idx.end(), 0);
    r.calibration_source = o.calibration.string();
  }
  r.train_windows = static_cast<int>(train_idx.size());
  r.calibration_windows = static_cast<int>(calib_idx.size());
  std::vector<int> test_idx(test.event.size()), robust_idx(robust.event.size());
  std::iota(test_idx.begin(), test_idx.end(), 0);
  std::iota(robust_idx.begin(), robust_idx.end(), 0);

  std::vector<Windows> faults(o.faults.size());
  for (std::size_t f = 0; f < o.faults.size(); ++f) {
    Say(o, "reading " + o.faults[f].second.string() + " (fault " + o.faults[f].first + ")");
    PMON_ASSIGN_OR_RETURN(faults[f], LoadWindows(o.faults[f].second, task, cfg, rate));
  }
  PluginLoader loader(PluginDirs(o));
  std::vector<Answers> calib_ans, test_ans, robust_ans;
  std::vector<std::vector<Answers>> fault_ans(o.faults.size());
  for (const std::string& name : o.monitors) {
    auto loaded = loader.LoadByName(name);
    if (!loaded.ok()) {
      std::string dirs;
      for (const auto& d : loader.directories()) dirs += " " + d.string();
      r.skipped.push_back(name + ": not available (" + std::string(loaded.status().message()) +
                          "; plugin directories:" + dirs + ")");
      Say(o, "skipping monitor " + r.skipped.back());
      continue;
    }
    GuardedMonitor mon(loaded->plugin);
    const auto cit = cfg.monitor_config.find(name);
    const std::string conf = cit == cfg.monitor_config.end() ? "{}" : cit->second;
    if (auto s = mon.Configure(conf, task); !s.ok())
      return absl::Status(s.code(), "monitor " + name + ": configure: " + std::string(s.message()));
    auto train_on = [&](const std::vector<int>& idx) -> absl::Status {
      std::vector<LabelledWindow> ex;
      for (int i : idx) ex.push_back(train.set.windows[i]);
      PMON_ASSIGN_OR_RETURN(AugmentedWindows aug,
                            AugmentWithNoise(ex, *stage, cfg.augment_noise, cfg.seed));
      ex.insert(ex.end(), aug.windows.begin(), aug.windows.end());
      PMON_RETURN_IF_ERROR(mon.Configure(conf, task));
      auto rep = mon.Train(TrainingSet{ex});
      return rep.status();
    };
    const auto t0 = std::chrono::steady_clock::now();
    if (mon.info().needs_training) {
      Say(o, "training " + name + " on " + std::to_string(train_idx.size()) + " windows");
      if (auto s = train_on(train_idx); !s.ok())
        return absl::Status(s.code(), "monitor " + name + ": train: " + std::string(s.message()));
    }
    r.train_seconds[name] =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (mon.info().needs_training) {
      Say(o, "trained " + name + " in " + std::to_string(r.train_seconds[name]) + " s");
    }
    Say(o, name + ": recognising " + std::to_string(calib_idx.size()) + " calibration and " +
               std::to_string(test_idx.size() + robust_idx.size()) + " test windows");
    calib_ans.push_back(RunMonitor(mon, task, *calib, calib_idx));
    test_ans.push_back(RunMonitor(mon, task, test, test_idx));
    if (!o.robust_test.empty()) robust_ans.push_back(RunMonitor(mon, task, robust, robust_idx));
    for (std::size_t f = 0; f < faults.size(); ++f) {
      std::vector<int> idx(faults[f].event.size());
      std::iota(idx.begin(), idx.end(), 0);
      fault_ans[f].push_back(RunMonitor(mon, task, faults[f], idx));
    }
    r.monitors.push_back(name);

    if (o.curve && mon.info().needs_training) {
      std::vector<CurvePoint>& curve = r.curve[name];
      for (int per = 1; per <= o.curve_max; ++per) {
        std::vector<int> sub;
        std::vector<int> taken(task.num_events(), 0);
        for (int i : train_idx)
          if (taken[train.event[i]]++ < per) sub.push_back(i);
        CurvePoint p;
        p.per_event = per;
        if (auto s = train_on(sub); !s.ok()) {
          p.accuracy = kNaN;
          p.error = std::string(s.message());
          Say(o, name + " curve n=" + std::to_string(per) + ": training failed: " + p.error);
        } else {
          const Answers a = RunMonitor(mon, task, test, test_idx);
          MethodStats st = NewStats(name, task.num_events());
          for (std::size_t i = 0; i < test_idx.size(); ++i) {
            const auto adm = task.Admissible(test.state[i]);
            Count(st, test.event[i], a.a[i].ok() ? adm[a.a[i].best] : -1, 0, 1);
          }
          p.accuracy = st.accuracy();
          for (int e = 0; e < task.num_events(); ++e)
            p.per_event_accuracy.push_back(
                st.per_event_n[e] ? static_cast<double>(st.per_event_correct[e]) / st.per_event_n[e]
                                  : kNaN);
          Say(o, name + " curve n=" + std::to_string(per) + ": accuracy " +
                     std::to_string(p.accuracy));
        }
        curve.push_back(std::move(p));
      }
    }
  }
  if (r.monitors.empty()) return absl::FailedPreconditionError("no monitor could be loaded");

  // Fusion calibration.
  FusionOptions fo = cfg.fusion;
  fo.order.clear();
  for (const auto& n : cfg.fusion_order) {
    const auto it = std::find(r.monitors.begin(), r.monitors.end(), n);
    if (it != r.monitors.end()) fo.order.push_back(static_cast<int>(it - r.monitors.begin()));
  }
  if (!fo.order.empty() && fo.order.size() != r.monitors.size()) fo.order.clear();
  fo.cost_us.clear();
  if (!cfg.fusion_cost_us.empty()) {
    std::string measured;
    for (const std::string& n : r.monitors) {
      const auto it = cfg.fusion_cost_us.find(n);
      fo.cost_us.push_back(it == cfg.fusion_cost_us.end() ? 0.0 : it->second);
      if (it == cfg.fusion_cost_us.end()) measured += " " + n;
    }
    Say(o, "fusion: compute costs pinned by the config" +
               (measured.empty() ? std::string() : "; measured for" + measured));
  }
  std::vector<LabelledWindow> calib_windows;
  for (int i : calib_idx) calib_windows.push_back(calib->set.windows[i]);
  std::vector<std::vector<MonitorAnswer>> calib_answers;
  for (auto& a : calib_ans) calib_answers.push_back(std::move(a.a));
  Say(o, "calibrating the fusion on " + std::to_string(calib_windows.size()) + " windows");
  PMON_ASSIGN_OR_RETURN(FusionCalibration calibration,
                        CalibrateFusion(task, r.monitors, calib_answers, calib_windows, fo));
  FusionModel& fusion = calibration.model;  // Score re-solves it for each λ of the sweep
  if (cfg.choose_lambda) {
    PMON_ASSIGN_OR_RETURN(r.lambda_choice,
                          ChooseLambda(task, r.monitors, calib_answers, calib_windows, fo,
                                       cfg.lambda_sweep, cfg.lambda_tolerance, cfg.seed));
    r.has_lambda_choice = true;
    PMON_RETURN_IF_ERROR(fusion.SolvePolicy(r.lambda_choice.lambda_us));
    Say(o, "controller lambda chosen on the calibration windows: " +
               std::to_string(r.lambda_choice.lambda_us) + " us per error");
  }
  r.fusion_json = fusion.ToJson();
  std::vector<LabelledWindow> train_windows;
  for (int i : train_idx) train_windows.push_back(train.set.windows[i]);
  auto baselines = [&](const Windows& w) {
    return PredictBaselines(task, train_windows, w.set.windows, stage->samples_needed());
  };
  // The novelty gate (novelty_gate.h): each monitor's own novelty model on the calibration
  // windows; the "+gate" policies leave a monitor out of a window it finds novel.
  std::vector<int> calib_state, calib_event;
  for (int i : calib_idx) {
    calib_state.push_back(calib->state[i]);
    calib_event.push_back(calib->event[i]);
  }
  auto gate = novelty::NoveltyGate::Fit(task, r.monitors, calib_answers, calib_state, calib_event,
                                        {.false_alarm_rate = novelty::kDefaultFalseAlarmRate});
  if (gate.ok()) {
    r.gate = gate->Describe();
    Say(o, "novelty " + r.gate);
  } else {
    r.gate = "gate: " + std::string(gate.status().message());
  }
  const novelty::NoveltyGate* g = gate.ok() ? &*gate : nullptr;
  r.test = Score(o.test.string(), task, test, r.monitors, test_ans, fusion, cfg.lambda_sweep,
                 baselines(test), g);
  if (!o.robust_test.empty()) {
    r.has_robust = true;
    r.robust = Score(o.robust_test.string(), task, robust, r.monitors, robust_ans, fusion,
                     cfg.lambda_sweep, baselines(robust), g);
  }

  // The monitor on its own: novelty, then whole trials with no state updates.
  auto answer_set = [&](const Windows& w, const std::vector<int>& idx,
                        const std::vector<std::vector<MonitorAnswer>>& per_monitor) {
    internal::AnswerSet a;
    a.answers = per_monitor;
    for (int i : idx) {
      a.state.push_back(w.state[i]);
      a.event.push_back(w.event[i]);
    }
    return a;
  };
  auto of = [](const std::vector<Answers>& v) {
    std::vector<std::vector<MonitorAnswer>> out;
    for (const Answers& a : v) out.push_back(a.a);
    return out;
  };
  std::map<std::string, internal::AnswerSet> fault_sets;
  for (std::size_t f = 0; f < faults.size(); ++f) {
    std::vector<int> idx(faults[f].event.size());
    std::iota(idx.begin(), idx.end(), 0);
    fault_sets[o.faults[f].first] = answer_set(faults[f], idx, of(fault_ans[f]));
  }
  Say(o, "novelty: calibrating on the calibration answers, leaving each event out in turn");
  std::shared_ptr<const novelty::MonitorNovelty> novelty;
  r.novelty = internal::EvaluateNovelty(task, r.monitors, answer_set(*calib, calib_idx, calib_answers),
                                        answer_set(test, test_idx, of(test_ans)), fault_sets,
                                        &novelty);
  if (o.standalone_trials > 0) {
    const std::uint64_t seed =
        o.standalone_seed != 0 ? o.standalone_seed
        : test.data.examples.empty() ? 1
                                     : test.data.examples.front().scenario().seed();
    Say(o, "standalone: " + std::to_string(o.standalone_trials) +
               " whole trials (seed " + std::to_string(seed) + "), no state updates");
    const Dataset& cd = o.calibration.empty() ? train.data : calib_file.data;
    const std::uint64_t calibration_seed =
        cd.examples.empty() ? seed + 1 : cd.examples.front().scenario().seed();
    Say(o, "standalone: training the monitors on trigger-placed windows (as pmon-monitor does)");
    const std::uint64_t train_seed =
        train.data.examples.empty() ? seed + 2 : train.data.examples.front().scenario().seed();
    auto online = internal::TrainOnline(
        task, cfg, rate, train.data, cd, r.monitors, loader, fo,
        r.has_lambda_choice ? r.lambda_choice.lambda_us : 0.0,
        {.trials = o.standalone_chain_training,
         .train_seed = train_seed,
         .calibration_seed = calibration_seed});
    if (!online.ok()) {
      r.standalone.note = "on-line training: " + std::string(online.status().message());
    } else {
      r.standalone = internal::RunStandalone(task, cfg, rate, seed, calibration_seed,
                                             o.standalone_trials, *online, o.progress);
      r.standalone.chain_trials = o.standalone_chain_training;
      r.standalone.chain_train_examples = online->chain_train_examples;
      r.standalone.chain_calibration_examples = online->chain_calibration_examples;
    }
  }
  return r;
}

}  // namespace pmon::eval
