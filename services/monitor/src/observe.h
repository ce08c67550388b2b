#pragma once
// The monitor server's metrics and live status page on its metrics endpoint
// (services/common metrics.h; docs/observability.md).
//
//   /metrics      the host's counters as pmon_monitor_* families, collected from
//                 MonitorHost::Stats() at scrape time, plus the endpoint's registry (RPCs).
//   /status.json  StatusJson(): streams, plugins and their health, the last verdicts with each
//                 monitor's answer and confidence, the wrench of the last scored window.
//   /             the status page (status/index.html, built in): plain HTML + JS that polls
//                 /status.json once a second and draws the window's F/T as SVG.
//
// Threading: the callbacks run on the endpoint's HTTP threads and only read the host through its
// thread-safe accessors. `host` must outlive `metrics`.

#include <string>

#include "pmon/monitor/monitor_host.h"
#include "pmon/service/metrics.h"

namespace pmon::monitor {

void AddHostMetrics(service::MetricsServer& metrics, const MonitorHost& host);
void AddStatusPage(service::MetricsServer& metrics, const MonitorHost& host);

// The /status.json document (one JSON object).
std::string StatusJson(const MonitorHost& host);

}  // namespace pmon::monitor
