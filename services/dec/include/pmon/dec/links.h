#pragma once
// The two peers of the DEC behind small interfaces, so that the state machine (trial.h) runs
// against the gRPC services (grpc_links.h: pmon-scorbot and pmon-monitor) or against fakes in
// tests (test/fakes.h), without MuJoCo and without gRPC.
//
// Units and frames are the wire's (proto/pmon/v1/scorbot.proto, monitor.proto): stamps in ns of
// the driver's clock, poses and twists in the task frame (m, rad, m/s, rad/s).
//
// Threading: a DriverLink and a MonitorSession are used by the trial's thread only; a
// MonitorSession may fill its queue from its own reader thread (Drain is then locked).
//
//   absl::StatusOr<v1::RobotState> st = driver.GetState();
//   PMON_RETURN_IF_ERROR(driver.Stream(&twist, 10, [&](v1::ScorbotBatch& b) { …; return true; }));
//   std::unique_ptr<MonitorSession> m = monitor.Open(/*deadline_s=*/120);
//   m->Write(request);  for (MonitorItem& item : m->Drain()) …

#include <chrono>
#include <functional>
#include <memory>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "pmon/v1/monitor.pb.h"
#include "pmon/v1/scorbot.pb.h"

namespace pmon::dec {

using Clock = std::chrono::steady_clock;

// pmon.v1.ScorbotService as the DEC uses it: unary calls and lock-step streaming of its on-demand
// clock. Errors: the RPC's status (code and message), with the call's name in the message.
class DriverLink {
 public:
  virtual ~DriverLink() = default;
  virtual absl::StatusOr<pmon::v1::RobotState> GetState() = 0;
  virtual absl::StatusOr<pmon::v1::RobotState> ClearFault() = 0;
  virtual absl::StatusOr<pmon::v1::RobotState> ServoOn() = 0;
  virtual absl::StatusOr<pmon::v1::RobotState> Home() = 0;
  virtual absl::StatusOr<pmon::v1::RobotState> ResetScenario(
      const pmon::v1::ResetScenarioRequest& request) = 0;
  // Advances the clock by `samples` holding `twist` (nullptr: at rest), one batch of up to
  // `samples` samples at a time, each handed to `on_batch` in order (it may move the batch's
  // columns out). `on_batch` returning false cancels the rest; Stream then returns OK.
  virtual absl::Status Stream(const pmon::v1::Twist2* twist, int samples,
                              const std::function<bool(pmon::v1::ScorbotBatch&)>& on_batch) = 0;
  // Zero velocity now (the safe stop); best effort, errors ignored.
  virtual void Abort() = 0;
};

// One response of the Monitor stream and when it arrived (wall clock).
struct MonitorItem {
  pmon::v1::MonitorResponse response;
  Clock::time_point received;
};

// One trial's pmon.v1.MonitorService.Monitor stream.
class MonitorSession {
 public:
  virtual ~MonitorSession() = default;
  // False when the stream is closed.
  virtual bool Write(const pmon::v1::MonitorRequest& request) = 0;
  // Everything received since the last call, in order.
  virtual std::vector<MonitorItem> Drain() = 0;
  // Waits up to `wait` for a response (used when running faster than real time, so that the
  // monitor's answer to a batch can come back before the next chunk moves the arm on).
  virtual void WaitFor(std::chrono::microseconds wait) = 0;
  // True once the server ended the stream.
  virtual bool closed() = 0;
  // Half-closes and ends the stream (idempotent); the stream's error, if any.
  virtual absl::Status Close() = 0;
};

// Opens a Monitor stream per trial; `deadline_s` bounds the whole stream.
class MonitorLink {
 public:
  virtual ~MonitorLink() = default;
  virtual std::unique_ptr<MonitorSession> Open(double deadline_s) = 0;
};

}  // namespace pmon::dec
