#include "pmon/scorbot/limit_flags.h"

namespace pmon::scorbot {

void AddLimitFlags(CLI::App& app, RunOptions* o) {
  app.add_option("--max-sensor-streams", o->limits.max_sensor_streams,
                 "concurrent StreamSensors calls; more get RESOURCE_EXHAUSTED")
      ->check(CLI::Range(1, 4096))
      ->capture_default_str();
  app.add_option_function<double>(
         "--move-lease-ms", [o](double ms) { o->driver.move_lease_s = ms * 1e-3; },
         "stop a point move when its client made no call for this long (ms, simulation clock; "
         "default 1000)")
      ->check(CLI::PositiveNumber);
}

}  // namespace pmon::scorbot
