#include "pmon/novelty/monitor_novelty.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "pmon/framework/status.h"

namespace pmon::novelty {
namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

absl::StatusOr<MonitorNovelty> MonitorNovelty::Fit(
    const TaskModel& task, std::span<const std::string> monitors,
    std::span<const std::vector<MonitorAnswer>> answers, std::span<const int> state,
    std::span<const int> event, const NoveltyOptions& options) {
  if (answers.size() != monitors.size())
    return InvalidField("answers.size()", answers.size(),
                        "== monitors.size() = " + std::to_string(monitors.size()));
  if (state.size() != event.size())
    return InvalidField("state.size()", state.size(),
                        "== event.size() = " + std::to_string(event.size()));
  for (std::size_t m = 0; m < answers.size(); ++m) {
    if (answers[m].size() != event.size())
      return InvalidField("answers[" + std::to_string(m) + "].size()", answers[m].size(),
                          "== event.size() = " + std::to_string(event.size()));
  }
  std::vector<int> truth(event.size());  // index of the true event in its admissible set
  for (std::size_t i = 0; i < event.size(); ++i) {
    if (state[i] < 0 || state[i] >= task.num_states())
      return InvalidField("state[" + std::to_string(i) + "]", state[i], "a state of the task");
    const auto adm = task.Admissible(state[i]);
    const auto it = std::find(adm.begin(), adm.end(), event[i]);
    if (it == adm.end())
      return InvalidField("event[" + std::to_string(i) + "]", event[i],
                          "admissible in state " + task.state(state[i]).name());
    truth[i] = static_cast<int>(it - adm.begin());
  }
  MonitorNovelty out;
  out.alpha_ = options.false_alarm_rate;
  std::vector<std::size_t> kept;  // answers index of each model
  for (std::size_t m = 0; m < monitors.size(); ++m) {
    std::vector<int> ev;
    std::vector<double> sc;
    std::string why;
    for (std::size_t i = 0; i < event.size(); ++i) {
      const MonitorAnswer& a = answers[m][i];
      if (!a.ok() || a.log_scores.size() != task.Admissible(state[i]).size()) continue;
      if (!std::isfinite(a.log_scores[truth[i]])) {
        why = "a non-finite score for its true event (window " + std::to_string(i) + ")";
        break;
      }
      ev.push_back(event[i]);
      sc.push_back(a.log_scores[truth[i]]);
    }
    if (why.empty()) {
      auto model = NoveltyModel::Fit(ev, sc, task.num_events(), options);
      if (model.ok()) {
        out.names_.push_back(monitors[m]);
        out.models_.push_back(*std::move(model));
        kept.push_back(m);
        continue;
      }
      why = std::string(model.status().message());
    }
    out.skipped_ += (out.skipped_.empty() ? "" : "; ") + monitors[m] + ": " + why;
  }
  if (out.models_.empty())
    return absl::InvalidArgumentError("novelty: no monitor can be calibrated (" + out.skipped_ +
                                      ")");
  // τ on the calibration windows' max over the models: the score a verdict gets.
  std::vector<double> max_novelty;
  std::vector<MonitorAnswer> one;
  for (std::size_t i = 0; i < event.size(); ++i) {
    one.clear();
    for (std::size_t j = 0; j < kept.size(); ++j) {
      one.push_back(answers[kept[j]][i]);
      one.back().name = out.names_[j];
    }
    const double v = out.Score(one, task.Admissible(state[i]));
    if (!std::isnan(v)) max_novelty.push_back(v);
  }
  out.windows_ = static_cast<int>(max_novelty.size());
  out.threshold_ = ThresholdForFalseAlarm(max_novelty, options.false_alarm_rate);
  return out;
}

namespace {
template <typename F>
double MaxOverMonitors(const std::vector<std::string>& names,
                       std::span<const MonitorAnswer> answers, std::span<const int> admissible,
                       F per_model) {
  double v = std::numeric_limits<double>::quiet_NaN();
  for (const MonitorAnswer& a : answers) {
    if (a.code != RecognizeCode::kOk || a.log_scores.size() != admissible.size()) continue;
    for (std::size_t j = 0; j < names.size(); ++j) {
      if (names[j] != a.name) continue;
      const double s = per_model(j, a.log_scores);
      v = std::isnan(v) ? s : std::max(v, s);
      break;
    }
  }
  return v;
}
}  // namespace

double MonitorNovelty::Score(std::span<const MonitorAnswer> answers,
                             std::span<const int> admissible) const {
  return MaxOverMonitors(names_, answers, admissible,
                         [&](std::size_t j, std::span<const double> scores) {
                           return models_[j].Score(admissible, scores);
                         });
}

double MonitorNovelty::ScoreWith(std::size_t j, const MonitorAnswer& a,
                                 std::span<const int> admissible) const {
  if (a.code != RecognizeCode::kOk || a.log_scores.size() != admissible.size()) return kNaN;
  return models_[j].Score(admissible, a.log_scores);
}

double MonitorNovelty::Shortfall(std::span<const MonitorAnswer> answers,
                                 std::span<const int> admissible) const {
  return MaxOverMonitors(names_, answers, admissible,
                         [&](std::size_t j, std::span<const double> scores) {
                           return models_[j].Shortfall(admissible, scores);
                         });
}

double MonitorNovelty::Evidence(double novelty) const {
  if (std::isnan(novelty)) return 1.0;
  const double floor = 0.5 / std::max(1, windows_);
  return std::max(1.0 - novelty, floor);
}

std::string MonitorNovelty::Describe() const {
  std::string d = "novelty: ";
  for (std::size_t j = 0; j < names_.size(); ++j) d += (j ? ", " : "") + names_[j];
  char buf[128];
  std::snprintf(buf, sizeof buf, "; unknown above %.4g (false-alarm rate %.3g on %d windows)",
                threshold_, alpha_, windows_);
  d += buf;
  if (!skipped_.empty()) d += "; no model for " + skipped_;
  return d;
}

}  // namespace pmon::novelty
