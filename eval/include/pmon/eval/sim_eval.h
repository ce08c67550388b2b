#pragma once
// Evaluation on simulated (or any task-labelled) datasets: `pmon eval --train A --test B`
// (docs/eval.md).
//
// Protocol. Every monitor plugin named in `monitors` is loaded through the real PluginLoader,
// configured with its JSON from the configuration, trained on the training windows, and run on
// the calibration and test windows over the admissible set of each window's true source state.
// Windows come from BuildWindows with the configured feature stage (default: the paper's spectral
// stage; made at each file's own sample rate, so a stage given in seconds follows a test set
// recorded at another rate) and `pretrigger` samples (at the training set's rate) before each
// labelled onset (the qualitative monitor compares
// the wrench before and after the event). Calibration windows are --calibration when given, else
// a held-out share of the training set (per event, chosen with `seed`); those are then not used
// for training. The fusion (framework/fusion.h) is calibrated on the calibration answers, with
// each monitor's mean compute there as its cost, and every policy is run on the test answers.
// Compute per verdict is the thread CPU time of the Recognize calls a policy asked for (the
// monitors are deterministic, so replaying recorded answers is the same as running them in the
// policy's order). A plugin that is not built is skipped with a note, never replaced.
//
// `curve` trains each monitor that needs training on the first n = 1 … curve_max training
// windows per event (in file order) and tests on the whole test set: the paper's Fig. 10.
//
// Threading: single-threaded apart from what the plugins do inside Train. Progress goes to the
// callback (`pmon eval` logs each line as a milestone, tools/pmon/commands.h).

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/eval/lambda_choice.h"
#include "pmon/framework/fusion.h"

namespace pmon::eval {

struct SimEvalOptions {
  std::filesystem::path train, test, calibration;  // calibration: empty = held out from train
  std::filesystem::path robust_test;               // optional second test set (widened variation)
  std::filesystem::path task = "tasks/l_shape_planar.textproto";
  std::filesystem::path config;  // eval/configs/sim_*.json; empty = built-in defaults
  std::vector<std::string> monitors = {"hmm", "qualitative", "energy"};
  std::vector<std::filesystem::path> plugin_dirs;
  bool curve = false;
  int curve_max = 20;
  std::filesystem::path report_dir;  // SVG pictures; empty = none
  std::filesystem::path csv;         // empty = none
  std::filesystem::path fusion_out;  // the calibrated fusion model (JSON); empty = none
  bool json = false;
  std::function<void(std::string_view)> progress;
  // Novelty against physical faults (pmon simulate --fault KIND): kind → dataset.
  std::vector<std::pair<std::string, std::filesystem::path>> faults;
  // Whole simulated trials streamed with no state updates (sim_eval_standalone.cc), drawn from
  // the test set's seed (and as many of the calibration set's, to choose the filter's options);
  // 0 = none (`pmon eval` runs 5 unless told otherwise).
  int standalone_trials = 0;
  std::uint64_t standalone_seed = 0;  // 0: the seed of the test set's first example
  // Chained trials of the training set's seed (and as many of the calibration set's) whose events
  // are added to the standalone monitors' training (and calibration) windows, scenarios apart
  // from the scored trials (sim_eval_standalone.h ChainTraining); 0 = the datasets alone.
  int standalone_chain_training = 0;
};

// The configuration file (pmon.v1.SimEvalConfig, docs/config.md): every key optional.
//   {"features": {…MakeFeatureStage JSON…}, "pretrigger": 150, "calibration_fraction": 0.25,
//    "seed": 7, "monitors": {"hmm": {…plugin config…}, "qualitative": {…}, "energy": {…}},
//    "fusion": {"confidence_bins":3, "laplace":1, "posterior_grid":20, "lambda_us":20000,
//               "tau":0.9, "order":["energy","hmm"]},
//    "lambda_sweep": [100, 1000, …]}
struct SimEvalConfig {
  std::string features_json = R"({"type":"spectral"})";
  int pretrigger = 150;  // samples (0.3 s at 500 Hz) before the onset
  double calibration_fraction = 0.25;
  std::uint64_t seed = 20261214;
  std::map<std::string, std::string> monitor_config;  // plugin name → JSON object text
  FusionOptions fusion;
  std::vector<std::string> fusion_order;  // names; resolved into fusion.order
  // fusion.cost_us by name (pinned costs, config.proto FusionOptions); resolved into
  // fusion.cost_us against the monitors run (one not named is measured). Empty: measured.
  std::map<std::string, double> fusion_cost_us;
  std::vector<double> lambda_sweep = {30, 100, 300, 1000, 3000, 10000, 30000, 100000, 1000000};
  std::vector<double> augment_noise;  // noise-injection scales (augment.h); empty: none
  bool choose_lambda = false;         // λ from the calibration windows (lambda_choice.h)
  double lambda_tolerance = 0.005;
  std::string source = "built-in defaults";
};
absl::StatusOr<SimEvalConfig> ParseSimEvalConfig(std::string_view json);
absl::StatusOr<SimEvalConfig> LoadSimEvalConfig(const std::filesystem::path& path);

// Accuracy and compute of one method (a monitor alone or a fusion policy) on one test set.
struct MethodStats {
  std::string name;
  int n = 0, correct = 0;
  std::vector<int> per_event_n, per_event_correct;  // by task event
  // confusion[true][predicted]: task events, plus a last column "no answer".
  std::vector<std::vector<int>> confusion;
  double compute_us_sum = 0;
  double mean_runs = 0;  // monitors run per verdict (fusion policies)
  double accuracy() const { return n ? static_cast<double>(correct) / n : 0.0; }
  double mean_compute_us() const { return n ? compute_us_sum / n : 0.0; }
};

struct TestResult {
  std::string file;
  std::vector<MethodStats> monitors;  // in the order of SimEvalResult::monitors
  std::vector<MethodStats> fusion;    // in FusionModel::Policies() order, singles excluded
  std::vector<MethodStats> baselines;  // baselines.h PredictBaselines, fitted on the training set
  // The controller at each λ of the sweep: (λ, accuracy, mean compute).
  struct SweepPoint {
    double lambda_us, accuracy, mean_compute_us, mean_runs;
  };
  std::vector<SweepPoint> sweep;
};

struct CurvePoint {
  int per_event = 0;
  double accuracy = 0;                     // NaN: training failed
  std::vector<double> per_event_accuracy;  // by task event
  std::string error;                       // why training failed
};

// "None of these" (novelty/monitor_novelty.h) on the test set: calibrated on the calibration
// answers (every monitor, max over them), threshold for a 1 % false-alarm rate.
struct NoveltyEval {
  bool ran = false;
  std::string note;  // the calibration described, or why there is none
  double threshold = 1, false_alarm_rate = 0.01;
  double good_flagged = 0;  // fraction of good test windows flagged unknown
  // Leave one event out: the event dropped from the task (the monitors' other events' models are
  // trained per event, so the rest stays as trained), novelty recalibrated without it; its test
  // windows against the other test windows.
  std::map<std::string, double> auc_left_out, detected_left_out;  // by event
  double auc_left_out_mean = 0, auc_left_out_min = 0, detected_left_out_mean = 0;
  std::map<std::string, double> auc_faults, detected_faults;  // by kind
  std::map<std::string, int> fault_windows;
};

// Whole trials streamed through the on-line pipeline with the monitor tracking on its own.
struct StandaloneEval {
  bool ran = false;
  std::string note;
  std::uint64_t seed = 0;
  int trials = 0, trials_reached = 0;  // the oracle chain reached the goal
  int events = 0;                      // labelled contact changes in the streams
  int right = 0;                       // the verdict of the change's trigger named its event
  int state_right = 0;                 // … and the belief's hard state after it was the truth
  int no_verdict = 0;                  // no trigger near the change
  int false_triggers = 0;              // verdicts with no labelled change near them
  int false_trigger_moved = 0;         // … after which the hard state left the true state
  int unknown = 0;                     // verdicts `unknown` (good trials: false alarms)
  int wrong = 0, recovered = 0;        // wrong verdicts; the next change's verdict right again
  std::vector<std::string> trial_lines;  // per trial: e1+ e5+ e8-(e7) … (the recovery)
  // The filter's options, chosen on trials of the calibration set's seed.
  std::uint64_t calibration_seed = 0;
  double p_false_alarm = 0, p_missed = 0, none_evidence = 0, calibration_accuracy = 0;
  // WindowBeliefOptions::after_change_none_evidence (one change per commanded motion; 0 = off).
  double after_change_none_evidence = 0;
  // The no-change model (novelty/no_change.h) fitted on the calibration trials, and whether the
  // chosen setting uses it (else L_none is none_evidence's level).
  std::string no_change;
  bool no_change_used = false;
  int calibration_triggers = 0, calibration_false_triggers = 0;
  // The calibration trials streamed with the state told (the supervised monitor on the same
  // windows): changes answered in their source state, and how many of them were named right.
  int calibration_told_events = 0, calibration_told_right = 0;
  // --standalone-chain-training: the chained trials and the examples their events added to the
  // training and calibration sets.
  int chain_trials = 0, chain_train_examples = 0, chain_calibration_examples = 0;
  // The first test trial, for the picture (standalone_belief.svg): the F/T trace (every 5th
  // sample), the labelled changes, and per verdict its window end, its belief (per state, the
  // verdict's top states; 0 for the rest) and whether it answered a change.
  struct Picture {
    std::vector<double> t, fx, fy, tz;  // s since the first sample; N, N, N·m
    std::vector<double> change_t;
    std::vector<std::string> change_name, state_names;
    std::vector<int> truth;  // the labelled state per trace point
    std::vector<double> verdict_t;
    std::vector<std::vector<double>> belief;  // [verdict][state]
    std::vector<char> answered;
  } picture;
  double accuracy() const { return events ? static_cast<double>(right) / events : 0.0; }
  double state_accuracy() const { return events ? static_cast<double>(state_right) / events : 0.0; }
};

struct SimEvalResult {
  std::vector<std::string> events;
  std::vector<std::string> monitors;  // the ones that ran
  std::vector<std::string> skipped;   // "name: reason"
  std::map<std::string, double> train_seconds;
  int train_windows = 0, calibration_windows = 0;
  std::string calibration_source;
  TestResult test;
  bool has_robust = false;
  TestResult robust;
  std::map<std::string, std::vector<CurvePoint>> curve;  // monitor → n = 1 … curve_max
  std::string fusion_json;
  // The novelty gate of the "+gate" fusion policies (pmon/novelty/novelty_gate.h): which monitors
  // it can leave out and their thresholds, or why there is none.
  std::string gate;
  SimEvalConfig config;
  NoveltyEval novelty;
  StandaloneEval standalone;
  bool has_lambda_choice = false;  // config.choose_lambda: the choice and its cross-fitted sweep
  LambdaChoice lambda_choice;
};

absl::StatusOr<SimEvalResult> SimEvaluate(const SimEvalOptions& options);

// Writers of the result.
std::string SimEvalTable(const SimEvalResult& r);  // the terminal table
std::string SimEvalJson(const SimEvalResult& r);   // {"monitors":{…},"fusion":{…},…}
std::string SimEvalCsv(const SimEvalResult& r);
absl::Status WriteSimEvalPictures(const SimEvalResult& r, const std::filesystem::path& dir);

}  // namespace pmon::eval
