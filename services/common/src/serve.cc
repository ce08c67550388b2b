#include "pmon/service/serve.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>
#include <pthread.h>
#include <signal.h>

#include <charconv>
#include <iostream>
#include <memory>

#include "absl/strings/str_cat.h"
#include "pmon/service/logging.h"

namespace pmon::service {
namespace {

std::string_view Strip(std::string_view s) {
  constexpr std::string_view kSpace = " \t\r\n";
  const auto b = s.find_first_not_of(kSpace);
  if (b == std::string_view::npos) return {};
  return s.substr(b, s.find_last_not_of(kSpace) - b + 1);
}

}  // namespace

std::string BoundAddress(std::string_view listen, int port) {
  const std::size_t colon = listen.rfind(':');
  const std::string_view host = colon == std::string_view::npos ? listen : listen.substr(0, colon);
  return std::string(host) + ":" + std::to_string(port);
}

void PrintListening(std::ostream& out, std::string_view address) {
  out << kListeningPrefix << address << std::endl;
}

absl::StatusOr<std::string> ParseListening(std::string_view line) {
  line = Strip(line);
  if (line.substr(0, kListeningPrefix.size()) != kListeningPrefix) {
    return absl::NotFoundError(absl::StrCat("not a listening line: '", std::string(line), "'"));
  }
  const std::string_view address = Strip(line.substr(kListeningPrefix.size()));
  auto bad = [&](std::string_view rule) {
    return absl::InvalidArgumentError(absl::StrCat("listening line '", std::string(line),
                                                   "': address '", std::string(address),
                                                   "': ", std::string(rule)));
  };
  const auto colon = address.rfind(':');
  if (colon == std::string_view::npos) return bad("expected HOST:PORT");
  const std::string_view host = address.substr(0, colon), port = address.substr(colon + 1);
  if (host.empty()) return bad("empty host");
  if (host.front() == '[' ? host.back() != ']' || host.size() < 3
                          : host.find_first_of("[]: \t") != std::string_view::npos) {
    return bad("host must be a name, an IPv4 address or a bracketed IPv6 address");
  }
  int p = 0;
  const auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), p);
  if (port.empty() || ec != std::errc() || end != port.data() + port.size() || p < 1 || p > 65535) {
    return bad("port must be an integer in [1, 65535]");
  }
  return std::string(address);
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
  const std::string line = absl::StrCat(std::string(program), ": signal ", sig, ", shutting down");
  if (LogIsJson()) {
    Log(LogLevel::kInfo, "shutdown", {{"signal", sig}, {"message", line}});
  } else {
    std::cerr << line << std::endl;
  }
  if (shutdown) shutdown();
  return sig;
}

std::string VersionLine(std::string_view program) {
  return std::string(program) + " " + PMON_VERSION;
}

}  // namespace pmon::service
