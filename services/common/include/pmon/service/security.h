#pragma once
// Server-side security of every pmon server (pmon-monitor, pmon-scorbot, pmon-dec; docs/security.md):
// TLS with gRPC's own SslServerCredentials (mutual TLS when a client CA is given), per-call bearer
// tokens with two roles checked against one per-method table, and the rule that a server listens
// on a non-loopback address only with TLS and tokens, or with --insecure (logged).
//
// Tokens: a token file has one line per token, "ROLE SHA256_HEX_OF_TOKEN" (roles observe and
// operate; blank lines and lines starting with '#' are skipped), so the file holds no secret. A
// client sends "authorization: Bearer TOKEN"; the server hashes it (SHA-256, nettle) and compares
// the digest with every entry in constant time (nettle's memeql_sec, no early exit).
//
// Where the check runs: a gRPC AuthMetadataProcessor on the server credentials, not a server
// interceptor. gRPC C++ server interceptors cannot end a call with a status before the handler
// runs (the handler would still be entered), whereas the processor runs in the transport before
// any handler, sees the call's ":path" (the full method name) and the token, and fails the call
// with exactly the code it returns. It is non-blocking (runs inline, no thread hop): a hash and a
// table look-up per call.
//
// Credentials chosen by MakeServerSecurity:
//   --tls-cert/--tls-key          SslServerCredentials (+ --tls-client-ca: client certificates
//                                 are required and verified against that CA — mutual TLS)
//   --auth-tokens without TLS     LocalServerCredentials(LOCAL_TCP): loopback peers only, tokens in
//                                 clear on the loopback interface (refused on any other address)
//   neither                       InsecureServerCredentials (loopback, or --insecure)
//
// Codes: a missing, malformed or unknown token is UNAUTHENTICATED; a known token whose role does
// not cover the method, or a method in no row of the table, is PERMISSION_DENIED.
//
//   service::SecurityOptions sec;                  // main.cc
//   service::AddSecurityFlags(app, &sec);          // --tls-cert --tls-key --tls-client-ca
//                                                  // --auth-tokens --insecure
//   PMON_ASSIGN_OR_RETURN(auto security, service::MakeServerSecurity(sec, listen, "pmon-scorbot"));
//   builder.AddListeningPort(listen, security.credentials, &port);
//
// Threading: a TokenTable is immutable once read and may be shared by any number of threads.

#include <grpcpp/security/server_credentials.h>

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"

namespace CLI {
class App;
}

namespace pmon::service {

// operate covers observe: an operate token may call every observe method.
enum class Role { kObserve = 1, kOperate = 2 };
std::string_view RoleName(Role role);  // "observe", "operate"

// One row of the role table: a full gRPC method name ("/pmon.v1.MonitorService/Train") and the
// least role that may call it.
struct MethodRole {
  std::string_view method;
  Role role;
};
// Every method of every pmon service, of grpc.health.v1.Health and of server reflection.
std::span<const MethodRole> MethodRoles();
// The least role for `method`; nullopt for a method in no row (denied to every token).
std::optional<Role> RequiredRole(std::string_view method);

class TokenTable {
 public:
  using Digest = std::array<std::uint8_t, 32>;
  // Reads a token file; INVALID_ARGUMENT naming the file, the line and the rule for a bad line
  // (unknown role, a hash that is not 64 hex digits, a repeated hash), NOT_FOUND when it cannot be
  // opened, INVALID_ARGUMENT when it holds no token.
  static absl::StatusOr<TokenTable> FromFile(const std::filesystem::path& file);
  // The same from the file's text; `name` names it in errors.
  static absl::StatusOr<TokenTable> FromText(std::string_view text, std::string_view name);

  // The role of a presented token, nullopt when it is unknown. Compares against every entry.
  std::optional<Role> Find(std::string_view token) const;
  int Count(Role role) const;
  std::size_t size() const { return entries_.size(); }

 private:
  struct Entry {
    Digest digest;
    Role role;
  };
  std::vector<Entry> entries_;
};

// SHA-256 of a token (nettle).
TokenTable::Digest HashToken(std::string_view token);
// The token file line for `token`: "ROLE HEX\n".
std::string TokenFileLine(Role role, std::string_view token);

// The decision for one call: the caller's role, or UNAUTHENTICATED (no "Bearer TOKEN" value, or an
// unknown token) / PERMISSION_DENIED (the role does not cover `method`, or `method` has no row).
// `authorization` is the value of the call's "authorization" metadata, nullopt when absent.
absl::StatusOr<Role> Authorize(const TokenTable& tokens, std::string_view method,
                               std::optional<std::string_view> authorization);

struct SecurityOptions {
  std::filesystem::path tls_cert, tls_key, tls_client_ca;  // PEM files
  std::filesystem::path auth_tokens;                       // the token file
  bool insecure = false;  // allow a non-loopback listen without TLS and tokens
  // The files a client may name (data_dirs.h; AddDataDirFlags): only pmon-monitor has any.
  std::vector<std::filesystem::path> data_dirs;
};

// Adds --tls-cert, --tls-key, --tls-client-ca, --auth-tokens and --insecure to a CLI11 app.
void AddSecurityFlags(CLI::App& app, SecurityOptions* options);

// Whether a --listen value ("HOST:PORT", "[::1]:PORT", "unix:PATH") names only this machine:
// 127.0.0.0/8, ::1, "localhost" and Unix sockets are; 0.0.0.0, [::], other names and addresses
// are not.
bool IsLoopbackListen(std::string_view listen);

struct ServerSecurity {
  std::shared_ptr<grpc::ServerCredentials> credentials;
  std::shared_ptr<const TokenTable> tokens;  // null without --auth-tokens
  std::string summary;  // one line for the log: what this server accepts
};

// Reads the PEM and token files and chooses the credentials (table above). Errors name the flag:
// INVALID_ARGUMENT for --tls-cert without --tls-key (or the reverse), --tls-client-ca without
// them, a bad token file, or --auth-tokens without TLS on a non-loopback address;
// FAILED_PRECONDITION for a non-loopback `listen` without TLS and tokens unless --insecure;
// NOT_FOUND for a file that cannot be read. Writes "<program>: security: <summary>" on stderr,
// and a warning when --insecure lets a non-loopback listen through.
absl::StatusOr<ServerSecurity> MakeServerSecurity(const SecurityOptions& options,
                                                  std::string_view listen,
                                                  std::string_view program);

// The whole of a small file (a PEM or a token file); NOT_FOUND naming `flag` and the file when it
// cannot be read.
absl::StatusOr<std::string> ReadSmallFile(const std::filesystem::path& file, std::string_view flag);

}  // namespace pmon::service
