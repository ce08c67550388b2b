#pragma once
// The Scorbot driver as a gRPC service (proto/pmon/v1/scorbot.proto): a thin edge over Driver
// and CellClock that validates requests, maps absl::Status onto gRPC status one to one, and
// streams sensor batches with one outstanding write per stream (back-pressure). The health
// service (grpc.health.v1) and server reflection are on.
//
// Threading: gRPC's synchronous server calls the handlers on its own threads; all shared state
// is in Driver and CellClock, which lock. Allocation per sensor batch: the batch message is
// reused (repeated fields keep their capacity); gRPC's serialisation allocates its buffers.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "grpcpp/server.h"
#include "pmon/scorbot/cell_clock.h"
#include "pmon/scorbot/driver.h"
#include "pmon/service/security.h"
#include "pmon/service/metrics.h"
#include "pmon/service/rpc_observer.h"
#include "pmon/service/limits.h"
#include "pmon/v1/scorbot.grpc.pb.h"

namespace pmon::scorbot {

inline constexpr std::uint32_t kDefaultBatchSize = 25;
inline constexpr std::uint32_t kMaxBatchSize = 500;
inline constexpr char kFrameId[] = "scorbot_wrist_ft";

// Caps of the service (flags of pmon-scorbot, limit_flags.h): each sensor stream holds a gRPC
// thread for its life, so the streams are capped and the one beyond is RESOURCE_EXHAUSTED naming
// --max-sensor-streams.
struct ServiceLimits {
  int max_sensor_streams = 32;
};

class ScorbotServiceImpl final : public pmon::v1::ScorbotService::Service {
 public:
  // Both must outlive the service.
  ScorbotServiceImpl(Driver* driver, CellClock* clock, ServiceLimits limits = {})
      : driver_(driver),
        clock_(clock),
        sensor_streams_("sensor streams", "--max-sensor-streams", limits.max_sensor_streams) {}

  grpc::Status GetState(grpc::ServerContext*, const pmon::v1::GetStateRequest*,
                        pmon::v1::RobotState*) override;
  grpc::Status Home(grpc::ServerContext*, const pmon::v1::HomeRequest*,
                    pmon::v1::RobotState*) override;
  grpc::Status ServoOn(grpc::ServerContext*, const pmon::v1::ServoRequest*,
                       pmon::v1::RobotState*) override;
  grpc::Status ServoOff(grpc::ServerContext*, const pmon::v1::ServoRequest*,
                        pmon::v1::RobotState*) override;
  grpc::Status StreamVelocity(grpc::ServerContext*, grpc::ServerReader<pmon::v1::VelocityCommand>*,
                              pmon::v1::StreamVelocityResponse*) override;
  grpc::Status MoveTo(grpc::ServerContext*, const pmon::v1::MoveToRequest*,
                      pmon::v1::RobotState*) override;
  grpc::Status Abort(grpc::ServerContext*, const pmon::v1::AbortRequest*,
                     pmon::v1::RobotState*) override;
  grpc::Status ClearFault(grpc::ServerContext*, const pmon::v1::ClearFaultRequest*,
                          pmon::v1::RobotState*) override;
  grpc::Status ResetScenario(grpc::ServerContext*, const pmon::v1::ResetScenarioRequest*,
                             pmon::v1::RobotState*) override;
  grpc::Status StreamSensors(grpc::ServerContext*, const pmon::v1::StreamSensorsRequest*,
                             grpc::ServerWriter<pmon::v1::ScorbotBatch>*) override;
  grpc::Status InjectFault(grpc::ServerContext*, const pmon::v1::InjectFaultRequest*,
                           pmon::v1::InjectFaultResponse*) override;
  grpc::Status ClearInjectedFaults(grpc::ServerContext*,
                                   const pmon::v1::ClearInjectedFaultsRequest*,
                                   pmon::v1::InjectFaultResponse*) override;

 private:
  std::uint64_t NewOwner() { return next_owner_.fetch_add(1) + 1; }
  Driver* const driver_;
  CellClock* const clock_;
  std::atomic<std::uint64_t> next_owner_{0};
  service::CallLimit sensor_streams_;
};

// Fills `batch` (its previous contents replaced, capacity kept: no allocation once warm unless a
// contact transition is named) from records; `previous_state` carries the contact state across
// batches so that transitions are found at batch boundaries too (−2: none yet).
void FillBatch(std::span<const StepRecord> records, const TaskModel& task, int* previous_state,
               pmon::v1::ScorbotBatch* batch);

// A running server: the driver, its clock, the service and gRPC's server, in that order of
// construction (and the reverse of destruction).
class ScorbotServer {
 public:
  // Boots the driver and starts serving on `listen` ("HOST:PORT"; port 0 picks a free one) with
  // `security` (TLS, tokens and the listen rule: services/common security.h) and `limits`.
  // UNAVAILABLE when the address cannot be bound. With `metrics.listen`, serves the driver's state
  // as pmon_scorbot_* metrics and the RPC metrics there (docs/observability.md).
  static absl::StatusOr<std::unique_ptr<ScorbotServer>> Start(
      std::unique_ptr<Driver> driver, ClockMode clock, const std::string& listen,
      const service::SecurityOptions& security = {},
      const service::MetricsOptions& metrics = {}, ServiceLimits limits = {});
  ~ScorbotServer();

  // "HOST:PORT" with the bound port.
  const std::string& address() const { return address_; }
  int port() const { return port_; }
  // HOST:PORT of the metrics endpoint; empty without one.
  std::string metrics_address() const { return metrics_ ? metrics_->address() : std::string(); }
  Driver& driver() { return *driver_; }
  void Shutdown();
  void Wait();

 private:
  ScorbotServer() = default;
  std::unique_ptr<Driver> driver_;
  std::unique_ptr<CellClock> clock_;
  std::unique_ptr<ScorbotServiceImpl> service_;
  std::unique_ptr<service::MetricsServer> metrics_;  // reads driver_ and clock_
  std::unique_ptr<service::RpcObserver> observer_;   // the interceptors point into it
  std::unique_ptr<grpc::Server> server_;
  std::string address_;
  int port_ = 0;
};

// Serves the driver's state on `metrics` (pmon_scorbot_* families, collected at scrape time).
// `driver` must outlive `metrics`.
void AddDriverMetrics(service::MetricsServer& metrics, const Driver& driver);

// What the `pmon-scorbot` binary needs.
struct RunOptions {
  std::string listen = "127.0.0.1:50061";
  std::string backend = "sim";  // "sim" or "replay"
  std::filesystem::path task = "tasks/l_shape_planar.textproto";
  std::filesystem::path replay;  // --backend replay
  ClockMode clock = ClockMode::kRealTime;
  DriverOptions driver;
  service::SecurityOptions security;  // --tls-cert, --auth-tokens, --insecure …
  service::MetricsOptions metrics;  // --metrics-listen
  ServiceLimits limits;
};

// Builds the back end named in `options`. INVALID_ARGUMENT for an unknown one or a missing
// --replay, UNIMPLEMENTED for "sim" when built without pmon_sim, and the loaders' errors.
absl::StatusOr<std::unique_ptr<Backend>> MakeBackend(const RunOptions& options);

// Starts the server, prints "listening on HOST:PORT" on stdout (flushed) once it serves, and
// blocks until SIGINT or SIGTERM; then shuts down gracefully.
absl::Status RunServer(const RunOptions& options);

}  // namespace pmon::scorbot
