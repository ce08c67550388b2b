#include "pmon/dec/service.h"

#include <chrono>

#include "absl/strings/str_cat.h"
#include "observe.h"
#include "pmon/dec/grpc_links.h"
#include "pmon/framework/status.h"
#include "pmon/service/rpc_observer.h"
#include "pmon/service/serve.h"
#include "pmon/service/status.h"

namespace pmon::dec {

namespace v1 = pmon::v1;

void AddDecSecurityFlags(CLI::App& app, DecSecurity* security) {
  service::AddSecurityFlags(app, &security->server);
  service::AddClientSecurityFlags(app, "monitor", &security->monitor);
  service::AddClientSecurityFlags(app, "scorbot", &security->scorbot);
}

absl::StatusOr<std::unique_ptr<Controller>> CreateGrpcController(const ControllerOptions& o,
                                                                  const DecSecurity& security) {
  if (absl::Status s = ValidateOptions(o, /*need_addresses=*/true); !s.ok()) return s;
  PMON_ASSIGN_OR_RETURN(service::ClientSecurity scorbot,
                        service::ClientSecurity::Load(security.scorbot, "--scorbot"));
  PMON_ASSIGN_OR_RETURN(service::ClientSecurity monitor,
                        service::ClientSecurity::Load(security.monitor, "--monitor"));
  return Controller::Create(
      o, std::make_unique<GrpcDriverLink>(o.scorbot_address, o.rpc_deadline_s, scorbot),
      std::make_unique<GrpcMonitorLink>(o.monitor_address, monitor));
}

grpc::Status ControllerServiceImpl::RunTask(grpc::ServerContext* context,
                                            const v1::RunTaskRequest* request,
                                            grpc::ServerWriter<v1::TaskProgress>* writer) {
  if (observer_) observer_->OnStart(*request);
  absl::Status s = controller_->RunTask(*request, [&](const v1::TaskProgress& p) {
    if (observer_) observer_->OnProgress(p);
    if (context->IsCancelled()) return false;
    return writer->Write(p);
  });
  return service::ToGrpcStatus(s);
}

grpc::Status ControllerServiceImpl::Abort(grpc::ServerContext*,
                                          const v1::ControllerAbortRequest* request,
                                          v1::ControllerAbortResponse* response) {
  response->set_was_running(controller_->Abort(request->reason()));
  return grpc::Status::OK;
}

absl::Status RunServer(const ControllerOptions& options, const std::string& listen,
                       const DecSecurity& security, const service::MetricsOptions& metrics) {
  const service::StopSignals stop;  // before any of the server's threads exist
  auto controller = CreateGrpcController(options, security);
  if (!controller.ok()) return controller.status();
  PMON_ASSIGN_OR_RETURN(service::ServerSecurity sec,
                        service::MakeServerSecurity(security.server, listen, "pmon-dec"));
  std::unique_ptr<service::MetricsServer> endpoint;
  if (!metrics.listen.empty()) {
    auto m = service::MetricsServer::Start(metrics.listen);
    if (!m.ok()) return m.status();
    endpoint = std::move(*m);
  }
  TrialObserver trials(endpoint.get());
  service::RpcObserver rpcs(endpoint.get());
  ControllerServiceImpl impl(controller->get(), &trials);
  service::EnableHealthAndReflection();
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort(listen, sec.credentials, &port);
  builder.SetMaxReceiveMessageSize(64 << 20);
  builder.SetMaxSendMessageSize(64 << 20);
  builder.RegisterService(&impl);
  rpcs.Install(builder);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (!server || port == 0) {
    return absl::UnavailableError(absl::StrCat("--listen = ", listen,
                                               ". Violated constraint: an address this "
                                               "process can bind"));
  }
  service::SetServing(server.get(), {"pmon.v1.ControllerService"}, true);
  service::ServeUntilStopped(stop, "pmon-dec", service::BoundAddress(listen, port), [&] {
    (*controller)->Abort("pmon-dec shutting down");
    server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2));
  });
  return absl::OkStatus();
}

}  // namespace pmon::dec
