// The monitor's live status page: /status.json from the host, / the built-in page that polls it.
#include <cmath>
#include <nlohmann/json.hpp>

#include "observe.h"

namespace pmon::monitor {

extern const char kStatusPageHtml[];  // status/index.html, built in (CMakeLists.txt)

namespace {

using nlohmann::json;

const char* HealthOf(const PluginReport& p) {
  if (p.faults > 0 && !p.last_fault.empty()) return "faulted";
  if (!p.trained) return "untrained";
  return "ok";
}

std::string StateName(const TaskModel& task, int s) {
  return s >= 0 && s < task.num_states() ? task.state(s).name() : std::string();
}

std::string EventName(const TaskModel& task, int e) {
  return e >= 0 && e < task.num_events() ? task.event(e).name() : std::string();
}

json Number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

}  // namespace

std::string StatusJson(const MonitorHost& host) {
  const TaskModel& task = host.task();
  const HostStats s = host.Stats();
  json j;
  j["task"] = s.task;
  j["uptime_s"] = s.uptime_s;
  j["serving"] = s.serving;
  j["sample_rate_hz"] = host.config().sample_rate_hz;
  j["streams_active"] = s.streams_active;
  j["streams_total"] = s.streams_total;
  j["events_total"] = s.events_total;
  j["verdicts_total"] = s.verdicts_total;
  j["fusion"] = {{"policy", s.fusion.policy}, {"calibrated", s.fusion.calibrated}};
  if (s.latency) {
    j["latency_us"] = {{"count", s.latency->count},
                       {"p50", s.latency->p50_us},
                       {"p99", s.latency->p99_us},
                       {"max", s.latency->max_us}};
  }
  json streams = json::array();
  for (const StreamReport& r : s.streams) {
    streams.push_back({{"id", r.id},
                       {"peer", r.peer},
                       {"state", StateName(task, r.state)},
                       {"batches", r.batches},
                       {"samples", r.samples},
                       {"events", r.events},
                       {"verdicts", r.verdicts},
                       {"gaps", r.gaps},
                       {"missing", r.missing},
                       {"queued", r.queued}});
  }
  j["streams"] = std::move(streams);
  json plugins = json::array();
  for (const PluginReport& p : s.plugins) {
    plugins.push_back({{"name", p.name},
                       {"version", p.version},
                       {"trained", p.trained},
                       {"recognitions", p.recognitions},
                       {"faults", p.faults},
                       {"last_fault", p.last_fault},
                       {"health", HealthOf(p)}});
  }
  j["plugins"] = std::move(plugins);
  const VerdictTrail::Snapshot trail = host.trail().Take();
  json verdicts = json::array();
  for (const VerdictTrail::Entry& e : trail.verdicts) {
    json monitors = json::array();
    for (int i = 0; i < e.monitors; ++i) {
      const VerdictTrail::MonitorEntry& m = e.monitor[static_cast<std::size_t>(i)];
      monitors.push_back({{"name", std::string(m.name.data())},
                          {"event", EventName(task, m.event)},
                          {"confidence", Number(m.confidence)},
                          {"code", RecognizeCodeName(m.code)},
                          {"faulted", m.faulted}});
    }
    verdicts.push_back({{"stream", e.stream},
                        {"event_id", e.event_id},
                        {"wall_ms", e.wall_ns / 1000000},
                        {"from_state", StateName(task, e.from_state)},
                        {"event", EventName(task, e.event)},
                        {"new_state", StateName(task, e.new_state)},
                        {"confidence", Number(e.confidence)},
                        {"server_us", static_cast<double>(e.server_ns) * 1e-3},
                        {"monitors", std::move(monitors)},
                        {"error", std::string(e.error.data())},
                        // The belief's view (null when no tracker ran / novelty not calibrated).
                        {"belief_state", e.belief.tracked ? json(StateName(task, e.belief.state))
                                                          : json(nullptr)},
                        {"entropy_bits", e.belief.tracked ? Number(e.belief.entropy_bits)
                                                          : json(nullptr)},
                        {"novelty", e.belief.novelty_calibrated ? Number(e.belief.novelty)
                                                                : json(nullptr)},
                        {"novelty_threshold", e.belief.novelty_calibrated
                                                  ? Number(e.belief.novelty_threshold)
                                                  : json(nullptr)},
                        {"unknown", e.belief.unknown}});
  }
  j["verdicts"] = std::move(verdicts);
  if (!trail.window.stamp_ns.empty()) {
    const VerdictTrail::Window& w = trail.window;
    json t = json::array();
    // Seconds from the trigger (from the first sample for a Recognize window, which has none).
    const std::int64_t t0 = w.trigger_stamp_ns != 0 ? w.trigger_stamp_ns : w.stamp_ns.front();
    for (std::int64_t ns : w.stamp_ns) t.push_back(static_cast<double>(ns - t0) * 1e-9);
    json window = {{"stream", w.stream}, {"event_id", w.event_id}, {"t_s", std::move(t)}};
    static constexpr const char* kAxes[kWrenchAxes] = {"fx", "fy", "fz", "tx", "ty", "tz"};
    for (int a = 0; a < kWrenchAxes; ++a) {
      json v = json::array();
      for (double x : w.wrench[a]) v.push_back(Number(x));
      window[kAxes[a]] = std::move(v);
    }
    j["window"] = std::move(window);
  }
  return j.dump();
}

void AddStatusPage(service::MetricsServer& metrics, const MonitorHost& host) {
  metrics.AddPage("/status.json", "application/json", [&host] { return StatusJson(host); });
  metrics.AddPage("/", "text/html; charset=utf-8", [] { return std::string(kStatusPageHtml); });
}

}  // namespace pmon::monitor
