#include "pmon/plugin_host/address_space.h"

#include <unistd.h>

#include <fstream>

namespace pmon::plugin_host {

std::uint64_t MappedBytes() {
  std::ifstream statm("/proc/self/statm");
  std::uint64_t pages = 0;
  statm >> pages;
  return pages * static_cast<std::uint64_t>(sysconf(_SC_PAGESIZE));
}

}  // namespace pmon::plugin_host
