// pmon eval: whole simulated trials streamed with no state updates — the monitor keeping track on
// its own (sim_eval_standalone.h, docs/standalone.md).
#include "sim_eval_standalone.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>

#include "pmon/belief/window_belief.h"
#include "pmon/eval/augment.h"
#include "pmon/framework/features.h"
#include "pmon/framework/sensor_batch.h"
#include "pmon/framework/fusion_calibration.h"
#include "pmon/framework/status.h"
#include "pmon/geometry/transfer.h"
#include "pmon/novelty/no_change.h"
#include "pmon/sim/cell.h"
#include "pmon/sim/chain.h"
#include "pmon/sim/generator.h"

namespace pmon::eval::internal {
namespace {

// A labelled change is answered by the first unused verdict whose window holds its onset (the
// primitive's start loads the contact and can trigger up to ~0.35 s before the onset, as in the
// DEC, whose verdict for a primitive is its first trigger: the window still holds the event), or
// whose trigger follows the onset by at most kAfterS (a soft separation triggers up to ~0.27 s
// late on line, docs/demo.md).
constexpr double kAfterS = 0.35;
constexpr int kBatch = 10;  // samples per Push: the DEC's chunk
// Shifted copies of each training window (samples): pmon demo's --train-window-offsets (the
// on-line trigger of a soft event wanders by about this much, docs/demo.md).
constexpr std::array<int, 6> kOnlineWindowOffsets = {-75, -50, -25, 25, 50, 75};
// Collecting the no-change model's windows, the pipeline is told the labelled state this long
// before each batch: longer than a change's trigger can follow it (kAfterS), shorter than a
// transfer (≥ quiet_s).
constexpr double kTellLagS = 0.4;

struct Change {
  std::int64_t stamp;
  int from, to, event;  // event −1: not a task event
};

std::string StateName(const TaskModel& task, int s) {
  return s >= 0 ? task.state(s).name() : std::string("?");
}

// The demo's detector (demo/include/pmon/demo/run.h): ΔF 20 N/s, hold-off 340 samples, the
// window from `pretrigger` samples before the trigger. The trial recorder waits for it to be
// quiet before each primitive, the streamed pipeline runs it.
DetectorConfig Detector(const SimEvalConfig& config, double rate_hz) {
  DetectorConfig det;
  det.sample_rate_hz = rate_hz;
  det.delta_f = 20.0;
  det.holdoff_samples = 340;
  det.pretrigger_samples = config.pretrigger;
  return det;
}

}  // namespace

namespace {

struct Trial {
  std::vector<Sample> samples;
  std::vector<int> labels;  // the labelled contact state per sample (−1: not a task state)
  std::vector<sim::ChainStep> steps;
  // The samples at which a commanded motion starts, ascending, and whether it is a primitive
  // (else a transfer; the DEC sends a MotionStart for each, and one for the transfer's press,
  // which the chain's steps do not time).
  std::vector<std::pair<std::size_t, bool>> motion_starts;
  bool reached = false;
};

// The first sample at or after `t_s` (cell time, s).
std::size_t SampleAt(const std::vector<Sample>& samples, double t_s) {
  const auto ns = static_cast<std::int64_t>(std::llround(t_s * 1e9));
  return static_cast<std::size_t>(
      std::lower_bound(samples.begin(), samples.end(), ns,
                       [](const Sample& a, std::int64_t v) { return a.stamp_ns < v; }) -
      samples.begin());
}

// Whole runs of the task's trajectory, recorded. Like the DEC (kTransfer), the recorder holds each
// transfer until the detector has been quiet for ChainOptions::quiet_s, so that the primitive's
// event finds the streamed detector armed.
// Scenarios first_trial, first_trial + 1, … of `seed`.
absl::StatusOr<std::vector<Trial>> Simulate(const TaskModel& task, const DetectorConfig& det,
                                            std::uint64_t seed, int trials, int first_trial = 0) {
  sim::GeneratorOptions go;
  go.seed = seed;
  go.approach_angle_rad = 0;
  go.angle_jitter_rad = 0;
  auto cell = sim::Cell::Create(task, sim::DrawScenario(go, 0, 0, 0));
  if (!cell.ok()) return cell.status();
  const std::vector<int> plan(task.trajectory().begin(), task.trajectory().end());
  if (plan.empty()) return absl::FailedPreconditionError("the task has no trajectory");
  std::vector<Trial> out(trials);
  for (int t = 0; t < trials; ++t) {
    sim::ChainOptions co;  // the transfer law's defaults (pmon simulate --chain)
    co.quiet_detector = det;
    Trial& tr = out[t];
    co.on_sample = [&tr](const Sample& s, int state) {
      tr.samples.push_back(s);
      tr.labels.push_back(state);
    };
    auto params = sim::DrawScenario(go, 0, first_trial + t, 0);
    params.set_speed_scale(1.0);
    auto chain =
        sim::RunChain(**cell, plan, geometry::PrimitiveStartPose(task, plan.front()), params, co);
    if (!chain.ok()) return chain.status();
    tr.reached = chain->reached;
    tr.steps = std::move(chain->steps);
    for (const sim::ChainStep& st : tr.steps) {
      if (st.primitive_start_s < 0) continue;
      tr.motion_starts.push_back({SampleAt(tr.samples, st.primitive_start_s - st.transfer_s), false});
      tr.motion_starts.push_back({SampleAt(tr.samples, st.primitive_start_s), true});
    }
  }
  return out;
}

// Each provoked event of each trial as a record-hold example (pmon simulate --record-hold): from
// kChainHoldS before the primitive's start (the end of the transfer's press) to kChainPostS after
// the labelled onset, motion_start_index at the primitive's start. So the monitors learn the
// windows a controller that moves like the chain sees (its transfers, its stop of the rotation at
// the contact), not only those of the generator's single primitives.
constexpr double kChainHoldS = 0.7, kChainPostS = 1.0;
constexpr int kChainFirstTrial = 1000;  // chained training scenarios: apart from the scored ones

void AppendChainExamples(const TaskModel& task, const std::vector<Trial>& trials, double rate_hz,
                         const std::string& tag, Dataset* d) {
  const auto hold = static_cast<std::size_t>(std::lround(kChainHoldS * rate_hz));
  const auto post = static_cast<std::size_t>(std::lround(kChainPostS * rate_hz));
  for (std::size_t t = 0; t < trials.size(); ++t) {
    const Trial& tr = trials[t];
    const std::size_t n = tr.samples.size();
    for (std::size_t k = 0; k < tr.steps.size(); ++k) {
      const sim::ChainStep& st = tr.steps[k];
      if (st.event < 0 || st.primitive_start_s < 0) continue;
      const std::string& name = task.event(st.event).name();
      if (std::find(d->header.event_names().begin(), d->header.event_names().end(), name) ==
          d->header.event_names().end())
        continue;  // an event the dataset does not cover
      const std::size_t ms = SampleAt(tr.samples, st.primitive_start_s);
      std::size_t on = ms;
      while (on < n && tr.labels[on] == st.from_state) ++on;
      if (on >= n || tr.labels[on] != task.event_to(st.event) || ms < hold) continue;
      const std::size_t first = ms - hold, last = std::min(n, on + post);
      pmon::v1::EventExample ex;
      ex.set_event(name);
      ex.set_from_state(task.state(task.event_from(st.event)).name());
      ex.set_to_state(task.state(task.event_to(st.event)).name());
      ex.set_onset_index(static_cast<int>(on - first));
      ex.set_motion_start_index(static_cast<int>(ms - first));
      ex.set_id(tag + "-trial" + std::to_string(t) + "-step" + std::to_string(k));
      ex.set_trial(tag + "-trial" + std::to_string(t));
      auto* b = ex.mutable_samples();
      b->set_frame_id(task.proto().wrench_frame());
      AppendSamples(std::span<const Sample>(tr.samples.data() + first, last - first), b);
      d->examples.push_back(std::move(ex));
    }
  }
}

// The labelled contact changes of a trial.
std::vector<Change> Changes(const TaskModel& task, const Trial& trial) {
  std::vector<Change> changes;
  const std::vector<int>& labels = trial.labels;
  int last = labels.empty() ? -1 : labels.front();
  for (std::size_t i = 1; i < labels.size(); ++i) {
    if (labels[i] < 0 || labels[i] == last) continue;
    if (last >= 0)
      changes.push_back(
          {trial.samples[i].stamp_ns, last, labels[i], task.EventBetween(last, labels[i])});
    last = labels[i];
  }
  return changes;
}

// Per change, the index of the verdict that answers it (−1: none): the first one not used by an
// earlier change whose window holds the onset or whose trigger follows it within kAfterS.
std::vector<int> Match(const std::vector<Change>& changes,
                       const std::vector<PipelineVerdict>& verdicts) {
  std::vector<int> hit(changes.size(), -1);
  std::vector<char> used(verdicts.size(), 0);
  for (std::size_t c = 0; c < changes.size(); ++c) {
    for (std::size_t j = 0; j < verdicts.size(); ++j) {
      const double dt = static_cast<double>(verdicts[j].trigger_stamp_ns - changes[c].stamp) * 1e-9;
      const bool holds = verdicts[j].window_start_stamp_ns <= changes[c].stamp &&
                         changes[c].stamp < verdicts[j].window_end_stamp_ns;
      if (!used[j] && (holds || (dt >= 0 && dt <= kAfterS))) {
        hit[c] = static_cast<int>(j);
        used[j] = 1;
        break;
      }
    }
  }
  return hit;
}

// Streams one trial through a fresh pipeline with `tracker` (may be null), announcing each of the
// trial's motion starts before the batch that holds it (Pipeline::NotifyMotionStart, as the DEC's
// MotionStart). `told_lag` ≥ 0: before every batch the pipeline is told the labelled state of
// `told_lag` samples earlier (so a window opened by a change's trigger, early or up to kAfterS
// late, is scored in the change's source state); < 0: never told.
absl::StatusOr<std::vector<PipelineVerdict>> Stream(const TaskModel& task,
                                                    const SimEvalConfig& config, double rate_hz,
                                                    const Trial& trial,
                                                    const std::shared_ptr<const MonitorSet>& set,
                                                    const Fusion& fusion, StateTracker* tracker,
                                                    int told_lag) {
  PMON_ASSIGN_OR_RETURN(auto stage, MakeFeatureStage(config.features_json, rate_hz));
  PMON_ASSIGN_OR_RETURN(
      auto pipe, Pipeline::Create(
                     &task, Detector(config, rate_hz), std::move(stage), [set] { return set; },
                     &fusion, task.initial_state(), tracker));
  std::vector<PipelineVerdict> verdicts;
  Pipeline::Sink sink;
  sink.on_verdict = [&](PipelineVerdict&& v) { verdicts.push_back(std::move(v)); };
  const std::vector<Sample>& samples = trial.samples;
  std::size_t next_motion = 0;
  for (std::size_t i = 0; i < samples.size(); i += kBatch) {
    for (; next_motion < trial.motion_starts.size() &&
           trial.motion_starts[next_motion].first < i + kBatch;
         ++next_motion)
      pipe->NotifyMotionStart(trial.motion_starts[next_motion].second);
    if (told_lag >= 0) {
      const int told = trial.labels[i >= static_cast<std::size_t>(told_lag) ? i - told_lag : 0];
      if (told >= 0 && told != pipe->state()) PMON_RETURN_IF_ERROR(pipe->SetState(told));
    }
    pipe->Push(std::span(samples).subspan(i, std::min<std::size_t>(kBatch, samples.size() - i)),
               sink);
  }
  return verdicts;
}

// The no-change model's data (novelty/no_change.h) from trials streamed with the state told:
// the shortfall, in the state the window was scored in, of every verdict that answers a change
// from that state (event) and of every verdict that answers none (no change); and the measured
// share of triggers that answer no change (the filter's p_false_alarm).
struct NoChangeData {
  std::vector<double> none, event;
  int triggers = 0, false_triggers = 0;
  int told_events = 0, told_right = 0;  // changes answered in their source state; named right
};

absl::Status CollectNoChange(const TaskModel& task, const SimEvalConfig& config, double rate_hz,
                             const std::vector<Trial>& trials,
                             const std::shared_ptr<const MonitorSet>& set, const Fusion& fusion,
                             const novelty::MonitorNovelty& novelty, NoChangeData* d) {
  const int lag = static_cast<int>(std::lround(kTellLagS * rate_hz));
  for (const Trial& trial : trials) {
    const std::vector<Change> changes = Changes(task, trial);
    PMON_ASSIGN_OR_RETURN(std::vector<PipelineVerdict> verdicts,
                          Stream(task, config, rate_hz, trial, set, fusion, nullptr, lag));
    const std::vector<int> hit = Match(changes, verdicts);
    std::vector<int> answers(verdicts.size(), -1);  // the change a verdict answers
    for (std::size_t c = 0; c < changes.size(); ++c) {
      if (hit[c] >= 0) answers[hit[c]] = static_cast<int>(c);
    }
    for (std::size_t j = 0; j < verdicts.size(); ++j) {
      const PipelineVerdict& v = verdicts[j];
      if (v.from_state < 0) continue;
      const double u = novelty.Shortfall(v.monitors, task.Admissible(v.from_state));
      ++d->triggers;
      if (answers[j] < 0) {
        ++d->false_triggers;
        d->none.push_back(u);
      } else if (changes[answers[j]].from == v.from_state) {
        d->event.push_back(u);
        ++d->told_events;
        d->told_right += v.event == changes[answers[j]].event;
      }
    }
  }
  return absl::OkStatus();
}

constexpr int kPictureStride = 5;  // trace samples per picture point

void KeepPicture(const TaskModel& task, const Trial& trial, const std::vector<Change>& changes,
                 const std::vector<PipelineVerdict>& verdicts, StandaloneEval::Picture* p) {
  *p = {};
  if (trial.samples.empty()) return;
  const std::int64_t t0 = trial.samples.front().stamp_ns;
  auto secs = [t0](std::int64_t ns) { return static_cast<double>(ns - t0) * 1e-9; };
  for (std::size_t i = 0; i < trial.samples.size(); i += kPictureStride) {
    const Sample& s = trial.samples[i];
    p->t.push_back(secs(s.stamp_ns));
    p->fx.push_back(s.wrench[kFx]);
    p->fy.push_back(s.wrench[kFy]);
    p->tz.push_back(s.wrench[kTz]);
    p->truth.push_back(trial.labels[i]);
  }
  for (const Change& c : changes) {
    p->change_t.push_back(secs(c.stamp));
    p->change_name.push_back(c.event >= 0 ? task.event(c.event).name() : "?");
  }
  for (int s = 0; s < task.num_states(); ++s) p->state_names.push_back(task.state(s).name());
  const std::vector<int> hit = Match(changes, verdicts);
  for (std::size_t j = 0; j < verdicts.size(); ++j) {
    const BeliefSummary& b = verdicts[j].belief;
    p->verdict_t.push_back(secs(verdicts[j].window_end_stamp_ns));
    std::vector<double> row(task.num_states(), 0.0);
    for (int k = 0; k < b.top_count; ++k) row[b.top[k].state] = b.top[k].probability;
    p->belief.push_back(std::move(row));
    p->answered.push_back(std::find(hit.begin(), hit.end(), static_cast<int>(j)) != hit.end());
  }
}

// Streams every trial through a fresh pipeline (the monitor alone, never told the state) and
// scores each labelled change against the verdict that answers it (Match).
absl::Status Score(const TaskModel& task, const SimEvalConfig& config, double rate_hz,
                   const std::vector<Trial>& trials, const std::shared_ptr<const MonitorSet>& set,
                   const Fusion& fusion,
                   const std::shared_ptr<const novelty::MonitorNovelty>& novelty,
                   const std::shared_ptr<const novelty::NoChangeModel>& no_change,
                   const belief::BeliefOptions& bo, const belief::WindowBeliefOptions& wo,
                   StandaloneEval* r) {
  for (std::size_t t = 0; t < trials.size(); ++t) {
    const std::vector<Sample>& samples = trials[t].samples;
    const std::vector<int>& labels = trials[t].labels;
    ++r->trials;
    r->trials_reached += trials[t].reached ? 1 : 0;
    const std::vector<Change> changes = Changes(task, trials[t]);
    PMON_ASSIGN_OR_RETURN(belief::WindowBelief wb, belief::WindowBelief::Create(task, bo, wo));
    wb.SetNovelty(novelty);
    wb.SetNoChange(no_change);
    PMON_ASSIGN_OR_RETURN(std::vector<PipelineVerdict> verdicts,
                          Stream(task, config, rate_hz, trials[t], set, fusion, &wb, -1));
    const std::vector<int> hit = Match(changes, verdicts);
    std::vector<char> used(verdicts.size(), 0);
    std::string line =
        "trial " + std::to_string(t) + (trials[t].reached ? "" : " (chain failed)") + ":";
    bool prev_wrong = false;
    for (std::size_t ci = 0; ci < changes.size(); ++ci) {
      const Change& c = changes[ci];
      ++r->events;
      const int hit_j = hit[ci];
      const std::string truth = c.event >= 0
                                    ? task.event(c.event).name()
                                    : StateName(task, c.from) + "->" + StateName(task, c.to);
      bool right = false;
      if (hit_j < 0) {
        ++r->no_verdict;
        line += " " + truth + "?";
      } else {
        used[hit_j] = 1;
        const PipelineVerdict& v = verdicts[hit_j];
        right = c.event >= 0 && v.event == c.event;
        r->right += right;
        const bool state_ok = v.belief.state == c.to;
        r->state_right += right && state_ok;
        line += " " + truth +
                (right ? "+"
                       : "-(" + (v.event >= 0 ? task.event(v.event).name() : std::string("none")) +
                             ")");
        if (!state_ok) line += "[" + StateName(task, v.belief.state) + "]";
        if (v.belief.unknown) line += "!";
      }
      if (!right) ++r->wrong;
      if (prev_wrong && right) ++r->recovered;
      prev_wrong = !right;
    }
    for (std::size_t j = 0; j < verdicts.size(); ++j) {
      r->unknown += verdicts[j].belief.unknown;
      if (used[j]) continue;
      ++r->false_triggers;
      int truth = -1;  // the true state when the false trigger's window closed
      for (std::size_t i = 0; i < samples.size(); ++i) {
        if (samples[i].stamp_ns > verdicts[j].window_end_stamp_ns) break;
        if (labels[i] >= 0) truth = labels[i];
      }
      if (verdicts[j].belief.state != truth) ++r->false_trigger_moved;
    }
    r->trial_lines.push_back(line);
    if (t == 0) KeepPicture(task, trials[t], changes, verdicts, &r->picture);
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<OnlineMonitors> TrainOnline(const TaskModel& task, const SimEvalConfig& config,
                                           double rate_hz, const Dataset& train,
                                           const Dataset& calibration,
                                           const std::vector<std::string>& monitors,
                                           const PluginLoader& loader,
                                           const FusionOptions& fusion_options, double lambda_us,
                                           const ChainTraining& chain) {
  const DetectorConfig det = Detector(config, rate_hz);
  PMON_ASSIGN_OR_RETURN(auto stage, MakeFeatureStage(config.features_json, rate_hz));
  OnlineMonitors out;
  Dataset train_plus, calibration_plus;
  const Dataset* train_set = &train;
  const Dataset* calibration_set = &calibration;
  if (chain.trials > 0) {
    train_plus = train;
    calibration_plus = calibration;
    PMON_ASSIGN_OR_RETURN(auto tt, Simulate(task, det, chain.train_seed, chain.trials,
                                            kChainFirstTrial));
    PMON_ASSIGN_OR_RETURN(auto ct, Simulate(task, det, chain.calibration_seed, chain.trials,
                                            kChainFirstTrial));
    AppendChainExamples(task, tt, rate_hz, "chain-train", &train_plus);
    AppendChainExamples(task, ct, rate_hz, "chain-calibration", &calibration_plus);
    out.chain_train_examples = static_cast<int>(train_plus.examples.size() - train.examples.size());
    out.chain_calibration_examples =
        static_cast<int>(calibration_plus.examples.size() - calibration.examples.size());
    train_set = &train_plus;
    calibration_set = &calibration_plus;
  }
  WindowPlacement train_placement{
      .detector = &det,
      .extra_offsets = {kOnlineWindowOffsets.begin(), kOnlineWindowOffsets.end()}};
  PMON_ASSIGN_OR_RETURN(WindowSet tw, BuildWindows(*train_set, task, *stage, config.pretrigger,
                                                   train_placement, &out.train_at_onset));
  PMON_ASSIGN_OR_RETURN(WindowSet cw, BuildWindows(*calibration_set, task, *stage, config.pretrigger,
                                                   WindowPlacement{.detector = &det}));
  out.train_windows = static_cast<int>(tw.windows.size());
  out.calibration_windows = static_cast<int>(cw.windows.size());
  std::vector<LabelledWindow> train_windows = tw.windows;
  PMON_ASSIGN_OR_RETURN(AugmentedWindows aug,
                        AugmentWithNoise(train_windows, *stage, config.augment_noise, config.seed));
  train_windows.insert(train_windows.end(), aug.windows.begin(), aug.windows.end());
  out.set = std::make_shared<MonitorSet>();
  std::vector<std::vector<MonitorAnswer>> answers;
  for (const std::string& name : monitors) {
    PMON_ASSIGN_OR_RETURN(LoadedPlugin loaded, loader.LoadByName(name));
    GuardedMonitor mon(loaded.plugin);
    const auto cit = config.monitor_config.find(name);
    const std::string conf = cit == config.monitor_config.end() ? "{}" : cit->second;
    PMON_RETURN_IF_ERROR(mon.Configure(conf, task));
    if (mon.info().needs_training)
      PMON_RETURN_IF_ERROR(mon.Train(TrainingSet{train_windows}).status());
    answers.push_back(RecognizeEach(mon, task, cw.windows));
    out.set->monitors.push_back({name, loaded.plugin});
  }
  PMON_ASSIGN_OR_RETURN(FusionCalibration fc,
                        CalibrateFusion(task, monitors, answers, cw.windows, fusion_options));
  if (lambda_us > 0) PMON_RETURN_IF_ERROR(fc.model.SolvePolicy(lambda_us));
  out.fusion = std::make_shared<const FusionModel>(std::move(fc.model));
  std::vector<int> state, event;
  for (const LabelledWindow& w : cw.windows) {
    event.push_back(w.event);
    state.push_back(task.event_from(w.event));
  }
  if (auto n = novelty::MonitorNovelty::Fit(task, monitors, answers, state, event); n.ok())
    out.novelty = std::make_shared<const novelty::MonitorNovelty>(*std::move(n));
  return out;
}

StandaloneEval RunStandalone(const TaskModel& task, const SimEvalConfig& config, double rate_hz,
                             std::uint64_t seed, std::uint64_t calibration_seed, int trials,
                             const OnlineMonitors& online,
                             const std::function<void(std::string_view)>& progress) {
  const std::shared_ptr<const MonitorSet> set = online.set;
  const std::shared_ptr<const FusionModel>& fusion_model = online.fusion;
  const std::shared_ptr<const novelty::MonitorNovelty>& novelty = online.novelty;
  StandaloneEval r;
  r.seed = seed;
  r.calibration_seed = calibration_seed;
  auto say = [&](const std::string& s) {
    if (progress) progress(s);
  };
  std::vector<std::string> names;
  for (const auto& e : set->monitors) names.push_back(e.name);
  std::optional<PolicyFusion> policy;
  if (fusion_model) {
    auto p = PolicyFusion::Create(fusion_model, {PolicyKind::kController}, names);
    if (!p.ok()) {
      r.note = "fusion: " + std::string(p.status().message());
      return r;
    }
    policy.emplace(*std::move(p));
  }
  ProductFusion product;
  const Fusion& fusion = policy ? static_cast<const Fusion&>(*policy) : product;

  // The filter's false-alarm prior and no-change level, chosen on trials of the calibration seed.
  say("standalone: " + std::to_string(trials) + " calibration trials (seed " +
      std::to_string(calibration_seed) + ")");
  auto cal = Simulate(task, Detector(config, rate_hz), calibration_seed, trials);
  if (!cal.ok()) {
    r.note = "calibration trials: " + std::string(cal.status().message());
    return r;
  }
  // The no-change model and the measured false-trigger share, from the calibration trials
  // streamed with the state told.
  std::shared_ptr<const novelty::NoChangeModel> no_change;
  double measured_p_fa = 0;
  if (novelty) {
    NoChangeData d;
    if (auto s = CollectNoChange(task, config, rate_hz, *cal, set, fusion, *novelty, &d); !s.ok()) {
      r.note = "calibration trials: " + std::string(s.message());
      return r;
    }
    r.calibration_triggers = d.triggers;
    r.calibration_false_triggers = d.false_triggers;
    if (auto m = novelty::NoChangeModel::Fit(d.none, d.event); m.ok()) {
      no_change = std::make_shared<const novelty::NoChangeModel>(*std::move(m));
      r.no_change = no_change->Describe();
    } else {
      r.no_change = "none: " + std::string(m.status().message());
    }
    measured_p_fa = d.triggers ? static_cast<double>(d.false_triggers) / d.triggers : 0.0;
    r.calibration_told_events = d.told_events;
    r.calibration_told_right = d.told_right;
    say("standalone: " + r.no_change + "; " + std::to_string(d.false_triggers) + " of " +
        std::to_string(d.triggers) + " calibration triggers answer no change; told the state, " +
        std::to_string(d.told_right) + " of " + std::to_string(d.told_events) +
        " changes named right");
  }
  struct Candidate {
    double p_fa, p_miss, none;
    bool model;
    double after_change;  // WindowBeliefOptions::after_change_none_evidence
  };
  // Every setting without the one-change-per-motion rule first (a tie keeps it off).
  std::vector<Candidate> grid;
  for (double after : {0.0, 1.0, 10.0, 100.0}) {
    for (double p_fa : {0.02, 0.1, 0.3, 0.5}) {
      for (double p_miss : {0.01, 0.1, 0.3}) {
        for (double none : {0.0, 0.05, 0.2}) grid.push_back({p_fa, p_miss, none, false, after});
      }
    }
    if (no_change) {
      // The measured false-trigger share (capped so that one change keeps some prior) and two
      // smaller priors.
      for (double p_fa : {0.3, 0.5, std::min(measured_p_fa, 0.8)}) {
        for (double p_miss : {0.01, 0.1, 0.3}) grid.push_back({p_fa, p_miss, 0.0, true, after});
      }
    }
  }
  double best = -1;
  for (const Candidate& g : grid) {
    StandaloneEval c;
    const belief::BeliefOptions bo{.p_false_alarm = g.p_fa, .p_missed = g.p_miss};
    const belief::WindowBeliefOptions wo{.none_evidence = g.none,
                                         .after_change_none_evidence = g.after_change};
    if (auto s = Score(task, config, rate_hz, *cal, set, fusion, novelty,
                       g.model ? no_change : nullptr, bo, wo, &c);
        !s.ok()) {
      r.note = "calibration trials: " + std::string(s.message());
      return r;
    }
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "  p_false_alarm %.2f, p_missed %.2f, %s, after a change in the motion %.0f: "
                  "%.1f %% right, hard state %.1f %%",
                  g.p_fa, g.p_miss,
                  g.model ? "no-change model" : Fmt("none_evidence %.2f", g.none).c_str(),
                  g.after_change,
                  100 * c.accuracy(), 100 * c.state_accuracy());
    say(buf);
    if (c.accuracy() > best) {
      best = c.accuracy();
      r.p_false_alarm = g.p_fa;
      r.p_missed = g.p_miss;
      r.none_evidence = g.none;
      r.no_change_used = g.model;
      r.after_change_none_evidence = g.after_change;
      r.calibration_accuracy = c.accuracy();
    }
  }
  say("standalone: " + std::to_string(trials) + " test trials (seed " + std::to_string(seed) + ")");
  auto test = Simulate(task, Detector(config, rate_hz), seed, trials);
  if (!test.ok()) {
    r.note = "trials: " + std::string(test.status().message());
    return r;
  }
  if (auto s = Score(task, config, rate_hz, *test, set, fusion, novelty,
                     r.no_change_used ? no_change : nullptr,
                     {.p_false_alarm = r.p_false_alarm, .p_missed = r.p_missed},
                     {.none_evidence = r.none_evidence,
                      .after_change_none_evidence = r.after_change_none_evidence},
                     &r);
      !s.ok()) {
    r.note = "trials: " + std::string(s.message());
    return r;
  }
  r.ran = true;
  for (const auto& l : r.trial_lines) say(l);
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "standalone: %d trials (seed %llu), %d changes, %d right (%.1f %%), %d false "
                "triggers; p_false_alarm %.2f p_missed %.2f none_evidence %.2f after a change in "
                "the motion %.0f chosen on seed %llu (%.1f %%)",
                r.trials, static_cast<unsigned long long>(seed), r.events, r.right,
                100.0 * r.accuracy(), r.false_triggers, r.p_false_alarm, r.p_missed,
                r.none_evidence, r.after_change_none_evidence,
                static_cast<unsigned long long>(calibration_seed), 100 * r.calibration_accuracy);
  say(buf);
  return r;
}

}  // namespace pmon::eval::internal
