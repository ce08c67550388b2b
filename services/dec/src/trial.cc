#include "pmon/dec/trial.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>
#include <utility>

#include "absl/strings/str_cat.h"
#include "pmon/framework/sensor_batch.h"
#include "pmon/geometry/transfer.h"

namespace pmon::dec {
namespace {

namespace v1 = pmon::v1;

v1::Twist2 ToProto(const geometry::Twist& t) {
  v1::Twist2 p;
  p.set_vx(t.vx);
  p.set_vy(t.vy);
  p.set_wz(t.wz);
  return p;
}

std::string RpcFailure(const absl::Status& s, const std::string& what) {
  return absl::StrCat("driver: ", what, " failed: ", s.message(), " (code ",
                      static_cast<int>(s.code()), ")");
}

}  // namespace

std::string_view TrialStateName(TrialState s) {
  switch (s) {
    case TrialState::kPrepare: return "prepare";
    case TrialState::kSettle: return "settle";
    case TrialState::kStepStart: return "step_start";
    case TrialState::kTransfer: return "transfer";
    case TrialState::kPrimitive: return "primitive";
    case TrialState::kVerdict: return "verdict";
    case TrialState::kHold: return "hold";
    case TrialState::kRecheck: return "recheck";
    case TrialState::kAdvance: return "advance";
    case TrialState::kSafeStop: return "safe_stop";
    case TrialState::kAborted: return "aborted";
    case TrialState::kDone: return "done";
  }
  return "unknown";
}

Trial::Trial(const TrialContext& context, const v1::RunTaskRequest& request, TrialPlan plan,
             Emit emit)
    : ctx_(context),
      o_(*context.options),
      task_(*context.task),
      req_(request),
      plan_(std::move(plan)),
      emit_(std::move(emit)),
      sample_ns_(std::llround(1e9 / context.options->sample_rate_hz)) {
  last_stamp_ = -sample_ns_;
  belief_ = task_.event_from(plan_.events.front());
}

int Trial::Samples(double s) const {
  return static_cast<int>(std::lround(s * o_.sample_rate_hz));
}

TrialResult Trial::Run() {
  wall0_ = Clock::now();
  final_.set_done(true);
  TrialResult result;
  TrialState s = TrialState::kPrepare;
  while (true) {
    result.path.push_back(s);
    switch (s) {
      case TrialState::kPrepare: s = Prepare(); break;
      case TrialState::kSettle: s = Settle(); break;
      case TrialState::kStepStart: s = StepStart(); break;
      case TrialState::kTransfer: s = Transfer(); break;
      case TrialState::kPrimitive: s = Primitive(); break;
      case TrialState::kVerdict: s = Verdict(); break;
      case TrialState::kHold: s = Hold(); break;
      case TrialState::kRecheck: s = Recheck(); break;
      case TrialState::kAdvance: s = Advance(); break;
      case TrialState::kSafeStop:
      case TrialState::kAborted:
      case TrialState::kDone:
        Finish(s);
        result.stop = stop_;
        return result;
    }
  }
}

TrialState Trial::StopWith(StopCode code, std::string reason, v1::StepOutcome step_outcome) {
  stop_ = {code, std::move(reason)};
  if (step_outcome != v1::STEP_OUTCOME_UNSPECIFIED) {
    sp_.set_outcome(step_outcome);
    sp_.set_note(stop_.reason);
    v1::TaskProgress m;
    *m.mutable_step() = sp_;
    if (!emit_(m)) cancelled_ = true;
  }
  return TaskOutcomeFor(code) == v1::TASK_OUTCOME_ABORTED_BY_USER ? TrialState::kAborted
                                                                  : TrialState::kSafeStop;
}

void Trial::Finish(TrialState terminal) {
  if (awaited_ && awaited_->step_ready && !cancelled_) {  // its final never came
    v1::TaskProgress m;
    *m.mutable_step() = awaited_->step;
    if (!emit_(m)) cancelled_ = true;
  }
  awaited_.reset();
  if (session_) (void)session_->Close();
  if (terminal != TrialState::kDone) ctx_.driver->Abort();  // safe stop: zero velocity now
  final_.set_outcome(TaskOutcomeFor(stop_.code));
  final_.set_reason(stop_.reason);
  final_.set_final_state(StateName(task_, belief_));
  final_.set_final_truth_state(StateName(task_, truth_state_));
  final_.set_steps(steps_);
  final_.set_mismatches(mismatches_);
  final_.set_recoveries(recoveries_);
  final_.set_wall_s(std::chrono::duration<double>(Clock::now() - wall0_).count());
  if (req_.record_samples()) {
    *final_.mutable_samples() = std::move(recording_);
    for (auto& s : recording_truth_) final_.add_truth_state(std::move(s));
  }
  if (!cancelled_) emit_(final_);
}

std::optional<Stop> Trial::CheckAbort() {
  if (auto why = ctx_.aborted ? ctx_.aborted() : std::nullopt) {
    return Stop{StopCode::kAbortRequested, *why};
  }
  return std::nullopt;
}

void Trial::SetMonitorState() {
  v1::MonitorRequest m;
  m.mutable_state()->set_state(StateName(task_, belief_));
  session_->Write(m);
}

void Trial::SendMotionStart(const std::string& what) {
  v1::MonitorRequest m;
  m.mutable_motion()->set_primitive(what);
  session_->Write(m);
}

// --- kPrepare: servo, homing, reset, the Monitor stream.
TrialState Trial::Prepare() {
  DriverLink& d = *ctx_.driver;
  auto st = d.GetState();
  if (!st.ok()) return StopWith(StopCode::kDriverRpc, RpcFailure(st.status(), "GetState"));
  if (st->state() == v1::DRIVER_STATE_FAULT) {
    st = d.ClearFault();
    if (!st.ok()) return StopWith(StopCode::kDriverRpc, RpcFailure(st.status(), "ClearFault"));
  }
  if (!st->servo_on()) {
    st = d.ServoOn();
    if (!st.ok()) return StopWith(StopCode::kDriverRpc, RpcFailure(st.status(), "ServoOn"));
  }
  if (!st->homed()) {
    st = d.Home();
    if (!st.ok()) return StopWith(StopCode::kDriverRpc, RpcFailure(st.status(), "Home"));
    // Homing needs the clock to run (on-demand clock): a short stream.
    for (int i = 0; i < 50 && st->state() == v1::DRIVER_STATE_HOMING; ++i) {
      if (auto s = d.Stream(nullptr, 5, [](v1::ScorbotBatch&) { return true; }); !s.ok()) {
        return StopWith(StopCode::kDriverRpc, RpcFailure(s, "StreamSensors (homing)"));
      }
      st = d.GetState();
      if (!st.ok()) return StopWith(StopCode::kDriverRpc, RpcFailure(st.status(), "GetState"));
    }
    if (!st->homed()) return StopWith(StopCode::kHomingFailed, "driver: homing did not finish");
  }
  // Start pose: the first primitive's start pose, unless given — where its training examples
  // start (5 mm higher, the free-space approach lasted 0.2 s longer and the first landing, e1,
  // was taken for e3 in 10 of 11 trials with the training set of seed 2).
  v1::Pose2 start =
      req_.has_start_pose() ? req_.start_pose()
                            : task_.event(plan_.events.front()).primitive().start_pose();
  for (const auto& dist : req_.disturbances()) {
    if (dist.kind() == "fixture") {
      start.set_x(start.x() + dist.dx());
      start.set_y(start.y() + dist.dy());
      start.set_theta(start.theta() + dist.dtheta());
    }
  }
  v1::ResetScenarioRequest r;
  *r.mutable_initial_pose() = start;
  if (req_.has_scenario()) *r.mutable_scenario() = req_.scenario();
  r.set_seed(req_.seed());
  st = d.ResetScenario(r);
  if (!st.ok()) return StopWith(StopCode::kDriverRpc, RpcFailure(st.status(), "ResetScenario"));

  session_ = ctx_.monitor->Open(o_.trial_deadline_s);
  SetMonitorState();
  pace_start_ = Clock::now();
  truth_state_ = st->contact_state().empty() ? -1 : task_.StateIndex(st->contact_state());
  return TrialState::kSettle;
}

// --- kSettle: at rest, so the detector sees the quiet baseline.
TrialState Trial::Settle() {
  if (auto s = StreamAtRest(Samples(o_.settle_s))) return StopWith(s->code, s->reason);
  (void)session_->Drain();  // a trigger on the settling reset is ignored
  return TrialState::kStepStart;
}

std::optional<Stop> Trial::StreamAtRest(int n) {
  for (int done = 0; done < n; done += o_.chunk_samples) {
    if (auto s = CheckAbort()) return s;
    if (auto s = StreamChunk(nullptr, std::min(o_.chunk_samples, n - done))) return s;
  }
  return std::nullopt;
}

std::optional<Stop> Trial::StreamChunk(const v1::Twist2* twist, int n) {
  std::optional<Stop> failure;
  absl::Status rpc = ctx_.driver->Stream(twist, n, [&](v1::ScorbotBatch& b) {
    v1::SensorBatch* batch = b.mutable_batch();
    for (auto& t : *batch->mutable_stamp_ns()) t += stamp_offset_;
    const int m = batch->stamp_ns_size();
    if (m == 0) return true;
    // Ground-truth transitions from the per-sample states, across chunks (the driver's own
    // `transitions` restart with each StreamSensors call, so a change on a chunk's first sample
    // would be lost).
    for (int i = 0; i < b.contact_state_size() && i < m; ++i) {
      const int now = b.contact_state(i);
      if (truth_prev_ != -2 && now != truth_prev_) {
        transitions_.push_back({batch->stamp_ns(i), truth_prev_, now});
      }
      truth_prev_ = now;
    }
    if (b.contact_state_size() > 0) truth_state_ = b.contact_state(b.contact_state_size() - 1);
    last_stamp_ = batch->stamp_ns(m - 1);
    if (batch->x_size() == m && batch->y_size() == m && batch->theta_size() == m) {
      pose_ = {batch->x(m - 1), batch->y(m - 1), batch->theta(m - 1)};
    }
    sim_elapsed_ns_ += static_cast<std::int64_t>(m) * sample_ns_;
    if (req_.record_samples()) {
      ToSamples(*batch, &recorded_rows_);
      AppendSamples(recorded_rows_, &recording_);
      for (int i = 0; i < m; ++i) {
        const int s = i < b.contact_state_size() ? b.contact_state(i) : -1;
        recording_truth_.push_back(StateName(task_, s));
      }
    }
    v1::MonitorRequest mr;
    *mr.mutable_batch() = std::move(*batch);
    sent_.push_back({last_stamp_, Clock::now()});
    if (sent_.size() > 512) sent_.pop_front();
    if (!session_->Write(mr)) {
      failure = Stop{StopCode::kMonitorClosed, "monitor: the Monitor stream closed"};
      return false;
    }
    if (b.state() == v1::DRIVER_STATE_FAULT && !failure) {
      auto fs = ctx_.driver->GetState();
      failure = Stop{StopCode::kDriverFault,
                     absl::StrCat("driver fault: ", fs.ok() ? fs->fault() : std::string())};
    }
    return true;
  });
  if (failure && failure->code == StopCode::kMonitorClosed) return failure;
  if (!rpc.ok()) {
    return Stop{StopCode::kDriverStream,
                absl::StrCat("driver: StreamSensors failed: ", rpc.message())};
  }
  if (failure) return failure;
  if (o_.pace > 0) {
    const auto due = pace_start_ + std::chrono::nanoseconds(static_cast<std::int64_t>(
                                       static_cast<double>(sim_elapsed_ns_) / o_.pace));
    std::this_thread::sleep_until(due);
  } else {
    // As fast as possible: give the monitor a moment to answer this batch (bounded).
    session_->WaitFor(std::chrono::microseconds(2000));
  }
  return std::nullopt;
}

// --- kStepStart: the step's progress message, disturbances.
TrialState Trial::StepStart() {
  desired_ = plan_.events.front();
  sp_ = v1::StepProgress();
  verdict_.reset();
  sp_.set_step(steps_);
  sp_.set_from_state(StateName(task_, belief_));
  sp_.set_desired_event(EventName(task_, desired_));
  sp_.set_desired_state(StateName(task_, task_.event_to(desired_)));
  const bool disturb = disturbed_step_ != steps_;  // not again after a transfer event's replan
  disturbed_step_ = steps_;
  for (const auto& d : req_.disturbances()) {
    if (disturb && d.kind() == "slip" && d.at_step() == steps_) {
      // The part slips in the gripper: the cell restarts with the workpiece displaced.
      auto now = ctx_.driver->GetState();
      if (!now.ok()) return StopWith(StopCode::kDriverRpc, RpcFailure(now.status(), "GetState"));
      v1::ResetScenarioRequest r;
      v1::Pose2* p = r.mutable_initial_pose();
      *p = now->pose();
      p->set_x(p->x() + d.dx());
      p->set_y(p->y() + d.dy());
      p->set_theta(p->theta() + d.dtheta());
      if (req_.has_scenario()) *r.mutable_scenario() = req_.scenario();
      r.set_seed(req_.seed());
      if (auto s = ctx_.driver->ResetScenario(r); !s.ok()) {
        return StopWith(StopCode::kDriverRpc, RpcFailure(s.status(), "ResetScenario (slip)"));
      }
      stamp_offset_ = last_stamp_ + sample_ns_;
      sp_.set_disturbance(absl::StrCat("slip (", d.dx() * 1e3, " mm, ", d.dy() * 1e3, " mm, ",
                                       d.dtheta(), " rad)"));
    }
  }
  if (steps_ == 0) {
    for (const auto& d : req_.disturbances()) {
      if (d.kind() == "fixture") {
        sp_.set_disturbance(absl::StrCat("fixture offset (", d.dx() * 1e3, " mm, ", d.dy() * 1e3,
                                         " mm, ", d.dtheta(), " rad)"));
      }
    }
  }
  // Not before the first primitive: the trial starts above it.
  if (steps_ > 0 && o_.transfer.max_speed > 0) return TrialState::kTransfer;
  if (auto next = AwaitFinal()) return *next;  // no transfer to await it in
  return TrialState::kPrimitive;
}

// --- kTransfer: to the primitive's start pose, then hold there until the detector is quiet.
TrialState Trial::Transfer() {
  const std::size_t tr0 = transitions_.size();
  const geometry::Pose target = geometry::PrimitiveStartPose(task_, desired_);
  const std::int64_t t0 = last_stamp_;
  std::int64_t last_trigger = std::numeric_limits<std::int64_t>::min() / 2;
  std::int64_t hold_from = 0;
  int pending = 0;
  bool arrived = false;
  SendMotionStart("transfer");
  while (true) {
    if (auto s = CheckAbort()) return StopWith(s->code, s->reason);
    if (!arrived && geometry::TransferArrived(pose_, target, o_.transfer)) {
      arrived = true;
      hold_from = last_stamp_;
      SendMotionStart("press");
    }
    geometry::Twist t;
    if (!arrived) {
      if (last_stamp_ - t0 > Ns(o_.transfer.timeout_s)) {
        return StopStep({StopCode::kTransferTimeout,
                         absl::StrCat("transfer: did not reach ", EventName(task_, desired_),
                                      "'s start pose within ", o_.transfer.timeout_s, " s")});
      }
      t = geometry::TransferTwist(*ctx_.mapper, task_, belief_, pose_, target, o_.transfer);
    } else {
      t = geometry::PressTwist(*ctx_.mapper, task_, belief_, pose_, o_.transfer);
    }
    const v1::Twist2 cmd = ToProto(t);
    if (auto s = StreamChunk(&cmd, o_.chunk_samples)) return StopStep(*s);
    for (auto& item : session_->Drain()) {
      const auto& r = item.response;
      if (r.has_verdict() && r.verdict().provisional()) continue;  // finals only here
      if (awaited_ && r.has_verdict() && r.verdict().event_id() == awaited_->event_id) {
        if (ResolveAwaited(r.verdict(), item.received)) return TrialState::kHold;
        continue;
      }
      if (r.has_event()) {
        ++pending;
        sp_.set_transfer_triggers(sp_.transfer_triggers() + 1);
        last_trigger = r.event().trigger_stamp_ns();
      }
      if (r.has_verdict()) {
        pending = std::max(0, pending - 1);
        if (auto next = TransferEvent(r.verdict(), item.received)) return *next;
      }
    }
    if (awaited_ && last_stamp_ - awaited_->trigger_ns > Ns(o_.window_s + kVerdictGraceS)) {
      return StopStep({StopCode::kVerdictTimeout,
                       "timeout: no final verdict within the observation window + grace of the "
                       "provisional verdict acted on"});
    }
    if (arrived && !awaited_ && last_stamp_ - hold_from >= Ns(o_.transfer.hold_s) &&
        last_stamp_ - last_trigger >= Ns(o_.quiet_s) &&
        (pending == 0 || last_stamp_ - last_trigger > Ns(o_.window_s + kVerdictGraceS))) {
      break;
    }
  }
  for (std::size_t i = tr0; i < transitions_.size(); ++i) {
    if (transitions_[i].from == transitions_[i].to) continue;
    sp_.add_transfer_truth_changes(absl::StrCat(StateName(task_, transitions_[i].from), "->",
                                                StateName(task_, transitions_[i].to)));
  }
  sp_.mutable_timings()->set_transfer_s(static_cast<double>(last_stamp_ - t0) * 1e-9);
  if (sp_.transfer_triggers() > 0) SetMonitorState();  // the monitor may have moved its state
  return TrialState::kPrimitive;
}

// --- kPrimitive: the event's motion primitive until the verdict of its trigger.
TrialState Trial::Primitive() {
  const auto& prim = task_.event(desired_).primitive();
  transitions_before_ = transitions_.size();
  v1::Twist2 twist;
  twist.set_vx(prim.vx());
  twist.set_vy(prim.vy());
  twist.set_wz(prim.wz());
  step_start_ = last_stamp_ + sample_ns_;
  SendMotionStart(EventName(task_, desired_));
  const double timeout_s =
      (prim.timeout_s() > 0 ? prim.timeout_s() : 5.0) * plan_.event_timeout_factor;
  bool triggered = false;
  std::uint64_t event_id = 0;
  std::optional<v1::Verdict> provisional;
  Clock::time_point provisional_at;
  step_final_.reset();
  while (!verdict_) {
    if (auto s = CheckAbort()) return StopWith(s->code, s->reason);
    v1::Twist2 cmd = twist;
    if (triggered) {
      if (o_.after_trigger == "translate" &&
          static_cast<double>(last_stamp_ + sample_ns_ - trigger_ns_) * 1e-9 >=
              o_.keep_rotation_s) {
        cmd.set_wz(0.0);
      }
    } else if (o_.ramp_s > 0) {
      const double k =
          std::min(1.0, (static_cast<double>(last_stamp_ + sample_ns_ - step_start_) * 1e-9 +
                         o_.chunk_samples / o_.sample_rate_hz) /
                            o_.ramp_s);
      cmd.set_vx(k * twist.vx());
      cmd.set_vy(k * twist.vy());
      cmd.set_wz(k * twist.wz());
    }
    const bool moving = !(triggered && o_.after_trigger == "stop");
    if (auto s = StreamChunk(moving ? &cmd : nullptr, o_.chunk_samples)) {
      return StopStep(*s);
    }
    for (auto& item : session_->Drain()) {
      const auto& r = item.response;
      // A trigger from before the primitive's first sample (the transfer's hold; its message
      // can arrive after the hold ended) is no event of this primitive.
      if (r.has_event() && !triggered && r.event().trigger_stamp_ns() >= step_start_) {
        triggered = true;
        event_id = r.event().event_id();
        trigger_ns_ = r.event().trigger_stamp_ns();
      } else if (r.has_verdict() && triggered && r.verdict().event_id() == event_id) {
        if (!r.verdict().provisional()) {
          verdict_ = r.verdict();
          verdict_at_ = item.received;
        } else if (o_.act_on_provisional && !provisional && Actionable(r.verdict())) {
          provisional = r.verdict();
          provisional_at = item.received;
        }
      }
    }
    if (verdict_) break;
    if (provisional &&
        last_stamp_ + sample_ns_ - trigger_ns_ >= Ns(o_.provisional_motion_s)) {
      break;
    }
    if (session_->closed()) {
      return StopStep({StopCode::kMonitorClosed, "monitor: the Monitor stream ended"});
    }
    if (!triggered && static_cast<double>(last_stamp_ - step_start_) * 1e-9 > timeout_s) {
      return StopStep({StopCode::kEventTimeout,
                       absl::StrCat("timeout: no event within ", timeout_s, " s of ",
                                    EventName(task_, desired_), "'s primitive")});
    }
    if (triggered && last_stamp_ - trigger_ns_ > Ns(o_.window_s + kVerdictGraceS)) {
      return StopStep({StopCode::kVerdictTimeout,
                       "timeout: no verdict within the observation window + grace"});
    }
  }
  // The verdict the step acts on: the provisional one when there is one. A final already in
  // that contradicts it wins before anything was done on it.
  if (verdict_) {
    step_final_ = verdict_;
    step_final_at_ = verdict_at_;
  }
  if (provisional && !(step_final_ && Contradicts(*step_final_, provisional->event()))) {
    verdict_ = provisional;
    verdict_at_ = provisional_at;
  }
  return TrialState::kVerdict;
}

Decision Trial::DecideVerdict() const {
  const int recognised = verdict_->event().empty() ? -1 : task_.EventIndex(verdict_->event());
  std::vector<int> adm;
  for (const auto& a : verdict_->admissible()) adm.push_back(task_.EventIndex(a));
  std::vector<double> lp(verdict_->fused().log_posterior().begin(),
                         verdict_->fused().log_posterior().end());
  return Decide(task_, belief_, desired_, plan_.goal, recognised, verdict_->confidence(), adm, lp,
                mismatches_, plan_.max_replans, plan_.min_confidence,
                {verdict_->unknown(), verdict_->novelty(), verdict_->novelty_threshold()},
                plan_.recheck_min_confidence);
}

// --- kVerdict: the step's record (timings, evaluation-only truth), then the decision.
TrialState Trial::Verdict() {
  const v1::Verdict& v = *verdict_;
  sp_.set_recognised_event(v.event());
  sp_.set_confidence(v.confidence());
  sp_.set_trigger_ns(trigger_ns_);
  sp_.set_verdict_window_end_ns(v.window_end_stamp_ns());
  // Timings.
  auto* tm = sp_.mutable_timings();
  tm->set_motion_s(static_cast<double>(trigger_ns_ - step_start_) * 1e-9);
  double window_s = 0, wall_ms = 0;
  tm->set_latency_ms(LatencyMs(v, verdict_at_, &window_s, &wall_ms));
  tm->set_window_s(window_s);
  tm->set_verdict_wall_ms(wall_ms);
  tm->set_server_ms(static_cast<double>(v.timings().server_ns()) * 1e-6);
  sp_.set_provisional(v.provisional());
  sp_.set_samples_used(v.samples_used());
  if (step_final_) {
    tm->set_final_latency_ms(LatencyMs(*step_final_, step_final_at_, &window_s, &wall_ms));
    sp_.set_final_event(step_final_->event());
    sp_.set_final_agrees(!v.provisional() || !Contradicts(*step_final_, v.event()));
  }
  SetTruth(transitions_before_, std::numeric_limits<std::int64_t>::min(), sp_);
  ++steps_;
  const bool known = !v.event().empty() && task_.EventIndex(v.event()) >= 0;
  if (!known || v.confidence() < plan_.min_confidence || v.unknown()) return TrialState::kHold;
  if (v.provisional() && !step_final_) {  // acted on before its final: remembered until it comes
    Awaited a;
    a.event_id = v.event_id();
    a.event = v.event();
    a.from = belief_;
    a.desired = desired_;
    a.plan = plan_.events;
    a.mismatches = mismatches_;
    a.recoveries = recoveries_;
    a.trigger_ns = trigger_ns_;
    awaited_ = std::move(a);
  }
  return Apply(DecideVerdict());
}

// --- kHold: zero velocity for hold_s before the re-check.
TrialState Trial::Hold() {
  if (auto s = StreamAtRest(Samples(o_.hold_s))) return StopWith(s->code, s->reason);
  (void)session_->Drain();
  return TrialState::kRecheck;
}

// --- kRecheck: the verdict's posterior with the plan's prior (Decide's low-confidence branch).
TrialState Trial::Recheck() { return Apply(DecideVerdict()); }

TrialState Trial::Apply(const Decision& d) {
  sp_.set_outcome(d.outcome);
  if (d.outcome == v1::STEP_OUTCOME_MISMATCH) ++mismatches_;
  if (d.stop) {
    sp_.set_new_state(StateName(task_, belief_));
    sp_.set_note(d.reason);
    sp_.set_mismatches(mismatches_);
    sp_.set_recoveries(recoveries_);
    v1::TaskProgress m;
    *m.mutable_step() = sp_;
    if (!emit_(m)) cancelled_ = true;
    return StopWith(d.code, d.reason);
  }
  if (d.outcome == v1::STEP_OUTCOME_LOW_CONFIDENCE) ++recoveries_;
  if (d.outcome == v1::STEP_OUTCOME_MISMATCH) {
    ++recoveries_;
    plan_.events = d.plan;
  } else {
    plan_.events.erase(plan_.events.begin());
  }
  belief_ = d.new_state;
  sp_.set_new_state(StateName(task_, belief_));
  sp_.set_confidence(d.confidence);
  sp_.set_note(d.note);
  sp_.set_mismatches(mismatches_);
  sp_.set_recoveries(recoveries_);
  for (int k : plan_.events) sp_.add_plan(EventName(task_, k));
  SetMonitorState();
  return TrialState::kAdvance;
}

// --- kAdvance: report the step; the next one or done.
TrialState Trial::Advance() {
  if (awaited_ && !awaited_->step_ready) {  // emitted with its final (ResolveAwaited)
    awaited_->step = sp_;
    awaited_->step_ready = true;
  } else {
    v1::TaskProgress m;
    *m.mutable_step() = sp_;
    if (!emit_(m)) cancelled_ = true;
  }
  if (cancelled_) return StopWith(StopCode::kClientCancelled, "the client cancelled RunTask");
  if (plan_.events.empty()) {
    if (auto next = AwaitFinal()) return *next;  // the goal only once its final agrees
    if (cancelled_) return StopWith(StopCode::kClientCancelled, "the client cancelled RunTask");
    stop_ = {};
    return TrialState::kDone;
  }
  return TrialState::kStepStart;
}

}  // namespace pmon::dec
