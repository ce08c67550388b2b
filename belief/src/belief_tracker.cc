#include "pmon/belief/belief_tracker.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "pmon/framework/status.h"

namespace pmon::belief {
namespace {

constexpr double kNegInf = -std::numeric_limits<double>::infinity();

}  // namespace

absl::StatusOr<BeliefTracker> BeliefTracker::Create(const TaskModel& task,
                                                    const BeliefOptions& o) {
  if (!(o.p_false_alarm >= 0 && o.p_false_alarm < 1))
    return InvalidField("BeliefOptions.p_false_alarm", o.p_false_alarm, "in [0, 1)");
  if (!(o.p_missed >= 0 && o.p_missed < 1))
    return InvalidField("BeliefOptions.p_missed", o.p_missed, "in [0, 1)");
  if (!(o.p_false_alarm + o.p_missed < 1))
    return InvalidField("BeliefOptions.p_false_alarm + p_missed", o.p_false_alarm + o.p_missed,
                        "< 1 (a detected event must be able to be one change)");
  if (!(o.floor >= 0 && o.floor < 0.5))
    return InvalidField("BeliefOptions.floor", o.floor, "in [0, 0.5)");
  if (!(o.candidate_mass > 0 && o.candidate_mass <= 1))
    return InvalidField("BeliefOptions.candidate_mass", o.candidate_mass, "in (0, 1]");
  if (!std::isfinite(o.log_likelihood_none))
    return InvalidField("BeliefOptions.log_likelihood_none", o.log_likelihood_none, "finite");
  if (task.num_states() < 1) return absl::FailedPreconditionError("task has no contact states");
  BeliefTracker t;
  t.options_ = o;
  t.states_ = task.num_states();
  t.events_ = task.num_events();
  t.from_.resize(t.events_);
  t.to_.resize(t.events_);
  t.p_event_.resize(t.events_);
  t.has_events_.assign(t.states_, 0);
  for (int e = 0; e < t.events_; ++e) {
    t.from_[e] = task.event_from(e);
    t.to_[e] = task.event_to(e);
    t.p_event_[e] = 1.0 / static_cast<double>(task.Admissible(t.from_[e]).size());
    t.has_events_[t.from_[e]] = 1;
  }
  for (auto* v : {&t.belief_, &t.one_, &t.miss_, &t.stay_, &t.predicted_}) v->assign(t.states_, 0);
  t.weight_.assign(t.events_, 0.0);
  t.candidates_.reserve(t.events_);
  t.is_candidate_.assign(t.events_, 0);
  const int init = task.initial_state() >= 0 ? task.initial_state() : 0;
  t.SetCertain(init);
  return t;
}

bool BeliefTracker::SetCertain(int state) {
  if (state < 0 || state >= states_) return false;
  std::fill(belief_.begin(), belief_.end(), 0.0);
  belief_[state] = 1.0;
  RefreshCandidates();
  return true;
}

void BeliefTracker::RefreshCandidates() {
  // Q(u): the belief after one change with no evidence (the missed event's landing states).
  std::fill(predicted_.begin(), predicted_.end(), 0.0);
  for (int e = 0; e < events_; ++e) predicted_[to_[e]] += belief_[from_[e]] * p_event_[e];
  candidates_.clear();
  for (int e = 0; e < events_; ++e) {
    const int s = from_[e];
    is_candidate_[e] = belief_[s] >= options_.candidate_mass ||
                       (options_.p_missed > 0 && predicted_[s] >= options_.candidate_mass);
    if (is_candidate_[e]) candidates_.push_back(e);  // capacity events_: never reallocates
  }
}

bool BeliefTracker::Update(std::span<const double> log_likelihood) {
  return Update(log_likelihood, options_.log_likelihood_none);
}

bool BeliefTracker::Update(std::span<const double> ll, double ll_none) {
  if (static_cast<int>(ll.size()) != events_) return false;
  // Shift by the largest log-likelihood in play so that the largest weight is exactly 1.
  double top = options_.p_false_alarm > 0 && !std::isnan(ll_none) ? ll_none : kNegInf;
  for (int e : candidates_) {
    if (ll[e] > top) top = ll[e];  // NaN compares false: ignored
  }
  if (!std::isfinite(top)) return false;
  for (int e = 0; e < events_; ++e) {
    const double v = is_candidate_[e] ? ll[e] : kNegInf;
    weight_[e] = v > kNegInf ? std::exp(v - top) : 0.0;  // NaN → 0 as well
  }
  const double w_none =
      options_.p_false_alarm > 0 && !std::isnan(ll_none) ? std::exp(ll_none - top) : 0.0;
  const double p_one = 1.0 - options_.p_false_alarm - options_.p_missed;
  std::fill(one_.begin(), one_.end(), 0.0);
  std::fill(miss_.begin(), miss_.end(), 0.0);
  for (int e = 0; e < events_; ++e) {
    if (weight_[e] == 0.0) continue;
    one_[to_[e]] += belief_[from_[e]] * p_event_[e] * weight_[e];
    miss_[to_[e]] += predicted_[from_[e]] * p_event_[e] * weight_[e];
  }
  double m_one = 0, m_fa = 0, m_miss = 0;
  for (int s = 0; s < states_; ++s) {
    one_[s] *= p_one;
    miss_[s] *= options_.p_missed;
    // A state that has no way out can only stay, whatever the trigger was.
    // (there, a trigger is a false alarm for certain: weight 1, not p_false_alarm).
    stay_[s] = belief_[s] * (has_events_[s] ? options_.p_false_alarm : 1.0) * w_none;
    m_one += one_[s];
    m_fa += stay_[s];
    m_miss += miss_[s];
  }
  const double total = m_one + m_fa + m_miss;
  if (!(total > 0) || !std::isfinite(total)) return false;
  const double mix = options_.floor / states_;
  for (int s = 0; s < states_; ++s) {
    belief_[s] = (1.0 - options_.floor) * (one_[s] + stay_[s] + miss_[s]) / total + mix;
  }
  last_branch_ = m_one >= m_fa && m_one >= m_miss ? 0 : (m_fa >= m_miss ? 1 : 2);
  RefreshCandidates();
  return true;
}

int BeliefTracker::HardState() const {
  return static_cast<int>(std::max_element(belief_.begin(), belief_.end()) - belief_.begin());
}

double BeliefTracker::EntropyBits() const {
  double h = 0;
  for (double p : belief_) {
    if (p > 0) h -= p * std::log2(p);
  }
  return h;
}

std::size_t BeliefTracker::TopK(std::span<StateProbability> out) const {
  const std::size_t k = std::min<std::size_t>(out.size(), static_cast<std::size_t>(states_));
  if (k == 0) return 0;
  std::size_t n = 0;
  for (int s = 0; s < states_; ++s) {
    const double p = belief_[s];
    if (n == k && !(p > out[k - 1].probability)) continue;
    std::size_t i = n < k ? n++ : k - 1;  // insertion position from the end
    while (i > 0 && out[i - 1].probability < p) {
      out[i] = out[i - 1];
      --i;
    }
    out[i] = {s, p};
  }
  return n;
}

}  // namespace pmon::belief
