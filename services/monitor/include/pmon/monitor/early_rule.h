#pragma once
// Early verdicts in the server (issue 15 item 4; docs/monitor.md "Early verdicts"): the rule a
// Calibrate with a dataset fits beside the fusion and the novelty, and what each Monitor stream
// asks it.
//
// Calibrate scores every calibration window's prefixes — its first n samples after the trigger,
// for each checkpoint n of EarlyOptions::checkpoints — with the fusion it installs
// (framework RecognizePrefix: the hmm plugin through its anytime mode, a fresh instance with
// "anytime_frames": t and the same model; the sample-reading monitors on the real samples only),
// fits per checkpoint a novelty (novelty::MonitorNovelty, the same α as the final verdicts',
// on the prefixes' answers) and the margin thresholds (framework/early_verdict.h FitStoppingRule:
// a provisional verdict right at least `target_precision` of the time on the calibration windows,
// checkpoint by checkpoint). A stream then hands out a provisional verdict at the first
// checkpoint whose margin threshold the fused posterior reaches and whose prefix novelty is not
// `unknown`; the final verdict follows as always. Without a calibration, or with
// `--early-verdicts off`, there are none.
//
// The flags: early_flags.h; EarlyOptions: early_options.h.
//
// Threading: an EarlyRule is immutable once built (shared by the streams); an EarlyGate belongs to
// one stream. EarlyGate::Fires allocates nothing.
//
//   pmon-monitor --early-verdicts on --early-checkpoints 64,96,128,192 --early-precision 0.99

#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "pmon/framework/early_verdict.h"
#include "pmon/framework/pipeline.h"
#include "pmon/monitor/early_options.h"
#include "pmon/novelty/monitor_novelty.h"

namespace pmon::monitor {

// What Calibrate fitted (null in InstalledFusion: no early verdicts).
struct EarlyRule {
  StoppingRule rule;
  // Per checkpoint: the novelty of the prefixes' answers (nullopt: none could be fitted; the
  // checkpoint then goes by the margin alone).
  std::vector<std::optional<novelty::MonitorNovelty>> novelty;
  std::vector<int> samples;  // rule.checkpoints' samples, for Checkpoints()
  std::string Describe(double sample_rate_hz) const;
};

// A stream's view of the installed rule (Pipeline::SetEarlyPolicy).
// The rule for `set` (names: its monitors) on the calibration `windows` with the fusion being
// installed. INVALID_ARGUMENT naming --early-checkpoints when a checkpoint is not below the
// stage's window; the fit's own errors (early_verdict.h).
absl::StatusOr<std::shared_ptr<const EarlyRule>> FitEarlyRule(
    const TaskModel& task, const MonitorSet& set, std::span<const std::string> names,
    std::span<const LabelledWindow> windows, FeatureStage& stage, const Fusion& fusion,
    double sample_rate_hz, const EarlyOptions& options);

class EarlyGate final : public EarlyPolicy {
 public:
  // null: no checkpoints.
  void Refresh(std::shared_ptr<const EarlyRule> rule) { rule_ = std::move(rule); }
  const EarlyRule* rule() const { return rule_.get(); }
  std::span<const int> Checkpoints() const override;
  // The margin rule and, when fitted, the prefix novelty (written into prefix.belief's novelty
  // fields, so the provisional verdict carries it).
  bool Fires(int index, PipelineVerdict& prefix) const override;

 private:
  std::shared_ptr<const EarlyRule> rule_;
};

}  // namespace pmon::monitor
