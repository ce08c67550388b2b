#pragma once
// The parts of `pmon eval --train A --test B` that judge the monitor on its own (issue 15):
// novelty ("none of these") on the test set, left-out events and physical faults
// (sim_eval_novelty.cc), and whole simulated trials streamed through the on-line pipeline with
// no state updates (sim_eval_standalone.cc). Internal to pmon::eval; sim_eval.cc calls them.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "pmon/eval/sim_eval.h"
#include "pmon/framework/dataset.h"
#include "pmon/framework/fusion.h"
#include "pmon/framework/pipeline.h"
#include "pmon/framework/plugin_loader.h"
#include "pmon/framework/task_model.h"
#include "pmon/novelty/monitor_novelty.h"

namespace pmon::eval::internal {

// Every monitor's answers on a set of windows: answers[m][i] over task.Admissible(state[i]).
struct AnswerSet {
  std::vector<std::vector<MonitorAnswer>> answers;
  std::vector<int> state, event;
};

// Fits the novelty on `calibration` (α = novelty::kDefaultFalseAlarmRate) and measures it on
// `test` (good windows), leaving each event out in turn, and on each fault set. `*model` gets
// the full-task calibration (null when none could be fitted; NoveltyEval::note says why).
NoveltyEval EvaluateNovelty(const TaskModel& task, const std::vector<std::string>& monitors,
                            const AnswerSet& calibration, const AnswerSet& test,
                            const std::map<std::string, AnswerSet>& faults,
                            std::shared_ptr<const novelty::MonitorNovelty>* model);

// The monitors as pmon-monitor trains them for on-line use (--train-windows trigger, the
// recipe of pmon demo, docs/demo.md): the windows of `train` placed where the standalone
// detector (the DEC's) first triggers near each onset, each with shifted copies at
// kOnlineWindowOffsets, then the fusion (the controller policy at `lambda_us`) and the novelty
// calibrated on `calibration`'s windows placed the same way. `monitors`: the plugins to load from
// `loader` (one fresh instance each), configured from config.monitor_config.
struct OnlineMonitors {
  std::shared_ptr<MonitorSet> set;
  std::shared_ptr<const FusionModel> fusion;
  std::shared_ptr<const novelty::MonitorNovelty> novelty;  // null when none could be fitted
  int train_windows = 0, calibration_windows = 0;
  int train_at_onset = 0;  // training examples with no trigger near the onset (kept there)
  int chain_train_examples = 0, chain_calibration_examples = 0;  // ChainTraining's additions
};
// Chained trials added to the training and calibration sets (their events cut as record-hold
// examples; only events the dataset's header names), scenarios apart from the scored trials':
// `trials` of `train_seed` to train, as many of `calibration_seed` to calibrate. 0 trials: the
// datasets alone.
struct ChainTraining {
  int trials = 0;
  std::uint64_t train_seed = 0, calibration_seed = 0;
};
absl::StatusOr<OnlineMonitors> TrainOnline(const TaskModel& task, const SimEvalConfig& config,
                                           double rate_hz, const Dataset& train,
                                           const Dataset& calibration,
                                           const std::vector<std::string>& monitors,
                                           const PluginLoader& loader,
                                           const FusionOptions& fusion_options, double lambda_us,
                                           const ChainTraining& chain);

// Simulates `trials` whole runs of the task's trajectory (sim/chain.h, scenarios drawn from
// `seed`; the recorder waits for a quiet detector before each primitive, as the DEC does),
// streams each through a Pipeline with `online` (TrainOnline: the monitors, the controller
// fusion, the novelty), a belief::WindowBelief, and never a state update; scores every labelled
// contact change against the verdict that answers it. The no-change model, the filter's
// p_false_alarm (measured) and p_missed are chosen first, on as many trials of
// `calibration_seed`.
StandaloneEval RunStandalone(const TaskModel& task, const SimEvalConfig& config, double rate_hz,
                             std::uint64_t seed, std::uint64_t calibration_seed, int trials,
                             const OnlineMonitors& online,
                             const std::function<void(std::string_view)>& progress);

// The belief over time under the F/T trace of StandaloneEval::picture (pmon eval --report DIR:
// DIR/standalone_belief.svg). Nothing is written when the standalone trials did not run.
absl::Status WriteStandalonePicture(const StandaloneEval& s, const std::filesystem::path& dir);

// printf-formats one number ("%.1f %%"): the writers' helper.
std::string Fmt(const char* format, double v);

// The JSON objects `novelty` and `standalone` of pmon eval --json, and their table lines.
nlohmann::ordered_json NoveltyJson(const NoveltyEval& n);
nlohmann::ordered_json StandaloneJson(const StandaloneEval& s);
std::string NoveltyTable(const NoveltyEval& n);
std::string StandaloneTable(const StandaloneEval& s);

}  // namespace pmon::eval::internal
