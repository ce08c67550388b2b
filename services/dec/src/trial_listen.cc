// Trial, the early-verdict and listening half (trial.h; docs/dec.md "Early verdicts" and
// "Listening during transfers"): which provisional verdicts the DEC acts on, the awaited final
// and its re-check, events recognised during a transfer.
#include <chrono>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "pmon/dec/trial.h"

namespace pmon::dec {

namespace v1 = pmon::v1;

// --- Early verdicts.
bool Trial::Actionable(const v1::Verdict& v) const {
  return !v.event().empty() && task_.EventIndex(v.event()) >= 0 && !v.unknown() &&
         v.confidence() >= plan_.min_confidence;
}

bool Trial::Contradicts(const v1::Verdict& final, const std::string& provisional_event) const {
  return final.event() != provisional_event || !Actionable(final);
}

double Trial::LatencyMs(const v1::Verdict& v, Clock::time_point received, double* window_s,
                        double* wall_ms) const {
  std::int64_t completing = v.window_end_stamp_ns();
  Clock::time_point sent_at = received;
  for (const auto& sb : sent_) {
    if (sb.last_stamp >= v.window_end_stamp_ns()) {
      completing = sb.last_stamp;
      sent_at = sb.sent;
      break;
    }
  }
  *window_s = static_cast<double>(completing - v.trigger_stamp_ns()) * 1e-9;
  *wall_ms = std::chrono::duration<double, std::milli>(received - sent_at).count();
  return *window_s * 1e3 + *wall_ms;
}

bool Trial::ResolveAwaited(const v1::Verdict& final, Clock::time_point received) {
  Awaited a = std::move(*awaited_);
  awaited_.reset();
  double window_s = 0, wall_ms = 0;
  const double latency = LatencyMs(final, received, &window_s, &wall_ms);
  const bool agrees = !Contradicts(final, a.event);
  a.step.mutable_timings()->set_final_latency_ms(latency);
  a.step.set_final_event(final.event());
  a.step.set_final_agrees(agrees);
  v1::TaskProgress m;
  *m.mutable_step() = a.step;
  if (!emit_(m)) cancelled_ = true;
  if (agrees) return false;
  // Re-check: back to the step's belief and plan, the final as its verdict (Hold, Recheck).
  belief_ = a.from;
  desired_ = a.desired;
  plan_.events = std::move(a.plan);
  mismatches_ = a.mismatches;
  recoveries_ = a.recoveries;
  verdict_ = final;
  verdict_at_ = received;
  sp_ = v1::StepProgress();
  sp_.set_step(steps_);
  sp_.set_kind("recheck");
  sp_.set_from_state(StateName(task_, belief_));
  sp_.set_desired_event(EventName(task_, desired_));
  sp_.set_desired_state(StateName(task_, task_.event_to(desired_)));
  sp_.set_recognised_event(final.event());
  sp_.set_confidence(final.confidence());
  sp_.set_final_event(final.event());
  auto* tm = sp_.mutable_timings();
  tm->set_window_s(window_s);
  tm->set_verdict_wall_ms(wall_ms);
  tm->set_latency_ms(latency);
  tm->set_final_latency_ms(latency);
  sp_.set_note(absl::StrCat("the final verdict (", final.event().empty() ? "none" : final.event(),
                            ", confidence ", final.confidence(), final.unknown() ? ", unknown" : "",
                            ") contradicts the provisional ", a.event,
                            " acted on: safe hold, then the decision on the final"));
  sp_.set_truth_state(StateName(task_, truth_state_));
  return true;
}

void Trial::SetTruth(std::size_t from_transition, std::int64_t not_before,
                     v1::StepProgress& step) const {
  for (std::size_t i = from_transition; i < transitions_.size(); ++i) {
    const auto& t = transitions_[i];
    if (t.from == t.to || t.stamp < not_before) continue;
    const int k = t.from >= 0 && t.to >= 0 ? task_.EventBetween(t.from, t.to) : -1;
    step.set_truth_event(
        k >= 0 ? EventName(task_, k)
               : absl::StrCat(StateName(task_, t.from), "->", StateName(task_, t.to)));
    step.set_truth_onset_ns(t.stamp);
    break;
  }
  step.set_truth_state(StateName(task_, truth_state_));
}

std::optional<TrialState> Trial::AwaitFinal() {
  while (awaited_) {
    if (auto s = CheckAbort()) return StopWith(s->code, s->reason);
    if (last_stamp_ - awaited_->trigger_ns > Ns(o_.window_s + kVerdictGraceS)) {
      return StopWith(StopCode::kVerdictTimeout,
                      "timeout: no final verdict within the observation window + grace of the "
                      "provisional verdict acted on");
    }
    if (auto s = StreamChunk(nullptr, o_.chunk_samples)) return StopWith(s->code, s->reason);
    for (auto& item : session_->Drain()) {
      const auto& r = item.response;
      if (awaited_ && r.has_verdict() && !r.verdict().provisional() &&
          r.verdict().event_id() == awaited_->event_id &&
          ResolveAwaited(r.verdict(), item.received)) {
        return TrialState::kHold;
      }
    }
  }
  return std::nullopt;
}

std::optional<TrialState> Trial::TransferEvent(const v1::Verdict& v, Clock::time_point received) {
  if (!o_.transfer_events || !Actionable(v)) return std::nullopt;
  const int k = task_.EventIndex(v.event());
  const int to = task_.event_to(k);
  if (task_.event_from(k) != belief_ || to == belief_) return std::nullopt;
  v1::StepProgress t;
  t.set_step(steps_);
  t.set_kind("transfer");
  t.set_from_state(StateName(task_, belief_));
  t.set_recognised_event(v.event());
  t.set_confidence(v.confidence());
  t.set_trigger_ns(v.trigger_stamp_ns());
  t.set_verdict_window_end_ns(v.window_end_stamp_ns());
  t.set_final_event(v.event());
  t.set_final_agrees(true);
  double window_s = 0, wall_ms = 0;
  auto* tm = t.mutable_timings();
  tm->set_latency_ms(LatencyMs(v, received, &window_s, &wall_ms));
  tm->set_window_s(window_s);
  tm->set_verdict_wall_ms(wall_ms);
  tm->set_final_latency_ms(tm->latency_ms());
  tm->set_server_ms(static_cast<double>(v.timings().server_ns()) * 1e-6);
  SetTruth(0, v.window_start_stamp_ns(), t);  // the first labelled change since the window began
  t.set_outcome(v1::STEP_OUTCOME_MISMATCH);
  ++mismatches_;
  t.set_mismatches(mismatches_);
  auto emit = [&] {
    v1::TaskProgress m;
    *m.mutable_step() = t;
    if (!emit_(m)) cancelled_ = true;
  };
  const std::string during = absl::StrCat("during the transfer to ", EventName(task_, desired_),
                                          "'s start pose: ", v.event(), " (confidence ",
                                          v.confidence(), ") → ", StateName(task_, to));
  if (mismatches_ > plan_.max_replans) {
    t.set_new_state(StateName(task_, belief_));
    t.set_note(during);
    emit();
    return StopWith(StopCode::kMismatchLimit,
                    absl::StrCat("mismatch limit: ", mismatches_, " mismatches > max_replans ",
                                 plan_.max_replans, " (", during, ")"));
  }
  auto path = task_.ShortestPath(to, plan_.goal);
  if (!path.ok()) {
    t.set_new_state(StateName(task_, belief_));
    t.set_note(during);
    emit();
    return StopWith(StopCode::kNoPath, absl::StrCat("no path from ", StateName(task_, to),
                                                    " to the goal (", during, ")"));
  }
  ++recoveries_;
  belief_ = to;
  plan_.events = *path;
  std::vector<std::string> names;
  for (int e : plan_.events) {
    names.push_back(EventName(task_, e));
    t.add_plan(names.back());
  }
  t.set_new_state(StateName(task_, belief_));
  t.set_recoveries(recoveries_);
  t.set_note(absl::StrCat(during, "; replanned: ", absl::StrJoin(names, " ")));
  emit();
  SetMonitorState();
  if (plan_.events.empty()) {
    stop_ = {};
    return TrialState::kDone;
  }
  return TrialState::kStepStart;
}

}  // namespace pmon::dec
