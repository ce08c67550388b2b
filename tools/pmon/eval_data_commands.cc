// pmon eval --data D.pmds --task T.textproto: cross-validation by trial on recorded (or any)
// datasets, monitors beside the majority and nearest-centroid baselines, detector-placed windows
// and the end-to-end figure (eval/include/pmon/eval/recorded_eval.h; docs/recorded-logs.md).
// The options join `pmon eval` (eval_commands.cc calls AddEvalDataOptions and RunEvalData).
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "commands.h"
#include "detector_args.h"
#include "eval_json.h"
#include "pmon/eval/recorded_eval.h"
#include "pmon/eval/uci.h"
#include "pmon/framework/dataset.h"
#include "pmon/framework/features.h"
#include "pmon/framework/pipeline.h"

namespace pmon::cli {
namespace {

struct DataArgs {
  std::string data, detector, per_window, calibrate = "auto";
  double tolerance = 0.1, max_early = 0.5, max_late = 0.3, pretrigger = 0.3;
  double budget = 0.5;
  std::uint64_t seed = 20261217;
};

DataArgs& Args() {
  static DataArgs args;
  return args;
}

nlohmann::json Figures(const eval::ClassFigures& c, const std::vector<std::string>& classes) {
  nlohmann::json j;
  j["accuracy"] = c.accuracy;
  for (std::size_t e = 0; e < classes.size(); ++e) {
    j["per_class"][classes[e]] =
        std::isnan(c.per_class[e]) ? nlohmann::json() : nlohmann::json(c.per_class[e]);
  }
  j["confusion"] = ConfusionJson(c.confusion);
  return j;
}

}  // namespace

void AddEvalDataOptions(CLI::App* ev) {
  DataArgs& a = Args();
  ev->add_option("--data", a.data,
                 "Recorded-data mode: a dataset (pmon log import, pmon simulate, import-uci); "
                 "k-fold CV grouped by trial (--folds, default 5) with --task; baselines beside "
                 "every figure (--task classification: one event per class, as for UCI sets)");
  ev->add_option("--detector", a.detector,
                 "Data mode: detector JSON or a file holding it (pmon detector calibrate --out): "
                 "detector-placed windows and the end-to-end figure");
  ev->add_option(
        "--calibrate-detector", a.calibrate,
        "Data mode, without --detector: calibrate a detector inside each outer fold on its "
        "training trials' records (pmon detector calibrate's search): yes, no, or auto "
        "(yes when the data holds whole-trial records: pmon log import, or pmon simulate "
        "--record-hold)")
      ->capture_default_str();
  ev->add_option("--detector-budget-per-min", a.budget,
                 "Data mode, calibrated detector: false-alarm budget per minute of record")
      ->capture_default_str();
  ev->add_option("--per-window", a.per_window,
                 "Data mode: write every window's scores from every monitor (CSV)");
  ev->add_option("--tolerance-s", a.tolerance,
                 "Data mode: a change counts as detected with a trigger within ±this")
      ->capture_default_str();
  ev->add_option("--max-early-s", a.max_early,
                 "Data mode: detector placement, earliest trigger before the onset")
      ->capture_default_str();
  ev->add_option("--max-late-s", a.max_late,
                 "Data mode: detector placement, latest trigger after the onset")
      ->capture_default_str();
  ev->add_option("--pretrigger-s", a.pretrigger,
                 "Data mode: seconds of samples before the onset in every window")
      ->capture_default_str();
  ev->add_option("--fold-seed", a.seed, "Data mode: seed of the trial folds")
      ->capture_default_str();
}

bool EvalDataGiven() { return !Args().data.empty(); }

int RunEvalData(const std::string& config, std::vector<std::filesystem::path> plugin_dirs,
                bool json, int folds, const std::string& task_path,
                const std::vector<std::string>& monitors) {
  const DataArgs& a = Args();
  auto fail = [](const absl::Status& s, int code = kExitUsage) {
    return Fail("pmon eval --data", s, code);
  };
  if (auto st = CheckOutputFile("--per-window", a.per_window); !st.ok()) return fail(st);
  LogStart({{"mode", "data"},
            {"config", config.empty() ? std::string("built-in") : config},
            {"data", a.data},
            {"task", task_path},
            {"folds", folds > 0 ? folds : 5},
            {"detector", a.detector.empty() ? std::string("none") : a.detector},
            {"calibrate_detector", a.calibrate}});
  auto d = ReadDataset(a.data);
  if (!d.ok()) return fail(d.status());
  // "classification": one source state, one event per class of the header (the UCI sets).
  auto task = task_path == "classification" ? eval::ClassificationTask(d->header)
                                            : TaskModel::FromTextFile(task_path);
  if (!task.ok()) return fail(task.status());
  eval::RecordedEvalOptions o;
  o.folds = folds > 0 ? folds : 5;
  o.seed = a.seed;
  o.tolerance_s = a.tolerance;
  o.max_early_s = a.max_early;
  o.max_late_s = a.max_late;
  o.pretrigger_s = a.pretrigger;
  o.per_window_csv = a.per_window;
  o.monitors = monitors;
  o.plugin_dirs = std::move(plugin_dirs);
  if (!config.empty()) {
    auto c = eval::LoadEvalConfig(config);
    if (!c.ok()) return fail(c.status());
    o.config = *std::move(c);
  } else {
    // The paper's spectral stage on every axis the data has.
    nlohmann::json f = {{"type", "spectral"}, {"window", 64}, {"windows", 4}};
    const auto& b = d->examples.empty() ? pmon::v1::SensorBatch() : d->examples.front().samples();
    const google::protobuf::RepeatedField<double>* cols[] = {&b.fx(), &b.fy(), &b.fz(),
                                                             &b.tx(), &b.ty(), &b.tz()};
    for (int ax = 0; ax < kWrenchAxes; ++ax) {
      if (!cols[ax]->empty() && !std::isnan(cols[ax]->Get(0)))
        f["channels"].push_back(AxisName(ax));
    }
    o.config.candidates = {eval::Setting{f.dump(), eval::Normalisation::kNone, "{}"}};
    o.config.source = "built-in";
  }
  if (!a.detector.empty()) {
    auto det = DetectorArg("--detector", a.detector, d->header.sample_rate_hz());
    if (!det.ok()) return fail(det.status());
    o.detector = *det;
  }
  if (a.calibrate != "auto" && a.calibrate != "yes" && a.calibrate != "no") {
    return fail(absl::InvalidArgumentError("--calibrate-detector = '" + a.calibrate +
                                           "'. Violated constraint: yes, no or auto"));
  }
  bool whole_trials = !d->records.empty();
  for (const auto& e : d->examples) whole_trials = whole_trials || e.motion_start_index() > 0;
  if (!o.detector && (a.calibrate == "yes" || (a.calibrate == "auto" && whole_trials))) {
    eval::DetectorSearch search;
    search.tolerance_s = a.tolerance;
    search.false_alarm_budget_per_min = a.budget;
    o.calibrate_detector = search;
  }
  Progress lines("pmon eval", Quiet());
  o.progress = [&lines](std::string_view l) { lines.Note(l); };
  auto r = eval::EvaluateRecorded(*d, *task, o);
  if (!r.ok()) return fail(r.status(), kExitFailed);
  if (!a.per_window.empty()) LogFileWritten("--per-window", a.per_window);
  // Each runnable monitor's accuracy at the onset, as accuracy_<name>, beside the baselines.
  std::vector<std::string> keys;
  for (const auto& m : r->monitors) keys.push_back("accuracy_" + m.name);
  std::vector<service::LogField> figures = {
      {"windows", r->windows},
      {"trials", r->trials},
      {"folds", r->folds},
      {"accuracy_majority", r->majority.accuracy},
      {"accuracy_nearest_centroid", r->nearest_centroid.accuracy}};
  for (std::size_t i = 0; i < r->monitors.size(); ++i) {
    if (r->monitors[i].runnable) figures.push_back({keys[i], r->monitors[i].at_onset.accuracy});
  }
  auto done = [&] { return LogDone(kExitOk, std::span<const service::LogField>(figures)); };

  if (json) {
    nlohmann::json j;
    j["data"] = a.data;
    j["task"] = task_path;
    j["windows"] = r->windows;
    j["trials"] = r->trials;
    j["folds"] = r->folds;
    j["trials_in_train_and_test"] = r->trials_in_train_and_test;
    j["classes"] = r->classes;
    j["class_counts"] = r->class_counts;
    j["settings"] = r->settings;
    j["baselines"]["majority"] = r->majority.accuracy;
    j["baselines"]["nearest_centroid"] = r->nearest_centroid.accuracy;
    j["baselines"]["details"]["majority"] = Figures(r->majority, r->classes);
    j["baselines"]["details"]["nearest_centroid"] = Figures(r->nearest_centroid, r->classes);
    const bool det = o.detector || o.calibrate_detector;
    if (det) {
      j["detector"]["calibrated_per_fold"] = o.calibrate_detector.has_value();
      for (const auto& fd : r->fold_detectors) {
        j["detector"]["folds"].push_back(nlohmann::json::parse(eval::DetectorJson(fd)));
      }
      if (o.calibrate_detector) {
        j["detector"]["calibration_saw_test_trials"] = r->calibration_saw_test_trials;
        j["detector"]["budget_per_min"] = a.budget;
      }
      j["baselines"]["nearest_centroid_at_detector"] = r->nearest_centroid_at_detector.accuracy;
      j["end_to_end"]["changes"] = r->changes;
      j["end_to_end"]["detected"] = r->detected;
      j["end_to_end"]["false_alarms"] = r->false_alarms;
      j["end_to_end"]["tolerance_s"] = a.tolerance;
      j["detector_windows_at_onset"] = r->detector_at_onset;
    }
    for (const auto& m : r->monitors) {
      nlohmann::json mj;
      mj["runnable"] = m.runnable;
      if (!m.runnable) {
        mj["reason"] = m.reason;
        mj["accuracy"] = nullptr;
        j["monitors"][m.name] = mj;
        continue;
      }
      mj = Figures(m.at_onset, r->classes);
      mj["runnable"] = true;
      mj["selected"] = m.selected;
      mj["failed_recognitions"] = m.failed_recognitions;
      if (det) {
        mj["accuracy_at_detector"] = m.at_detector.accuracy;
        mj["end_to_end"] = r->changes ? double(m.end_to_end_recognised) / r->changes : 0.0;
        j["end_to_end"][m.name] = mj["end_to_end"];
      }
      j["monitors"][m.name] = mj;
    }
    j["seconds"] = r->seconds;
    std::cout << j.dump() << "\n";
    return done();
  }
  std::printf(
      "%s: %d windows from %d trials, %d classes; %d-fold CV grouped by trial (trials in "
      "both train and test: %d)\n",
      a.data.c_str(), r->windows, r->trials, static_cast<int>(r->classes.size()), r->folds,
      r->trials_in_train_and_test);
  const bool det = o.detector || o.calibrate_detector;
  std::printf("\n%-22s %9s %11s %11s\n", "method", "at onset", det ? "at detector" : "",
              det ? "end to end" : "");
  for (const auto& m : r->monitors) {
    if (!m.runnable) {
      std::printf("%-22s  cannot run: %s\n", m.name.c_str(), m.reason.c_str());
      continue;
    }
    std::printf("%-22s %8.1f%%", m.name.c_str(), 100 * m.at_onset.accuracy);
    if (det) {
      std::printf(" %10.1f%% %10.1f%%", 100 * m.at_detector.accuracy,
                  r->changes ? 100.0 * m.end_to_end_recognised / r->changes : 0.0);
    }
    std::printf("\n");
  }
  std::printf("%-22s %8.1f%%\n", "baseline: majority", 100 * r->majority.accuracy);
  std::printf("%-22s %8.1f%%", "baseline: centroid", 100 * r->nearest_centroid.accuracy);
  if (det) std::printf(" %10.1f%%", 100 * r->nearest_centroid_at_detector.accuracy);
  std::printf("\n");
  if (det) {
    std::printf(
        "\ndetector%s: %d / %d changes hit within ±%.3f s, %d false alarms; %d windows "
        "had no trigger in range and stayed at the onset\n",
        o.calibrate_detector ? " (calibrated on each fold's training trials)" : "", r->detected,
        r->changes, a.tolerance, r->false_alarms, r->detector_at_onset);
    if (o.calibrate_detector) {
      for (std::size_t f = 0; f < r->fold_detectors.size(); ++f) {
        std::printf("  fold %zu: calibrated on %zu training trials: %s\n", f + 1,
                    r->calibration_trials[f].size(),
                    eval::DetectorJson(r->fold_detectors[f]).c_str());
      }
      std::printf("  test-fold trials seen by a calibration: %d\n", r->calibration_saw_test_trials);
    }
  }
  std::printf("\n%-16s %6s", "class", "n");
  for (const auto& m : r->monitors) {
    if (m.runnable) std::printf(" %10s", m.name.c_str());
  }
  std::printf(" %10s\n", "centroid");
  for (std::size_t e = 0; e < r->classes.size(); ++e) {
    std::printf("%-16s %6d", r->classes[e].c_str(), r->class_counts[e]);
    for (const auto& m : r->monitors) {
      if (m.runnable) std::printf(" %9.1f%%", 100 * m.at_onset.per_class[e]);
    }
    std::printf(" %9.1f%%\n", 100 * r->nearest_centroid.per_class[e]);
  }
  if (!a.per_window.empty()) std::printf("\nper-window scores: %s\n", a.per_window.c_str());
  return done();
}

}  // namespace pmon::cli
