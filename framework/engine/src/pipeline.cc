#include "pmon/framework/pipeline.h"

#include <array>
#include <chrono>
#include <cmath>
#include <limits>

#include "pmon/framework/status.h"

namespace pmon {
namespace {

constexpr double kNegInf = -std::numeric_limits<double>::infinity();

std::int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

double LogSumExp(std::span<const double> v) {
  double top = kNegInf;
  for (double x : v) top = std::max(top, x);
  if (!std::isfinite(top)) return top;  // empty, all −inf (or +inf)
  double sum = 0.0;
  for (double x : v) sum += std::exp(x - top);
  return top + std::log(sum);
}

MonitorAnswer MakeAnswer(RecognizeCode code, const Recognition& r, std::int64_t compute_ns) {
  MonitorAnswer a;
  a.code = code;
  a.log_scores.assign(r.log_scores.begin(), r.log_scores.end());
  a.compute_ns = compute_ns;
  if (code == RecognizeCode::kOk && r.best >= 0 &&
      r.best < static_cast<int>(r.log_scores.size())) {
    a.best = r.best;
    a.confidence = r.confidence;
  }
  return a;
}

ProductRule::ProductRule(std::span<double> log_posterior) : lp_(log_posterior) {
  std::fill(lp_.begin(), lp_.end(), 0.0);
}

bool ProductRule::Add(std::span<const double> log_scores) {
  if (log_scores.size() != lp_.size()) return false;
  for (double s : log_scores) {
    if (std::isnan(s)) return false;
  }
  const double lse = LogSumExp(log_scores);
  if (!std::isfinite(lse)) return false;  // no usable posterior from this monitor
  for (std::size_t i = 0; i < lp_.size(); ++i) lp_[i] += log_scores[i] - lse;
  ++used_;
  return true;
}

int ProductRule::Finish(double* confidence) {
  *confidence = 0.0;
  const double z = used_ > 0 ? LogSumExp(lp_) : kNegInf;
  if (!std::isfinite(z)) {  // no monitor, or the monitors rule out every event between them
    std::fill(lp_.begin(), lp_.end(), kNegInf);
    return -1;
  }
  int best = -1;
  double top = kNegInf;
  for (std::size_t i = 0; i < lp_.size(); ++i) {
    lp_[i] -= z;
    if (lp_[i] > top) {
      top = lp_[i];
      best = static_cast<int>(i);
    }
  }
  *confidence = std::exp(top);
  return best;
}

void ProductFusion::Fuse(std::span<const MonitorAnswer> outputs, FusedVerdict& out) const {
  ProductRule rule(out.log_posterior);
  for (const MonitorAnswer& o : outputs) {
    if (o.code == RecognizeCode::kOk) rule.Add(o.log_scores);
  }
  out.monitors_used = rule.used();
  out.best = rule.Finish(&out.confidence);
}

namespace {

// The verdict's frame: states, admissible set, stamps. False (with out.error) when the state has
// no admissible event.
bool StartVerdict(const TaskModel& task, int state, std::span<const Sample> window,
                  const Fusion& fusion, PipelineVerdict& out) {
  out.from_state = state;
  out.new_state = state;
  out.event = -1;
  out.confidence = 0.0;
  out.error.clear();
  out.fusion = fusion.name();
  const std::span<const int> admissible = task.Admissible(state);
  out.admissible.assign(admissible.begin(), admissible.end());
  if (!window.empty()) {
    out.window_start_stamp_ns = window.front().stamp_ns;
    out.window_end_stamp_ns = window.back().stamp_ns;
  }
  if (admissible.empty()) {
    out.error = "state '" + task.state(state).name() + "' has no admissible events";
    return false;
  }
  return true;
}

// The verdict of a window no monitor ran on (StartVerdict leaves out.monitors to RunMonitors,
// which reuses its elements and their buffers).
void NoMonitors(PipelineVerdict& out) { out.monitors.clear(); }

// Monitors, fusion and the verdict's event over a frame StartVerdict made; t1 = when the features
// were ready (for the timings).
// A null monitors[m] sits out (code kBadInput, named after base[m]).
void RunMonitors(const TaskModel& task, int state, const EventWindow& ew,
                 std::span<const std::shared_ptr<GuardedMonitor>> monitors, const Fusion& fusion,
                 std::uint32_t always_run, std::int64_t t1, PipelineVerdict& out,
                 std::span<const std::shared_ptr<GuardedMonitor>> base = {}) {
  const std::span<const int> admissible = task.Admissible(state);
  const std::size_t n = admissible.size();
  constexpr int kMaxSlots = 32;  // monitors beyond this many are never tracked in `slot`
  std::array<int, kMaxSlots> slot;  // index into out.monitors, -1 until run
  slot.fill(-1);
  out.monitors.reserve(monitors.size());  // never reallocates: run's references stay valid
  // The answers of the previous window are reused in place (their buffers keep their capacity);
  // `used` of them are this window's, the rest are cut off at the end.
  std::size_t used = 0;
  auto run = [&](int m) -> const MonitorAnswer& {
    if (m < kMaxSlots && slot[m] >= 0) return out.monitors[slot[m]];
    if (m < kMaxSlots) slot[m] = static_cast<int>(used);
    MonitorAnswer& r = used < out.monitors.size() ? out.monitors[used] : out.monitors.emplace_back();
    ++used;
    r.code = RecognizeCode::kNotTrained;
    r.faulted = false;
    r.fault.clear();
    r.best = -1;
    r.confidence = 0.0;
    r.log_scores.assign(n, kNegInf);
    if (!monitors[m]) {
      r.name = static_cast<std::size_t>(m) < base.size() ? base[m]->info().name : std::string();
      r.code = RecognizeCode::kBadInput;
      r.compute_ns = 0;
      return r;
    }
    GuardedMonitor& g = *monitors[m];
    r.name = g.info().name;
    Recognition rec{std::span<double>(r.log_scores)};
    const std::int64_t m0 = NowNs();
    r.code = g.Recognize(ew, admissible, rec);
    r.compute_ns = rec.compute_ns > 0 ? rec.compute_ns : NowNs() - m0;
    r.faulted = g.faulted();
    if (r.faulted) r.fault = g.fault();
    if (r.code == RecognizeCode::kOk && rec.best >= 0 && rec.best < static_cast<int>(n)) {
      r.best = rec.best;
      r.confidence = rec.confidence;
    }
    return r;
  };
  out.fused.log_posterior.assign(n, kNegInf);
  out.fused.best = -1;
  out.fused.confidence = 0.0;
  out.fused.monitors_used = 0;
  std::int64_t t2 = 0;
  if (fusion.sequential()) {
    fusion.Decide(state, static_cast<int>(monitors.size()), std::cref(run), out.fused);
    t2 = NowNs();
    out.recognize_ns = 0;
    for (std::size_t i = 0; i < used; ++i) out.recognize_ns += out.monitors[i].compute_ns;
    out.fusion_ns = t2 - t1 - out.recognize_ns;
    for (std::size_t m = 0; m < monitors.size() && m < 32; ++m) {
      if (always_run >> m & 1u) run(static_cast<int>(m));
    }
    out.monitors.resize(used);
  } else {
    for (std::size_t m = 0; m < monitors.size(); ++m) run(static_cast<int>(m));
    out.monitors.resize(used);
    t2 = NowNs();
    out.recognize_ns = t2 - t1;
    fusion.FuseInState(state, out.monitors, out.fused);  // all ran, in set order
    out.fusion_ns = NowNs() - t2;
  }
  if (out.fused.best >= 0) {
    out.event = admissible[out.fused.best];
    out.new_state = task.event_to(out.event);
    out.confidence = out.fused.confidence;
  } else if (monitors.empty()) {
    out.error = "no monitor loaded";
  } else {
    out.error = "no monitor gave an answer (";
    for (std::size_t m = 0; m < out.monitors.size(); ++m) {
      out.error +=
          (m ? ", " : "") + out.monitors[m].name + ": " + RecognizeCodeName(out.monitors[m].code);
    }
    out.error += ")";
  }
}

}  // namespace

void RecognizeWindow(const TaskModel& task, int state, std::span<const Sample> window,
                     int onset_index, double sample_rate_hz, FeatureStage& stage,
                     std::span<const std::shared_ptr<GuardedMonitor>> monitors,
                     const Fusion& fusion, std::span<double> features, PipelineVerdict& out,
                     std::uint32_t always_run, std::span<const std::span<const int>> prefetch) {
  // A state without events still gets its features (a StateTracker may score other states).
  const bool has_events = StartVerdict(task, state, window, fusion, out);
  const int needed = stage.samples_needed();
  const int before = stage.samples_before();
  if (onset_index < 0 || static_cast<int>(window.size()) - onset_index < needed) {
    if (!has_events) return NoMonitors(out);  // its error stands
    out.error = "window has " + std::to_string(window.size() - std::max(onset_index, 0)) +
                " samples from the onset; the feature stage needs " + std::to_string(needed);
    return NoMonitors(out);
  }
  if (onset_index < before) {
    if (!has_events) return NoMonitors(out);  // its error stands
    out.error = "window has " + std::to_string(onset_index) +
                " samples before the onset; the feature stage needs " + std::to_string(before);
    return NoMonitors(out);
  }
  const int frames = stage.frames(), dim = stage.dim();
  const std::int64_t t0 = NowNs();
  stage.Compute(window.subspan(onset_index - before), features);
  const std::int64_t t1 = NowNs();
  out.features_ns = t1 - t0;
  if (!has_events) return NoMonitors(out);
  for (int i = 0; i < frames * dim; ++i) {
    if (!std::isfinite(features[i])) {
      out.error = "feature " + std::to_string(i % dim) + " of frame " + std::to_string(i / dim) +
                  " is not finite: a channel the '" + stage.name() +
                  "' stage reads is missing (NaN) in the window";
      return NoMonitors(out);
    }
  }
  EventWindow ew;
  ew.samples = window;
  ew.onset_index = onset_index;
  ew.sample_rate_hz = sample_rate_hz;
  ew.features = FeatureView{features.data(), frames, dim};
  if (!prefetch.empty()) {
    for (const auto& g : monitors) {
      if (g) g->Prefetch(ew, prefetch);
    }
  }
  RunMonitors(task, state, ew, monitors, fusion, always_run, t1, out);
}

void RecognizeInState(const TaskModel& task, int state, const EventWindow& window,
                      std::span<const std::shared_ptr<GuardedMonitor>> monitors,
                      const Fusion& fusion, std::uint32_t always_run, PipelineVerdict& out) {
  if (!StartVerdict(task, state, window.samples, fusion, out)) return NoMonitors(out);
  out.features_ns = 0;
  RunMonitors(task, state, window, monitors, fusion, always_run, NowNs(), out);
}

void RecognizePrefix(const TaskModel& task, int state, std::span<Sample> window, int onset_index,
                     int samples, double sample_rate_hz, FeatureStage& stage,
                     std::span<const std::shared_ptr<GuardedMonitor>> monitors,
                     std::span<const std::vector<std::shared_ptr<GuardedMonitor>>> prefix_monitors,
                     const Fusion& fusion, std::span<double> features, PipelineVerdict& out) {
  const int needed = stage.samples_needed();
  const int before = stage.samples_before();
  const int real = onset_index + samples;
  const bool has_events = StartVerdict(task, state, window.first(real), fusion, out);
  out.provisional = true;
  out.samples_used = samples;
  out.window_samples = stage.samples_needed();
  if (!has_events) return NoMonitors(out);
  if (samples < 1 || samples >= needed || onset_index < before ||
      static_cast<int>(window.size()) < onset_index + needed) {
    out.error = "prefix of " + std::to_string(samples) + " samples: outside 1 … " +
                std::to_string(needed - 1) + " or the window buffer is short";
    return NoMonitors(out);
  }
  for (int i = real; i < onset_index + needed; ++i) window[i] = window[real - 1];
  const int frames = stage.frames(), dim = stage.dim();
  const int t = std::min(frames - 1, samples / (needed / frames));
  if (t >= static_cast<int>(prefix_monitors.size())) {
    out.error = "no prefix scorers for " + std::to_string(t) + " frames";
    return NoMonitors(out);
  }
  const std::int64_t t0 = NowNs();
  stage.Compute(window.subspan(onset_index - before), features);
  const std::int64_t t1 = NowNs();
  out.features_ns = t1 - t0;
  for (int i = 0; i < t * dim; ++i) {
    if (!std::isfinite(features[i])) {
      out.error = "feature " + std::to_string(i % dim) + " of frame " + std::to_string(i / dim) +
                  " is not finite";
      return NoMonitors(out);
    }
  }
  EventWindow ew;
  ew.samples = window.first(real);
  ew.onset_index = onset_index;
  ew.sample_rate_hz = sample_rate_hz;
  ew.features = FeatureView{features.data(), frames, dim};
  RunMonitors(task, state, ew, prefix_monitors[t], fusion, 0, t1, out, monitors);
}

absl::StatusOr<std::unique_ptr<Pipeline>> Pipeline::Create(
    const TaskModel* task, DetectorConfig detector, std::unique_ptr<FeatureStage> stage,
    MonitorSource monitors, const Fusion* fusion, int initial_state, StateTracker* tracker) {
  if (!task || !stage || !fusion || !monitors) {
    return absl::InvalidArgumentError("pipeline: task, stage, monitors and fusion are required");
  }
  PMON_RETURN_IF_ERROR(ValidateDetectorConfig(detector));
  if (detector.holdoff_samples < stage->samples_needed()) {
    return InvalidField("detector.holdoff_samples", detector.holdoff_samples,
                        ">= the feature stage's window (" +
                            std::to_string(stage->samples_needed()) +
                            " samples), so that one event yields one window");
  }
  if (detector.pretrigger_samples < 0) {
    return InvalidField("detector.pretrigger_samples", detector.pretrigger_samples, ">= 0");
  }
  if (detector.pretrigger_samples < stage->samples_before()) {
    return InvalidField("detector.pretrigger_samples", detector.pretrigger_samples,
                        ">= the samples the feature stage reads before the trigger (" +
                            std::to_string(stage->samples_before()) + ")");
  }
  if (initial_state < 0 || initial_state >= task->num_states()) {
    return InvalidField("initial_state", initial_state,
                        "0 <= state < " + std::to_string(task->num_states()));
  }
  return std::unique_ptr<Pipeline>(
      new Pipeline(task, detector, std::move(stage), std::move(monitors), fusion, initial_state,
                   tracker));
}

Pipeline::Pipeline(const TaskModel* task, DetectorConfig detector,
                   std::unique_ptr<FeatureStage> stage, MonitorSource monitors,
                   const Fusion* fusion, int initial_state, StateTracker* tracker)
    : task_(task),
      detector_config_(detector),
      detector_(detector),
      stage_(std::move(stage)),
      source_(std::move(monitors)),
      fusion_(fusion),
      tracker_(tracker),
      extra_(tracker ? static_cast<std::size_t>(task->num_states()) : 0),
      prefix_window_(
          static_cast<std::size_t>(detector.pretrigger_samples + stage_->samples_needed())),
      prefix_features_(static_cast<std::size_t>(stage_->frames()) * stage_->dim()),
      ring_(static_cast<std::size_t>(detector.pretrigger_samples + stage_->samples_needed()),
            std::llround(1e9 / detector.sample_rate_hz)),
      window_(static_cast<std::size_t>(detector.pretrigger_samples + stage_->samples_needed())),
      features_(static_cast<std::size_t>(stage_->frames()) * stage_->dim()),
      state_(initial_state) {
  prefetch_sets_.reserve(extra_.size());
  detector_.SetContactState(task_->state(state_).name());
}

void Pipeline::SetEarlyPolicy(const EarlyPolicy* policy) { early_next_ = policy; }

absl::Status Pipeline::SetState(int state) {
  if (state < 0 || state >= task_->num_states()) {
    return InvalidField("state", state, "0 <= state < " + std::to_string(task_->num_states()));
  }
  state_ = state;
  detector_.SetContactState(task_->state(state_).name());
  state_set_while_open_ = open_;
  if (tracker_) tracker_->SetCertain(state);
  return absl::OkStatus();
}

void Pipeline::RefreshMonitors() {
  std::shared_ptr<const MonitorSet> now = source_();
  if (now == set_) return;
  set_ = std::move(now);
  guards_.clear();
  prefix_guards_.clear();
  if (!set_) return;
  for (const auto& e : set_->monitors) {
    guards_.push_back(std::make_shared<GuardedMonitor>(e.plugin));
  }
  prefix_guards_ = MakePrefixGuards(*set_, guards_, stage_->frames());
}

std::vector<std::vector<std::shared_ptr<GuardedMonitor>>> MakePrefixGuards(
    const MonitorSet& set, std::span<const std::shared_ptr<GuardedMonitor>> guards, int frames) {
  std::vector<std::vector<std::shared_ptr<GuardedMonitor>>> rows(
      static_cast<std::size_t>(std::max(frames, 0)));
  for (std::size_t m = 0; m < set.monitors.size() && m < guards.size(); ++m) {
    const MonitorSet::Entry& e = set.monitors[m];
    const bool features = guards[m]->info().needs & kNeedsFeatures;
    for (int t = 0; t < frames; ++t) {
      std::shared_ptr<GuardedMonitor> g;
      if (!features) {
        g = guards[m];
      } else if (t >= 1 && t - 1 < static_cast<int>(e.prefix.size()) && e.prefix[t - 1]) {
        g = std::make_shared<GuardedMonitor>(e.prefix[t - 1]);
      }
      rows[t].push_back(std::move(g));
    }
  }
  return rows;
}

void Pipeline::Push(std::span<const Sample> samples, const Sink& sink) {
  for (const Sample& s : samples) {
    ring_.Push(s);
    ++samples_;
    std::optional<Trigger> t = detector_.Push(s);
    if (open_) {
      if (--remaining_ == 0) {
        CloseWindow(sink);
      } else if (early_) {
        Checkpoint(stage_->samples_needed() - remaining_, sink);
      }
      continue;
    }
    if (!t) continue;
    open_ = true;
    trigger_ = *t;
    window_state_ = state_;
    state_set_while_open_ = false;
    open_id_ = next_event_id_++;
    onset_in_window_ =
        std::min<int>(detector_config_.pretrigger_samples, static_cast<int>(ring_.size()) - 1);
    remaining_ = stage_->samples_needed() - 1;
    early_ = early_next_;
    next_checkpoint_ = 0;
    provisional_sent_ = false;
    if (sink.on_event) sink.on_event(EventNotice{open_id_, trigger_, window_state_});
    if (remaining_ == 0) {
      CloseWindow(sink);
    } else if (early_) {
      Checkpoint(1, sink);
    }
  }
}

void Pipeline::Checkpoint(int elapsed, const Sink& sink) {
  const std::span<const int> at = early_->Checkpoints();
  if (provisional_sent_ || next_checkpoint_ >= static_cast<int>(at.size()) ||
      at[next_checkpoint_] != elapsed) {
    return;
  }
  const int index = next_checkpoint_++;
  RefreshMonitors();
  const std::size_t len = static_cast<std::size_t>(onset_in_window_ + stage_->samples_needed());
  std::span<Sample> window(prefix_window_.data(), len);
  ring_.CopyLatest(window.first(static_cast<std::size_t>(onset_in_window_ + elapsed)));
  RecognizePrefix(*task_, window_state_, window, onset_in_window_, elapsed,
                  detector_config_.sample_rate_hz, *stage_, guards_, prefix_guards_, *fusion_,
                  prefix_features_, prefix_);
  prefix_.event_id = open_id_;
  prefix_.trigger_stamp_ns = trigger_.stamp_ns;
  if (prefix_.event < 0 || !early_->Fires(index, prefix_)) return;
  provisional_sent_ = true;
  if (sink.on_verdict) sink.on_verdict(PipelineVerdict(prefix_));
}

void Pipeline::CloseWindow(const Sink& sink) {
  open_ = false;
  RefreshMonitors();
  const std::size_t len = static_cast<std::size_t>(onset_in_window_ + stage_->samples_needed());
  std::span<Sample> window(window_.data(), len);
  ring_.CopyLatest(window);
  last_window_ = window;
  PipelineVerdict v;
  v.event_id = open_id_;
  v.trigger_stamp_ns = trigger_.stamp_ns;
  v.samples_used = stage_->samples_needed();
  v.window_samples = v.samples_used;
  // The verdict keeps exactly the monitors its policy ran (a sequential policy saves their
  // compute); only the extra states the tracker asks for also run what it reads (AlwaysRun: may
  // change between windows with a new calibration, so asked per window).
  const std::uint32_t always_run = tracker_ && set_ ? tracker_->AlwaysRun(*set_) : 0;
  // The tracker's extra states are known before the window is scored: with them, the window's
  // state and theirs go to each out-of-process monitor as one request (window_prefetch.h).
  std::span<const int> extra_states;
  prefetch_sets_.clear();
  if (tracker_) {
    extra_states = tracker_->ExtraStates(window_state_);
    extra_states = extra_states.first(std::min(extra_states.size(), extra_.size()));
    if (!extra_states.empty()) {
      prefetch_sets_.push_back(task_->Admissible(window_state_));
      for (int s : extra_states) prefetch_sets_.push_back(task_->Admissible(s));
    }
  }
  RecognizeWindow(*task_, window_state_, window, onset_in_window_, detector_config_.sample_rate_hz,
                  *stage_, guards_, *fusion_, features_, v, 0, prefetch_sets_);
  int next = v.event >= 0 ? v.new_state : -1;
  if (tracker_) {
    bool features_ok = true;  // RecognizeWindow computed them (the window is always complete)
    for (double f : features_) features_ok = features_ok && std::isfinite(f);
    std::size_t n_extra = 0;
    if (features_ok) {
      EventWindow ew;
      ew.samples = window;
      ew.onset_index = onset_in_window_;
      ew.sample_rate_hz = detector_config_.sample_rate_hz;
      ew.features = FeatureView{features_.data(), stage_->frames(), stage_->dim()};
      for (int s : extra_states) {
        if (n_extra >= extra_.size()) break;
        RecognizeInState(*task_, s, ew, guards_, *fusion_, always_run, extra_[n_extra++]);
      }
    }
    next = tracker_->Update(v, std::span<const PipelineVerdict>(extra_.data(), n_extra));
  }
  if (!prefetch_sets_.empty()) {
    for (const auto& g : guards_) {
      if (g) g->DropPrefetch();
    }
  }
  // A state set while the window was open (e.g. the controller's ground truth) is newer than this
  // verdict and stands.
  if (next >= 0 && !state_set_while_open_) {
    state_ = next;
    detector_.SetContactState(task_->state(state_).name());  // its delta_f_by_state
  }
  if (sink.on_verdict) sink.on_verdict(std::move(v));
}

}  // namespace pmon
