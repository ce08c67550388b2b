// Fuzz target: .pmds datasets (ReadDataset) — the file Train reads from a path a client names.
// Seeds (fuzz/corpus/dataset_fuzzer): a PMONDS02 file (an example and a trial record), whose
// mutations mostly stop at a record's checksum, and a PMONDS01 file, which has no checksum, so
// that its mutations reach the protobuf parser and the example and record checks behind it.
#include <cstddef>
#include <cstdint>

#include "fuzz_input.h"
#include "pmon/framework/dataset.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  pmon::fuzz::FileFromBytes file(data, size);
  (void)pmon::ReadDataset(file.path());
  return 0;
}
