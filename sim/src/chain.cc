#include "pmon/sim/chain.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "absl/strings/str_cat.h"
#include "pmon/framework/status.h"
#include "pmon/sim/generator.h"

namespace pmon::sim {
namespace {

double WrapAngle(double a) { return std::remainder(a, 2.0 * std::numbers::pi); }

constexpr int kControlSamples = 10;  // control period: 10 samples = 20 ms (the DEC's chunk)

std::string StateName(const TaskModel& task, int s) {
  return s >= 0 ? task.state(s).name() : std::string("?");
}

}  // namespace

Pose2 PrimitiveStartPose(const TaskModel& task, int event) {
  const auto& p = task.event(event).primitive();
  if (p.has_start_pose()) return {p.start_pose().x(), p.start_pose().y(), p.start_pose().theta()};
  const auto& ip = task.proto().initial_pose();
  return {ip.x(), ip.y(), ip.theta()};
}

Twist2 TransferTwist(const ContactMapper& mapper, const TaskModel& task, int state,
                     const Pose2& now, const Pose2& target, const TransferOptions& o) {
  double vx = o.gain * (target.x - now.x), vy = o.gain * (target.y - now.y);
  const double v = std::hypot(vx, vy);
  if (v > o.max_speed) vx *= o.max_speed / v, vy *= o.max_speed / v;
  const double w =
      std::clamp(o.gain * WrapAngle(target.theta - now.theta), -o.max_rate, o.max_rate);
  // Body-origin twist → grasp-point twist: v_g = v_o + ω × (R(θ)·grasp).
  const auto& g = task.proto().workpiece().grasp();
  const double c = std::cos(now.theta), s = std::sin(now.theta);
  const double rx = c * g.x() - s * g.y(), ry = s * g.x() + c * g.y();
  Twist2 t{vx - w * ry, vy + w * rx, w};
  if (state >= 0) {
    const Vec2 d = PressDirection(mapper, task, state, now);
    t.vx += o.press * d.x;
    t.vy += o.press * d.y;
  }
  return t;
}

bool TransferArrived(const Pose2& now, const Pose2& target, const TransferOptions& o) {
  return std::hypot(target.x - now.x, target.y - now.y) < o.tolerance_m &&
         std::abs(WrapAngle(target.theta - now.theta)) < o.tolerance_rad;
}

absl::StatusOr<ChainResult> RunChain(Cell& cell, const std::vector<int>& plan, const Pose2& start,
                                     const pmon::v1::ScenarioParameters& params,
                                     const ChainOptions& o) {
  const TaskModel& task = cell.task();
  const double rate = cell.options().sensor_hz;
  PMON_RETURN_IF_ERROR(cell.Reset(start, params));
  ChainResult res;
  auto run = [&](const Twist2& t, int n, std::vector<LabelledEvent>* events) -> absl::Status {
    PMON_RETURN_IF_ERROR(cell.SetCartesianVelocity(t));
    for (int i = 0; i < n; ++i) {
      cell.StepToNextSample();
      if (auto e = cell.TakeEvent(); e && events) events->push_back(*e);
    }
    return absl::OkStatus();
  };
  PMON_RETURN_IF_ERROR(run({}, static_cast<int>(0.6 * rate), nullptr));  // settle at rest
  for (int desired : plan) {
    ChainStep step;
    step.desired = desired;
    const Pose2 target = PrimitiveStartPose(task, desired);
    // Transfer, then hold, in the current (labelled) state.
    std::vector<LabelledEvent> changes;
    const double t0 = cell.time_s();
    int state = cell.contact_state();
    while (!TransferArrived(cell.workpiece_pose(), target, o.transfer)) {
      if (cell.time_s() - t0 > o.transfer.timeout_s) {
        step.failure = "transfer timeout";
        break;
      }
      const Twist2 t =
          TransferTwist(cell.mapper(), task, state, cell.workpiece_pose(), target, o.transfer);
      PMON_RETURN_IF_ERROR(run(t, kControlSamples, &changes));
    }
    const Vec2 d = PressDirection(cell.mapper(), task, state, cell.workpiece_pose());
    if (step.failure.empty()) {
      PMON_RETURN_IF_ERROR(run({o.transfer.press * d.x, o.transfer.press * d.y, 0.0},
                               static_cast<int>(o.transfer.hold_s * rate), &changes));
    }
    step.transfer_s = cell.time_s() - t0;
    for (const auto& e : changes) {
      step.transfer_changes.push_back(StateName(task, e.from) + "->" + StateName(task, e.to));
    }
    step.from_state = cell.contact_state();
    if (step.failure.empty() && step.from_state != task.event_from(desired)) {
      step.failure = "transfer ended in " + StateName(task, step.from_state);
    }
    if (!step.failure.empty()) {
      step.to_state = cell.contact_state();
      res.steps.push_back(step);
      break;
    }
    // The primitive, until the labeller's event (the oracle trigger).
    const auto& p = task.event(desired).primitive();
    const double timeout = (p.timeout_s() > 0 ? p.timeout_s() : 5.0) * o.timeout_factor;
    PMON_RETURN_IF_ERROR(cell.SetCartesianVelocity({p.vx(), p.vy(), p.wz()}));
    const double tp = cell.time_s();
    std::optional<LabelledEvent> ev;
    while (!ev && cell.time_s() - tp < timeout) {
      cell.StepToNextSample();
      ev = cell.TakeEvent();
    }
    if (!ev) {
      step.failure = "no event";
      step.to_state = cell.contact_state();
      res.steps.push_back(step);
      break;
    }
    step.onset_s = ev->onset_s - tp;
    step.event = (ev->from >= 0 && ev->to >= 0) ? task.EventBetween(ev->from, ev->to) : -1;
    const Twist2 after{p.vx(), p.vy(), o.keep_rotation ? p.wz() : 0.0};
    std::vector<LabelledEvent> later;
    PMON_RETURN_IF_ERROR(run(after, static_cast<int>(o.after_trigger_s * rate), &later));
    PMON_RETURN_IF_ERROR(run({}, kControlSamples, &later));
    step.to_state = cell.contact_state();
    if (step.event != desired) {
      step.failure =
          absl::StrCat("provoked ", StateName(task, ev->from), "->", StateName(task, ev->to));
    } else if (step.to_state != task.event_to(desired)) {
      step.failure = "left " + StateName(task, task.event_to(desired)) + " for " +
                     StateName(task, step.to_state) + " after the event";
    }
    res.steps.push_back(step);
    if (!step.failure.empty()) break;
  }
  res.final_state = cell.contact_state();
  res.reached = res.steps.size() == plan.size() && res.steps.back().failure.empty();
  res.simulated_s = cell.time_s();
  return res;
}

}  // namespace pmon::sim
