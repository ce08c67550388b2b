#pragma once
// pmon-scorbot's resource flags, in one call so that main.cc gets one line:
//   --max-sensor-streams N   concurrent StreamSensors calls (each holds a thread); the one beyond
//                            is RESOURCE_EXHAUSTED naming the flag (default 32)
//   --move-lease-ms MS       a point move stops when its client made no call for this long
//                            (simulation clock; default 1000)
//
//   pmon::scorbot::AddLimitFlags(app, &options);
//   CLI11_PARSE(app, argc, argv);

#include "CLI/CLI.hpp"
#include "pmon/scorbot/server.h"

namespace pmon::scorbot {

void AddLimitFlags(CLI::App& app, RunOptions* options);

}  // namespace pmon::scorbot
