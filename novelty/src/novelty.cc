#include "pmon/novelty/novelty.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "pmon/framework/status.h"

namespace pmon::novelty {
namespace {

constexpr double kMadToSigma = 1.4826;  // MAD of a Gaussian · this = σ

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

absl::StatusOr<NoveltyModel> NoveltyModel::Fit(std::span<const int> true_event,
                                               std::span<const double> true_score,
                                               int num_events, const NoveltyOptions& o) {
  if (!(o.false_alarm_rate > 0 && o.false_alarm_rate < 0.5))
    return InvalidField("NoveltyOptions.false_alarm_rate", o.false_alarm_rate, "in (0, 0.5)");
  if (o.min_windows_per_event < 2)
    return InvalidField("NoveltyOptions.min_windows_per_event", o.min_windows_per_event, ">= 2");
  if (num_events < 1) return InvalidField("num_events", num_events, ">= 1");
  if (true_event.size() != true_score.size())
    return InvalidField("true_score.size()", true_score.size(),
                        "== true_event.size() = " + std::to_string(true_event.size()));
  std::vector<std::vector<double>> per(num_events);
  for (std::size_t i = 0; i < true_event.size(); ++i) {
    const int e = true_event[i];
    if (e < 0 || e >= num_events)
      return InvalidField("true_event[" + std::to_string(i) + "]", e,
                          "in [0, " + std::to_string(num_events) + ")");
    if (!std::isfinite(true_score[i]))
      return InvalidField("true_score[" + std::to_string(i) + "]", true_score[i], "finite");
    per[e].push_back(true_score[i]);
  }
  NoveltyModel m;
  m.options_ = o;
  m.location_.assign(num_events, 0.0);
  m.scale_.assign(num_events, 0.0);
  for (int e = 0; e < num_events; ++e) {
    const auto& s = per[e];
    if (s.empty()) continue;
    if (static_cast<int>(s.size()) < o.min_windows_per_event)
      return InvalidField("calibration windows of event " + std::to_string(e), s.size(),
                          ">= " + std::to_string(o.min_windows_per_event) + " (or none)");
    const double med = Median(s);
    std::vector<double> dev(s.size());
    for (std::size_t i = 0; i < s.size(); ++i) dev[i] = std::abs(s[i] - med);
    m.location_[e] = med;
    m.scale_[e] = std::max(kMinScale, kMadToSigma * Median(dev));
  }
  for (std::size_t i = 0; i < true_event.size(); ++i) {
    const int e = true_event[i];
    m.pooled_.push_back((m.location_[e] - true_score[i]) / m.scale_[e]);
  }
  if (m.pooled_.empty()) return absl::InvalidArgumentError("no calibration windows");
  std::sort(m.pooled_.begin(), m.pooled_.end());
  // τ: the (1 − α) quantile of the calibration windows' own novelty, so that at most α·n of them
  // lie above it.
  std::vector<double> nov(m.pooled_.size());
  for (std::size_t i = 0; i < nov.size(); ++i) nov[i] = m.Cdf(m.pooled_[i]);
  m.threshold_ = ThresholdForFalseAlarm(nov, o.false_alarm_rate);
  return m;
}

bool NoveltyModel::calibrated(int event) const {
  return event >= 0 && event < static_cast<int>(scale_.size()) && scale_[event] > 0;
}

double NoveltyModel::Cdf(double z) const {
  const auto lo = std::lower_bound(pooled_.begin(), pooled_.end(), z);
  const auto hi = std::upper_bound(lo, pooled_.end(), z);
  const double below = static_cast<double>(lo - pooled_.begin());
  const double ties = static_cast<double>(hi - lo);
  return (below + 0.5 * ties) / static_cast<double>(pooled_.size());
}

double NoveltyModel::Score(int best_event, double best_score) const {
  if (!calibrated(best_event) || !(best_score > -std::numeric_limits<double>::infinity()))
    return 1.0;
  if (std::isnan(best_score)) return 1.0;
  return Cdf((location_[best_event] - best_score) / scale_[best_event]);
}

double NoveltyModel::Score(std::span<const int> admissible, std::span<const double> scores) const {
  int best = -1;
  double top = -std::numeric_limits<double>::infinity();
  const std::size_t n = std::min(admissible.size(), scores.size());
  for (std::size_t i = 0; i < n; ++i) {
    if (scores[i] > top) {  // NaN compares false
      top = scores[i];
      best = admissible[i];
    }
  }
  return Score(best, top);
}

double NoveltyModel::Shortfall(std::span<const int> admissible,
                               std::span<const double> scores) const {
  int best = -1;
  double top = -std::numeric_limits<double>::infinity();
  const std::size_t n = std::min(admissible.size(), scores.size());
  for (std::size_t i = 0; i < n; ++i) {
    if (scores[i] > top) {
      top = scores[i];
      best = admissible[i];
    }
  }
  if (!calibrated(best) || !(top > -std::numeric_limits<double>::infinity()))
    return std::numeric_limits<double>::infinity();
  return (location_[best] - top) / scale_[best];
}

double ThresholdForFalseAlarm(std::span<const double> good, double alpha) {
  if (good.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::vector<double> v(good.begin(), good.end());
  std::sort(v.begin(), v.end());
  const auto keep = static_cast<std::size_t>(std::ceil((1.0 - alpha) * static_cast<double>(v.size())));
  return v[std::clamp<std::size_t>(keep, 1, v.size()) - 1];
}

double RocAuc(std::span<const double> good, std::span<const double> novel) {
  if (good.empty() || novel.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::vector<double> g(good.begin(), good.end());
  std::sort(g.begin(), g.end());
  double u = 0;
  for (double x : novel) {
    const auto lo = std::lower_bound(g.begin(), g.end(), x);
    const auto hi = std::upper_bound(lo, g.end(), x);
    u += static_cast<double>(lo - g.begin()) + 0.5 * static_cast<double>(hi - lo);
  }
  return u / (static_cast<double>(g.size()) * static_cast<double>(novel.size()));
}

}  // namespace pmon::novelty
