#pragma once
// Novelty of a window from the answers of several monitors (what the monitor server and `pmon
// eval` compute for each verdict): one NoveltyModel (novelty.h) per monitor whose calibration
// scores allow one, combined by the max over the monitors that answered, and the `unknown`
// threshold τ chosen so that a fraction α of the calibration windows' max exceeds it
// (ThresholdForFalseAlarm). The same recipe bench/novelty_measure.cc measured with --monitors.
//
// Which monitors: a monitor gets a model when every calibration window it answered gives its
// true event a finite score and NoveltyModel::Fit accepts them (e.g. a monitor whose scores are
// −inf for its true event on some windows gets none); Describe() says which and why not.
//
// Threading: immutable after Fit; share it (the server's streams read one through a shared_ptr).
// Allocation: Fit allocates; Score, IsUnknown, Evidence allocate nothing and do not throw.
//
//   // answers[m][i]: monitor m on calibration window i, over the admissible set of state[i]
//   auto nov = MonitorNovelty::Fit(task, names, answers, state, event,
//                                  {.false_alarm_rate = 0.01});
//   double v = nov->Score(verdict.monitors, task.Admissible(verdict.from_state));  // NaN: none
//   bool unknown = nov->IsUnknown(v);

#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/framework/pipeline.h"
#include "pmon/framework/task_model.h"
#include "pmon/novelty/novelty.h"

namespace pmon::novelty {

// The `unknown` false-alarm rate the server and `pmon eval` state: 1 % of good windows.
inline constexpr double kDefaultFalseAlarmRate = 0.01;

class MonitorNovelty {
 public:
  // `monitors[m]` names answers[m]; answers[m][i] is monitor m's answer on calibration window i
  // (its log_scores over task.Admissible(state[i])), event[i] the window's true task event, which
  // must be admissible in state[i]. INVALID_ARGUMENT for sizes that disagree, bad indices, bad
  // options, or when no monitor can be calibrated (the message gives each one's reason).
  static absl::StatusOr<MonitorNovelty> Fit(const TaskModel& task,
                                            std::span<const std::string> monitors,
                                            std::span<const std::vector<MonitorAnswer>> answers,
                                            std::span<const int> state, std::span<const int> event,
                                            const NoveltyOptions& options = {});

  // Max over `answers` (matched to the models by name; only usable ones: code kOk, one score per
  // admissible event) of each model's novelty over `admissible`; NaN when none has a model.
  double Score(std::span<const MonitorAnswer> answers, std::span<const int> admissible) const;
  // Model j's novelty of one answer, whatever its name (NaN when the answer is not usable: code
  // kOk and one score per admissible event). j < monitors().size().
  double ScoreWith(std::size_t j, const MonitorAnswer& answer,
                   std::span<const int> admissible) const;
  bool IsUnknown(double novelty) const { return novelty > threshold_; }  // NaN: false
  // The same max over the monitors of NoveltyModel::Shortfall (σ units; NaN when none has a
  // model): the statistic the no-change model (no_change.h) reads.
  double Shortfall(std::span<const MonitorAnswer> answers, std::span<const int> admissible) const;
  // How well a state's events explain the window, from its novelty: the calibration tail
  // P(a good window scores at least this novel) = 1 − novelty, floored at half a calibration
  // window (1/(2n)) so that no state is excluded by one window; 1 for NaN (no evidence).
  double Evidence(double novelty) const;

  double threshold() const { return threshold_; }
  double false_alarm_rate() const { return alpha_; }
  int windows() const { return windows_; }  // calibration windows with a score
  const std::vector<std::string>& monitors() const { return names_; }  // those with a model
  std::string Describe() const;  // e.g. "novelty: hmm, energy; τ 0.991 at α 1 % (500 windows)"

 private:
  MonitorNovelty() = default;
  std::vector<std::string> names_;
  std::vector<NoveltyModel> models_;
  std::string skipped_;
  double threshold_ = 1.0, alpha_ = kDefaultFalseAlarmRate;
  int windows_ = 0;
};

}  // namespace pmon::novelty
