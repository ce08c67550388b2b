// pmon eval — cross-validated evaluation of a monitor plugin (eval/, docs/uci.md).
//   pmon eval --uci PATH/lpN.data [--uci …] [--folds 5] [--repeats 10] [--config FILE] [--json]
// and pmon dataset import-uci PATH/lpN.data --out FILE.pmds.
//
// `pmon eval` has modes, one per data source; each mode is a function Run<Mode>(options) chosen
// in RunEval below. Only the UCI mode exists so far (--uci); a mode for simulated data
// (--train/--test) is to be added the same way: its options, a Run function, one branch.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <tuple>
#include <vector>

#include "absl/strings/str_cat.h"
#include "commands.h"
#include "eval_json.h"
#include "pmon/eval/evaluator.h"
#include "pmon/eval/sim_eval.h"
#include "pmon/eval/uci.h"
#include "pmon/framework/dataset.h"
#include "pmon/framework/plugin_loader.h"
#include "pmon/paths/paths.h"

namespace pmon::cli {

nlohmann::json ConfusionJson(const eval::ConfusionMatrix& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (int t = 0; t < m.classes; ++t) {
    nlohmann::json row = nlohmann::json::array();
    for (int p = 0; p < m.classes; ++p) row.push_back(m.at(t, p));
    rows.push_back(row);
  }
  return rows;
}

// The recorded-data mode (--data), tools/pmon/eval_data_commands.cc.
void AddEvalDataOptions(CLI::App* ev);
bool EvalDataGiven();
int RunEvalData(const std::string& config, std::vector<std::filesystem::path> plugin_dirs,
                bool json, int folds, const std::string& task,
                const std::vector<std::string>& monitors);

namespace {

struct EvalOptions {
  std::vector<std::string> uci;  // UCI mode: lpN.data files, evaluated one at a time
  std::string config;
  int folds = 0;                 // 0: from the configuration
  int repeats = 0;               // 0: from the configuration
  int permutation_repeats = -2;  // -2: from the configuration
  std::vector<std::string> plugin_dirs;
  bool json = false;
};

nlohmann::json MethodJson(const eval::MethodResult& m) {
  nlohmann::json j = nlohmann::ordered_json::object();
  j["accuracy_mean"] = m.Accuracy().mean;
  j["accuracy_sd"] = m.Accuracy().sd;
  j["macro_f1_mean"] = m.MacroF1().mean;
  j["macro_f1_sd"] = m.MacroF1().sd;
  j["accuracy_per_repeat"] = m.accuracy;
  j["confusion"] = ConfusionJson(m.confusion);
  return j;
}

nlohmann::ordered_json ResultJson(const eval::UciImport& imp, const eval::EvalConfig& cfg,
                                  const eval::EvalResult& r) {
  nlohmann::ordered_json j;
  j["file"] = imp.file;
  j["n"] = r.n;
  j["accuracy_mean"] = r.monitor.Accuracy().mean;
  j["accuracy_sd"] = r.monitor.Accuracy().sd;
  j["macro_f1_mean"] = r.monitor.MacroF1().mean;
  j["macro_f1_sd"] = r.monitor.MacroF1().sd;
  // Every baseline under the same folds (mean accuracy over the repeats), beside accuracy_mean.
  j["baselines"] = {{"majority", r.majority_cv.Accuracy().mean},
                    {"nearest_centroid", r.nearest_centroid.Accuracy().mean},
                    {"naive_bayes", r.naive_bayes.Accuracy().mean},
                    {"knn", r.knn.Accuracy().mean}};
  j["majority_baseline"] = r.majority_baseline;
  j["permuted_accuracy"] = r.permuted.Accuracy().mean;
  j["permuted_accuracy_sd"] = r.permuted.Accuracy().sd;
  j["chance"] = r.chance;
  j["baseline_accuracy"] = r.naive_bayes.Accuracy().mean;
  j["baseline_accuracy_sd"] = r.naive_bayes.Accuracy().sd;
  j["baseline_macro_f1_mean"] = r.naive_bayes.MacroF1().mean;
  j["baseline"] = "gaussian_naive_bayes_raw90";
  j["majority_cv_accuracy"] = r.majority_cv.Accuracy().mean;
  j["n_raw"] = imp.n_raw;
  j["dropped"] = imp.dropped;
  j["checksum"] = imp.checksum;
  j["classes"] = r.classes;
  j["class_counts"] = r.class_counts;
  j["plugin"] = r.plugin;
  j["plugin_version"] = r.plugin_version;
  j["candidates"] = nlohmann::ordered_json::array();
  for (const auto& c : cfg.candidates) {
    nlohmann::ordered_json cj;
    cj["features"] = nlohmann::ordered_json::parse(c.features_json);
    cj["normalise"] = eval::NormalisationName(c.normalisation);
    cj["config"] = nlohmann::ordered_json::parse(c.plugin_config);
    j["candidates"].push_back(cj);
  }
  j["selected"] = r.selected;
  j["disqualified"] = r.disqualified;
  j["folds"] = cfg.folds;
  j["repeats"] = cfg.repeats;
  j["seed"] = cfg.seed;
  j["config"] = cfg.source;
  j["monitor"] = MethodJson(r.monitor);
  j["naive_bayes"] = MethodJson(r.naive_bayes);
  j["nearest_centroid"] = MethodJson(r.nearest_centroid);
  j["knn"] = MethodJson(r.knn);
  j["permuted"] = MethodJson(r.permuted);
  j["permuted_naive_bayes"] = MethodJson(r.permuted_nb);
  j["failed_recognitions"] = r.failed_recognitions;
  if (!r.first_failure.empty()) j["first_failure"] = r.first_failure;
  j["train_seconds"] = r.train_seconds;
  j["seconds"] = r.seconds;
  j["attribution"] = eval::kUciAttribution;
  return j;
}

void PrintMatrix(const eval::EvalResult& r, const eval::ConfusionMatrix& m) {
  std::size_t w = 10;
  for (const auto& c : r.classes) w = std::max(w, c.size());
  std::printf("  %-*s", static_cast<int>(w), "true \\ predicted");
  for (std::size_t c = 0; c < r.classes.size(); ++c) std::printf(" %6zu", c);
  std::printf("\n");
  for (int t = 0; t < m.classes; ++t) {
    std::printf("  %zu %-*s", static_cast<std::size_t>(t), static_cast<int>(w - 2),
                r.classes[t].c_str());
    for (int p = 0; p < m.classes; ++p) std::printf(" %6lld", static_cast<long long>(m.at(t, p)));
    std::printf("\n");
  }
}

void PrintTable(const eval::UciImport& imp, const eval::EvalConfig& cfg,
                const eval::EvalResult& r) {
  std::printf("%s: n = %d after de-duplication (%d in the file; dropped #", imp.file.c_str(), r.n,
              imp.n_raw);
  for (std::size_t i = 0; i < imp.dropped.size(); ++i)
    std::printf("%s%d", i ? ", #" : "", imp.dropped[i]);
  if (imp.dropped.empty()) std::printf("none");
  std::printf("); checksum %s\n", imp.checksum.c_str());
  std::printf("classes:");
  for (std::size_t c = 0; c < r.classes.size(); ++c) {
    std::printf(" %s %d%s", r.classes[c].c_str(), r.class_counts[c],
                c + 1 < r.classes.size() ? "," : "");
  }
  std::printf("\nprotocol: stratified %d-fold CV x %d repeats, seed %llu; config %s\n", cfg.folds,
              cfg.repeats, static_cast<unsigned long long>(cfg.seed), cfg.source.c_str());
  if (cfg.candidates.size() == 1) {
    std::printf("setting: %s (normalisation statistics from the training folds)\n",
                cfg.candidates[0].Describe().c_str());
  } else {
    std::printf(
        "%zu candidate settings, one chosen per outer training fold by an inner %d-fold CV\n",
        cfg.candidates.size(), cfg.inner_folds);
  }
  std::printf("\n%-34s %18s %18s\n", "method", "accuracy", "macro-F1");
  auto row = [](const std::string& name, const eval::MethodResult& m) {
    std::printf("%-34s %8.3f ± %-7.3f %8.3f ± %-7.3f\n", name.c_str(), m.Accuracy().mean,
                m.Accuracy().sd, m.MacroF1().mean, m.MacroF1().sd);
  };
  row("plugin '" + r.plugin + "' " + r.plugin_version, r.monitor);
  row("naive Bayes, 90 raw values", r.naive_bayes);
  row("majority class (training folds)", r.majority_cv);
  row("nearest centroid, mean wrench", r.nearest_centroid);
  row("k-NN (LOO k), monitor's features", r.knn);
  if (!r.permuted.accuracy.empty()) {
    row("plugin, permuted labels", r.permuted);
    row("naive Bayes, permuted labels", r.permuted_nb);
  }
  std::printf("majority-class share of the file %.3f; chance (sum p^2) %.3f\n", r.majority_baseline,
              r.chance);
  if (r.selected.size() > 1) {
    std::printf("settings chosen by the inner CV (outer folds out of %d):\n",
                (cfg.repeats + static_cast<int>(r.permuted.accuracy.size())) * cfg.folds);
    for (std::size_t c = 0; c < r.selected.size(); ++c) {
      if (r.selected[c] > 0) {
        std::printf("  %4d x %s\n", r.selected[c], cfg.candidates[c].Describe().c_str());
      }
    }
  }
  if (r.disqualified > 0) {
    std::printf("inner-CV fits that failed to train (setting left out of that choice): %lld\n",
                static_cast<long long>(r.disqualified));
  }
  if (r.failed_recognitions > 0) {
    std::printf("failed recognitions (counted wrong): %lld, first: %s\n",
                static_cast<long long>(r.failed_recognitions), r.first_failure.c_str());
  }
  std::printf("\nconfusion of plugin '%s', summed over %d repeats:\n", r.plugin.c_str(),
              cfg.repeats);
  PrintMatrix(r, r.monitor.confusion);
  std::printf("confusion of naive Bayes, summed over %d repeats:\n", cfg.repeats);
  PrintMatrix(r, r.naive_bayes.confusion);
  std::printf("%.1f s (plugin training %.1f s)\ndata: %s\n\n", r.seconds, r.train_seconds,
              eval::kUciAttribution);
}

int RunUci(const EvalOptions& o) {
  eval::EvalConfig cfg;
  cfg.source = "built-in defaults";
  if (!o.config.empty()) {
    auto c = eval::LoadEvalConfig(o.config);
    if (!c.ok()) {
      std::cerr << "pmon eval: " << c.status().message() << "\n";
      return 2;
    }
    cfg = *c;
  }
  if (o.folds > 0) cfg.folds = o.folds;
  if (o.repeats > 0) cfg.repeats = o.repeats;
  if (o.permutation_repeats >= -1) cfg.permutation_repeats = o.permutation_repeats;
  std::string files;
  for (const auto& path : o.uci) files += (files.empty() ? "" : ",") + path;
  LogStart({{"mode", "uci"},
            {"config", cfg.source},
            {"uci", files},
            {"plugin", cfg.plugin},
            {"folds", cfg.folds},
            {"repeats", cfg.repeats}});

  PluginLoader loader(PluginDirs(o.plugin_dirs));
  auto loaded = loader.LoadByName(cfg.plugin);
  if (!loaded.ok()) {
    std::string dirs;
    for (const auto& d : loader.directories()) dirs += " " + d.string();
    return Fail("pmon eval",
                absl::Status(loaded.status().code(),
                             absl::StrCat("plugin '", cfg.plugin, "': ", loaded.status().message(),
                                          " (plugin directories:", dirs,
                                          "; set --plugin-dir or PMON_PLUGIN_DIR)")),
                kExitUsage);
  }
  GuardedMonitor monitor(loaded->plugin);
  int rc = 0;
  int evaluated = 0;
  for (const auto& path : o.uci) {
    auto imp = eval::ImportUci(path);
    if (!imp.ok()) return Fail("pmon eval", imp.status(), kExitUsage);
    if (imp->checksum.rfind("MISMATCH", 0) == 0) {
      std::cerr << "pmon eval: WARNING " << imp->checksum << "\n";
      service::Log(service::LogLevel::kWarn, "checksum_mismatch",
                   {{"file", imp->file}, {"checksum", imp->checksum}});
    }
    auto task = eval::ClassificationTask(imp->dataset.header);
    if (!task.ok()) {
      return Fail("pmon eval",
                  absl::Status(task.status().code(),
                               imp->file + ": " + std::string(task.status().message())),
                  kExitUsage);
    }
    Progress lines("pmon eval", Quiet());
    const eval::Progress progress = [&](std::string_view line) {
      lines.Note(absl::StrCat(imp->file, ": ", std::string(line)));
    };
    auto r = eval::Evaluate(imp->dataset, *task, monitor, cfg, progress);
    if (!r.ok()) {
      Fail("pmon eval",
           absl::Status(r.status().code(), imp->file + ": " + std::string(r.status().message())),
           kExitFailed);
      rc = kExitFailed;
      continue;
    }
    ++evaluated;
    service::Log(service::LogLevel::kInfo, "file_evaluated",
                 {{"file", imp->file},
                  {"n", r->n},
                  {"accuracy_mean", r->monitor.Accuracy().mean},
                  {"accuracy_sd", r->monitor.Accuracy().sd},
                  {"majority_baseline", r->majority_baseline},
                  {"seconds", r->seconds},
                  {"train_seconds", r->train_seconds}});
    if (o.json) {
      std::cout << ResultJson(*imp, cfg, *r).dump() << std::endl;
    } else {
      PrintTable(*imp, cfg, *r);
      std::fflush(stdout);
    }
  }
  return LogDone(rc, {{"files", o.uci.size()}, {"evaluated", evaluated}});
}

int RunEval(const EvalOptions& o) {
  if (!o.uci.empty()) return RunUci(o);
  std::cerr << "pmon eval: give a data source (--uci PATH/lpN.data)\n";
  return 2;
}

// Sim mode: evaluates, prints the table (or the JSON) to stdout, writes the CSV, the fusion model
// and the pictures. 0 ok, 1 the evaluation or a write failed, 2 bad input.
int RunSim(eval::SimEvalOptions so) {
  std::string monitors;
  for (const auto& m : so.monitors) monitors += (monitors.empty() ? "" : ",") + m;
  LogStart({{"mode", "sim"},
            {"config", so.config.string()},
            {"train", so.train.string()},
            {"calibration", so.calibration.string()},
            {"test", so.test.string()},
            {"robust_test", so.robust_test.string()},
            {"monitors", monitors},
            {"task", so.task.string()}});
  Progress lines("pmon eval", Quiet());
  so.progress = [&lines](std::string_view l) { lines.Note(l); };
  auto r = eval::SimEvaluate(so);
  if (!r.ok()) {
    const absl::StatusCode c = r.status().code();
    return Fail("pmon eval", r.status(),
                c == absl::StatusCode::kInvalidArgument || c == absl::StatusCode::kNotFound ||
                        c == absl::StatusCode::kFailedPrecondition
                    ? kExitUsage
                    : kExitFailed);
  }
  if (so.json) {
    std::cout << eval::SimEvalJson(*r) << std::endl;
  } else {
    std::cout << eval::SimEvalTable(*r) << std::flush;
  }
  for (const auto& [flag, file, text] : {std::tuple{"--csv", so.csv, eval::SimEvalCsv(*r)},
                                         {"--fusion-out", so.fusion_out, r->fusion_json + "\n"}}) {
    if (file.empty()) continue;
    std::ofstream out(file);
    out << text;
    out.close();
    if (!out) {
      return Fail("pmon eval",
                  absl::UnavailableError(absl::StrCat("cannot write ", flag, " ", file.string())),
                  kExitFailed);
    }
    LogFileWritten(flag, file);
  }
  if (!so.report_dir.empty()) {
    if (auto s = eval::WriteSimEvalPictures(*r, so.report_dir); !s.ok()) {
      return Fail("pmon eval", s, kExitFailed);
    }
    LogFileWritten("--report", so.report_dir);
  }
  // Each monitor's and policy's accuracy on the test set, as accuracy_<name>.
  std::vector<std::string> keys;
  std::vector<const eval::MethodStats*> methods;
  for (const auto* group : {&r->test.monitors, &r->test.fusion}) {
    for (const auto& m : *group) {
      keys.push_back("accuracy_" + m.name);
      methods.push_back(&m);
    }
  }
  std::vector<service::LogField> figures = {
      {"test_windows", r->test.monitors.empty() ? 0 : r->test.monitors.front().n},
      {"train_windows", r->train_windows},
      {"calibration_windows", r->calibration_windows}};
  for (std::size_t i = 0; i < methods.size(); ++i) {
    figures.push_back({keys[i], methods[i]->accuracy()});
  }
  return LogDone(kExitOk, std::span<const service::LogField>(figures));
}

int RunImportUci(const std::string& path, const std::string& out, bool json) {
  if (auto st = CheckOutputFile("--out", out); !st.ok())
    return Fail("pmon dataset import-uci", st, 2);
  auto imp = eval::ImportUci(path);
  if (!imp.ok()) {
    std::cerr << "pmon dataset import-uci: " << imp.status().message() << "\n";
    return 2;
  }
  if (auto s = WriteDataset(out, imp->dataset); !s.ok()) {
    std::cerr << "pmon dataset import-uci: " << s.message() << "\n";
    return 1;
  }
  if (json) {
    nlohmann::ordered_json j;
    j["file"] = imp->file;
    j["n_raw"] = imp->n_raw;
    j["n"] = imp->n;
    j["dropped"] = imp->dropped;
    j["checksum"] = imp->checksum;
    j["out"] = out;
    std::cout << j.dump() << "\n";
    return 0;
  }
  std::cout << imp->file << ": " << imp->n_raw << " instances, " << imp->n
            << " after de-duplication; checksum " << imp->checksum << "\n";
  for (const auto& d : imp->duplicates) {
    std::cout << "  identical windows";
    for (std::size_t i = 0; i < d.indices.size(); ++i) {
      std::cout << " #" << d.indices[i] << " (" << d.labels[i] << ")";
    }
    std::cout << (d.conflicting ? ": conflicting labels, all dropped\n" : ": first kept\n");
  }
  std::cout << "wrote " << imp->n << " examples (raw sensor counts, " << eval::kUciSampleRateHz
            << " Hz, onset 0) to " << out << "\n";
  return 0;
}

}  // namespace

void AddEvalCommands(CLI::App& app) {
  CLI::App* ev = app.add_subcommand(
      "eval", "Cross-validated evaluation of a monitor plugin with baselines (docs/uci.md)");
  auto o = std::make_shared<EvalOptions>();
  ev->add_option("--uci", o->uci,
                 "UCI Robot Execution Failures file lpN.data (repeatable; each file is its own "
                 "problem)");
  ev->add_option("--config", o->config,
                 "Evaluation configuration: a JSON file, or a shipped one by name (paper, "
                 "sim_default, sim_spectral, sim_noise_level, uci_hmm, uci_centroid: "
                 "<share/pmon>/eval/configs/NAME.json): feature stage, plugins and their "
                 "configuration, folds, repeats, seed. Default: sim mode "
                 "eval/configs/sim_default.json (the validated setup; --config paper for the "
                 "paper's settings), UCI mode the built-in defaults");
  ev->add_option("--folds", o->folds, "Folds of the stratified CV (overrides the configuration)")
      ->check(CLI::Range(2, 1000));
  ev->add_option("--repeats", o->repeats, "Repeats of the CV (overrides the configuration)")
      ->check(CLI::Range(1, 1000));
  ev->add_option("--permutation-repeats", o->permutation_repeats,
                 "Repeats of the label-permutation run (-1: as --repeats, 0: none)")
      ->check(CLI::Range(-1, 1000));
  ev->add_option("--plugin-dir", o->plugin_dirs,
                 "Plugin directory (repeatable; default PMON_PLUGIN_DIR, else "
                 "<prefix>/lib/pmon/plugins installed or <build>/plugins)");
  ev->add_flag("--json", o->json,
               "One JSON object per file and line (JSONL): {\"file\":\"lp1\",\"n\":…,"
               "\"accuracy_mean\":…,\"accuracy_sd\":…,\"macro_f1_mean\":…,"
               "\"majority_baseline\":…,\"permuted_accuracy\":…,…}");
  // Simulated-data mode (eval/include/pmon/eval/sim_eval.h, docs/eval.md): --train/--test.
  auto so = std::make_shared<eval::SimEvalOptions>();
  so->task = paths::DataFile(paths::kDefaultTask);
  ev->add_option("--train", so->train, "Sim mode: training dataset (.pmds)");
  ev->add_option("--test", so->test, "Sim mode: independent test dataset (.pmds, other seeds)");
  ev->add_option("--calibration", so->calibration,
                 "Sim mode: fusion calibration dataset (default: a held-out share of --train)");
  ev->add_option("--robust-test", so->robust_test,
                 "Sim mode: a second test set (e.g. widened variation), same trained models");
  ev->add_option("--task", so->task, "Sim mode: task file")->capture_default_str();
  ev->add_option("--monitors", so->monitors, "Sim mode: plugins, e.g. hmm,qualitative,energy")
      ->delimiter(',');
  ev->add_flag("--curve", so->curve, "Sim mode: accuracy against training examples per event");
  ev->add_option("--curve-max", so->curve_max, "Sim mode: largest n of --curve")
      ->capture_default_str();
  ev->add_option("--report", so->report_dir, "Sim mode: folder for the SVG pictures");
  ev->add_option("--csv", so->csv, "Sim mode: write the table as CSV");
  ev->add_option("--fusion-out", so->fusion_out, "Sim mode: write the calibrated fusion (JSON)");
  ev->add_option_function<std::vector<std::string>>(
      "--fault",
      [so](const std::vector<std::string>& values) {
        for (const std::string& v : values) {
          const auto eq = v.find('=');
          if (eq == std::string::npos || eq == 0 || eq + 1 == v.size())
            throw CLI::ValidationError("--fault", "'" + v + "': expected KIND=FILE");
          so->faults.emplace_back(v.substr(0, eq), v.substr(eq + 1));
        }
      },
      "Sim mode: KIND=FILE, a fault set (pmon simulate --fault KIND) for novelty.auc_faults");
  so->standalone_trials = 5;
  ev->add_option("--standalone-trials", so->standalone_trials,
                 "Sim mode: whole trials streamed with no state updates (0: none)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  ev->add_option("--standalone-seed", so->standalone_seed,
                 "Sim mode: their scenario seed (0: the test set's first example's)");
  so->standalone_chain_training = 20;
  ev->add_option("--standalone-chain-training", so->standalone_chain_training,
                 "Sim mode: chained trials of the training set's seed (and as many of the "
                 "calibration set's) whose events are added to the standalone monitors' training "
                 "and calibration windows (0: the datasets alone; docs/standalone.md §4.2)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  AddEvalDataOptions(ev);
  OnRun(ev, [o, so, ev]() {
    if (EvalDataGiven()) {
      return RunEvalData(ConfigFile(o->config).string(), PluginDirs(o->plugin_dirs), o->json,
                         o->folds, so->task,
                         ev->count("--monitors") ? so->monitors : std::vector<std::string>{});
    }
    if (so->train.empty() && so->test.empty()) {
      o->config = ConfigFile(o->config).string();
      return RunEval(*o);
    }
    if (!o->uci.empty()) {
      std::cerr << "pmon eval: --uci and --train/--test are different modes\n";
      return 2;
    }
    for (const auto& [flag, file] :
         {std::pair{"--csv", so->csv}, {"--fusion-out", so->fusion_out}}) {
      if (auto st = CheckOutputFile(flag, file); !st.ok()) return Fail("pmon eval", st, 2);
    }
    if (auto st = CheckOutputFolder("--report", so->report_dir); !st.ok()) {
      return Fail("pmon eval", st, 2);
    }
    so->config =
        o->config.empty() ? paths::DataFile(paths::kDefaultSimEvalConfig) : ConfigFile(o->config);
    so->plugin_dirs = PluginDirs(o->plugin_dirs);
    so->json = o->json;
    return RunSim(*so);
  });

  // `pmon dataset import-uci` joins the dataset group (registered before this one).
  CLI::App* ds = nullptr;
  try {
    ds = app.get_subcommand("dataset");
  } catch (const CLI::OptionNotFound&) {
    ds = app.add_subcommand("dataset", "Labelled event datasets (.pmds)");
  }
  CLI::App* imp = ds->add_subcommand(
      "import-uci", "Import a UCI Robot Execution Failures lpN.data file (de-duplicated) as .pmds");
  auto path = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  imp->add_option("FILE", *path, "lpN.data")->required();
  imp->add_option("--out", *out, "Dataset file to write (.pmds)")->required();
  imp->add_flag("--json", *json,
                "Print {\"file\",\"n_raw\",\"n\",\"dropped\",\"checksum\",\"out\"}");
  OnRun(imp, [path, out, json]() { return RunImportUci(*path, *out, *json); });
}

PMON_REGISTER_COMMANDS(AddEvalCommands, 40)

}  // namespace pmon::cli
