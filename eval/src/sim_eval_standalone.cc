// pmon eval: whole simulated trials streamed with no state updates — the monitor keeping track on
// its own (sim_eval_standalone.h, docs/standalone.md).
#include "sim_eval_standalone.h"

#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>

#include "pmon/belief/window_belief.h"
#include "pmon/framework/features.h"
#include "pmon/framework/status.h"
#include "pmon/geometry/transfer.h"
#include "pmon/sim/cell.h"
#include "pmon/sim/chain.h"
#include "pmon/sim/generator.h"

namespace pmon::eval::internal {
namespace {


// A labelled change is answered by the first trigger from kBeforeS before its onset (the
// detector's ΔT derivative can fire a little early on a hard impact) to kAfterS after it (a soft
// separation triggers up to ~0.27 s late on line, docs/demo.md).
constexpr double kBeforeS = 0.15;
constexpr double kAfterS = 0.35;
constexpr int kBatch = 10;  // samples per Push: the DEC's chunk

struct Change {
  std::int64_t stamp;
  int from, to, event;  // event −1: not a task event
};

std::string StateName(const TaskModel& task, int s) {
  return s >= 0 ? task.state(s).name() : std::string("?");
}

}  // namespace

namespace {

struct Trial {
  std::vector<Sample> samples;
  std::vector<int> labels;  // the labelled contact state per sample (−1: not a task state)
  bool reached = false;
};

absl::StatusOr<std::vector<Trial>> Simulate(const TaskModel& task, std::uint64_t seed, int trials) {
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
    Trial& tr = out[t];
    co.on_sample = [&tr](const Sample& s, int state) {
      tr.samples.push_back(s);
      tr.labels.push_back(state);
    };
    auto params = sim::DrawScenario(go, 0, t, 0);
    params.set_speed_scale(1.0);
    auto chain =
        sim::RunChain(**cell, plan, geometry::PrimitiveStartPose(task, plan.front()), params, co);
    if (!chain.ok()) return chain.status();
    tr.reached = chain->reached;
  }
  return out;
}

// Streams every trial through a fresh pipeline (the monitor alone, never told the state) and
// scores each labelled change against the first unused verdict triggered near its onset.
absl::Status Score(const TaskModel& task, const SimEvalConfig& config, double rate_hz,
                   const std::vector<Trial>& trials, const std::shared_ptr<const MonitorSet>& set,
                   const Fusion& fusion,
                   const std::shared_ptr<const novelty::MonitorNovelty>& novelty,
                   const belief::BeliefOptions& bo, const belief::WindowBeliefOptions& wo,
                   StandaloneEval* r) {
  // The demo's detector (demo/include/pmon/demo/run.h): ΔF 20 N/s, hold-off 340 samples, the
  // window from `pretrigger` samples before the trigger.
  DetectorConfig det;
  det.sample_rate_hz = rate_hz;
  det.delta_f = 20.0;
  det.holdoff_samples = 340;
  det.pretrigger_samples = config.pretrigger;
  for (std::size_t t = 0; t < trials.size(); ++t) {
    const std::vector<Sample>& samples = trials[t].samples;
    const std::vector<int>& labels = trials[t].labels;
    ++r->trials;
    r->trials_reached += trials[t].reached ? 1 : 0;
    std::vector<Change> changes;
    int last = labels.empty() ? -1 : labels.front();
    for (std::size_t i = 1; i < labels.size(); ++i) {
      if (labels[i] < 0 || labels[i] == last) continue;
      if (last >= 0)
        changes.push_back(
            {samples[i].stamp_ns, last, labels[i], task.EventBetween(last, labels[i])});
      last = labels[i];
    }
    PMON_ASSIGN_OR_RETURN(auto stage, MakeFeatureStage(config.features_json, rate_hz));
    PMON_ASSIGN_OR_RETURN(belief::WindowBelief wb, belief::WindowBelief::Create(task, bo, wo));
    wb.SetNovelty(novelty);
    PMON_ASSIGN_OR_RETURN(auto pipe, Pipeline::Create(
                                         &task, det, std::move(stage), [set] { return set; },
                                         &fusion, task.initial_state(), &wb));
    std::vector<PipelineVerdict> verdicts;
    Pipeline::Sink sink;
    sink.on_verdict = [&](PipelineVerdict&& v) { verdicts.push_back(std::move(v)); };
    for (std::size_t i = 0; i < samples.size(); i += kBatch) {
      pipe->Push(std::span(samples).subspan(i, std::min<std::size_t>(kBatch, samples.size() - i)),
                 sink);
    }
    std::vector<char> used(verdicts.size(), 0);
    std::string line =
        "trial " + std::to_string(t) + (trials[t].reached ? "" : " (chain failed)") + ":";
    bool prev_wrong = false;
    for (const Change& c : changes) {
      ++r->events;
      int hit = -1;
      for (std::size_t j = 0; j < verdicts.size(); ++j) {
        const double dt = static_cast<double>(verdicts[j].trigger_stamp_ns - c.stamp) * 1e-9;
        if (!used[j] && dt >= -kBeforeS && dt <= kAfterS) {
          hit = static_cast<int>(j);
          break;
        }
      }
      const std::string truth = c.event >= 0
                                    ? task.event(c.event).name()
                                    : StateName(task, c.from) + "->" + StateName(task, c.to);
      bool right = false;
      if (hit < 0) {
        ++r->no_verdict;
        line += " " + truth + "?";
      } else {
        used[hit] = 1;
        const PipelineVerdict& v = verdicts[hit];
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
  }
  return absl::OkStatus();
}

}  // namespace

StandaloneEval RunStandalone(const TaskModel& task, const SimEvalConfig& config, double rate_hz,
                             std::uint64_t seed, std::uint64_t calibration_seed, int trials,
                             std::shared_ptr<const MonitorSet> set,
                             std::shared_ptr<const FusionModel> fusion_model,
                             std::shared_ptr<const novelty::MonitorNovelty> novelty,
                             const std::function<void(std::string_view)>& progress) {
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
  auto cal = Simulate(task, calibration_seed, trials);
  if (!cal.ok()) {
    r.note = "calibration trials: " + std::string(cal.status().message());
    return r;
  }
  double best = -1;
  for (double p_fa : {0.02, 0.1, 0.3, 0.5}) {
    for (double p_miss : {0.01, 0.1, 0.3}) {
      for (double none : {0.0, 0.05, 0.2}) {
        StandaloneEval c;
        const belief::BeliefOptions bo{.p_false_alarm = p_fa, .p_missed = p_miss};
        const belief::WindowBeliefOptions wo{.none_evidence = none};
        if (auto s = Score(task, config, rate_hz, *cal, set, fusion, novelty, bo, wo, &c);
            !s.ok()) {
          r.note = "calibration trials: " + std::string(s.message());
          return r;
        }
        char buf[160];
        std::snprintf(buf, sizeof buf,
                      "  p_false_alarm %.2f, p_missed %.2f, none_evidence %.2f: %.1f %% right",
                      p_fa, p_miss, none, 100 * c.accuracy());
        say(buf);
        if (c.accuracy() > best) {
          best = c.accuracy();
          r.p_false_alarm = p_fa;
          r.p_missed = p_miss;
          r.none_evidence = none;
          r.calibration_accuracy = c.accuracy();
        }
      }
    }
  }
  say("standalone: " + std::to_string(trials) + " test trials (seed " + std::to_string(seed) + ")");
  auto test = Simulate(task, seed, trials);
  if (!test.ok()) {
    r.note = "trials: " + std::string(test.status().message());
    return r;
  }
  if (auto s = Score(task, config, rate_hz, *test, set, fusion, novelty,
                     {.p_false_alarm = r.p_false_alarm, .p_missed = r.p_missed},
                     {.none_evidence = r.none_evidence}, &r);
      !s.ok()) {
    r.note = "trials: " + std::string(s.message());
    return r;
  }
  r.ran = true;
  for (const auto& l : r.trial_lines) say(l);
  char buf[240];
  std::snprintf(buf, sizeof buf,
                "standalone: %d trials (seed %llu), %d changes, %d right (%.1f %%), %d false "
                "triggers; p_false_alarm %.2f p_missed %.2f none_evidence %.2f chosen on seed %llu "
                "(%.1f %%)",
                r.trials, static_cast<unsigned long long>(seed), r.events, r.right,
                100.0 * r.accuracy(), r.false_triggers, r.p_false_alarm, r.p_missed,
                r.none_evidence, static_cast<unsigned long long>(calibration_seed),
                100 * r.calibration_accuracy);
  say(buf);
  return r;
}

nlohmann::ordered_json StandaloneJson(const StandaloneEval& s) {
  nlohmann::ordered_json j;
  j["ran"] = s.ran;
  if (!s.note.empty()) j["note"] = s.note;
  if (!s.ran) return j;
  j["accuracy"] = s.accuracy();
  j["state_accuracy"] = s.state_accuracy();
  j["seed"] = s.seed;
  j["trials"] = s.trials;
  j["trials_reached"] = s.trials_reached;
  j["events"] = s.events;
  j["right"] = s.right;
  j["no_verdict"] = s.no_verdict;
  j["false_triggers"] = s.false_triggers;
  j["false_triggers_moving_the_state"] = s.false_trigger_moved;
  j["unknown_verdicts"] = s.unknown;
  j["wrong"] = s.wrong;
  j["recovered_at_next_event"] = s.recovered;
  j["trials_detail"] = s.trial_lines;
  j["calibration_seed"] = s.calibration_seed;
  j["p_false_alarm"] = s.p_false_alarm;
  j["p_missed"] = s.p_missed;
  j["none_evidence"] = s.none_evidence;
  j["calibration_accuracy"] = s.calibration_accuracy;
  return j;
}

std::string StandaloneTable(const StandaloneEval& s) {
  std::ostringstream os;
  if (s.ran) {
    os << "\nstandalone (whole trials, no state updates, seed " << s.seed << "): " << s.right << "/"
       << s.events << " changes right (" << Fmt("%.1f %%", 100 * s.accuracy())
       << "), hard state right " << Fmt("%.1f %%", 100 * s.state_accuracy()) << ", "
       << s.false_triggers << " false triggers (" << s.false_trigger_moved << " moved the state), "
       << s.recovered << " of " << s.wrong << " wrong recovered at the next change\n";
    for (const auto& l : s.trial_lines) os << "  " << l << "\n";
  }
  return os.str();
}

}  // namespace pmon::eval::internal
