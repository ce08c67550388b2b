#pragma once
// The DEC's links (links.h) over gRPC: the Scorbot driver (pmon.v1.ScorbotService, on-demand
// clock: each Stream is one `StreamSensors{as_fast_as_possible, max_samples, hold = twist}` call)
// and the monitor server's Monitor stream (pmon.v1.MonitorService; one reader thread per stream
// fills a queue). Every unary call and every stream chunk carries `rpc_deadline_s`; the Monitor
// stream the deadline Open is given. Channels connect lazily, with the given client security
// (TLS to the server's CA and a bearer token: services/common client_security.h; the driver
// needs an operate token, the monitor an observe one).
//
//   auto driver = std::make_unique<GrpcDriverLink>("127.0.0.1:50051", /*rpc_deadline_s=*/10);
//   auto monitor = std::make_unique<GrpcMonitorLink>("127.0.0.1:50052", monitor_security);

#include <memory>
#include <string>

#include "pmon/dec/links.h"
#include "pmon/service/client_security.h"
#include "pmon/v1/monitor.grpc.pb.h"
#include "pmon/v1/scorbot.grpc.pb.h"

namespace pmon::dec {

class GrpcDriverLink final : public DriverLink {
 public:
  GrpcDriverLink(const std::string& address, double rpc_deadline_s,
                 const service::ClientSecurity& security = service::ClientSecurity::Insecure());
  absl::StatusOr<pmon::v1::RobotState> GetState() override;
  absl::StatusOr<pmon::v1::RobotState> ClearFault() override;
  absl::StatusOr<pmon::v1::RobotState> ServoOn() override;
  absl::StatusOr<pmon::v1::RobotState> Home() override;
  absl::StatusOr<pmon::v1::RobotState> ResetScenario(
      const pmon::v1::ResetScenarioRequest& request) override;
  absl::Status Stream(const pmon::v1::Twist2* twist, int samples,
                      const std::function<bool(pmon::v1::ScorbotBatch&)>& on_batch) override;
  void Abort() override;

 private:
  std::unique_ptr<pmon::v1::ScorbotService::Stub> stub_;
  double deadline_s_;
};

class GrpcMonitorLink final : public MonitorLink {
 public:
  explicit GrpcMonitorLink(
      const std::string& address,
      const service::ClientSecurity& security = service::ClientSecurity::Insecure());
  std::unique_ptr<MonitorSession> Open(double deadline_s) override;

 private:
  std::unique_ptr<pmon::v1::MonitorService::Stub> stub_;
};

}  // namespace pmon::dec
