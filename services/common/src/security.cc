#include "pmon/service/security.h"

#include "pmon/service/logging.h"

#include <grpcpp/security/auth_metadata_processor.h>
#include <grpcpp/security/server_credentials.h>
#include <nettle/memops.h>
#include <nettle/sha2.h>

#include <CLI/CLI.hpp>
#include <fstream>
#include <iostream>
#include <iterator>

#include "absl/strings/ascii.h"
#include "absl/strings/escaping.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"

namespace pmon::service {
namespace {

constexpr Role kObserve = Role::kObserve;
constexpr Role kOperate = Role::kOperate;

// Reading is observe; anything that changes the server, its models or the cell is operate.
// security_test checks that every method of every service descriptor has a row.
constexpr MethodRole kMethodRoles[] = {
    {"/pmon.v1.MonitorService/ListPlugins", kObserve},
    {"/pmon.v1.MonitorService/LoadPlugin", kOperate},
    {"/pmon.v1.MonitorService/UnloadPlugin", kOperate},
    {"/pmon.v1.MonitorService/Train", kOperate},
    {"/pmon.v1.MonitorService/Calibrate", kOperate},
    {"/pmon.v1.MonitorService/GetModel", kObserve},
    {"/pmon.v1.MonitorService/PutModel", kOperate},
    {"/pmon.v1.MonitorService/Recognize", kObserve},
    {"/pmon.v1.MonitorService/Monitor", kObserve},
    {"/pmon.v1.MonitorService/GetStats", kObserve},
    {"/pmon.v1.ScorbotService/GetState", kObserve},
    {"/pmon.v1.ScorbotService/Home", kOperate},
    {"/pmon.v1.ScorbotService/ServoOn", kOperate},
    {"/pmon.v1.ScorbotService/ServoOff", kOperate},
    {"/pmon.v1.ScorbotService/StreamVelocity", kOperate},
    {"/pmon.v1.ScorbotService/MoveTo", kOperate},
    {"/pmon.v1.ScorbotService/Abort", kOperate},
    {"/pmon.v1.ScorbotService/ClearFault", kOperate},
    {"/pmon.v1.ScorbotService/ResetScenario", kOperate},
    {"/pmon.v1.ScorbotService/StreamSensors", kObserve},
    {"/pmon.v1.ScorbotService/InjectFault", kOperate},
    {"/pmon.v1.ScorbotService/ClearInjectedFaults", kOperate},
    {"/pmon.v1.ControllerService/RunTask", kOperate},
    {"/pmon.v1.ControllerService/Abort", kOperate},
    {"/grpc.health.v1.Health/Check", kObserve},
    {"/grpc.health.v1.Health/Watch", kObserve},
    {"/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo", kObserve},
};

constexpr std::string_view kBearer = "Bearer ";

class TokenProcessor final : public grpc::AuthMetadataProcessor {
 public:
  explicit TokenProcessor(std::shared_ptr<const TokenTable> tokens) : tokens_(std::move(tokens)) {}
  bool IsBlocking() const override { return false; }

  grpc::Status Process(const InputMetadata& metadata, grpc::AuthContext* context,
                       OutputMetadata* consumed, OutputMetadata*) override {
    auto get = [&](std::string_view key) -> std::optional<std::string_view> {
      const auto it = metadata.find(grpc::string_ref(key.data(), key.size()));
      if (it == metadata.end()) return std::nullopt;
      return std::string_view(it->second.data(), it->second.size());
    };
    const std::string_view method = get(":path").value_or("");
    const std::optional<std::string_view> auth = get("authorization");
    absl::StatusOr<Role> role = Authorize(*tokens_, method, auth);
    if (!role.ok()) {
      return grpc::Status(static_cast<grpc::StatusCode>(role.status().code()),
                          std::string(role.status().message()));
    }
    context->AddProperty("pmon.role", std::string(RoleName(*role)));
    // The token is not passed on to the handler's metadata.
    consumed->insert({"authorization", std::string(*auth)});
    return grpc::Status::OK;
  }

 private:
  std::shared_ptr<const TokenTable> tokens_;
};

bool Given(const std::filesystem::path& p) { return !p.empty(); }

}  // namespace

std::string_view RoleName(Role role) { return role == kOperate ? "operate" : "observe"; }

std::span<const MethodRole> MethodRoles() { return kMethodRoles; }

std::optional<Role> RequiredRole(std::string_view method) {
  for (const MethodRole& r : kMethodRoles) {
    if (r.method == method) return r.role;
  }
  return std::nullopt;
}

TokenTable::Digest HashToken(std::string_view token) {
  sha256_ctx ctx;
  sha256_init(&ctx);
  sha256_update(&ctx, token.size(), reinterpret_cast<const std::uint8_t*>(token.data()));
  TokenTable::Digest d;
  sha256_digest(&ctx, d.size(), d.data());
  return d;
}

std::string TokenFileLine(Role role, std::string_view token) {
  const TokenTable::Digest d = HashToken(token);
  return absl::StrCat(std::string(RoleName(role)), " ",
                      absl::BytesToHexString(absl::string_view(
                          reinterpret_cast<const char*>(d.data()), d.size())),
                      "\n");
}

absl::StatusOr<std::string> ReadSmallFile(const std::filesystem::path& file,
                                          std::string_view flag) {
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    return absl::NotFoundError(absl::StrCat(std::string(flag), " = ", file.string(), ": cannot open"));
  }
  return std::string(std::istreambuf_iterator<char>(in), {});
}

absl::StatusOr<TokenTable> TokenTable::FromFile(const std::filesystem::path& file) {
  absl::StatusOr<std::string> text = ReadSmallFile(file, "--auth-tokens");
  if (!text.ok()) return text.status();
  return FromText(*text, file.string());
}

absl::StatusOr<TokenTable> TokenTable::FromText(std::string_view text, std::string_view name) {
  TokenTable table;
  int line_no = 0;
  for (absl::string_view line : absl::StrSplit(absl::string_view(text.data(), text.size()), '\n')) {
    ++line_no;
    line = absl::StripAsciiWhitespace(line);
    if (line.empty() || line.front() == '#') continue;
    auto bad = [&](std::string_view rule) {
      return absl::InvalidArgumentError(
          absl::StrCat("--auth-tokens ", std::string(name), ":", line_no, ": ", std::string(rule)));
    };
    std::vector<absl::string_view> fields =
        absl::StrSplit(line, absl::ByAnyChar(" \t"), absl::SkipEmpty());
    if (fields.size() != 2) return bad("expected 'ROLE SHA256_HEX' (two fields)");
    Entry e;
    if (fields[0] == "observe") {
      e.role = kObserve;
    } else if (fields[0] == "operate") {
      e.role = kOperate;
    } else {
      return bad(absl::StrCat("role = '", fields[0], "'. Violated constraint: observe or operate"));
    }
    const absl::string_view hex = fields[1];
    if (hex.size() != 64 ||
        !std::all_of(hex.begin(), hex.end(), [](char c) { return absl::ascii_isxdigit(c); })) {
      return bad("the hash must be 64 hexadecimal digits (the SHA-256 of the token, e.g. from "
                 "`printf %s TOKEN | sha256sum`)");
    }
    const std::string bytes = absl::HexStringToBytes(hex);
    std::copy(bytes.begin(), bytes.end(), e.digest.begin());
    for (const Entry& other : table.entries_) {
      if (other.digest == e.digest) return bad("this token's hash is listed twice");
    }
    table.entries_.push_back(e);
  }
  if (table.entries_.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("--auth-tokens ", std::string(name), ": no token (one line per token: ROLE SHA256_HEX)"));
  }
  return table;
}

std::optional<Role> TokenTable::Find(std::string_view token) const {
  const Digest d = HashToken(token);
  std::optional<Role> found;
  for (const Entry& e : entries_) {
    // Every entry is compared (no early exit), each comparison in constant time.
    if (memeql_sec(e.digest.data(), d.data(), d.size()) != 0) found = e.role;
  }
  return found;
}

int TokenTable::Count(Role role) const {
  return static_cast<int>(
      std::count_if(entries_.begin(), entries_.end(), [&](const Entry& e) { return e.role == role; }));
}

absl::StatusOr<Role> Authorize(const TokenTable& tokens, std::string_view method,
                               std::optional<std::string_view> authorization) {
  const std::string m(method);
  if (!authorization) {
    return absl::UnauthenticatedError(
        absl::StrCat(m, ": no credentials (send 'authorization: Bearer TOKEN')"));
  }
  std::string_view token = *authorization;
  if (token.substr(0, kBearer.size()) != kBearer || token.size() == kBearer.size()) {
    return absl::UnauthenticatedError(
        absl::StrCat(m, ": the authorization metadata must be 'Bearer TOKEN'"));
  }
  token.remove_prefix(kBearer.size());
  const std::optional<Role> role = tokens.Find(token);
  if (!role) return absl::UnauthenticatedError(absl::StrCat(m, ": unknown token"));
  const std::optional<Role> needed = RequiredRole(method);
  if (!needed) {
    return absl::PermissionDeniedError(
        absl::StrCat(m, ": not in the role table (denied to every token)"));
  }
  if (static_cast<int>(*role) < static_cast<int>(*needed)) {
    return absl::PermissionDeniedError(absl::StrCat(m, " needs the ", std::string(RoleName(*needed)),
                                                    " role; this token is ",
                                                    std::string(RoleName(*role))));
  }
  return *role;
}

void AddSecurityFlags(CLI::App& app, SecurityOptions* o) {
  app.add_option("--tls-cert", o->tls_cert,
                 "PEM certificate chain of this server: serve TLS (with --tls-key)");
  app.add_option("--tls-key", o->tls_key, "PEM private key of --tls-cert");
  app.add_option("--tls-client-ca", o->tls_client_ca,
                 "PEM CA bundle: require client certificates signed by it (mutual TLS)");
  app.add_option("--auth-tokens", o->auth_tokens,
                 "token file, one line per token: ROLE SHA256_HEX_OF_TOKEN (roles observe, "
                 "operate); every call then needs 'authorization: Bearer TOKEN' "
                 "(docs/security.md has the role of each method)");
  app.add_flag("--insecure", o->insecure,
               "allow listening on a non-loopback address without TLS and tokens");
}

bool IsLoopbackListen(std::string_view listen_std) {
  const absl::string_view listen(listen_std.data(), listen_std.size());
  if (absl::StartsWith(listen, "unix:") || absl::StartsWith(listen, "unix-abstract:")) {
    return true;
  }
  absl::string_view host = listen;
  if (const auto colon = listen.rfind(':');
      colon != std::string_view::npos && !absl::EndsWith(listen, "]")) {
    host = listen.substr(0, colon);
  }
  if (absl::ConsumePrefix(&host, "[")) absl::ConsumeSuffix(&host, "]");
  if (absl::EqualsIgnoreCase(host, "localhost") || host == "::1") return true;
  std::vector<absl::string_view> octets = absl::StrSplit(host, '.');
  if (octets.size() != 4 || octets[0] != "127") return false;
  for (absl::string_view o : octets) {
    int v = 0;
    if (o.empty() || o.size() > 3 || !absl::SimpleAtoi(o, &v) || v < 0 || v > 255) return false;
  }
  return true;
}

absl::StatusOr<ServerSecurity> MakeServerSecurity(const SecurityOptions& o,
                                                  std::string_view listen,
                                                  std::string_view program) {
  if (Given(o.tls_cert) != Given(o.tls_key)) {
    return absl::InvalidArgumentError(
        "--tls-cert and --tls-key: give both (the certificate and its private key) or neither");
  }
  const bool tls = Given(o.tls_cert);
  if (Given(o.tls_client_ca) && !tls) {
    return absl::InvalidArgumentError(
        "--tls-client-ca: needs --tls-cert and --tls-key (mutual TLS is TLS)");
  }
  const bool loopback = IsLoopbackListen(listen);
  ServerSecurity s;
  if (Given(o.auth_tokens)) {
    absl::StatusOr<TokenTable> t = TokenTable::FromFile(o.auth_tokens);
    if (!t.ok()) return t.status();
    s.tokens = std::make_shared<const TokenTable>(*std::move(t));
    if (!tls && !loopback) {
      return absl::InvalidArgumentError(absl::StrCat(
          "--auth-tokens without --tls-cert: --listen = ", std::string(listen),
          ". Violated constraint: a loopback address (bearer tokens would cross the network in "
          "clear; add --tls-cert and --tls-key)"));
    }
  }
  if (!loopback && !(tls && s.tokens) && !o.insecure) {
    return absl::FailedPreconditionError(absl::StrCat(
        "--listen = ", std::string(listen),
        " is not a loopback address: refusing to serve it without TLS and tokens (give "
        "--tls-cert, --tls-key and --auth-tokens, or --insecure to serve it anyway)"));
  }
  if (tls) {
    grpc::SslServerCredentialsOptions ssl;
    grpc::SslServerCredentialsOptions::PemKeyCertPair pair;
    absl::StatusOr<std::string> cert = ReadSmallFile(o.tls_cert, "--tls-cert");
    if (!cert.ok()) return cert.status();
    absl::StatusOr<std::string> key = ReadSmallFile(o.tls_key, "--tls-key");
    if (!key.ok()) return key.status();
    pair.cert_chain = *std::move(cert);
    pair.private_key = *std::move(key);
    ssl.pem_key_cert_pairs.push_back(std::move(pair));
    if (Given(o.tls_client_ca)) {
      absl::StatusOr<std::string> ca = ReadSmallFile(o.tls_client_ca, "--tls-client-ca");
      if (!ca.ok()) return ca.status();
      ssl.pem_root_certs = *std::move(ca);
      ssl.client_certificate_request = GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY;
    }
    s.credentials = grpc::SslServerCredentials(ssl);
    if (s.credentials == nullptr) {
      return absl::InvalidArgumentError("--tls-cert/--tls-key: gRPC refused the certificate");
    }
  } else if (s.tokens) {
    s.credentials = grpc::experimental::LocalServerCredentials(LOCAL_TCP);
  } else {
    s.credentials = grpc::InsecureServerCredentials();
  }
  if (s.tokens) s.credentials->SetAuthMetadataProcessor(std::make_shared<TokenProcessor>(s.tokens));

  s.summary = absl::StrCat(
      tls ? (Given(o.tls_client_ca) ? "mutual TLS" : "TLS") : "no TLS", ", ",
      s.tokens ? absl::StrCat(s.tokens->size(), " tokens (", s.tokens->Count(kObserve),
                              " observe, ", s.tokens->Count(kOperate), " operate)")
               : std::string("no tokens (every method open to every client)"),
      ", listening on ", std::string(listen), loopback ? " (loopback)" : "");
  // Through the server's log (services/common logging.h), so --log-format json stays one
  // object per line.
  Log(LogLevel::kInfo, "security", {{"server", program}, {"summary", s.summary}});
  if (!loopback && !(tls && s.tokens)) {
    const std::string warning =
        absl::StrCat("--insecure: serving ", std::string(listen), " without ",
                     tls ? "tokens" : "TLS or tokens",
                     ": any client that reaches this address may call every method");
    Log(LogLevel::kWarn, "insecure", {{"server", program}, {"message", warning}});
  }
  return s;
}

}  // namespace pmon::service
