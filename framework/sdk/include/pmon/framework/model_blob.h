#pragma once
// The envelope every saved model travels in: a fixed header, then the plugin's payload.
//
//   offset  size  field
//   0       8     magic "PMONMDL\0"
//   8       4     envelope version (1), little-endian
//   12      4     payload format version (the plugin's own), little-endian
//   16      8     payload length in bytes, little-endian
//   24      4     CRC-32 (IEEE) of the payload
//   28      2     kind length K; then K bytes of kind (the plugin name, e.g. "hmm")
//   30+K    ...   payload
//
// Unwrap refuses, without touching any model: a short or foreign buffer (INVALID_ARGUMENT), a
// truncated payload or a checksum mismatch (DATA_LOSS), another plugin's kind
// (INVALID_ARGUMENT), an unknown payload version (FAILED_PRECONDITION).

#include <cstdint>
#include <string>
#include <string_view>

#include "absl/status/statusor.h"

namespace pmon {

std::string WrapModelBlob(std::string_view kind, std::uint32_t payload_version,
                          std::string_view payload);

// Returns the payload; `max_payload_version` is the newest version the caller can read.
absl::StatusOr<std::string_view> UnwrapModelBlob(std::string_view blob, std::string_view kind,
                                                 std::uint32_t max_payload_version,
                                                 std::uint32_t* payload_version = nullptr);

// CRC-32/IEEE 802.3 (zlib's crc32; Python's and Node's zlib.crc32 give the same value): the
// model envelope's checksum and that of every .pmds record (dataset.h).
std::uint32_t Crc32(std::string_view bytes);

}  // namespace pmon
