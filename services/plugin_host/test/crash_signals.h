#pragma once
// For the tests that crash a child process on purpose (a plugin host, or a server with the
// plugin in process) and check the signal it died of. Under AddressSanitizer the child would
// catch its own SIGSEGV or SIGBUS, print a report and abort (signal 6, with abort_on_error), so
// the tests would see the sanitizer, not the crash. Including this header appends
// handle_segv=0:handle_sigbus=0 to ASAN_OPTIONS before main, for the children only: this
// process has parsed its options already, and ASan still checks every child's memory accesses.
// A release build is unchanged.
#include <cstdlib>
#include <string>

namespace pmon::testing {
#if defined(__SANITIZE_ADDRESS__)
inline const bool kChildrenDieOfTheirSignals = [] {
  const char* o = std::getenv("ASAN_OPTIONS");
  const std::string now = o ? o : "";
  ::setenv("ASAN_OPTIONS", (now + (now.empty() ? "" : ":") + "handle_segv=0:handle_sigbus=0").c_str(),
           1);
  return true;
}();
#endif
}  // namespace pmon::testing
