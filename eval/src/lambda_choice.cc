#include "pmon/eval/lambda_choice.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "pmon/framework/fusion_calibration.h"
#include "pmon/framework/status.h"

namespace pmon::eval {

absl::StatusOr<LambdaChoice> ChooseLambda(const TaskModel& task,
                                          const std::vector<std::string>& monitors,
                                          std::span<const std::vector<MonitorAnswer>> answers,
                                          std::span<const LabelledWindow> windows,
                                          const FusionOptions& options,
                                          std::span<const double> sweep, double tolerance,
                                          std::uint64_t seed) {
  if (sweep.empty()) return InvalidField("lambda_sweep", "[]", "at least one value");
  if (!(tolerance >= 0 && tolerance <= 1))
    return InvalidField("lambda_tolerance", tolerance, "0 <= tolerance <= 1");
  // Halves per event.
  std::vector<int> half(windows.size(), 0);
  std::mt19937_64 rng(seed);
  for (int e = 0; e < task.num_events(); ++e) {
    std::vector<int> of;
    for (std::size_t i = 0; i < windows.size(); ++i)
      if (windows[i].event == e) of.push_back(static_cast<int>(i));
    if (of.empty()) continue;
    if (of.size() < 2) {
      return InvalidField("calibration windows of " + task.event(e).name(),
                          static_cast<int>(of.size()), ">= 2 to choose lambda by cross-fitting");
    }
    std::shuffle(of.begin(), of.end(), rng);
    for (std::size_t k = 0; k < of.size(); ++k) half[of[k]] = static_cast<int>(k % 2);
  }
  std::vector<double> hits(sweep.size(), 0), compute(sweep.size(), 0);
  int n = 0;
  for (int h = 0; h < 2; ++h) {
    std::vector<LabelledWindow> fit_w;
    std::vector<std::vector<MonitorAnswer>> fit_a(monitors.size());
    std::vector<int> held;
    for (std::size_t i = 0; i < windows.size(); ++i) {
      if (half[i] == h) {
        held.push_back(static_cast<int>(i));
        continue;
      }
      fit_w.push_back(windows[i]);
      for (std::size_t m = 0; m < monitors.size(); ++m) fit_a[m].push_back(answers[m][i]);
    }
    PMON_ASSIGN_OR_RETURN(FusionCalibration cal,
                          CalibrateFusion(task, monitors, fit_a, fit_w, options));
    for (std::size_t l = 0; l < sweep.size(); ++l) {
      PMON_RETURN_IF_ERROR(cal.model.SolvePolicy(sweep[l]));
      for (int i : held) {
        const int state = task.event_from(windows[i].event);
        const auto adm = task.Admissible(state);
        const Decision d =
            cal.model.Decide({PolicyKind::kController}, state,
                             [&](int m) -> const MonitorAnswer& { return answers[m][i]; });
        hits[l] += d.best >= 0 && adm[d.best] == windows[i].event;
        // The model's cost of each monitor run (pinned or the calibration's mean), not this
        // window's measured time: the choice must not follow the machine's load.
        for (std::size_t m = 0; m < monitors.size(); ++m)
          if (d.ran & (1u << m)) compute[l] += cal.model.cost_us()[m];
      }
    }
    n += static_cast<int>(held.size());
  }
  LambdaChoice c;
  double best = 0;
  for (std::size_t l = 0; l < sweep.size(); ++l) {
    c.points.push_back({sweep[l], hits[l] / std::max(n, 1), compute[l] / std::max(n, 1)});
    best = std::max(best, c.points.back().accuracy);
  }
  const LambdaChoice::Point* chosen = nullptr;
  for (const auto& p : c.points) {
    if (p.accuracy + tolerance < best) continue;
    if (!chosen || p.mean_compute_us < chosen->mean_compute_us ||
        (p.mean_compute_us == chosen->mean_compute_us && p.lambda_us > chosen->lambda_us)) {
      chosen = &p;
    }
  }
  c.lambda_us = chosen->lambda_us;
  return c;
}

}  // namespace pmon::eval
