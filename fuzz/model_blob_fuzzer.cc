// Fuzz target: the model envelope (UnwrapModelBlob), which every plugin's LoadModel and the
// server's PutModel pass untrusted bytes through first.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "pmon/framework/model_blob.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string_view bytes(reinterpret_cast<const char*>(data), size);
  std::uint32_t version = 0;
  auto payload = pmon::UnwrapModelBlob(bytes, "hmm", 1, &version);
  if (payload.ok() && payload->size() > bytes.size()) __builtin_trap();
  return 0;
}
