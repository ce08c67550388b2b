// Fuzz target: .pmds datasets (ReadDataset) — the file Train reads from a path a client names.
#include <cstddef>
#include <cstdint>

#include "fuzz_input.h"
#include "pmon/framework/dataset.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  pmon::fuzz::FileFromBytes file(data, size);
  (void)pmon::ReadDataset(file.path());
  return 0;
}
