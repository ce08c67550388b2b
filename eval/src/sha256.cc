#include "pmon/eval/sha256.h"

#include <nettle/sha2.h>

#include <array>
#include <fstream>
#include <sstream>
#include <vector>

namespace pmon::eval {
namespace {

constexpr std::size_t kFileChunk = 64 * 1024;

std::string Hex(sha256_ctx& ctx) {
  std::array<std::uint8_t, SHA256_DIGEST_SIZE> d;
  sha256_digest(&ctx, d.size(), d.data());
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  out.reserve(2 * d.size());
  for (std::uint8_t b : d) {
    out.push_back(kHex[b >> 4]);
    out.push_back(kHex[b & 0xf]);
  }
  return out;
}

}  // namespace

std::string Sha256Hex(std::string_view bytes) {
  sha256_ctx ctx;
  sha256_init(&ctx);
  sha256_update(&ctx, bytes.size(), reinterpret_cast<const std::uint8_t*>(bytes.data()));
  return Hex(ctx);
}

absl::StatusOr<std::string> Sha256HexOfFile(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return absl::NotFoundError("cannot open " + file.string());
  sha256_ctx ctx;
  sha256_init(&ctx);
  std::vector<char> buf(kFileChunk);
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    sha256_update(&ctx, static_cast<std::size_t>(in.gcount()),
                  reinterpret_cast<const std::uint8_t*>(buf.data()));
  }
  if (in.bad()) return absl::DataLossError("read error in " + file.string());
  return Hex(ctx);
}

absl::Status VerifySha256Sums(const std::filesystem::path& file,
                              const std::filesystem::path& sums) {
  std::ifstream list(sums);
  if (!list) return absl::NotFoundError("no checksum list " + sums.string());
  const std::string name = file.filename().string();
  std::string line, expected;
  while (std::getline(list, line)) {
    std::istringstream ls(line);
    std::string digest, listed;
    if (!(ls >> digest >> listed)) continue;
    if (!listed.empty() && listed[0] == '*') listed.erase(0, 1);  // binary-mode marker
    if (listed == name) expected = digest;
  }
  if (expected.empty()) return absl::NotFoundError(sums.string() + " does not list " + name);
  absl::StatusOr<std::string> got = Sha256HexOfFile(file);
  if (!got.ok()) return got.status();
  if (*got != expected) {
    return absl::DataLossError(file.string() + ": SHA-256 " + *got + " differs from " + expected +
                               " listed in " + sums.string());
  }
  return absl::OkStatus();
}

}  // namespace pmon::eval
