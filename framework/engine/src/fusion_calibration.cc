#include "pmon/framework/fusion_calibration.h"

#include <time.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "pmon/framework/status.h"

namespace pmon {

double ThreadCpuUs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e6 + static_cast<double>(ts.tv_nsec) * 1e-3;
}

std::int64_t& RemoteCpuNs() {
  thread_local std::int64_t ns = 0;
  return ns;
}

std::vector<MonitorAnswer> RecognizeEach(GuardedMonitor& monitor, const TaskModel& task,
                                         std::span<const LabelledWindow> windows) {
  std::vector<MonitorAnswer> out;
  out.reserve(windows.size());
  std::vector<double> scores;
  for (const LabelledWindow& w : windows) {
    const std::span<const int> adm = task.Admissible(task.event_from(w.event));
    scores.assign(adm.size(), -std::numeric_limits<double>::infinity());
    Recognition r;
    r.log_scores = scores;
    RemoteCpuNs() = 0;
    const double t0 = ThreadCpuUs();
    const RecognizeCode code = monitor.Recognize(w.window, adm, r);
    const double us = ThreadCpuUs() - t0 + static_cast<double>(RemoteCpuNs()) * 1e-3;
    out.push_back(MakeAnswer(code, r, std::llround(us * 1e3)));
  }
  return out;
}

absl::StatusOr<FusionCalibration> CalibrateFusion(
    const TaskModel& task, std::vector<std::string> monitors,
    std::span<const std::vector<MonitorAnswer>> answers, std::span<const LabelledWindow> windows,
    const FusionOptions& options) {
  const std::size_t m = monitors.size();
  if (answers.size() != m) {
    return InvalidField("answers", answers.size(), "one answer list per monitor (" +
                                                       std::to_string(m) + ")");
  }
  for (std::size_t j = 0; j < m; ++j) {
    if (answers[j].size() != windows.size()) {
      return InvalidField("answers[" + monitors[j] + "]", answers[j].size(),
                          "one answer per window (" + std::to_string(windows.size()) + ")");
    }
  }
  std::vector<CalibrationExample> examples;
  std::vector<double> cost(m, 0.0), right(m, 0.0);
  for (std::size_t i = 0; i < windows.size(); ++i) {
    CalibrationExample ex;
    ex.state = task.event_from(windows[i].event);
    const std::span<const int> adm = task.Admissible(ex.state);
    ex.truth = static_cast<int>(std::find(adm.begin(), adm.end(), windows[i].event) - adm.begin());
    if (ex.truth >= static_cast<int>(adm.size())) continue;  // not admissible there
    for (std::size_t j = 0; j < m; ++j) {
      const MonitorAnswer& a = answers[j][i];
      cost[j] += a.compute_us();
      if (a.ok() && a.best == ex.truth) ++right[j];
      ex.answers.push_back(a);
    }
    examples.push_back(std::move(ex));
  }
  if (examples.empty()) {
    return InvalidField("windows", windows.size(),
                        "at least one labelled window whose event is admissible in its state");
  }
  FusionCalibration c;
  c.windows = static_cast<int>(examples.size());
  for (std::size_t j = 0; j < m; ++j) {
    cost[j] /= static_cast<double>(examples.size());
    right[j] /= static_cast<double>(examples.size());
  }
  if (!options.cost_us.empty()) {
    if (options.cost_us.size() != m)
      return InvalidField("options.cost_us.size", options.cost_us.size(), "one cost per monitor");
    for (std::size_t j = 0; j < m; ++j)  // pinned (FusionOptions::cost_us); 0: measured
      if (options.cost_us[j] > 0) cost[j] = options.cost_us[j];
  }
  c.cost_us = cost;
  c.accuracy = right;
  PMON_ASSIGN_OR_RETURN(c.model,
                        FusionModel::Calibrate(task, std::move(monitors), cost, examples, options));
  return c;
}

}  // namespace pmon
