#pragma once
// The calling process's mapped address space, as the host's RLIMIT_AS sees it: the first field of
// /proc/self/statm (pages) in bytes; 0 when it cannot be read. The host compares it with
// --memory-limit-mb before applying the limit (a sanitizer build maps terabytes of shadow memory
// at start, so no limit can apply there), and tests ask it to know whether the limit applies.
// Threading: any thread. Allocation: a file stream.
//
//   if (plugin_host::MappedBytes() >= limit) { /* leave RLIMIT_AS off, say so */ }

#include <cstdint>

namespace pmon::plugin_host {

std::uint64_t MappedBytes();

}  // namespace pmon::plugin_host
