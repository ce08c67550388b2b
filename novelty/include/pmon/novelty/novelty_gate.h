#pragma once
// Fusion that knows when a monitor is out of its depth (#16, docs/robustness.md "Novelty-gated
// fusion"): per monitor its own novelty model and threshold — MonitorNovelty fitted on that
// monitor's calibration answers alone, τ_m at the false-alarm rate α of its own calibration
// windows — and a monitor whose answer on a window is novel by that model (novelty > τ_m) is left
// out of that window's fusion: its answer counts as none (FusionModel's symbol 0, no vote in the
// simple rules), so the monitors still on familiar ground carry the verdict. A window on which
// every monitor is out of its depth keeps all of them (a verdict from strangers beats none; the
// window's own `unknown` says the rest).
//
// Threading: immutable after Fit. Allocation: Fit allocates; OutOfDepth and LeavesOut do not.
//
//   auto gate = NoveltyGate::Fit(task, names, calib_answers, state, event, {.false_alarm_rate = 0.01});
//   if (gate->LeavesOut(m, answers, admissible)) … fuse "no answer" for monitor m

#include <optional>
#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/framework/pipeline.h"
#include "pmon/framework/task_model.h"
#include "pmon/novelty/monitor_novelty.h"

namespace pmon::novelty {

class NoveltyGate {
 public:
  // As MonitorNovelty::Fit, one monitor at a time; a monitor that cannot be calibrated is never
  // gated (Describe says why). INVALID_ARGUMENT for sizes that disagree or bad indices.
  static absl::StatusOr<NoveltyGate> Fit(const TaskModel& task,
                                         std::span<const std::string> monitors,
                                         std::span<const std::vector<MonitorAnswer>> answers,
                                         std::span<const int> state, std::span<const int> event,
                                         const NoveltyOptions& options = {});

  // Monitor m's answer is novel by its own model over `admissible` (false: no model, or an
  // answer that is not usable).
  bool OutOfDepth(int m, const MonitorAnswer& answer, std::span<const int> admissible) const;
  // The fusion should read "no answer" for monitor m: m is out of its depth and some other
  // monitor of `answers` (answers[i] is monitor i's; null: none) has a usable answer and is not.
  bool LeavesOut(int m, std::span<const MonitorAnswer* const> answers,
                 std::span<const int> admissible) const;
  int monitors() const { return static_cast<int>(per_.size()); }
  std::string Describe() const;  // e.g. "gate: hmm τ 0.990, energy τ 0.993, qualitative: none (…)"

 private:
  NoveltyGate() = default;
  std::vector<std::string> names_;
  std::vector<std::optional<MonitorNovelty>> per_;
  std::vector<std::string> why_not_;
};

}  // namespace pmon::novelty
