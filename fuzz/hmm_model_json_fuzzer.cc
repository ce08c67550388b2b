// Fuzz target: Gaussian-HMM models as JSON (pmon hmm fit/score/sample read these, and the hmm
// plugin's model payload is built on the same reader).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "pmon/hmm/model_io.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  (void)pmon::hmm::ModelFromJson(std::string_view(reinterpret_cast<const char*>(data), size));
  return 0;
}
