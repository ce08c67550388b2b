// Fuzz target: task files in protobuf text format (TaskModel::FromText), the file every command
// and server reads first. Any input must give a TaskModel or a status, never a crash.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "pmon/framework/task_model.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  auto task = pmon::TaskModel::FromText(
      std::string_view(reinterpret_cast<const char*>(data), size));
  if (task.ok()) {
    // Exercise the queries the DEC and the monitor make on a validated task.
    for (int s = 0; s < task->num_states(); ++s) {
      (void)task->Admissible(s);
      (void)task->ShortestPath(s, task->num_states() - 1);
    }
  }
  return 0;
}
