// The driver's state as pmon_scorbot_* metrics, read from Driver::GetState() on each scrape.
#include "pmon/scorbot/server.h"

namespace pmon::scorbot {

void AddDriverMetrics(service::MetricsServer& metrics, const Driver& driver) {
  metrics.AddCollector([&driver](service::Families& out) {
    using service::AddCounter;
    using service::AddGauge;
    const pmon::v1::RobotState s = driver.GetState();
    for (int st = pmon::v1::DRIVER_STATE_BOOT; st <= pmon::v1::DRIVER_STATE_FAULT; ++st) {
      std::string name = pmon::v1::DriverState_Name(static_cast<pmon::v1::DriverState>(st));
      name = name.substr(std::string_view("DRIVER_STATE_").size());
      AddGauge(out, "pmon_scorbot_state",
               "1 for the driver's state machine state, 0 for the others", s.state() == st ? 1 : 0,
               {{"state", name}});
    }
    AddGauge(out, "pmon_scorbot_servo_on", "1 when the servos are on", s.servo_on() ? 1 : 0);
    AddGauge(out, "pmon_scorbot_homed", "1 when the arm is homed", s.homed() ? 1 : 0);
    AddGauge(out, "pmon_scorbot_episode", "Scenario resets since start",
             static_cast<double>(driver.episode()));
    AddGauge(out, "pmon_scorbot_sim_time_seconds", "The cell's clock since the last reset, s",
             static_cast<double>(s.stamp_ns()) * 1e-9);
    AddGauge(out, "pmon_scorbot_samples", "Sensor samples produced since the last reset",
             static_cast<double>(s.samples()));
    AddGauge(out, "pmon_scorbot_velocity_commands",
             "Velocity commands accepted since the last reset",
             static_cast<double>(s.velocity_commands()));
    AddGauge(out, "pmon_scorbot_watchdog_trips", "Watchdog stops since the last reset",
             static_cast<double>(s.watchdog_trips()));
    AddGauge(out, "pmon_scorbot_injected_faults", "Sensor faults injected and active now",
             static_cast<double>(s.injected_faults_size()));
    AddCounter(out, "pmon_scorbot_clock_overruns_total",
               "Times the real-time clock fell over 100 ms behind the wall clock",
               static_cast<double>(s.clock_overruns()));
  });
}

}  // namespace pmon::scorbot
