#include "pmon/sim/chain.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "pmon/framework/status.h"
#include "pmon/geometry/transfer.h"

namespace pmon::sim {
namespace {

constexpr int kControlSamples = 10;  // control period: 10 samples = 20 ms (the DEC's chunk)

std::string StateName(const TaskModel& task, int s) {
  return s >= 0 ? task.state(s).name() : std::string("?");
}

}  // namespace

absl::StatusOr<ChainResult> RunChain(Cell& cell, const std::vector<int>& plan, const Pose& start,
                                     const pmon::v1::ScenarioParameters& params,
                                     const ChainOptions& o) {
  const TaskModel& task = cell.task();
  const double rate = cell.options().sensor_hz;
  if (o.quiet_detector) PMON_RETURN_IF_ERROR(ValidateDetectorConfig(*o.quiet_detector));
  if (!(o.quiet_s >= 0)) return InvalidField("ChainOptions.quiet_s", o.quiet_s, ">= 0");
  PMON_RETURN_IF_ERROR(cell.Reset(start, params));
  ChainResult res;
  std::optional<EventDetector> detector;
  if (o.quiet_detector) detector.emplace(*o.quiet_detector);
  double last_trigger_s = -1e9;  // cell time of the quiet detector's last trigger
  auto sampled = [&](const Sample& s) {
    if (o.on_sample) o.on_sample(s, cell.contact_state());
    if (detector && detector->Push(s)) last_trigger_s = cell.time_s();
  };
  auto run = [&](const Twist& t, int n, std::vector<LabelledEvent>* events) -> absl::Status {
    PMON_RETURN_IF_ERROR(cell.SetCartesianVelocity(t));
    for (int i = 0; i < n; ++i) {
      sampled(cell.StepToNextSample());
      if (auto e = cell.TakeEvent(); e && events) events->push_back(*e);
    }
    return absl::OkStatus();
  };
  PMON_RETURN_IF_ERROR(run({}, static_cast<int>(0.6 * rate), nullptr));  // settle at rest
  for (int desired : plan) {
    ChainStep step;
    step.desired = desired;
    const Pose target = geometry::PrimitiveStartPose(task, desired);
    // Transfer, then hold, in the current (labelled) state.
    std::vector<LabelledEvent> changes;
    const double t0 = cell.time_s();
    int state = cell.contact_state();
    while (!geometry::TransferArrived(cell.workpiece_pose(), target, o.transfer)) {
      if (cell.time_s() - t0 > o.transfer.timeout_s) {
        step.failure = "transfer timeout";
        break;
      }
      const Twist t = geometry::TransferTwist(cell.mapper(), task, state, cell.workpiece_pose(),
                                              target, o.transfer);
      PMON_RETURN_IF_ERROR(run(t, kControlSamples, &changes));
    }
    if (step.failure.empty()) {
      PMON_RETURN_IF_ERROR(
          run(geometry::PressTwist(cell.mapper(), task, state, cell.workpiece_pose(), o.transfer),
              static_cast<int>(o.transfer.hold_s * rate), &changes));
      while (detector && cell.time_s() - last_trigger_s < o.quiet_s) {
        if (cell.time_s() - t0 > o.transfer.timeout_s) {
          step.failure = "detector not quiet within the transfer timeout";
          break;
        }
        PMON_RETURN_IF_ERROR(
            run(geometry::PressTwist(cell.mapper(), task, state, cell.workpiece_pose(), o.transfer),
                kControlSamples, &changes));
      }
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
    const Twist full{p.vx(), p.vy(), p.wz()};
    const Twist translate{p.vx(), p.vy(), 0.0};
    PMON_RETURN_IF_ERROR(cell.SetCartesianVelocity(full));
    const double tp = cell.time_s();
    step.primitive_start_s = tp;
    std::optional<LabelledEvent> ev;
    while (!ev && cell.time_s() - tp < timeout) {
      sampled(cell.StepToNextSample());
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
    std::vector<LabelledEvent> later;
    PMON_RETURN_IF_ERROR(run(o.keep_rotation ? full : translate,
                             static_cast<int>(o.after_trigger_s * rate), &later));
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
