#include "pmon/belief/window_belief.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "pmon/framework/status.h"

namespace pmon::belief {
namespace {
constexpr double kNegInf = -std::numeric_limits<double>::infinity();
constexpr double kMaxAfterChange = 1e6;
}  // namespace

absl::StatusOr<WindowBelief> WindowBelief::Create(const TaskModel& task,
                                                  const BeliefOptions& options,
                                                  const WindowBeliefOptions& window_options) {
  if (!(window_options.none_evidence >= 0 && window_options.none_evidence <= 1))
    return InvalidField("WindowBeliefOptions.none_evidence", window_options.none_evidence,
                        "in [0, 1]");
  if (!(window_options.after_change_none_evidence >= 0 &&
        window_options.after_change_none_evidence <= kMaxAfterChange))
    return InvalidField("WindowBeliefOptions.after_change_none_evidence",
                        window_options.after_change_none_evidence, "in [0, 1e6]");
  absl::StatusOr<BeliefTracker> t = BeliefTracker::Create(task, options);
  if (!t.ok()) return t.status();
  return WindowBelief(task, *std::move(t), window_options);
}

WindowBelief::WindowBelief(const TaskModel& task, BeliefTracker tracker,
                           const WindowBeliefOptions& o)
    : task_(&task),
      tracker_(std::move(tracker)),
      window_options_(o),
      loglik_(static_cast<std::size_t>(task.num_events()), kNegInf),
      marked_(static_cast<std::size_t>(task.num_states()), 0) {
  extra_states_.reserve(static_cast<std::size_t>(task.num_states()));
}

void WindowBelief::SetNovelty(std::shared_ptr<const novelty::MonitorNovelty> novelty) {
  novelty_ = std::move(novelty);
}

std::uint32_t WindowBelief::AlwaysRun(const MonitorSet& set) const {
  if (!novelty_) return 0;
  std::uint32_t mask = 0;
  for (std::size_t m = 0; m < set.monitors.size() && m < 32; ++m) {
    for (const std::string& n : novelty_->monitors()) {
      if (n == set.monitors[m].name) mask |= 1u << m;
    }
  }
  return mask;
}

std::span<const int> WindowBelief::ExtraStates(int window_state) {
  extra_states_.clear();  // capacity num_states: never reallocates
  std::fill(marked_.begin(), marked_.end(), 0);
  if (window_state >= 0 && window_state < static_cast<int>(marked_.size()))
    marked_[window_state] = 1;
  for (int e : tracker_.Candidates()) {
    const int s = task_->event_from(e);
    if (marked_[s]) continue;
    marked_[s] = 1;
    extra_states_.push_back(s);
  }
  return extra_states_;
}

double WindowBelief::AddState(const PipelineVerdict& v) {
  if (v.from_state < 0 || v.fused.best < 0) return std::numeric_limits<double>::quiet_NaN();
  const std::span<const int> adm = task_->Admissible(v.from_state);
  if (adm.size() != v.fused.log_posterior.size()) return std::numeric_limits<double>::quiet_NaN();
  const double nov =
      novelty_ ? novelty_->Score(v.monitors, adm) : std::numeric_limits<double>::quiet_NaN();
  const double log_e = std::log(novelty_ ? novelty_->Evidence(nov) : 1.0);
  const double log_k = std::log(static_cast<double>(adm.size()));
  for (std::size_t i = 0; i < adm.size(); ++i) {
    loglik_[adm[i]] = v.fused.log_posterior[i] + log_k + log_e;
  }
  return nov;
}

void WindowBelief::SetNoChange(std::shared_ptr<const novelty::NoChangeModel> no_change) {
  no_change_ = std::move(no_change);
}

void WindowBelief::MotionStarted(std::int64_t after_stamp_ns, bool primitive) {
  if (!primitive) return;  // a transfer belongs to the primitive before it
  motion_after_ns_[static_cast<std::size_t>(motions_ % kMotions)] = after_stamp_ns;
  ++motions_;
}

bool WindowBelief::MotionOf(std::int64_t trigger_ns, std::int64_t* start) const {
  bool found = false;
  for (int i = 0; i < std::min(motions_, kMotions); ++i) {
    const std::int64_t s = motion_after_ns_[static_cast<std::size_t>(i)];
    if (s < trigger_ns && (!found || s > *start)) {
      *start = s;
      found = true;
    }
  }
  return found;
}

int WindowBelief::Update(PipelineVerdict& verdict, std::span<const PipelineVerdict> extra) {
  std::fill(loglik_.begin(), loglik_.end(), kNegInf);
  const double nov = AddState(verdict);
  for (const PipelineVerdict& v : extra) AddState(v);
  const int before = tracker_.HardState();
  double log_none =
      !novelty_ ? tracker_.options().log_likelihood_none
      : no_change_ && !std::isnan(nov)
          ? std::log(novelty_->Evidence(nov)) +
                no_change_->LogRatio(novelty_->Shortfall(
                    verdict.monitors, task_->Admissible(verdict.from_state)))
      : window_options_.none_evidence > 0.0 ? std::log(window_options_.none_evidence)
                                             : std::log(novelty_->Evidence(novelty_->threshold()));
  std::int64_t motion = 0;
  if (window_options_.after_change_none_evidence > 0.0 && changed_ &&
      MotionOf(verdict.trigger_stamp_ns, &motion) && last_change_trigger_ns_ > motion)
    log_none = std::max(log_none, std::log(window_options_.after_change_none_evidence));
  tracker_.Update(loglik_, log_none);
  if (tracker_.HardState() != before) {
    last_change_trigger_ns_ = verdict.trigger_stamp_ns;
    changed_ = true;
  }

  BeliefSummary& b = verdict.belief;
  b.tracked = true;
  b.state = tracker_.HardState();
  b.top_count = static_cast<int>(tracker_.TopK(b.top));
  b.entropy_bits = tracker_.EntropyBits();
  b.branch = tracker_.last_branch();
  b.novelty_calibrated = novelty_ != nullptr && !std::isnan(nov);
  b.novelty = b.novelty_calibrated ? nov : 0.0;
  b.novelty_threshold = novelty_ ? novelty_->threshold() : 1.0;
  b.unknown = b.novelty_calibrated && novelty_->IsUnknown(nov);
  if (b.unknown) ++unknown_;
  if (b.novelty_calibrated) worst_ = std::max(worst_, nov);
  return b.state;
}

}  // namespace pmon::belief
