// The monitor host's counters as Prometheus families, built from MonitorHost::Stats() on each
// scrape (nothing is added to the stream path but the latency histogram's Observe).
#include "observe.h"
#include "prometheus/metric_family.h"

namespace pmon::monitor {

void AddHostMetrics(service::MetricsServer& metrics, const MonitorHost& host) {
  metrics.AddCollector([&host](service::Families& out) {
    using service::AddCounter;
    using service::AddGauge;
    const HostStats s = host.Stats();
    AddGauge(out, "pmon_monitor_uptime_seconds", "Seconds since the monitor host started",
             s.uptime_s);
    AddGauge(out, "pmon_monitor_serving",
             "1 when some plugin is loaded and every loaded plugin is trained (grpc.health.v1)",
             s.serving ? 1 : 0);
    AddGauge(out, "pmon_monitor_streams_active", "Monitor streams open now",
             static_cast<double>(s.streams_active));
    AddCounter(out, "pmon_monitor_streams_opened_total", "Monitor streams admitted",
               static_cast<double>(s.streams_total));
    AddCounter(out, "pmon_monitor_streams_rejected_total",
               "Monitor streams refused beyond max_streams (RESOURCE_EXHAUSTED)",
               static_cast<double>(s.streams_rejected));
    AddCounter(out, "pmon_monitor_events_total", "Events detected on all streams",
               static_cast<double>(s.events_total));
    const char* kVerdicts = "Verdicts sent (streams and Recognize), by outcome";
    AddCounter(out, "pmon_monitor_verdicts_total", kVerdicts,
               static_cast<double>(s.verdicts_total - s.verdicts_without_event),
               {{"outcome", "event"}});
    AddCounter(out, "pmon_monitor_verdicts_total", kVerdicts,
               static_cast<double>(s.verdicts_without_event), {{"outcome", "no_event"}});
    prometheus::MetricFamily latency{
        "pmon_monitor_verdict_latency_seconds",
        "Server-side latency: the batch that completed a window received → its verdict, seconds",
        prometheus::MetricType::Histogram,
        {host.LatencyHistogram()}};
    out.push_back(std::move(latency));
    AddGauge(out, "pmon_monitor_plugins_loaded", "Plugins loaded",
             static_cast<double>(s.plugins.size()));
    for (const PluginReport& p : s.plugins) {
      const service::Labels l = {{"plugin", p.name}};
      AddCounter(out, "pmon_monitor_plugin_recognitions_total",
                 "Recognize calls of a plugin (it ran for a verdict)",
                 static_cast<double>(p.recognitions), l);
      AddCounter(out, "pmon_monitor_plugin_faults_total",
                 "Plugin calls that threw or failed internally (the host marked it faulted)",
                 static_cast<double>(p.faults), l);
      AddGauge(out, "pmon_monitor_plugin_trained", "1 when the plugin has a trained model",
               p.trained ? 1 : 0, l);
    }
    for (const TrainingReport& t : s.trainings) {
      const char* kRuns = "Training runs (the Train RPC), by plugin and result";
      AddCounter(out, "pmon_monitor_training_runs_total", kRuns, static_cast<double>(t.ok),
                 {{"plugin", t.plugin}, {"result", "ok"}});
      AddCounter(out, "pmon_monitor_training_runs_total", kRuns, static_cast<double>(t.failed),
                 {{"plugin", t.plugin}, {"result", "failed"}});
      AddGauge(out, "pmon_monitor_training_last_seconds",
               "Wall time of the plugin's last training run, seconds", t.last_seconds,
               {{"plugin", t.plugin}});
    }
    AddGauge(out, "pmon_monitor_fusion_info", "The fusion in effect (value 1), by policy", 1,
             {{"policy", s.fusion.policy}, {"calibrated", s.fusion.calibrated ? "1" : "0"}});
  });
}

}  // namespace pmon::monitor
