#pragma once
// The discrete event controller (DEC): runs an assembly task closed loop on the monitor's verdicts
// (DESIGN §7, proto/pmon/v1/controller.proto, docs/demo.md).
//
// The DEC is a gRPC client of the Scorbot driver (pmon.v1.ScorbotService) and of the monitor
// server's Monitor stream (pmon.v1.MonitorService). It drives the driver's on-demand clock: each
// chunk of the motion is one `StreamSensors{as_fast_as_possible, max_samples = chunk, hold =
// twist}` call (lock-step velocity control), paced to `pace` × real time, and every batch is
// forwarded at once into the trial's Monitor stream. For each desired event it holds the event's
// motion primitive (the task file's Event.primitive) until the monitor's verdict arrives, then:
//   * recognised state = desired target  → next event of the plan;
//   * another state                      → mismatch: replan TaskModel::ShortestPath(recognised,
//                                          goal) and continue, at most `max_replans` times;
//   * confidence < min_confidence         → safe hold (zero velocity for hold_s), then a re-check:
//     the verdict's fused posterior is combined with the plan's prior (kPlanPrior on the desired
//     event, the rest spread evenly over the other admissible events); the re-checked best event is
//     accepted when its posterior reaches min_confidence, else a safe stop;
//   * no trigger before event_timeout_factor × primitive.timeout_s, no verdict within the window
//     plus kVerdictGraceS, a driver FAULT or a failed RPC → safe stop (driver Abort) with a reason.
// The driver's ground truth (MuJoCo contact state) is never read for a decision; it is copied into
// the progress messages for evaluation only.
//
// Threading: RunTask runs one trial at a time (a second concurrent call gets FAILED_PRECONDITION);
// Abort may be called from any thread. RunTask starts one reader thread for the Monitor stream.
// Every RPC carries a deadline (`rpc_deadline_s`; the Monitor stream: the trial's time bound).

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "grpcpp/grpcpp.h"
#include "pmon/framework/task_model.h"
#include "pmon/sim/chain.h"
#include "pmon/v1/controller.grpc.pb.h"
#include "pmon/v1/monitor.grpc.pb.h"
#include "pmon/v1/scorbot.grpc.pb.h"

namespace pmon::dec {

// Prior probability the re-check gives the planned event (the DEC commanded its primitive).
inline constexpr double kPlanPrior = 0.7;
// A verdict must come within the observation window plus this much simulated time after the
// trigger, else the step is a timeout (the monitor is late or the stream is broken).
inline constexpr double kVerdictGraceS = 1.0;

struct ControllerOptions {
  std::string scorbot_address;   // HOST:PORT of pmon-scorbot (started with --clock on-demand)
  std::string monitor_address;   // HOST:PORT of pmon-monitor
  std::filesystem::path task;    // the task file, the same one the driver and the monitor use
  double rpc_deadline_s = 10.0;  // every unary call and sensor-stream chunk
  int chunk_samples = 10;        // samples per StreamSensors call (20 ms at 500 Hz)
  double pace = 1.0;             // × real time; 0 runs as fast as the cell computes
  double settle_s = 0.6;         // at rest after the reset, before the first primitive
  double hold_s = 0.3;           // safe hold before a re-check
  // From the trigger to the verdict: "continue" the primitive (the training examples do the same),
  // "translate" (the primitive without its rotation: a rotation "until contact" ends at the
  // contact) or "stop" (zero velocity).
  std::string after_trigger = "translate";
  // "translate" keeps the primitive's rotation this long after the trigger: a trigger often comes
  // at the start of the rotation (the commanded motion loads the contact), before the event itself
  // (e5: ~0.4 s later), while a rotation kept to the verdict overshoots the next contact (e22
  // seats the tip: g11 ~0.45 s after its trigger). Measured with `pmon simulate --chain` and
  // `pmon demo` (docs/demo.md).
  double keep_rotation_s = 0.35;
  // Each primitive's twist ramps up linearly over this time, so that the change of command is no
  // force step the detector would take for an event.
  double ramp_s = 0.0;
  // Before every primitive but the first, a transfer (pmon/sim/chain.h): a slow compliant pose
  // servo of the measured workpiece pose (the batches' x, y, theta) to the primitive's start pose,
  // pressing into the believed state's contacts, then a hold there (transfer.hold_s) — so that each
  // primitive starts where its training examples start, and the detector's ΔT history holds the
  // quiet, loaded contact when the primitive begins. Triggers during a transfer are counted and
  // their verdicts ignored (no commanded event); the hold lasts until `quiet_s` have passed since
  // the last such trigger, so the detector is armed (not in its hold-off) when the primitive
  // starts. transfer.max_speed = 0 turns transfers off (primitives chained as they end).
  pmon::sim::TransferOptions transfer;
  double quiet_s =
      0.9;  // > hold-off (0.68 s at 340 samples) + ΔT/2: detector re-armed, history fresh
  int max_replans = 4;
  double min_confidence = 0.6;
  double event_timeout_factor = 1.5;
  double trial_deadline_s = 120.0;  // the Monitor stream's deadline
};

// Pure decision logic, testable without servers.
struct Decision {
  pmon::v1::StepOutcome outcome = pmon::v1::STEP_OUTCOME_UNSPECIFIED;
  int new_state = -1;       // belief after the step
  std::vector<int> plan;    // events still to run
  double confidence = 0.0;  // after a re-check, the re-checked posterior
  std::string note;
  bool stop = false;  // safe stop
  std::string reason;
};

// Decides after a verdict in state `from` for desired event `desired` toward `goal`.
// `recognised` is the verdict's event index (-1 none), `confidence` its fused confidence,
// `admissible`/`log_posterior` the verdict's fused result (may be empty), `mismatches` the count
// before this step. Deterministic; no allocation beyond the returned vectors.
Decision Decide(const TaskModel& task, int from, int desired, int goal, int recognised,
                double confidence, const std::vector<int>& admissible,
                const std::vector<double>& log_posterior, int mismatches, int max_replans,
                double min_confidence);

class Controller {
 public:
  // Loads the task, makes the channels (they connect lazily). INVALID_ARGUMENT names a bad option.
  static absl::StatusOr<std::unique_ptr<Controller>> Create(const ControllerOptions& options);

  // Runs one trial; `emit` gets every progress message (the last has done = true) and returns
  // false to cancel (e.g. the RPC client went away). Returns an error only for bad requests or a
  // task already running; a trial that ends badly is a final message with SAFE_STOP.
  absl::Status RunTask(const pmon::v1::RunTaskRequest& request,
                       const std::function<bool(const pmon::v1::TaskProgress&)>& emit);
  // Asks the running trial to stop; returns whether one was running.
  bool Abort(const std::string& reason);

  const TaskModel& task() const { return task_; }

 private:
  Controller(ControllerOptions options, TaskModel task, pmon::sim::ContactMapper mapper);

  ControllerOptions options_;
  TaskModel task_;
  pmon::sim::ContactMapper mapper_;  // the task's geometry (press directions of transfers)
  std::unique_ptr<pmon::v1::ScorbotService::Stub> scorbot_;
  std::unique_ptr<pmon::v1::MonitorService::Stub> monitor_;
  std::mutex run_mu_;
  std::atomic<bool> running_{false}, abort_{false};
  std::mutex abort_mu_;
  std::string abort_reason_;
};

// The gRPC service over a Controller.
class ControllerServiceImpl final : public pmon::v1::ControllerService::Service {
 public:
  explicit ControllerServiceImpl(Controller* controller) : controller_(controller) {}
  grpc::Status RunTask(grpc::ServerContext* context, const pmon::v1::RunTaskRequest* request,
                       grpc::ServerWriter<pmon::v1::TaskProgress>* writer) override;
  grpc::Status Abort(grpc::ServerContext* context, const pmon::v1::ControllerAbortRequest* request,
                     pmon::v1::ControllerAbortResponse* response) override;

 private:
  Controller* controller_;
};

// Starts the server, prints "listening on HOST:PORT" (flushed) once it serves, blocks until
// SIGINT/SIGTERM, then shuts down (aborting a running trial).
absl::Status RunServer(const ControllerOptions& options, const std::string& listen);

}  // namespace pmon::dec
