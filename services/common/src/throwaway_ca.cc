#include "pmon/service/throwaway_ca.h"

#include <fcntl.h>
#include <openssl/bn.h>
#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/rand.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <memory>

#include "absl/strings/escaping.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace pmon::service {
namespace {

namespace fs = std::filesystem;

constexpr long kNotBeforeS = -3600;         // an hour ago: clocks a little apart still agree
constexpr long kValidS = 2 * 24 * 3600;     // two days: longer than any run that makes one
constexpr int kSerialBits = 64;

struct Free {
  void operator()(EVP_PKEY* p) const { EVP_PKEY_free(p); }
  void operator()(X509* p) const { X509_free(p); }
  void operator()(BIO* p) const { BIO_free(p); }
  void operator()(BIGNUM* p) const { BN_free(p); }
  void operator()(X509_EXTENSION* p) const { X509_EXTENSION_free(p); }
};
template <typename T>
using Ptr = std::unique_ptr<T, Free>;

absl::Status OpenSslError(std::string_view call) {
  char buf[256] = {};
  ERR_error_string_n(ERR_get_error(), buf, sizeof buf);
  return absl::InternalError(absl::StrCat("OpenSSL ", std::string(call), ": ", buf));
}

std::string ToPem(BIO* bio) {
  char* data = nullptr;
  const long n = BIO_get_mem_data(bio, &data);
  return std::string(data, static_cast<std::size_t>(n));
}

absl::StatusOr<std::string> CertPem(X509* x) {
  Ptr<BIO> b(BIO_new(BIO_s_mem()));
  if (!b || PEM_write_bio_X509(b.get(), x) != 1) return OpenSslError("PEM_write_bio_X509");
  return ToPem(b.get());
}

absl::StatusOr<std::string> KeyPem(EVP_PKEY* k) {
  Ptr<BIO> b(BIO_new(BIO_s_mem()));
  if (!b || PEM_write_bio_PrivateKey(b.get(), k, nullptr, nullptr, 0, nullptr, nullptr) != 1) {
    return OpenSslError("PEM_write_bio_PrivateKey");
  }
  return ToPem(b.get());
}

absl::Status AddExtension(X509* cert, X509* issuer, int nid, const std::string& value) {
  X509V3_CTX ctx;
  X509V3_set_ctx(&ctx, issuer, cert, nullptr, nullptr, 0);
  Ptr<X509_EXTENSION> ext(X509V3_EXT_conf_nid(nullptr, &ctx, nid, value.c_str()));
  if (!ext || X509_add_ext(cert, ext.get(), -1) != 1) {
    return OpenSslError(absl::StrCat("X509V3_EXT_conf_nid ", OBJ_nid2sn(nid), " ", value));
  }
  return absl::OkStatus();
}

// A certificate for `key` named `cn`, signed by `issuer_key` (self-signed when issuer is null).
absl::StatusOr<Ptr<X509>> MakeCert(EVP_PKEY* key, std::string_view cn, X509* issuer,
                                   EVP_PKEY* issuer_key,
                                   const std::vector<std::pair<int, std::string>>& extensions) {
  Ptr<X509> x(X509_new());
  Ptr<BIGNUM> serial(BN_new());
  if (!x || !serial || X509_set_version(x.get(), 2) != 1 ||
      BN_rand(serial.get(), kSerialBits, BN_RAND_TOP_ANY, BN_RAND_BOTTOM_ANY) != 1 ||
      BN_to_ASN1_INTEGER(serial.get(), X509_get_serialNumber(x.get())) == nullptr ||
      X509_gmtime_adj(X509_getm_notBefore(x.get()), kNotBeforeS) == nullptr ||
      X509_gmtime_adj(X509_getm_notAfter(x.get()), kValidS) == nullptr ||
      X509_set_pubkey(x.get(), key) != 1) {
    return OpenSslError("X509 fields");
  }
  X509_NAME* name = X509_get_subject_name(x.get());
  const std::string cn_s(cn);
  if (X509_NAME_add_entry_by_txt(name, "CN", MBSTRING_UTF8,
                                 reinterpret_cast<const unsigned char*>(cn_s.c_str()), -1, -1,
                                 0) != 1 ||
      X509_set_issuer_name(x.get(), issuer ? X509_get_subject_name(issuer) : name) != 1) {
    return OpenSslError("X509 names");
  }
  X509* signer = issuer ? issuer : x.get();
  for (const auto& [nid, value] : extensions) {
    if (absl::Status s = AddExtension(x.get(), signer, nid, value); !s.ok()) return s;
  }
  if (X509_sign(x.get(), issuer_key, EVP_sha256()) <= 0) return OpenSslError("X509_sign");
  return x;
}

template <typename T, typename Read>
absl::StatusOr<Ptr<T>> FromPem(const std::string& pem, Read read, std::string_view what) {
  Ptr<BIO> b(BIO_new_mem_buf(pem.data(), static_cast<int>(pem.size())));
  Ptr<T> out(b ? read(b.get(), nullptr, nullptr, nullptr) : nullptr);
  if (!out) return OpenSslError(what);
  return out;
}

absl::Status WriteFile(const fs::path& path, std::string_view text, mode_t mode) {
  const int fd = open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC | O_NOFOLLOW, mode);
  if (fd < 0) return absl::InternalError(absl::StrCat(path.string(), ": ", std::strerror(errno)));
  const ssize_t n = write(fd, text.data(), text.size());
  const bool ok = n == static_cast<ssize_t>(text.size()) && fchmod(fd, mode) == 0;
  close(fd);
  if (!ok) return absl::InternalError(absl::StrCat(path.string(), ": short write"));
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<ThrowawayCa> ThrowawayCa::Create(std::string_view name) {
  Ptr<EVP_PKEY> key(EVP_EC_gen("P-256"));
  if (!key) return OpenSslError("EVP_EC_gen");
  absl::StatusOr<Ptr<X509>> cert =
      MakeCert(key.get(), name, nullptr, key.get(),
               {{NID_basic_constraints, "critical,CA:TRUE"},
                {NID_key_usage, "critical,keyCertSign,cRLSign"},
                {NID_subject_key_identifier, "hash"}});
  if (!cert.ok()) return cert.status();
  ThrowawayCa ca;
  absl::StatusOr<std::string> cert_pem = CertPem(cert->get());
  if (!cert_pem.ok()) return cert_pem.status();
  absl::StatusOr<std::string> key_pem = KeyPem(key.get());
  if (!key_pem.ok()) return key_pem.status();
  ca.ca_ = {*std::move(cert_pem), *std::move(key_pem)};
  return ca;
}

absl::StatusOr<IssuedCert> ThrowawayCa::Issue(std::string_view common_name,
                                              const std::vector<std::string>& dns_names,
                                              const std::vector<std::string>& ip_addresses) const {
  absl::StatusOr<Ptr<X509>> ca = FromPem<X509>(ca_.cert_pem, PEM_read_bio_X509, "CA certificate");
  if (!ca.ok()) return ca.status();
  absl::StatusOr<Ptr<EVP_PKEY>> ca_key =
      FromPem<EVP_PKEY>(ca_.key_pem, PEM_read_bio_PrivateKey, "CA key");
  if (!ca_key.ok()) return ca_key.status();
  Ptr<EVP_PKEY> key(EVP_EC_gen("P-256"));
  if (!key) return OpenSslError("EVP_EC_gen");
  std::vector<std::string> san;
  for (const auto& d : dns_names) san.push_back("DNS:" + d);
  for (const auto& ip : ip_addresses) san.push_back("IP:" + ip);
  std::vector<std::pair<int, std::string>> ext = {
      {NID_basic_constraints, "critical,CA:FALSE"},
      {NID_key_usage, "critical,digitalSignature,keyEncipherment"},
      {NID_ext_key_usage, "serverAuth,clientAuth"},
      {NID_authority_key_identifier, "keyid"}};
  if (!san.empty()) ext.push_back({NID_subject_alt_name, absl::StrJoin(san, ",")});
  absl::StatusOr<Ptr<X509>> cert = MakeCert(key.get(), common_name, ca->get(), ca_key->get(), ext);
  if (!cert.ok()) return cert.status();
  absl::StatusOr<std::string> cert_pem = CertPem(cert->get());
  if (!cert_pem.ok()) return cert_pem.status();
  absl::StatusOr<std::string> key_pem = KeyPem(key.get());
  if (!key_pem.ok()) return key_pem.status();
  return IssuedCert{*std::move(cert_pem), *std::move(key_pem)};
}

absl::StatusOr<std::string> RandomToken() {
  unsigned char bytes[32];
  if (RAND_bytes(bytes, sizeof bytes) != 1) return OpenSslError("RAND_bytes");
  return absl::BytesToHexString(absl::string_view(reinterpret_cast<char*>(bytes), sizeof bytes));
}

SecurityOptions ThrowawaySecurity::Server(bool mutual) const {
  SecurityOptions o;
  o.tls_cert = cert;
  o.tls_key = key;
  o.auth_tokens = tokens;
  if (mutual) o.tls_client_ca = ca;
  return o;
}

ClientSecurity ThrowawaySecurity::Client(Role role, bool mutual) const {
  return ClientSecurity::FromPem(ca_pem, role == Role::kOperate ? operate_token : observe_token,
                                 mutual ? cert_pem : "", mutual ? key_pem : "");
}

ClientSecurityOptions ThrowawaySecurity::ClientFiles(Role role, bool mutual) const {
  ClientSecurityOptions o;
  o.tls_ca = ca;
  o.token_file = role == Role::kOperate ? operate_token_file : observe_token_file;
  if (mutual) o.tls_cert = cert, o.tls_key = key;
  return o;
}

absl::StatusOr<ThrowawaySecurity> WriteThrowawaySecurity(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || chmod(dir.c_str(), 0700) != 0) {
    return absl::InternalError(absl::StrCat(dir.string(), ": cannot create (", ec.message(), ")"));
  }
  absl::StatusOr<ThrowawayCa> ca = ThrowawayCa::Create("pmon throwaway CA");
  if (!ca.ok()) return ca.status();
  absl::StatusOr<IssuedCert> leaf = ca->Issue("pmon", {"localhost"}, {"127.0.0.1", "::1"});
  if (!leaf.ok()) return leaf.status();
  absl::StatusOr<std::string> observe = RandomToken(), operate = RandomToken();
  if (!observe.ok()) return observe.status();
  if (!operate.ok()) return operate.status();
  ThrowawaySecurity s{dir / "ca.pem",        dir / "server.pem",    dir / "server.key",
                      dir / "tokens",        dir / "observe.token", dir / "operate.token",
                      ca->cert_pem(),        leaf->cert_pem,        leaf->key_pem,
                      *observe,              *operate};
  const std::string table = absl::StrCat(
      "# pmon throwaway tokens: ROLE SHA256_HEX_OF_TOKEN (the tokens are in *.token)\n",
      TokenFileLine(Role::kObserve, s.observe_token), TokenFileLine(Role::kOperate, s.operate_token));
  const std::string observe_line = s.observe_token + "\n", operate_line = s.operate_token + "\n";
  const std::tuple<const fs::path&, std::string_view, mode_t> files[] = {
      {s.ca, s.ca_pem, 0644},
      {s.cert, s.cert_pem, 0644},
      {s.key, s.key_pem, 0600},
      {s.tokens, table, 0600},
      {s.observe_token_file, observe_line, 0600},
      {s.operate_token_file, operate_line, 0600}};
  for (const auto& [path, text, mode] : files) {
    if (absl::Status st = WriteFile(path, text, mode); !st.ok()) return st;
  }
  return s;
}

}  // namespace pmon::service
