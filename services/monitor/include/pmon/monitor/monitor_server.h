#pragma once
// The monitor server (DESIGN §7, docs/monitor.md): a gRPC server (proto/pmon/v1/monitor.proto)
// over a MonitorHost (monitor_host.h) — plugins, live recognition on sensor streams, training,
// calibrated fusion, models — with grpc.health.v1 (service "" and "pmon.v1.MonitorService":
// NOT_SERVING until at least one plugin is loaded and every loaded plugin is trained) and server
// reflection.
//
// Layout: server_config.h (configuration and its seam to the engine's readers), monitor_host.h
// (the domain, no gRPC), src/proto_convert (messages ⇄ domain, edge checks), src/monitor_stream
// (the Monitor bidi reactor), src/monitor_service (the RPC handlers), this file (start, stop,
// RunServer). Status codes: absl::Status maps one to one onto gRPC (services/common).
//
//   auto server = MonitorServer::Start(config);     // listens on config.listen
//   auto stub = v1::MonitorService::NewStub(server.value()->InProcessChannel());
//   server.value()->Shutdown();

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "pmon/monitor/server_config.h"
#include "pmon/service/security.h"
#include "pmon/service/metrics.h"
#include "pmon/service/rpc_observer.h"

namespace pmon::monitor {

class MonitorHost;

class MonitorServer {
 public:
  // Validates the config, loads the task, the plugins and their saved models, installs the
  // --fusion model, and starts serving with `security` (TLS, tokens, the listen rule and the
  // data directories: services/common security.h). UNAVAILABLE when the address cannot be bound.
  // With `metrics.listen`, also serves /metrics, the status page / and /status.json there
  // (src/observe.h). Every RPC is logged (services/common rpc_observer.h).
  static absl::StatusOr<std::unique_ptr<MonitorServer>> Start(
      const ServerConfig& config, const service::SecurityOptions& security = {},
      const service::MetricsOptions& metrics = {});
  ~MonitorServer();

  const std::string& address() const { return address_; }  // HOST:PORT with the bound port
  int port() const { return port_; }
  // HOST:PORT of the metrics endpoint; empty without one.
  std::string metrics_address() const { return metrics_ ? metrics_->address() : std::string(); }
  MonitorHost& host() { return *host_; }
  std::shared_ptr<grpc::Channel> InProcessChannel();
  // Stops accepting calls, cancels open streams after `grace`.
  void Shutdown(std::chrono::milliseconds grace = std::chrono::milliseconds(500));
  void Wait();

 private:
  MonitorServer() = default;
  std::unique_ptr<MonitorHost> host_;
  std::unique_ptr<grpc::Service> service_;
  std::unique_ptr<service::MetricsServer> metrics_;  // reads host_; outlives server_
  std::unique_ptr<service::RpcObserver> observer_;   // the interceptors point into it
  std::unique_ptr<grpc::Server> server_;
  std::string address_;
  int port_ = 0;
};

// The pmon-monitor process: blocks SIGINT and SIGTERM, starts the server, prints "listening on
// HOST:PORT" (services/common serve.h), runs until a stop signal, shuts down gracefully. Returns
// the exit code: 0 after a signal, 2 when the server cannot start (the reason on stderr).
int RunServer(const ServerConfig& config, const service::SecurityOptions& security = {},
              const service::MetricsOptions& metrics = {});

}  // namespace pmon::monitor
