#include "pmon/service/serve.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>
#include <pthread.h>
#include <signal.h>

#include <iostream>
#include <memory>

namespace pmon::service {

std::string BoundAddress(std::string_view listen, int port) {
  const std::size_t colon = listen.rfind(':');
  const std::string_view host = colon == std::string_view::npos ? listen : listen.substr(0, colon);
  return std::string(host) + ":" + std::to_string(port);
}

void PrintListening(std::ostream& out, std::string_view address) {
  out << kListeningPrefix << address << std::endl;
}

std::string ParseListening(std::string_view line) {
  while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.remove_suffix(1);
  if (line.substr(0, kListeningPrefix.size()) != kListeningPrefix) return "";
  return std::string(line.substr(kListeningPrefix.size()));
}

void EnableHealthAndReflection() {
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
}

void SetServing(grpc::Server* server, std::initializer_list<std::string_view> services,
                bool serving) {
  grpc::HealthCheckServiceInterface* health = server ? server->GetHealthCheckService() : nullptr;
  if (health == nullptr) return;
  health->SetServingStatus("", serving);
  for (std::string_view s : services) health->SetServingStatus(std::string(s), serving);
}

struct StopSignals::Masks {
  sigset_t stop;
  sigset_t previous;
};

StopSignals::StopSignals() : masks_(std::make_unique<Masks>()) {
  sigemptyset(&masks_->stop);
  sigaddset(&masks_->stop, SIGINT);
  sigaddset(&masks_->stop, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &masks_->stop, &masks_->previous);
}

StopSignals::~StopSignals() { pthread_sigmask(SIG_SETMASK, &masks_->previous, nullptr); }

int StopSignals::Wait() const {
  int sig = 0;
  while (sigwait(&masks_->stop, &sig) != 0) {
  }
  return sig;
}

int ServeUntilStopped(const StopSignals& stop, std::string_view program, std::string_view address,
                      const std::function<void()>& shutdown) {
  PrintListening(std::cout, address);
  const int sig = stop.Wait();
  std::cerr << program << ": signal " << sig << ", shutting down" << std::endl;
  if (shutdown) shutdown();
  return sig;
}

std::string VersionLine(std::string_view program) {
  return std::string(program) + " " + PMON_VERSION;
}

}  // namespace pmon::service
