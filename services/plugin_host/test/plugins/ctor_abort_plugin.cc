// A well-formed plugin library whose static constructor aborts: dlopen runs it, so no file check
// can catch it, and only a process of its own keeps the server alive (isolation tests).
#include <cstdlib>

#include "pmon/framework/plugin_export.h"

namespace {

__attribute__((constructor)) void AbortOnLoad() { std::abort(); }

std::unique_ptr<pmon::MonitorPlugin> Create() { return nullptr; }

}  // namespace

PMON_EXPORT_MONITOR(Create)
