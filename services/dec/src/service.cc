#include "pmon/dec/service.h"

#include <signal.h>

#include <chrono>
#include <iostream>

#include "absl/strings/str_cat.h"
#include "grpcpp/ext/proto_server_reflection_plugin.h"
#include "grpcpp/health_check_service_interface.h"
#include "pmon/dec/grpc_links.h"

namespace pmon::dec {
namespace {

namespace v1 = pmon::v1;

grpc::Status ToGrpc(const absl::Status& s) {
  if (s.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(s.code()), std::string(s.message()));
}

}  // namespace

absl::StatusOr<std::unique_ptr<Controller>> CreateGrpcController(const ControllerOptions& o) {
  if (absl::Status s = ValidateOptions(o, /*need_addresses=*/true); !s.ok()) return s;
  return Controller::Create(o, std::make_unique<GrpcDriverLink>(o.scorbot_address, o.rpc_deadline_s),
                            std::make_unique<GrpcMonitorLink>(o.monitor_address));
}

grpc::Status ControllerServiceImpl::RunTask(grpc::ServerContext* context,
                                            const v1::RunTaskRequest* request,
                                            grpc::ServerWriter<v1::TaskProgress>* writer) {
  absl::Status s = controller_->RunTask(*request, [&](const v1::TaskProgress& p) {
    if (context->IsCancelled()) return false;
    return writer->Write(p);
  });
  return ToGrpc(s);
}

grpc::Status ControllerServiceImpl::Abort(grpc::ServerContext*,
                                          const v1::ControllerAbortRequest* request,
                                          v1::ControllerAbortResponse* response) {
  response->set_was_running(controller_->Abort(request->reason()));
  return grpc::Status::OK;
}

absl::Status RunServer(const ControllerOptions& options, const std::string& listen) {
  auto controller = CreateGrpcController(options);
  if (!controller.ok()) return controller.status();
  ControllerServiceImpl service(controller->get());
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort(listen, grpc::InsecureServerCredentials(), &port);
  builder.SetMaxReceiveMessageSize(64 << 20);
  builder.SetMaxSendMessageSize(64 << 20);
  builder.RegisterService(&service);
  // Block the stop signals in every thread (gRPC's included) and wait for them here.
  sigset_t stop;
  sigemptyset(&stop);
  sigaddset(&stop, SIGINT);
  sigaddset(&stop, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop, nullptr);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (!server || port == 0) {
    return absl::UnavailableError(absl::StrCat("--listen = ", listen,
                                               ". Violated constraint: an address this "
                                               "process can bind"));
  }
  server->GetHealthCheckService()->SetServingStatus("pmon.v1.ControllerService", true);
  const std::string host = listen.substr(0, listen.rfind(':'));
  std::cout << "listening on " << host << ":" << port << std::endl;
  int sig = 0;
  sigwait(&stop, &sig);
  std::cerr << "pmon-dec: signal " << sig << ", shutting down\n";
  (*controller)->Abort("pmon-dec shutting down");
  server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2));
  return absl::OkStatus();
}

}  // namespace pmon::dec
