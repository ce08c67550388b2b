#pragma once
// The controller's misclassification cost λ (fusion.h FusionOptions::lambda_us, µs of compute per
// error) chosen on the calibration windows alone instead of by hand (#16). Two-fold cross-fitting:
// the calibration windows are split in two halves per event (seeded shuffle); the fusion is
// calibrated on one half and the controller, solved at each λ of the sweep, decides the other
// half; then the other way round. Each λ scores the pooled accuracy and mean compute over both
// halves. Chosen: the cheapest λ (least mean compute; ties: the larger λ) whose pooled accuracy
// is within `tolerance` of the best λ's — "as accurate as it gets on held-out data, at the least
// compute". The caller then solves the fusion calibrated on all windows at the chosen λ. The
// test set is never read.
//
//   PMON_ASSIGN_OR_RETURN(eval::LambdaChoice c, eval::ChooseLambda(task, names, answers, windows,
//                                                                 options, sweep, 0.005, seed));
//   PMON_RETURN_IF_ERROR(fusion.SolvePolicy(c.lambda_us));
//
// Single-threaded; allocates (two calibrations per call).

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/framework/fusion.h"
#include "pmon/framework/monitor_plugin.h"
#include "pmon/framework/task_model.h"

namespace pmon::eval {

struct LambdaChoice {
  double lambda_us = 0;
  struct Point {
    double lambda_us, accuracy, mean_compute_us;
  };
  std::vector<Point> points;  // the cross-fitted sweep, in sweep order
};

// `answers[m][i]`: monitor m's answer to windows[i]. INVALID_ARGUMENT for an empty sweep, a
// tolerance outside [0, 1], or fewer than two windows of any event that has windows;
// CalibrateFusion's errors.
absl::StatusOr<LambdaChoice> ChooseLambda(const TaskModel& task,
                                          const std::vector<std::string>& monitors,
                                          std::span<const std::vector<MonitorAnswer>> answers,
                                          std::span<const LabelledWindow> windows,
                                          const FusionOptions& options,
                                          std::span<const double> sweep, double tolerance,
                                          std::uint64_t seed);

}  // namespace pmon::eval
