#pragma once
// The discrete event controller (DEC): runs an assembly task closed loop on the monitor's verdicts
// (DESIGN §7, proto/pmon/v1/controller.proto, docs/dec.md).
//
// The Controller validates a RunTaskRequest against its task, resolves the plan and the limits,
// and runs one Trial (trial.h: the state machine, its transition table and its decisions) against
// a driver and a monitor behind the interfaces of links.h — the gRPC services in production
// (grpc_links.h, service.h), fakes in tests.
//
// Threading: RunTask runs one trial at a time (a second concurrent call gets FAILED_PRECONDITION);
// Abort may be called from any thread.
//
//   auto c = Controller::Create(options, std::move(driver), std::move(monitor));
//   PMON_RETURN_IF_ERROR((*c)->RunTask(request, [](const v1::TaskProgress& p) { …; return true; }));

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "pmon/dec/decide.h"
#include "pmon/dec/links.h"
#include "pmon/dec/options.h"
#include "pmon/dec/trial.h"
#include "pmon/framework/task_model.h"
#include "pmon/geometry/contact_map.h"
#include "pmon/v1/controller.pb.h"

namespace pmon::dec {

class Controller {
 public:
  // Loads options.task, validates the options (addresses not needed: the links are given).
  // INVALID_ARGUMENT names a bad option; the task file's errors as TaskModel reports them.
  static absl::StatusOr<std::unique_ptr<Controller>> Create(const ControllerOptions& options,
                                                            std::unique_ptr<DriverLink> driver,
                                                            std::unique_ptr<MonitorLink> monitor);

  // Runs one trial; `emit` gets every progress message (the last has done = true) and returns
  // false to cancel (e.g. the RPC client went away). Returns an error only for bad requests or a
  // task already running; a trial that ends badly is a final message with SAFE_STOP. `result`,
  // when given, receives the trial's typed stop and the states it went through.
  absl::Status RunTask(const pmon::v1::RunTaskRequest& request,
                       const std::function<bool(const pmon::v1::TaskProgress&)>& emit,
                       TrialResult* result = nullptr);
  // Asks the running trial to stop; returns whether one was running.
  bool Abort(const std::string& reason);

  const TaskModel& task() const { return task_; }
  const ControllerOptions& options() const { return options_; }

 private:
  Controller(ControllerOptions options, TaskModel task, geometry::ContactMapper mapper,
             std::unique_ptr<DriverLink> driver, std::unique_ptr<MonitorLink> monitor);
  // The request → plan and limits; INVALID_ARGUMENT names the request's field.
  absl::StatusOr<TrialPlan> Resolve(const pmon::v1::RunTaskRequest& request) const;

  ControllerOptions options_;
  TaskModel task_;
  geometry::ContactMapper mapper_;  // the task's geometry (press directions of transfers)
  std::unique_ptr<DriverLink> driver_;
  std::unique_ptr<MonitorLink> monitor_;
  std::mutex run_mu_;
  std::atomic<bool> running_{false}, abort_{false};
  std::mutex abort_mu_;
  std::string abort_reason_;
};

}  // namespace pmon::dec
