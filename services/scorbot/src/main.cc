// pmon-scorbot: the Scorbot driver service. See docs/scorbot.md.
#include <iostream>
#include <map>

#include "CLI/CLI.hpp"
#include "pmon/paths/paths.h"
#include "pmon/scorbot/limit_flags.h"
#include "pmon/scorbot/server.h"
#include "pmon/service/security.h"
#include "pmon/service/logging.h"
#include "pmon/service/metrics.h"
#include "pmon/service/serve.h"

int main(int argc, char** argv) {
  pmon::scorbot::RunOptions o;
  o.task = pmon::paths::DataFile(pmon::paths::kDefaultTask);
  double watchdog_ms = o.driver.watchdog_timeout_s * 1e3;
  std::string clock = "realtime";
  CLI::App app{
      "pmon-scorbot: the Scorbot driver as a gRPC service (pmon.v1.ScorbotService).\n"
      "Homing, servo on/off, Cartesian velocity streaming with a watchdog, point moves, abort,\n"
      "a state machine, sensor streaming at 500 Hz in batches, scenario reset, ground-truth\n"
      "contact states and sensor fault injection. Back ends: the MuJoCo simulated cell (sim)\n"
      "and replay of a recorded log (replay). Prints 'listening on HOST:PORT' once it serves;\n"
      "stops on SIGINT/SIGTERM."};
  app.set_version_flag("--version", pmon::service::VersionLine("pmon-scorbot"));
  app.add_option("--listen", o.listen, "HOST:PORT to serve on; port 0 picks a free one")
      ->capture_default_str();
  app.add_option("--backend", o.backend, "sim (MuJoCo cell) or replay (a recorded log)")
      ->check(CLI::IsMember({"sim", "replay"}))
      ->capture_default_str();
  app.add_option("--task", o.task, "task file (pmon.v1.Task text format)")->capture_default_str();
  app.add_option("--replay", o.replay,
                 "recorded log for --backend replay: a dataset (.pmds) or a CSV F/T log");
  app.add_option("--watchdog-ms", watchdog_ms,
                 "stop the arm when velocity commands stop for longer than this (ms, "
                 "simulation clock)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--clock", clock,
                 "realtime: the cell runs at 500 Hz against the wall clock; on-demand: it runs "
                 "only while a sensor stream holds it (deterministic episodes)")
      ->check(CLI::IsMember({"realtime", "on-demand"}))
      ->capture_default_str();
  app.add_option("--max-speed", o.driver.max_linear_speed, "linear speed limit, m/s")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--max-angular-speed", o.driver.max_angular_speed, "angular speed limit, rad/s")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--force-limit", o.driver.force_limit_n,
                 "protective stop (FAULT) above this force during a motion, N")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  pmon::service::AddSecurityFlags(app, &o.security);
  pmon::service::LoggingOptions log;
  pmon::service::AddLoggingFlags(app, &log);
  pmon::service::AddQuietFlag(app, &log);
  pmon::service::AddMetricsFlags(app, &o.metrics);
  pmon::scorbot::AddLimitFlags(app, &o);
  CLI11_PARSE(app, argc, argv);
  if (auto st = pmon::service::InitLogging(log, "pmon-scorbot"); !st.ok()) {
    std::cerr << "pmon-scorbot: " << st << "\n";
    return 2;
  }
  o.driver.watchdog_timeout_s = watchdog_ms * 1e-3;
  o.clock = clock == "on-demand" ? pmon::scorbot::ClockMode::kOnDemand
                                 : pmon::scorbot::ClockMode::kRealTime;
  if (absl::Status st = pmon::scorbot::RunServer(o); !st.ok()) {
    std::cerr << "pmon-scorbot: " << st << "\n";
    return 1;
  }
  return 0;
}
