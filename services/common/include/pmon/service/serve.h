#pragma once
// The scaffolding every pmon server shares (pmon-monitor, pmon-scorbot, pmon-dec): health and
// reflection, the bound address, the "listening on HOST:PORT" line, stop signals and a graceful
// shutdown, and --version.
//
// Start-up contract of a server binary (the demo, the tests and scripts read it): once the server
// serves it prints exactly one line "listening on HOST:PORT" on stdout (flushed), HOST as given to
// --listen and PORT the bound one (port 0 picks a free one). On SIGINT or SIGTERM it says
// "<program>: signal N, shutting down" on stderr (with --log-format json, as the "message" of a
// "shutdown" log line), shuts down gracefully (open calls get a grace
// time, then are cancelled) and exits 0.
//
// Signals: StopSignals blocks SIGINT and SIGTERM in the constructing thread, so every thread
// started afterwards (gRPC's included) inherits the mask and only Wait() receives them — no
// handler runs on an arbitrary thread. Construct it first in main/RunServer, before any server or
// thread exists.
//
//   service::StopSignals stop;                       // before the server starts its threads
//   service::EnableHealthAndReflection();            // before the ServerBuilder
//   ... builder.AddListeningPort(listen, creds, &port); server = builder.BuildAndStart();
//   service::SetServing(server.get(), {"pmon.v1.MonitorService"}, true);
//   service::ServeUntilStopped(stop, "pmon-monitor", service::BoundAddress(listen, port),
//                              [&] { server->Shutdown(Deadline(grace)); });

#include <grpcpp/server.h>

#include <functional>
#include <initializer_list>
#include <memory>
#include <ostream>
#include <string>
#include <string_view>

#include "absl/status/statusor.h"

namespace pmon::service {

inline constexpr std::string_view kListeningPrefix = "listening on ";

// "HOST:PORT" from a --listen value "HOST:PORT0" and the port actually bound.
std::string BoundAddress(std::string_view listen, int port);

// Writes "listening on ADDRESS\n" and flushes.
void PrintListening(std::ostream& out, std::string_view address);

// The address of a "listening on HOST:PORT" line (surrounding blanks and CR/LF ignored).
// NOT_FOUND when `line` is other output; INVALID_ARGUMENT naming the line and the rule when it is
// a listening line with a malformed address (HOST a name, IPv4 or [IPv6]; PORT in [1, 65535]).
absl::StatusOr<std::string> ParseListening(std::string_view line);

// Turns on gRPC's default health service and server reflection for servers built afterwards.
void EnableHealthAndReflection();

// Sets the grpc.health.v1 status of the whole server ("") and of each named service.
void SetServing(grpc::Server* server, std::initializer_list<std::string_view> services,
                bool serving);

class StopSignals {
 public:
  StopSignals();  // blocks SIGINT and SIGTERM in this thread (and threads it starts later)
  ~StopSignals();  // restores the previous mask
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;
  // Waits for SIGINT or SIGTERM and returns its number.
  int Wait() const;

 private:
  struct Masks;
  std::unique_ptr<Masks> masks_;
};

// Prints the listening line, waits for a stop signal, reports it on stderr as
// "<program>: signal N, shutting down", runs `shutdown` and returns the signal number.
int ServeUntilStopped(const StopSignals& stop, std::string_view program, std::string_view address,
                      const std::function<void()>& shutdown);

// "<program> <version>" (the project's version), for --version.
std::string VersionLine(std::string_view program);

}  // namespace pmon::service
