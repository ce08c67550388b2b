#pragma once
// The one calibration loop of the fusion (DESIGN §6.1, fusion.h): run every trained monitor on
// held-out labelled windows, time each Recognize in CPU time of the calling thread, and calibrate
// a FusionModel on the answers with each monitor's mean CPU time as its cost. The monitor server's
// Calibrate RPC and `pmon eval` (eval/src/sim_eval.cc) both use it, so their models agree.
//
// Why thread CPU time, not wall time: on a shared machine wall time adds whatever the scheduler
// gives other processes (the same energy-monitor calls measured 0.2 to 1.2 ms of wall time under
// load). Recognize runs on the calling thread (monitor_plugin.h: allocation-free, no threads of its
// own on the hot path), so its thread's CPU time is its cost.
//
// Each window is scored in the contact state its event leaves (task.event_from(window.event)),
// over that state's admissible events; a window whose event is not admissible there is skipped
// (it cannot be a calibration example).
//
// Threading: no shared state; the monitors must not be trained concurrently with these calls.
// Allocation: one answer (its score vector) per window and monitor.
//
//   std::vector<std::vector<MonitorAnswer>> answers;
//   for (GuardedMonitor& m : monitors) answers.push_back(RecognizeEach(m, task, windows));
//   PMON_ASSIGN_OR_RETURN(FusionCalibration c,
//                         CalibrateFusion(task, names, answers, windows, FusionOptions()));
//   // c.model is solved; c.cost_us[m] and c.accuracy[m] describe monitor m alone.

#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/framework/fusion.h"
#include "pmon/framework/monitor_plugin.h"
#include "pmon/framework/task_model.h"

namespace pmon {

// CPU time consumed by the calling thread, µs (CLOCK_THREAD_CPUTIME_ID).
double ThreadCpuUs();

// CPU time, ns, that the last Recognize called on this thread spent in another process: an
// out-of-process plugin's host (docs/isolation.md) sets it after each call, an in-process plugin
// leaves it alone. RecognizeEach zeroes it before each call and adds it to the thread's own.
std::int64_t& RemoteCpuNs();

// `monitor`'s answer for each window (same order), each timed in CPU time: this thread's, plus
// the plugin's host's when it runs out of process (MonitorAnswer::compute_ns). Scores start at −inf for events the plugin leaves unscored.
std::vector<MonitorAnswer> RecognizeEach(GuardedMonitor& monitor, const TaskModel& task,
                                         std::span<const LabelledWindow> windows);

struct FusionCalibration {
  FusionModel model;             // calibrated, policy solved
  std::vector<double> cost_us;   // per monitor: mean CPU µs per window (the model's costs)
  std::vector<double> accuracy;  // per monitor alone: right / windows used
  int windows = 0;               // windows used (admissible in their state)
};

// `answers[m][i]` is monitor m's answer for windows[i] (RecognizeEach). INVALID_ARGUMENT when the
// sizes disagree or no window is usable, and FusionModel::Calibrate's errors.
absl::StatusOr<FusionCalibration> CalibrateFusion(
    const TaskModel& task, std::vector<std::string> monitors,
    std::span<const std::vector<MonitorAnswer>> answers, std::span<const LabelledWindow> windows,
    const FusionOptions& options);

}  // namespace pmon
