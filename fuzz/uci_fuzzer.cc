// Fuzz target: UCI Robot Execution Failures files (ParseUciFile).
#include <cstddef>
#include <cstdint>

#include "fuzz_input.h"
#include "pmon/framework/uci.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  pmon::fuzz::FileFromBytes file(data, size);
  (void)pmon::ParseUciFile(file.path());
  return 0;
}
