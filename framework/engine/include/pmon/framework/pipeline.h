#pragma once
// The online monitoring pipeline of one sensor stream (DESIGN §1):
//
//   samples → event detector (eqs. 16–17) → event window (optional pre-trigger samples, then the
//   feature stage's samples_needed() from the trigger) → feature stage, once per window → each
//   monitor's Recognize over the admissible events of the current contact state → fusion →
//   verdict, and the contact state moves to the fused event's target.
//
// Each trigger yields exactly one EventNotice at once and exactly one PipelineVerdict when its
// window is complete. The detector's hold-off must cover the window (validated), so windows never
// overlap.
//
// Fusion is a small interface so that other policies (issue 6: calibrated fusion and the sensory
// perception controller) can be put behind it. The one policy here, ProductFusion, is the plain
// rule "run all + product": each monitor's scores are normalised to a posterior over the admissible
// set (uniform prior) and the posteriors are multiplied (summed in the log domain) and normalised
// again. With one monitor that is exactly its own verdict and confidence (eq. 18).
//
// Monitors come from a MonitorSource, snapshotted once per window, so a server can swap a newly
// trained model in while streams run. Each pipeline wraps the shared plugins in its own
// GuardedMonitor, so a plugin that throws is marked faulted in this stream's verdicts (until the
// plugin is replaced) and the other monitors carry on.
//
// Early verdicts (early_verdict.h): with an EarlyPolicy, an open window is also scored on its
// first n samples at each of the policy's checkpoints (RecognizePrefix) and the first prefix
// verdict the policy accepts is handed out at once as provisional (same event_id, `provisional`
// set, `samples_used` = n); the final verdict follows when the window is complete, as without.
// A provisional verdict moves neither the state nor the tracker.
//
// Threading: a Pipeline is not thread-safe (one per stream, one caller at a time). The plugins it
// calls must allow concurrent Recognize (monitor_plugin.h). Allocation: Create sizes every buffer;
// Push allocates only when the monitor set changes or a verdict is handed out (its strings and
// score vectors); a checkpoint that does not fire allocates nothing once the prefix verdict's
// buffers have grown (the first window).

#include <array>
#include <cstdint>
#include <limits>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/framework/event_detector.h"
#include "pmon/framework/features.h"
#include "pmon/framework/guarded_monitor.h"
#include "pmon/framework/signal.h"
#include "pmon/framework/task_model.h"

namespace pmon {

// One monitor's answer for one window: the one type between the plugin's Recognition (what a
// plugin writes) and the wire's pmon.v1.MonitorScore. The pipeline fills it (its log_scores are
// the buffer the plugin wrote into), every fusion policy reads it as it is, the server converts
// it, and calibration (fusion_calibration.h) records it.
struct MonitorAnswer {
  std::string name;  // the plugin's name ("" where only the position matters, e.g. calibration)
  RecognizeCode code = RecognizeCode::kNotTrained;
  bool faulted = false;  // the plugin threw: GuardedMonitor marked it
  std::string fault;
  int best = -1;                   // index into the admissible set; -1 unless code is kOk
  double confidence = 0.0;         // eq. 18, in [1/K, 1]; 0 without a best
  std::vector<double> log_scores;  // per admissible event, −inf where impossible
  // This Recognize call: the plugin's own figure, else wall time; thread CPU time where
  // fusion_calibration.h measured it.
  std::int64_t compute_ns = 0;
  // A usable answer: code kOk and a best inside the scores.
  bool ok() const {
    return code == RecognizeCode::kOk && best >= 0 && best < static_cast<int>(log_scores.size());
  }
  double compute_us() const { return static_cast<double>(compute_ns) * 1e-3; }
};

// An answer from a Recognize result (its scores copied; best and confidence kept only when ok).
MonitorAnswer MakeAnswer(RecognizeCode code, const Recognition& r, std::int64_t compute_ns);

struct FusedVerdict {
  std::vector<double> log_posterior;  // normalised, per admissible event (sized by the caller)
  int best = -1;                      // index into the admissible set, -1: no answer
  double confidence = 0.0;
  int monitors_used = 0;
};

// How a fusion policy sees one window. Two modes:
//   - batch (the default): every monitor runs, then FuseInState combines their outputs;
//   - sequential (sequential() = true): Decide is handed a `run(m)` that runs monitor m (at most
//     once; a second call returns the same output) and chooses which monitors to run and when to
//     stop, e.g. the sensory perception controller of DESIGN §6. Monitors it never runs do not
//     appear in the verdict.
// `state` is the contact state the window was opened in (task index). All calls must not throw
// and may come from several threads at once.
class Fusion {
 public:
  virtual ~Fusion() = default;
  virtual std::string name() const = 0;
  // `out.log_posterior` has outputs[i].log_scores.size() entries.
  virtual void Fuse(std::span<const MonitorAnswer> outputs, FusedVerdict& out) const = 0;
  virtual void FuseInState(int state, std::span<const MonitorAnswer> outputs,
                           FusedVerdict& out) const {
    Fuse(outputs, out);
  }
  virtual bool sequential() const { return false; }
  // Sequential mode only. `num_monitors` monitors are available, indexed 0…num_monitors-1 in the
  // order of the monitor set.
  virtual void Decide(int state, int num_monitors,
                      const std::function<const MonitorAnswer&(int monitor)>& run,
                      FusedVerdict& out) const {}
};

// The product rule ("run all + product", DESIGN §6.4) — its one home; ProductFusion and the
// fusion model's kProduct policy both use it. Each usable monitor's scores become a posterior over
// the admissible set (uniform prior, s_i − logsumexp(s)), the posteriors are multiplied (summed in
// the log domain) and normalised again. Writes into the caller's buffer; no allocation.
//   ProductRule rule(log_posterior);                   // K entries, set to 0
//   for (each monitor) rule.Add(its_log_scores);        // false: not usable, skipped
//   int best = rule.Finish(&confidence);
class ProductRule {
 public:
  explicit ProductRule(std::span<double> log_posterior);
  // Adds one monitor; false (nothing added) when its scores have another size than the buffer,
  // hold a NaN, or have no finite value.
  bool Add(std::span<const double> log_scores);
  int used() const { return used_; }
  // Normalises and returns the best index with its posterior in *confidence; −1 (confidence 0, the
  // buffer −inf throughout) when no monitor was added or they rule out every event between them.
  int Finish(double* confidence);

 private:
  std::span<double> lp_;
  int used_ = 0;
};

// The product rule over the monitors whose code is kOk (ProductRule). No monitor usable → best -1.
class ProductFusion final : public Fusion {
 public:
  std::string name() const override { return "product"; }
  void Fuse(std::span<const MonitorAnswer> outputs, FusedVerdict& out) const override;
};

// log Σ exp(v), −inf for an empty span or all −inf.
double LogSumExp(std::span<const double> v);

// The plugins a pipeline runs. A new set (a different pointer) means new plugin objects.
struct MonitorSet {
  struct Entry {
    std::string name;
    std::shared_ptr<MonitorPlugin> plugin;
    // For a monitor that reads the feature stage (kNeedsFeatures): prefix[t - 1] scores the
    // first t of the T feature frames as the beginning of a longer sequence (the hmm plugin's
    // "anytime_frames": t, the same model), t = 1 … T − 1; empty when it has no such mode, and
    // it then sits out prefix verdicts. A monitor that reads samples is handed the prefix itself.
    std::vector<std::shared_ptr<MonitorPlugin>> prefix = {};
  };
  std::vector<Entry> monitors;
};
using MonitorSource = std::function<std::shared_ptr<const MonitorSet>()>;

// Detector settings from JSON (pmon.v1.DetectorConfig, docs/config.md): {"delta_t_s" or
// "delta_t_samples", "delta_f", "holdoff_samples" or "holdoff_s", "pretrigger_samples" or
// "pretrigger_s", "channel_x":"fx", "channel_y":"fy", "sample_rate_hz"}; keys absent keep
// `defaults`, times in seconds are converted at defaults.sample_rate_hz (or the JSON's
// sample_rate_hz). Unknown keys and bad values are INVALID_ARGUMENT naming the key. Implemented
// over the typed path (config.cc, DetectorFromMessage).
absl::StatusOr<DetectorConfig> ParseDetectorConfig(std::string_view json, DetectorConfig defaults);

// A contact state and its probability (a belief's top states).
struct StateProbability {
  int state = -1;
  double probability = 0.0;
};

// The monitor's own tracking of one window (a StateTracker fills it; absent without one).
// Fixed size, so that filling it allocates nothing.
struct BeliefSummary {
  static constexpr int kTop = 3;        // top states carried by a verdict
  bool tracked = false;                 // a StateTracker ran on this window
  int state = -1;                       // the hard state after the update (argmax)
  std::array<StateProbability, kTop> top{};  // most probable first; `top_count` valid
  int top_count = 0;
  double entropy_bits = 0.0;            // of the whole belief
  bool novelty_calibrated = false;      // false: novelty not computed (no calibration)
  double novelty = 0.0;                 // [0, 1]: how unlike the calibration windows
  double novelty_threshold = 1.0;       // unknown iff novelty > this
  bool unknown = false;                 // "none of these"
  int branch = 0;                       // 0 one change, 1 false alarm, 2 missed event
};

struct PipelineVerdict {
  std::uint64_t event_id = 0;  // 1, 2, … per pipeline; 0 for RecognizeWindow
  int from_state = -1;
  std::vector<int> admissible;  // event indices
  int event = -1;               // fused best event (task index), -1 none
  int new_state = -1;
  double confidence = 0.0;
  std::vector<MonitorAnswer> monitors;  // the monitors that ran, in the order they ran
  FusedVerdict fused;
  std::string fusion;
  std::string error;  // why there is no event
  std::int64_t trigger_stamp_ns = 0, window_start_stamp_ns = 0, window_end_stamp_ns = 0;
  std::int64_t features_ns = 0, recognize_ns = 0, fusion_ns = 0;
  BeliefSummary belief;
  // Early verdicts: a provisional verdict was scored on the first `samples_used` samples from
  // the trigger; a final one on the whole window (samples_used = the stage's samples_needed()).
  bool provisional = false;
  int samples_used = 0;
  int window_samples = 0;  // the stage's samples_needed() (0 for RecognizeWindow)
};

struct EventNotice {
  std::uint64_t event_id = 0;
  Trigger trigger;
  int state = -1;
};

// Scores one complete window with a set of guarded monitors and a fusion: the shared core of the
// stream pipeline and of one-shot recognition. `window` must hold the stage's samples_needed()
// samples from window.onset_index on; `features` receives stage.frames()·stage.dim() values.
// Checks the samples the stage reads are finite (else the verdict's error says which sample and
// axis, and no monitor runs). `always_run`: as for RecognizeInState below. `prefetch`: the
// admissible sets this window will also be scored against on this thread (RecognizeInState with
// the same features), handed to each monitor's Prefetch once the features are ready
// (window_prefetch.h); the caller drops them when done.
void RecognizeWindow(const TaskModel& task, int state, std::span<const Sample> window,
                     int onset_index, double sample_rate_hz, FeatureStage& stage,
                     std::span<const std::shared_ptr<GuardedMonitor>> monitors,
                     const Fusion& fusion, std::span<double> features, PipelineVerdict& out,
                     std::uint32_t always_run = 0,
                     std::span<const std::span<const int>> prefetch = {});

// The same core for a window whose features are computed already (`window.features` valid):
// the verdict of `state`'s admissible events. `always_run` (bit m: monitor m of `monitors`) names
// monitors that run even when a sequential policy would skip them (their answers appear in the
// verdict; the fusion decides without them). Used for the extra states a StateTracker scores.
void RecognizeInState(const TaskModel& task, int state, const EventWindow& window,
                      std::span<const std::shared_ptr<GuardedMonitor>> monitors,
                      const Fusion& fusion, std::uint32_t always_run, PipelineVerdict& out);

// Scores the first `samples` samples from the trigger of a window (samples < the stage's
// samples_needed()): the early verdicts' core, shared by the pipeline and the calibration.
// `window` is a buffer of onset_index + samples_needed() samples whose first onset_index +
// `samples` are real; the rest are overwritten with the last real one, so the stage can run
// (its frames from t = samples / frame length on are then not the event's and no monitor reads
// them). `prefix_monitors[t][m]` is what scores monitor m (the set's order, as `monitors`) with
// t frames complete: for a monitor that reads features its prefix scorer of t frames (null: it
// sits out, code kBadInput, as always at t = 0), for the others the monitor itself, handed the
// real samples only. The verdict's `samples_used` = samples. Allocation as RecognizeWindow.
void RecognizePrefix(const TaskModel& task, int state, std::span<Sample> window, int onset_index,
                     int samples, double sample_rate_hz, FeatureStage& stage,
                     std::span<const std::shared_ptr<GuardedMonitor>> monitors,
                     std::span<const std::vector<std::shared_ptr<GuardedMonitor>>> prefix_monitors,
                     const Fusion& fusion, std::span<double> features, PipelineVerdict& out);

// When to hand a prefix verdict out (early_verdict.h has the calibrated rule). Called on the
// pipeline's thread; must not allocate or throw.
// The rows RecognizePrefix takes, for a monitor set and its guards (same order): row t (t = 0 …
// frames − 1) holds, per monitor, a guard of its prefix scorer of t frames, null where it has
// none, or the monitor's own guard when it reads samples, not features.
std::vector<std::vector<std::shared_ptr<GuardedMonitor>>> MakePrefixGuards(
    const MonitorSet& set, std::span<const std::shared_ptr<GuardedMonitor>> guards, int frames);

class EarlyPolicy {
 public:
  virtual ~EarlyPolicy() = default;
  // Samples from the trigger, ascending, each below the window's samples_needed().
  virtual std::span<const int> Checkpoints() const = 0;
  // `prefix` was scored at checkpoint `index`: true hands it out as provisional. The policy may
  // fill prefix.belief's novelty fields (what the provisional verdict then carries).
  virtual bool Fires(int index, PipelineVerdict& prefix) const = 0;
};

// Keeps a pipeline's contact state from the windows' verdicts (belief/window_belief.h is the one
// implementation: a forward filter over the contact network with a novelty score). Without one,
// the state moves to each fused event's target. Called by the pipeline on its caller's thread.
class StateTracker {
 public:
  virtual ~StateTracker() = default;
  // Bit m: monitor m of `set` runs in every window (e.g. the ones a novelty score reads). Asked
  // once per window; must not allocate.
  virtual std::uint32_t AlwaysRun(const MonitorSet& set) const = 0;
  // The states, other than `window_state`, to score the same window in before Update (a view
  // valid until the next call).
  virtual std::span<const int> ExtraStates(int window_state) = 0;
  // `verdict` (the window state's) and `extra[i]` (scored in ExtraStates()[i]) → fills
  // verdict.belief and returns the state the next window is opened in. Must not allocate.
  virtual int Update(PipelineVerdict& verdict, std::span<const PipelineVerdict> extra) = 0;
  // A state given from outside (ContactStateUpdate): certainty.
  virtual void SetCertain(int state) = 0;
  // The controller commands a motion now (Pipeline::NotifyMotionStart): the samples stamped after
  // `after_stamp_ns` (the last one pushed; INT64_MIN before any) belong to it; `primitive`: one
  // of the task's event primitives (else a transfer or its press). Default: nothing.
  virtual void MotionStarted(std::int64_t after_stamp_ns, bool primitive) {
    (void)after_stamp_ns;
    (void)primitive;
  }
};

class Pipeline {
 public:
  struct Sink {
    std::function<void(const EventNotice&)> on_event;
    std::function<void(PipelineVerdict&&)> on_verdict;
  };

  // `task`, `fusion` and `tracker` (optional) must outlive the pipeline. Errors: invalid detector
  // config (INVALID_ARGUMENT naming the field), hold-off shorter than the window, sample rates of
  // detector and pipeline that differ, initial_state out of range. With a tracker, every window is
  // also scored in the tracker's ExtraStates (features computed once) and the tracker chooses the
  // next window's state; SetState tells it too.
  static absl::StatusOr<std::unique_ptr<Pipeline>> Create(const TaskModel* task,
                                                          DetectorConfig detector,
                                                          std::unique_ptr<FeatureStage> stage,
                                                          MonitorSource monitors,
                                                          const Fusion* fusion, int initial_state,
                                                          StateTracker* tracker = nullptr);

  // Feeds samples (already validated: finite where present, stamps increasing). Calls the sink
  // for every trigger and every completed window, in order, on the calling thread.
  void Push(std::span<const Sample> samples, const Sink& sink);

  // Sets the contact state (e.g. the controller's ground truth or a reset). INVALID_ARGUMENT if out
  // of range. The detector follows the pipeline's state, set here or moved by a verdict
  // (EventDetector::SetContactState: its delta_f_by_state and channels_by_state). A window already open is scored against the state it was opened in, and its verdict
  // then leaves the state as set here (the newer information).
  absl::Status SetState(int state);
  int state() const { return state_; }
  // The controller commands a motion now, before the Push of its first sample
  // (EventDetector::NotifyMotionStart: no trigger for the detector's motion_blank_samples; the
  // tracker's MotionStarted). `primitive`: an event's primitive, not a transfer or its press. An
  // open window stays open.
  void NotifyMotionStart(bool primitive = true) {
    detector_.NotifyMotionStart();
    if (tracker_)
      tracker_->MotionStarted(
          ring_.size() > 0 ? ring_.back().stamp_ns : std::numeric_limits<std::int64_t>::min(),
          primitive);
  }
  // Early verdicts from the next window on (nullptr: none). `policy` must outlive its use.
  void SetEarlyPolicy(const EarlyPolicy* policy);

  std::int64_t samples() const { return samples_; }
  std::int64_t events() const { return next_event_id_ - 1; }
  std::int64_t gaps() const { return ring_.gaps(); }
  std::int64_t missing_samples() const { return ring_.missing_samples(); }
  bool window_open() const { return open_; }
  // The samples the last verdict was scored on (empty before the first; valid until the next
  // window closes) — for the monitor's status page.
  std::span<const Sample> last_window() const { return last_window_; }

 private:
  Pipeline(const TaskModel* task, DetectorConfig detector, std::unique_ptr<FeatureStage> stage,
           MonitorSource monitors, const Fusion* fusion, int initial_state,
           StateTracker* tracker);
  void RefreshMonitors();
  void CloseWindow(const Sink& sink);
  void Checkpoint(int elapsed, const Sink& sink);  // early verdicts of the open window

  const TaskModel* task_;
  DetectorConfig detector_config_;
  EventDetector detector_;
  std::unique_ptr<FeatureStage> stage_;
  MonitorSource source_;
  const Fusion* fusion_;
  StateTracker* tracker_;
  std::vector<PipelineVerdict> extra_;  // one per state: reused, so their buffers are kept
  // The admissible events of the window's state and the extra states: one Prefetch per monitor
  // (window_prefetch.h), so an out-of-process monitor scores them all in one round trip.
  std::vector<std::span<const int>> prefetch_sets_;
  std::shared_ptr<const MonitorSet> set_;
  std::vector<std::shared_ptr<GuardedMonitor>> guards_;
  // prefix_guards_[t][m]: what scores monitor m with t frames complete (RecognizePrefix).
  std::vector<std::vector<std::shared_ptr<GuardedMonitor>>> prefix_guards_;
  const EarlyPolicy* early_ = nullptr;       // the open window's (taken when it opened)
  const EarlyPolicy* early_next_ = nullptr;  // SetEarlyPolicy's, from the next window on
  int next_checkpoint_ = 0;                  // index into early_->Checkpoints()
  bool provisional_sent_ = false;
  PipelineVerdict prefix_;                   // reused: its buffers keep their capacity
  std::vector<Sample> prefix_window_;
  std::vector<double> prefix_features_;
  SampleRing ring_;
  std::vector<Sample> window_;
  std::span<const Sample> last_window_;  // into window_
  std::vector<double> features_;
  int state_;
  int window_state_ = -1;
  bool open_ = false;
  bool state_set_while_open_ = false;
  int remaining_ = 0;  // samples still needed to complete the open window
  int onset_in_window_ = 0;
  Trigger trigger_;
  std::uint64_t open_id_ = 0;
  std::uint64_t next_event_id_ = 1;
  std::int64_t samples_ = 0;
};

}  // namespace pmon
