#pragma once
// SHA-256 (FIPS 180-4) of a byte string or a file, for checking data files against a SHA256SUMS
// list. The digest is Nettle's (Debian's nettle-dev, the library GnuTLS uses). Pure functions,
// thread-safe; a file is hashed in 64 KiB pieces, not read into memory.
//
//   absl::Status s = VerifySha256Sums(dir / "lp1.data", dir / "SHA256SUMS");

#include <filesystem>
#include <string>
#include <string_view>

#include "absl/status/statusor.h"

namespace pmon::eval {

// Lower-case hex digest (64 characters).
std::string Sha256Hex(std::string_view bytes);

// The digest of a file's bytes; NOT_FOUND when it cannot be opened, DATA_LOSS on a read error.
absl::StatusOr<std::string> Sha256HexOfFile(const std::filesystem::path& file);

// Looks `file`'s name up in `sums` (lines "<64 hex>  <name>", as sha256sum writes them) and
// compares it with the file's digest. NOT_FOUND when the list does not exist or does not name the
// file; DATA_LOSS when the digest differs (the message has both digests).
absl::Status VerifySha256Sums(const std::filesystem::path& file, const std::filesystem::path& sums);

}  // namespace pmon::eval
