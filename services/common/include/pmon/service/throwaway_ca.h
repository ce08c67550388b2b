#pragma once
// A throwaway certificate authority and token set for a run that supervises its own servers
// (`pmon demo`, the load bench, the security tests): a self-signed CA, one certificate it issues
// for 127.0.0.1 / localhost (used by the servers, and by clients for mutual TLS), and one random
// token per role, written with the token file the servers read (docs/security.md). Made with
// OpenSSL's library (libcrypto): EC P-256 keys, SHA-256 signatures, valid from an hour ago for two
// days. Nothing here is for a deployment: the CA's key is thrown away with the object.
//
//   PMON_ASSIGN_OR_RETURN(auto sec, service::WriteThrowawaySecurity(out / "tls"));
//   argv += {"--tls-cert", sec.cert.string(), "--tls-key", sec.key.string(),
//            "--auth-tokens", sec.tokens.string()};
//   auto channel = sec.Client(service::Role::kOperate).Channel(address);
//
// Errors: INTERNAL naming the OpenSSL call that failed; the file errors of the writes.

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/service/client_security.h"
#include "pmon/service/security.h"

namespace pmon::service {

struct IssuedCert {
  std::string cert_pem, key_pem;
};

class ThrowawayCa {
 public:
  // A new self-signed CA named `name` (its common name).
  static absl::StatusOr<ThrowawayCa> Create(std::string_view name);
  // A certificate for `common_name` with these DNS names and IP addresses as subject alternative
  // names, good for TLS servers and clients, signed by this CA.
  absl::StatusOr<IssuedCert> Issue(std::string_view common_name,
                                   const std::vector<std::string>& dns_names,
                                   const std::vector<std::string>& ip_addresses) const;
  const std::string& cert_pem() const { return ca_.cert_pem; }

 private:
  IssuedCert ca_;
};

// 32 random bytes (OpenSSL's RAND_bytes) as 64 hex digits.
absl::StatusOr<std::string> RandomToken();

// The files of WriteThrowawaySecurity, and the secrets a client needs.
struct ThrowawaySecurity {
  std::filesystem::path ca, cert, key, tokens, observe_token_file, operate_token_file;
  std::string ca_pem, cert_pem, key_pem, observe_token, operate_token;

  // Server flags for TLS + tokens; `mutual` also requires client certificates of this CA.
  SecurityOptions Server(bool mutual = false) const;
  // A client of such a server holding the token of `role` (and, with `mutual`, the certificate).
  ClientSecurity Client(Role role, bool mutual = false) const;
  // The same as files, for a client process (e.g. pmon-dec's --monitor-* flags).
  ClientSecurityOptions ClientFiles(Role role, bool mutual = false) const;
};

// Creates `dir` (0700) and writes ca.pem, server.pem, server.key, tokens (the token file),
// observe.token and operate.token into it; keys and tokens are 0600.
absl::StatusOr<ThrowawaySecurity> WriteThrowawaySecurity(const std::filesystem::path& dir);

}  // namespace pmon::service
