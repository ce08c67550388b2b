#pragma once
// pmon-monitor's early-verdict flags (early_rule.h) in one call, so that main.cc gets one line:
//
//   pmon::monitor::EarlyOptions early;
//   pmon::monitor::AddEarlyFlags(app, &early);
//   CLI11_PARSE(app, argc, argv);
//   config.early = early;

#include <string>

#include "CLI/CLI.hpp"
#include "pmon/monitor/early_options.h"

namespace pmon::monitor {

inline void AddEarlyFlags(CLI::App& app, EarlyOptions* o) {
  app.add_option_function<std::string>(
         "--early-verdicts", [o](const std::string& v) { o->enabled = v == "on"; },
         "on: after a Calibrate with a dataset, provisional verdicts before the window ends, "
         "where the calibrated stopping rule allows (docs/monitor.md \"Early verdicts\"); off: "
         "final verdicts only (default on)")
      ->check(CLI::IsMember({"on", "off"}));
  app.add_option("--early-checkpoints", o->checkpoints,
                 "Samples after the trigger at which an open window's prefix is scored, "
                 "ascending, each below the feature stage's window")
      ->delimiter(',')
      ->capture_default_str();
  app.add_option("--early-precision", o->rule.target_precision,
                 "Fraction of the calibration windows' provisional verdicts that must be right, "
                 "per checkpoint")
      ->check(CLI::Range(0.5, 1.0))
      ->capture_default_str();
}

}  // namespace pmon::monitor
