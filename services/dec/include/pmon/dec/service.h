#pragma once
// pmon-dec as a gRPC service: pmon.v1.ControllerService over a Controller whose links are the
// gRPC clients of pmon-scorbot and pmon-monitor (grpc_links.h). RPC handlers convert and call the
// Controller; nothing else.
//
//   DecSecurity security;
//   AddDecSecurityFlags(app, &security);  // main.cc
//   PMON_RETURN_IF_ERROR(RunServer(options, "127.0.0.1:0", security));  // until SIGINT/SIGTERM

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "grpcpp/grpcpp.h"
#include "pmon/dec/controller.h"
#include "pmon/service/client_security.h"
#include "pmon/service/security.h"
#include "pmon/service/metrics.h"
#include "pmon/v1/controller.grpc.pb.h"

namespace CLI {
class App;
}

namespace pmon::dec {

// pmon-dec's security (services/common security.h, client_security.h): its own server side, and
// the client side towards each of the two servers it calls.
struct DecSecurity {
  service::SecurityOptions server;                  // --tls-cert, --auth-tokens, --insecure …
  service::ClientSecurityOptions monitor, scorbot;  // --monitor-tls-ca, --scorbot-token-file …
};
// Adds the server flags and the --monitor-* and --scorbot-* client flags.
void AddDecSecurityFlags(CLI::App& app, DecSecurity* security);

// A Controller over gRPC links to options.scorbot_address and options.monitor_address.
// INVALID_ARGUMENT names a bad option (both addresses are needed here); the client security's
// file errors.
absl::StatusOr<std::unique_ptr<Controller>> CreateGrpcController(
    const ControllerOptions& options, const DecSecurity& security = {});

class TrialObserver;

// The gRPC service over a Controller; `observer` (optional) logs and counts the trials.
class ControllerServiceImpl final : public pmon::v1::ControllerService::Service {
 public:
  explicit ControllerServiceImpl(Controller* controller, TrialObserver* observer = nullptr)
      : controller_(controller), observer_(observer) {}
  grpc::Status RunTask(grpc::ServerContext* context, const pmon::v1::RunTaskRequest* request,
                       grpc::ServerWriter<pmon::v1::TaskProgress>* writer) override;
  grpc::Status Abort(grpc::ServerContext* context, const pmon::v1::ControllerAbortRequest* request,
                     pmon::v1::ControllerAbortResponse* response) override;

 private:
  Controller* controller_;
  TrialObserver* observer_;
};

// Starts the server, prints "listening on HOST:PORT" (flushed) once it serves, blocks until
// SIGINT/SIGTERM, then shuts down (aborting a running trial). With `metrics.listen`, serves the
// trial and RPC metrics there (docs/observability.md).
absl::Status RunServer(const ControllerOptions& options, const std::string& listen,
                       const DecSecurity& security = {},
                       const service::MetricsOptions& metrics = {});

}  // namespace pmon::dec
