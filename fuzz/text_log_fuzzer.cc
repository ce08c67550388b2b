// Fuzz target: recorded F/T text logs and their labels (logs/ text_log.h), the input of
// `pmon log import`: ReadTextLog with a header line (columns from the file: delimiter detection,
// column names, numbers, stamps, rates and gaps, trial columns), and ReadLabels (time,state or
// time,event, optional trial column). The first byte picks the reader; the rest is the file.
#include <cstddef>
#include <cstdint>

#include "fuzz_input.h"
#include "pmon/logs/text_log.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  pmon::fuzz::FileFromBytes file(data + 1, size - 1);
  if (data[0] % 2 == 0) {
    pmon::logs::TextLogOptions o;  // columns from the header
    (void)pmon::logs::ReadTextLog(file.path(), o);
  } else {
    (void)pmon::logs::ReadLabels(file.path(), pmon::logs::TimeUnit::kSeconds);
  }
  return 0;
}
