#pragma once
// Client side of security.h (docs/security.md): the channel a pmon client (the DEC towards the
// monitor and the driver, `pmon demo`, the load bench) opens to a server — TLS verified against
// a root CA, a bearer token on every call, and a client certificate for mutual TLS.
//
//   TLS (tls_ca given)      SslCredentials(root CA [, client cert]) + AccessTokenCredentials: gRPC
//                           itself sends "authorization: Bearer TOKEN" and never over plaintext
//   token without tls_ca    LocalCredentials(LOCAL_TCP) + the token: loopback servers only (gRPC
//                           refuses any other peer), for a server with --auth-tokens and no TLS
//   neither                 InsecureChannelCredentials
//
//   service::ClientSecurityOptions o;
//   service::AddClientSecurityFlags(app, "monitor", &o);   // --monitor-tls-ca, --monitor-token-file…
//   PMON_ASSIGN_OR_RETURN(auto creds, service::ClientSecurity::Load(o, "--monitor"));
//   auto channel = creds.Channel(address, args);
//
// Threading: a ClientSecurity is immutable once loaded; Channel may be called from any thread.

#include <grpcpp/channel.h>
#include <grpcpp/security/credentials.h>
#include <grpcpp/support/channel_arguments.h>

#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

#include "absl/status/statusor.h"

namespace CLI {
class App;
}

namespace pmon::service {

struct ClientSecurityOptions {
  std::filesystem::path tls_ca;              // PEM root CA of the server's certificate: use TLS
  std::filesystem::path token_file;          // the bearer token (its first line)
  std::filesystem::path tls_cert, tls_key;   // PEM client certificate and key (mutual TLS)
  std::string tls_server_name;               // the name to verify instead of the address's host
};

// Adds --PEER-tls-ca, --PEER-token-file, --PEER-tls-cert, --PEER-tls-key and
// --PEER-tls-server-name ("" peer: --tls-ca, --token-file, …) to a CLI11 app.
void AddClientSecurityFlags(CLI::App& app, std::string_view peer, ClientSecurityOptions* options);

class ClientSecurity {
 public:
  // Reads the files. `flag_prefix` ("--monitor") names the flags in errors: NOT_FOUND for a file
  // that cannot be read, INVALID_ARGUMENT for an empty token file, a token that is not printable
  // ASCII, or a client certificate without its key (or TLS options without tls_ca).
  static absl::StatusOr<ClientSecurity> Load(const ClientSecurityOptions& options,
                                             std::string_view flag_prefix);
  // No TLS, no token (tests, and servers on loopback without security).
  static ClientSecurity Insecure() { return ClientSecurity(); }
  // The same from values instead of files (the demo, the bench and the tests).
  static ClientSecurity FromPem(std::string root_ca_pem, std::string token,
                                std::string client_cert_pem = {}, std::string client_key_pem = {},
                                std::string server_name = {});

  std::shared_ptr<grpc::ChannelCredentials> Credentials() const;
  // A channel to `address` with these credentials and `args` (the server name override added).
  std::shared_ptr<grpc::Channel> Channel(const std::string& address,
                                         grpc::ChannelArguments args = {}) const;
  bool tls() const { return !root_ca_.empty(); }
  bool has_token() const { return !token_.empty(); }

 private:
  ClientSecurity() = default;
  std::string root_ca_, token_, cert_, key_, server_name_;
};

}  // namespace pmon::service
