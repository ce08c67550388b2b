// Fuzz target: F/T logs as CSV (ReadCsv), the replay back end's and pmon dataset's input.
#include <cstddef>
#include <cstdint>

#include "fuzz_input.h"
#include "pmon/framework/dataset.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  pmon::fuzz::FileFromBytes file(data, size);
  (void)pmon::ReadCsv(file.path(), 500.0);
  return 0;
}
