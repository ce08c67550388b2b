#include "pmon/service/client_security.h"

#include <grpcpp/create_channel.h>

#include <CLI/CLI.hpp>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "pmon/service/security.h"

namespace pmon::service {
namespace {

// The token as call metadata on a LocalCredentials channel (whose security level, NONE for
// LOCAL_TCP, is below what AccessTokenCredentials asks for).
class TokenPlugin final : public grpc::MetadataCredentialsPlugin {
 public:
  explicit TokenPlugin(std::string token) : value_("Bearer " + std::move(token)) {}
  bool IsBlocking() const override { return false; }
  grpc::Status GetMetadata(grpc::string_ref, grpc::string_ref, const grpc::AuthContext&,
                           std::multimap<std::string, std::string>* metadata) override {
    metadata->insert({"authorization", value_});
    return grpc::Status::OK;
  }

 private:
  std::string value_;
};

std::string Flag(std::string_view peer, std::string_view name) {
  return peer.empty() ? absl::StrCat("--", std::string(name))
                      : absl::StrCat("--", std::string(peer), "-", std::string(name));
}

}  // namespace

void AddClientSecurityFlags(CLI::App& app, std::string_view peer, ClientSecurityOptions* o) {
  const std::string who = peer.empty() ? "the server" : absl::StrCat("pmon-", std::string(peer));
  app.add_option(Flag(peer, "tls-ca"), o->tls_ca,
                 absl::StrCat("PEM root CA of ", who, "'s certificate: connect with TLS"));
  app.add_option(Flag(peer, "token-file"), o->token_file,
                 absl::StrCat("file holding the bearer token sent to ", who, " (first line)"));
  app.add_option(Flag(peer, "tls-cert"), o->tls_cert,
                 absl::StrCat("PEM client certificate for ", who, " (mutual TLS)"));
  app.add_option(Flag(peer, "tls-key"), o->tls_key,
                 absl::StrCat("PEM private key of ", Flag(peer, "tls-cert")));
  app.add_option(Flag(peer, "tls-server-name"), o->tls_server_name,
                 absl::StrCat("name to verify in ", who,
                              "'s certificate (default: the address's host)"));
}

absl::StatusOr<ClientSecurity> ClientSecurity::Load(const ClientSecurityOptions& o,
                                                    std::string_view prefix) {
  const std::string p(prefix.empty() ? "-" : prefix);
  ClientSecurity c;
  if (!o.tls_ca.empty()) {
    absl::StatusOr<std::string> ca = ReadSmallFile(o.tls_ca, p + "-tls-ca");
    if (!ca.ok()) return ca.status();
    c.root_ca_ = *std::move(ca);
  } else if (!o.tls_cert.empty() || !o.tls_key.empty() || !o.tls_server_name.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(p, "-tls-cert/-tls-key/-tls-server-name: need ", p, "-tls-ca (TLS)"));
  }
  if (o.tls_cert.empty() != o.tls_key.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(p, "-tls-cert and ", p, "-tls-key: give both or neither"));
  }
  if (!o.tls_cert.empty()) {
    absl::StatusOr<std::string> cert = ReadSmallFile(o.tls_cert, p + "-tls-cert");
    if (!cert.ok()) return cert.status();
    absl::StatusOr<std::string> key = ReadSmallFile(o.tls_key, p + "-tls-key");
    if (!key.ok()) return key.status();
    c.cert_ = *std::move(cert);
    c.key_ = *std::move(key);
  }
  if (!o.token_file.empty()) {
    absl::StatusOr<std::string> text = ReadSmallFile(o.token_file, p + "-token-file");
    if (!text.ok()) return text.status();
    const absl::string_view first =
        absl::StripAsciiWhitespace(absl::string_view(*text).substr(0, text->find('\n')));
    if (first.empty() ||
        !std::all_of(first.begin(), first.end(), [](char ch) { return ch > ' ' && ch < 127; })) {
      return absl::InvalidArgumentError(absl::StrCat(
          p, "-token-file = ", o.token_file.string(),
          ": the first line must be the token (printable ASCII, no blanks)"));
    }
    c.token_ = std::string(first);
  }
  c.server_name_ = o.tls_server_name;
  return c;
}

ClientSecurity ClientSecurity::FromPem(std::string root_ca_pem, std::string token,
                                       std::string client_cert_pem, std::string client_key_pem,
                                       std::string server_name) {
  ClientSecurity c;
  c.root_ca_ = std::move(root_ca_pem);
  c.token_ = std::move(token);
  c.cert_ = std::move(client_cert_pem);
  c.key_ = std::move(client_key_pem);
  c.server_name_ = std::move(server_name);
  return c;
}

std::shared_ptr<grpc::ChannelCredentials> ClientSecurity::Credentials() const {
  if (tls()) {
    grpc::SslCredentialsOptions ssl;
    ssl.pem_root_certs = root_ca_;
    ssl.pem_cert_chain = cert_;
    ssl.pem_private_key = key_;
    std::shared_ptr<grpc::ChannelCredentials> creds = grpc::SslCredentials(ssl);
    if (!has_token()) return creds;
    return grpc::CompositeChannelCredentials(creds, grpc::AccessTokenCredentials(token_));
  }
  if (has_token()) {
    return grpc::CompositeChannelCredentials(
        grpc::experimental::LocalCredentials(LOCAL_TCP),
        grpc::experimental::MetadataCredentialsFromPlugin(std::make_unique<TokenPlugin>(token_),
                                            GRPC_SECURITY_NONE));
  }
  return grpc::InsecureChannelCredentials();
}

std::shared_ptr<grpc::Channel> ClientSecurity::Channel(const std::string& address,
                                                       grpc::ChannelArguments args) const {
  if (tls() && !server_name_.empty()) args.SetSslTargetNameOverride(server_name_);
  return grpc::CreateCustomChannel(address, Credentials(), args);
}

}  // namespace pmon::service
