#include "pmon/dec/controller.h"

#include <cmath>
#include <utility>

#include "absl/strings/str_cat.h"
#include "pmon/dec/request_checks.h"
#include "pmon/framework/status.h"

namespace pmon::dec {

namespace v1 = pmon::v1;

absl::Status ValidateOptions(const ControllerOptions& o, bool need_addresses) {
  auto bad = [](const std::string& field, auto value, const std::string& constraint) {
    return absl::InvalidArgumentError(absl::StrCat("ControllerOptions.", field, " = ", value,
                                                   ". Violated constraint: ", constraint));
  };
  if (need_addresses && o.scorbot_address.empty())
    return bad("scorbot_address", "\"\"", "HOST:PORT");
  if (need_addresses && o.monitor_address.empty())
    return bad("monitor_address", "\"\"", "HOST:PORT");
  if (!(o.rpc_deadline_s > 0)) return bad("rpc_deadline_s", o.rpc_deadline_s, "> 0");
  if (o.chunk_samples < 1 || o.chunk_samples > 500)
    return bad("chunk_samples", o.chunk_samples, "1..500");
  if (!(o.sample_rate_hz > 0) || !std::isfinite(o.sample_rate_hz))
    return bad("sample_rate_hz", o.sample_rate_hz, "> 0");
  if (!(o.window_s > 0) || !std::isfinite(o.window_s)) return bad("window_s", o.window_s, "> 0");
  if (!(o.pace >= 0) || !std::isfinite(o.pace)) return bad("pace", o.pace, ">= 0");
  if (!(o.min_confidence >= 0 && o.min_confidence <= 1))
    return bad("min_confidence", o.min_confidence, "in [0, 1]");
  if (!(o.recheck_min_confidence <= 1) ||
      (o.recheck_min_confidence < 0 && o.recheck_min_confidence != -1.0))
    return bad("recheck_min_confidence", o.recheck_min_confidence, "-1 (min_confidence) or in [0, 1]");
  if (o.max_replans < 0) return bad("max_replans", o.max_replans, ">= 0");
  if (o.after_trigger != "continue" && o.after_trigger != "translate" && o.after_trigger != "stop")
    return bad("after_trigger", o.after_trigger, "continue, translate or stop");
  if (!(o.ramp_s >= 0)) return bad("ramp_s", o.ramp_s, ">= 0");
  if (!(o.event_timeout_factor > 0))
    return bad("event_timeout_factor", o.event_timeout_factor, "> 0");
  if (!(o.transfer.max_speed >= 0)) return bad("transfer.max_speed", o.transfer.max_speed, ">= 0");
  if (!(o.transfer.max_rate > 0)) return bad("transfer.max_rate", o.transfer.max_rate, "> 0");
  if (!(o.transfer.press >= 0)) return bad("transfer.press", o.transfer.press, ">= 0");
  if (!(o.transfer.hold_s >= 0)) return bad("transfer.hold_s", o.transfer.hold_s, ">= 0");
  if (!(o.quiet_s >= 0)) return bad("quiet_s", o.quiet_s, ">= 0");
  if (!(o.provisional_motion_s >= 0) || !std::isfinite(o.provisional_motion_s))
    return bad("provisional_motion_s", o.provisional_motion_s, ">= 0");
  return absl::OkStatus();
}

Controller::Controller(ControllerOptions options, TaskModel task, geometry::ContactMapper mapper,
                       std::unique_ptr<DriverLink> driver, std::unique_ptr<MonitorLink> monitor)
    : options_(std::move(options)),
      task_(std::move(task)),
      mapper_(std::move(mapper)),
      driver_(std::move(driver)),
      monitor_(std::move(monitor)) {}

absl::StatusOr<std::unique_ptr<Controller>> Controller::Create(
    const ControllerOptions& o, std::unique_ptr<DriverLink> driver,
    std::unique_ptr<MonitorLink> monitor) {
  if (absl::Status s = ValidateOptions(o, /*need_addresses=*/false); !s.ok()) return s;
  if (!driver || !monitor) return absl::InvalidArgumentError("Controller::Create: null link");
  auto task = TaskModel::FromTextFile(o.task);
  if (!task.ok()) return task.status();
  auto mapper = geometry::ContactMapper::FromTask(*task);
  if (!mapper.ok()) return mapper.status();
  return std::unique_ptr<Controller>(new Controller(o, std::move(*task), std::move(*mapper),
                                                    std::move(driver), std::move(monitor)));
}

bool Controller::Abort(const std::string& reason) {
  {
    std::lock_guard<std::mutex> l(abort_mu_);
    abort_reason_ = reason.empty() ? "Abort requested" : reason;
  }
  abort_ = true;
  return running_.load();
}

absl::StatusOr<TrialPlan> Controller::Resolve(const v1::RunTaskRequest& req) const {
  const TaskModel& task = task_;
  TrialPlan p;
  if (req.events_size() == 0) {
    p.events.assign(task.trajectory().begin(), task.trajectory().end());
  } else {
    for (int i = 0; i < req.events_size(); ++i) {
      const int k = task.EventIndex(req.events(i));
      if (k < 0) {
        return absl::InvalidArgumentError(absl::StrCat("RunTaskRequest.events[", i, "] = \"",
                                                       req.events(i),
                                                       "\". Violated constraint: an event of "
                                                       "the task"));
      }
      if (!p.events.empty() && task.event_from(k) != task.event_to(p.events.back())) {
        return absl::InvalidArgumentError(
            absl::StrCat("RunTaskRequest.events[", i, "] = \"", req.events(i),
                         "\". Violated constraint: starts where the previous event ends (",
                         task.state(task.event_to(p.events.back())).name(), ")"));
      }
      p.events.push_back(k);
    }
  }
  if (p.events.empty()) return absl::InvalidArgumentError("RunTaskRequest.events: empty plan");
  PMON_RETURN_IF_ERROR(ValidateRunTaskNumbers(req));
  p.goal = task.event_to(p.events.back());
  p.max_replans = req.max_replans() > 0 ? req.max_replans() : options_.max_replans;
  p.min_confidence = req.min_confidence() > 0 ? req.min_confidence() : options_.min_confidence;
  if (p.min_confidence > 1) {
    return absl::InvalidArgumentError(absl::StrCat(
        "RunTaskRequest.min_confidence = ", p.min_confidence, ". Violated constraint: <= 1"));
  }
  p.recheck_min_confidence = options_.recheck_min_confidence < 0 ? p.min_confidence
                                                                 : options_.recheck_min_confidence;
  p.event_timeout_factor =
      req.event_timeout_factor() > 0 ? req.event_timeout_factor() : options_.event_timeout_factor;
  for (int i = 0; i < req.disturbances_size(); ++i) {
    const auto& d = req.disturbances(i);
    if (d.kind() != "slip" && d.kind() != "fixture") {
      return absl::InvalidArgumentError(absl::StrCat("RunTaskRequest.disturbances[", i,
                                                     "].kind = \"", d.kind(),
                                                     "\". Violated constraint: slip or fixture"));
    }
  }
  return p;
}

absl::Status Controller::RunTask(const v1::RunTaskRequest& req,
                                 const std::function<bool(const v1::TaskProgress&)>& emit,
                                 TrialResult* result) {
  std::unique_lock<std::mutex> run_lock(run_mu_, std::try_to_lock);
  if (!run_lock.owns_lock()) {
    return absl::FailedPreconditionError("RunTask: a task is already running (one at a time)");
  }
  running_ = true;
  abort_ = false;
  struct Running {
    std::atomic<bool>* r;
    ~Running() { *r = false; }
  } running_guard{&running_};

  absl::StatusOr<TrialPlan> plan = Resolve(req);
  if (!plan.ok()) return plan.status();
  TrialContext ctx;
  ctx.options = &options_;
  ctx.task = &task_;
  ctx.mapper = &mapper_;
  ctx.driver = driver_.get();
  ctx.monitor = monitor_.get();
  ctx.aborted = [this]() -> std::optional<std::string> {
    if (!abort_) return std::nullopt;
    std::lock_guard<std::mutex> l(abort_mu_);
    return abort_reason_;
  };
  Trial trial(ctx, req, *std::move(plan), emit);
  TrialResult r = trial.Run();
  if (result) *result = std::move(r);
  return absl::OkStatus();
}

}  // namespace pmon::dec
