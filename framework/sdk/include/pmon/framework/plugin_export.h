#pragma once
// What a monitor plugin's one .cc file uses to export itself:
//
//   std::unique_ptr<pmon::MonitorPlugin> CreateMyMonitor() { return std::make_unique<My>(); }
//   PMON_EXPORT_MONITOR(CreateMyMonitor)
//
// It exports two symbols, visible even though plugins build with hidden visibility:
//   pmon_monitor_api_version  (std::uint32_t, = kMonitorApiVersion at build time)
//   pmon_create_monitor       (Boost.DLL alias of the factory)

#include <boost/dll/alias.hpp>
#include <cstdint>
#include <memory>

#include "pmon/framework/monitor_plugin.h"

namespace pmon {
using MonitorFactory = std::unique_ptr<MonitorPlugin>();
}  // namespace pmon

#define PMON_EXPORT_MONITOR(factory)                                               \
  extern "C" BOOST_SYMBOL_EXPORT const std::uint32_t pmon_monitor_api_version =    \
      ::pmon::kMonitorApiVersion;                                                  \
  BOOST_DLL_ALIAS(factory, pmon_create_monitor)
