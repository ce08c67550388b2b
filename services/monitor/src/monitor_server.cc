#include "pmon/monitor/monitor_server.h"

#include <fstream>
#include <iostream>
#include <iterator>

#include "monitor_service.h"
#include "observe.h"
#include "pmon/framework/fusion.h"
#include "pmon/framework/pipeline.h"
#include "pmon/framework/status.h"
#include "pmon/monitor/monitor_host.h"
#include "pmon/service/serve.h"

namespace pmon::monitor {

namespace {

constexpr char kServiceName[] = "pmon.v1.MonitorService";

absl::Status WithContext(const absl::Status& s, const std::string& context) {
  return absl::Status(s.code(), context + ": " + std::string(s.message()));
}

// --fusion FILE --policy NAME at start.
absl::Status InstallFusionFile(const ServerConfig& config, MonitorHost& host) {
  if (config.fusion_file.empty()) {
    if (!config.fusion_policy.empty() && config.fusion_policy != "product") {
      return InvalidField("--policy", "'" + config.fusion_policy + "'",
                          "\"product\" unless --fusion FILE gives a calibrated model");
    }
    return absl::OkStatus();
  }
  const std::string flag = "--fusion " + config.fusion_file.string();
  std::ifstream in(config.fusion_file, std::ios::binary);
  if (!in) return absl::NotFoundError("--fusion: cannot open " + config.fusion_file.string());
  const std::string text(std::istreambuf_iterator<char>(in), {});
  auto model = FusionModel::FromJson(text, host.task());
  if (!model.ok()) return WithContext(model.status(), flag);
  const std::string policy = config.fusion_policy.empty() ? "controller" : config.fusion_policy;
  auto installed =
      host.InstallFusion(std::make_shared<const FusionModel>(std::move(*model)), policy, flag);
  if (!installed.ok()) return WithContext(installed.status(), flag + " --policy " + policy);
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<std::unique_ptr<MonitorServer>> MonitorServer::Start(
    const ServerConfig& config, const service::SecurityOptions& security,
    const service::MetricsOptions& metrics) {
  PMON_RETURN_IF_ERROR(ValidateServerConfig(config));
  PMON_ASSIGN_OR_RETURN(service::DataDirs data_dirs, service::DataDirs::Create(security.data_dirs));
  PMON_ASSIGN_OR_RETURN(TaskModel task, TaskModel::FromTextFile(config.task_file));
  PMON_ASSIGN_OR_RETURN(DetectorConfig detector, MakeDetector(config));
  // Check the feature stage and the detector fit together once, before serving.
  {
    PMON_ASSIGN_OR_RETURN(std::unique_ptr<FeatureStage> stage, MakeStage(config));
    const ProductFusion fusion;
    PMON_RETURN_IF_ERROR(Pipeline::Create(
                             &task, detector, std::move(stage),
                             [] { return std::shared_ptr<const MonitorSet>(); }, &fusion, 0)
                             .status());
  }
  auto server = std::unique_ptr<MonitorServer>(new MonitorServer());
  server->host_ = std::make_unique<MonitorHost>(config, std::move(task), detector);
  server->host_->set_data_dirs(std::move(data_dirs));
  for (const auto& p : config.plugins) {
    auto s = server->host_->Load(p.name, p.config);
    if (!s.ok()) return WithContext(s.status(), "--plugin " + p.name);
  }
  PMON_RETURN_IF_ERROR(InstallFusionFile(config, *server->host_));
  server->service_ = std::make_unique<MonitorServiceImpl>(server->host_.get());
  if (!metrics.listen.empty()) {
    PMON_ASSIGN_OR_RETURN(server->metrics_, service::MetricsServer::Start(metrics.listen));
    AddHostMetrics(*server->metrics_, *server->host_);
    AddStatusPage(*server->metrics_, *server->host_);
  }
  server->observer_ = std::make_unique<service::RpcObserver>(server->metrics_.get());

  PMON_ASSIGN_OR_RETURN(service::ServerSecurity sec,
                        service::MakeServerSecurity(security, config.listen, "pmon-monitor"));
  service::EnableHealthAndReflection();
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort(config.listen, sec.credentials, &port);
  builder.RegisterService(server->service_.get());
  server->observer_->Install(builder);
  builder.SetMaxReceiveMessageSize(config.max_message_bytes);
  builder.SetMaxSendMessageSize(config.max_message_bytes);
  builder.AddChannelArgument(GRPC_ARG_MAX_CONCURRENT_STREAMS, config.max_streams + 16);
  server->server_ = builder.BuildAndStart();
  if (!server->server_ || port == 0) {
    return absl::UnavailableError("cannot listen on " + config.listen);
  }
  server->port_ = port;
  server->address_ = service::BoundAddress(config.listen, port);
  grpc::Server* grpc_server = server->server_.get();
  server->host_->set_on_health([grpc_server](bool serving) {
    service::SetServing(grpc_server, {kServiceName}, serving);
  });
  return server;
}

MonitorServer::~MonitorServer() { Shutdown(std::chrono::milliseconds(0)); }

std::shared_ptr<grpc::Channel> MonitorServer::InProcessChannel() {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(host_->config().max_message_bytes);
  args.SetMaxSendMessageSize(host_->config().max_message_bytes);
  return server_->InProcessChannel(args);
}

void MonitorServer::Shutdown(std::chrono::milliseconds grace) {
  if (!server_) return;
  host_->set_on_health(nullptr);
  server_->Shutdown(std::chrono::system_clock::now() + grace);
  server_->Wait();
  server_.reset();
}

void MonitorServer::Wait() {
  if (server_) server_->Wait();
}

int RunServer(const ServerConfig& config, const service::SecurityOptions& security,
              const service::MetricsOptions& metrics) {
  const service::StopSignals stop;  // before any server thread exists
  auto server = MonitorServer::Start(config, security, metrics);
  if (!server.ok()) {
    std::cerr << "pmon-monitor: " << server.status() << "\n";
    return 2;
  }
  service::ServeUntilStopped(stop, "pmon-monitor", (*server)->address(),
                             [&] { (*server)->Shutdown(); });
  return 0;
}

}  // namespace pmon::monitor
