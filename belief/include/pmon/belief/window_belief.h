#pragma once
// The monitor on its own (docs/standalone.md): a pipeline's StateTracker (framework/pipeline.h)
// that keeps a BeliefTracker over the contact states from each window's fused verdicts and a
// calibrated novelty score (novelty/monitor_novelty.h), and says "unknown" for a window no
// admissible event explains.
//
// Likelihoods. The pipeline scores each window in its hard state and in every other state the
// tracker's Candidates() leave (ExtraStates). For a scored state s with K admissible events, the
// fused (calibrated) posterior P(e | Y, s) says which of s's events it was, and the novelty of
// the window against s's events says whether s explains it at all: E_s = 1 − novelty_s, the
// calibration tail (MonitorNovelty::Evidence). The filter's event likelihood is then
//   L(e) = K · P(e | Y, s) · E_s              for e leaving s,
// so that the one-change branch gives state s the mass P(s) · E_s, split among its events by the
// fused posterior. The no-change likelihood is L_none = 1 − τ (τ the unknown threshold): a
// trigger whose window every candidate state explains worse than an `unknown` window is more
// likely a false alarm than an event (WindowBeliefOptions::none_evidence sets another level);
// with a no-change model (SetNoChange, novelty/no_change.h) L_none = E_w · g_none(z_w)/g_event(z_w)
// for the window state w (z its shortfall), a calibrated likelihood. Without a novelty calibration
// E_s = 1 and L_none =
// BeliefOptions::log_likelihood_none (the state's mass follows the network; the fusion picks the
// event).
//
// Verdict fields (PipelineVerdict::belief): the hard state (argmax), the top kTop states with
// their probabilities, the entropy, the novelty of the window against the window state's events,
// its threshold and `unknown` (novelty > τ). Per stream: unknown_count() and worst_novelty().
//
// Threading: one per stream, not shared; SetNovelty between windows. Allocation: Create
// allocates; AlwaysRun, ExtraStates, Update and SetCertain allocate nothing and do not throw.
//
//   auto wb = pmon::belief::WindowBelief::Create(task, {});
//   wb->SetNovelty(installed_novelty);       // shared_ptr<const MonitorNovelty>, may be null
//   auto pipeline = Pipeline::Create(&task, det, std::move(stage), source, &fusion,
//                                    task.initial_state(), &*wb);

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/belief/belief_tracker.h"
#include "pmon/framework/pipeline.h"
#include "pmon/framework/task_model.h"
#include "pmon/novelty/monitor_novelty.h"
#include "pmon/novelty/no_change.h"

namespace pmon::belief {

// With a novelty calibration: the no-change likelihood L_none, on the scale of E_s. A value in
// (0, 1]; 0 = 1 − τ (a window explained as badly as an `unknown` one). Without a calibration
// BeliefOptions::log_likelihood_none is used.
struct WindowBeliefOptions {
  double none_evidence = 0.0;
  // One contact change per primitive: when the window's trigger follows the same primitive start
  // (MotionStarted with primitive, the DEC's MotionStart naming an event; the transfer after a
  // primitive counts as part of it) as the trigger of the last window that moved the hard state,
  // L_none is at least this (same scale, in [0, 1e6]; a one-change branch's L(e) is at most K,
  // the state's admissible events), so that a second trigger of one primitive (e19's primitive
  // loads the contact, then P1 meets the bottom 0.34 s later and the detector triggers again at
  // the end of its hold-off) or of the transfer after it needs that much more evidence to move
  // the state again. 0 (the default): off; also off for triggers before the first primitive.
  double after_change_none_evidence = 0.0;
};

class WindowBelief final : public StateTracker {
 public:
  // BeliefTracker::Create's errors; none_evidence outside [0, 1] is INVALID_ARGUMENT. `task` must
  // outlive the object.
  static absl::StatusOr<WindowBelief> Create(const TaskModel& task, const BeliefOptions& options,
                                             const WindowBeliefOptions& window_options = {});

  void SetNovelty(std::shared_ptr<const novelty::MonitorNovelty> novelty);
  // With a novelty calibration and a no-change model (may be null: then L_none is the
  // none_evidence level): L_none = E(u) · g_none(z)/g_event(z) for the window's novelty u and
  // shortfall z in the window state (the one-change branch gives that state E(u), so the ratio
  // decides between the two), instead of a constant level. Between windows.
  void SetNoChange(std::shared_ptr<const novelty::NoChangeModel> no_change);
  const novelty::MonitorNovelty* novelty() const { return novelty_.get(); }

  std::uint32_t AlwaysRun(const MonitorSet& set) const override;
  std::span<const int> ExtraStates(int window_state) override;
  int Update(PipelineVerdict& verdict, std::span<const PipelineVerdict> extra) override;
  void SetCertain(int state) override { tracker_.SetCertain(state); }
  void MotionStarted(std::int64_t after_stamp_ns, bool primitive) override;

  const BeliefTracker& tracker() const { return tracker_; }
  std::uint64_t unknown_count() const { return unknown_; }
  double worst_novelty() const { return worst_; }  // 0 until a novelty was computed

 private:
  WindowBelief(const TaskModel& task, BeliefTracker tracker, const WindowBeliefOptions& o);
  // Writes `v`'s state's likelihoods into loglik_; returns the window's novelty there (NaN: none).
  double AddState(const PipelineVerdict& v);

  const TaskModel* task_;
  BeliefTracker tracker_;
  WindowBeliefOptions window_options_;
  std::shared_ptr<const novelty::MonitorNovelty> novelty_;
  std::shared_ptr<const novelty::NoChangeModel> no_change_;
  std::vector<double> loglik_;     // per task event
  std::vector<int> extra_states_;  // capacity num_states
  std::vector<char> marked_;       // per state
  std::uint64_t unknown_ = 0;
  double worst_ = 0.0;
  // The last kMotions primitive starts (MotionStarted's stamps, a ring) and the trigger stamp of
  // the last window that moved the hard state.
  static constexpr int kMotions = 8;
  std::array<std::int64_t, kMotions> motion_after_ns_{};
  int motions_ = 0;  // seen, in all
  std::int64_t last_change_trigger_ns_ = 0;
  bool changed_ = false;  // last_change_trigger_ns_ is set
  // The stamp of the primitive start that `trigger_ns` belongs to (the latest one before it);
  // false when none kept is before it.
  bool MotionOf(std::int64_t trigger_ns, std::int64_t* start) const;
};

}  // namespace pmon::belief
