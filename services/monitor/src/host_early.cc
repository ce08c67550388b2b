// MonitorHost, early-verdict half (early_rule.h): the plugins' prefix scorers, the stopping rule
// fitted at Calibrate, and a stream's gate.
#include <cmath>
#include <limits>

#include "pmon/framework/status.h"
#include "pmon/monitor/early_rule.h"
#include "pmon/monitor/monitor_host.h"

namespace pmon::monitor {
namespace {

constexpr double kNegInf = -std::numeric_limits<double>::infinity();

}  // namespace

std::string EarlyRule::Describe(double sample_rate_hz) const {
  std::string d = rule.Describe(sample_rate_hz);
  int with = 0;
  for (const auto& n : novelty) with += n ? 1 : 0;
  return d + " (prefix novelty at " + std::to_string(with) + " of " +
         std::to_string(novelty.size()) + " checkpoints)";
}

std::span<const int> EarlyGate::Checkpoints() const {
  return rule_ ? std::span<const int>(rule_->samples) : std::span<const int>();
}

bool EarlyGate::Fires(int index, PipelineVerdict& prefix) const {
  if (!rule_ || !rule_->rule.Fires(index, Margin(prefix.fused))) return false;
  const auto& nov = rule_->novelty[static_cast<std::size_t>(index)];
  if (!nov) return true;
  const double n = nov->Score(prefix.monitors, prefix.admissible);
  BeliefSummary& b = prefix.belief;
  b.novelty_calibrated = !std::isnan(n);
  b.novelty = b.novelty_calibrated ? n : 0.0;
  b.novelty_threshold = nov->threshold();
  b.unknown = b.novelty_calibrated && nov->IsUnknown(n);
  return !b.unknown;
}

std::vector<std::shared_ptr<MonitorPlugin>> MonitorHost::PrefixScorersLocked(HostedPlugin& h) {
  if (h.prefix_of == h.plugin) return h.prefix;
  h.prefix_of = h.plugin;
  h.prefix.clear();
  absl::StatusOr<std::unique_ptr<FeatureStage>> stage = MakeStage();
  // Out of process each scorer would be a process of its own: prefixes stay in process only.
  if (!stage.ok() || !(h.info.needs & kNeedsFeatures) || !config_.early.enabled ||
      config_.isolation.mode != IsolationMode::kInProcess) {
    return h.prefix;
  }
  GuardedMonitor base(h.plugin);
  if (!base.trained()) return h.prefix;
  absl::StatusOr<std::string> blob = base.SaveModel();
  if (!blob.ok()) return h.prefix;
  for (int t = 1; t < (*stage)->frames(); ++t) {
    absl::StatusOr<LoadedPlugin> lp = LoadPluginInstance(loader_, h.name, config_.isolation);
    if (!lp.ok()) break;
    GuardedMonitor g(lp->plugin);
    google::protobuf::Struct config = h.config;
    (*config.mutable_fields())["anytime_frames"].set_number_value(t);
    // A plugin without an anytime mode refuses the key: it sits out the prefixes.
    if (!ConfigurePlugin(g, config, task_).ok() || !g.LoadModel(*blob).ok()) break;
    h.prefix.push_back(lp->plugin);
  }
  if (static_cast<int>(h.prefix.size()) != (*stage)->frames() - 1) h.prefix.clear();
  return h.prefix;
}

absl::StatusOr<std::shared_ptr<const EarlyRule>> FitEarlyRule(
    const TaskModel& task, const MonitorSet& set, std::span<const std::string> names,
    std::span<const LabelledWindow> windows, FeatureStage& stage, const Fusion& fusion,
    double sample_rate_hz, const EarlyOptions& options) {
  const int needed = stage.samples_needed();
  for (std::size_t c = 0; c < options.checkpoints.size(); ++c) {
    if (options.checkpoints[c] >= needed) {
      return InvalidField("--early-checkpoints[" + std::to_string(c) + "]", options.checkpoints[c],
                          "below the feature stage's window (" + std::to_string(needed) +
                              " samples after the trigger)");
    }
  }
  std::vector<std::shared_ptr<GuardedMonitor>> guards;
  for (const auto& e : set.monitors) guards.push_back(std::make_shared<GuardedMonitor>(e.plugin));
  const auto rows = MakePrefixGuards(set, guards, stage.frames());
  const std::size_t nc = options.checkpoints.size(), nw = windows.size(), nm = guards.size();
  std::vector<int> state(nw), event(nw);
  for (std::size_t i = 0; i < nw; ++i) {
    event[i] = windows[i].event;
    state[i] = task.event_from(windows[i].event);
  }
  // answers[c][m][i] (MonitorNovelty's layout) and the fused outcome per checkpoint and window.
  std::vector<std::vector<std::vector<MonitorAnswer>>> answers(
      nc, std::vector<std::vector<MonitorAnswer>>(nm, std::vector<MonitorAnswer>(nw)));
  std::vector<std::vector<PrefixOutcome>> outcomes(nc, std::vector<PrefixOutcome>(nw));
  std::vector<Sample> buffer;
  std::vector<double> features(static_cast<std::size_t>(stage.frames()) * stage.dim());
  const ProductFusion all;  // batch: every monitor runs, in set order; fused below
  PipelineVerdict v;
  for (std::size_t i = 0; i < nw; ++i) {
    const EventWindow& w = windows[i].window;
    if (static_cast<int>(w.samples.size()) < w.onset_index + needed) continue;
    for (std::size_t c = 0; c < nc; ++c) {
      buffer.assign(w.samples.begin(), w.samples.begin() + w.onset_index + needed);
      RecognizePrefix(task, state[i], buffer, w.onset_index, options.checkpoints[c], sample_rate_hz,
                      stage, guards, rows, all, features, v);
      if (v.monitors.size() != nm) continue;  // no event could be scored
      for (std::size_t m = 0; m < nm; ++m) answers[c][m][i] = v.monitors[m];
      FusedVerdict f;
      f.log_posterior.assign(v.admissible.size(), kNegInf);
      if (fusion.sequential()) {
        fusion.Decide(
            state[i], static_cast<int>(nm),
            [&](int m) -> const MonitorAnswer& { return v.monitors[m]; }, f);
      } else {
        fusion.FuseInState(state[i], v.monitors, f);
      }
      PrefixOutcome& o = outcomes[c][i];
      o.margin = Margin(f);
      o.correct = f.best >= 0 && v.admissible[f.best] == event[i];
    }
  }
  auto rule = std::make_shared<EarlyRule>();
  rule->samples = options.checkpoints;
  for (std::size_t c = 0; c < nc; ++c) {
    absl::StatusOr<novelty::MonitorNovelty> nov =
        novelty::MonitorNovelty::Fit(task, names, answers[c], state, event,
                                     {.false_alarm_rate = novelty::kDefaultFalseAlarmRate});
    if (nov.ok()) {
      std::vector<MonitorAnswer> one(nm);
      for (std::size_t i = 0; i < nw; ++i) {
        for (std::size_t m = 0; m < nm; ++m) one[m] = answers[c][m][i];
        outcomes[c][i].eligible = !nov->IsUnknown(nov->Score(one, task.Admissible(state[i])));
      }
      rule->novelty.emplace_back(*std::move(nov));
    } else {
      rule->novelty.emplace_back(std::nullopt);
    }
  }
  PMON_ASSIGN_OR_RETURN(rule->rule, FitStoppingRule(options.checkpoints, outcomes, options.rule));
  return std::shared_ptr<const EarlyRule>(std::move(rule));
}

std::string MonitorHost::InstallEarlyLocked(std::span<const LabelledWindow> windows,
                                            FeatureStage& stage) {
  std::shared_ptr<const InstalledFusion> installed;
  std::shared_ptr<const MonitorSet> set;
  std::vector<std::string> names;
  {
    std::lock_guard<std::mutex> l(mu_);
    installed = fusion_;
    set = set_;
    names = NamesLocked();
  }
  auto f = std::make_shared<InstalledFusion>(*installed);
  if (!config_.early.enabled) {
    f->message += "; early verdicts off (--early-verdicts off)";
  } else {
    HostFusion fusion;
    fusion.Refresh(installed);
    absl::StatusOr<std::shared_ptr<const EarlyRule>> rule = FitEarlyRule(
        task_, *set, names, windows, stage, fusion, config_.sample_rate_hz, config_.early);
    if (rule.ok()) {
      f->early = *std::move(rule);
      f->message += "; " + f->early->Describe(config_.sample_rate_hz);
    } else {
      f->message += "; no early verdicts (" + std::string(rule.status().message()) + ")";
    }
  }
  {
    std::lock_guard<std::mutex> l(mu_);
    fusion_ = f;
  }
  return f->Describe();
}

}  // namespace pmon::monitor
