#pragma once
// The metrics endpoint of a pmon server: `--metrics-listen HOST:PORT` serves Prometheus text
// (exposition format 0.0.4) at /metrics, every metric named pmon_…, and any further pages a
// server adds (the monitor's status page at / and /status.json, services/monitor status_page.h).
//
// Why civetweb + prometheus-cpp-core rather than prometheus-cpp-pull's Exposer: Exposer 1.0
// serves registries only and keeps its CivetServer private, so a status page could not share the
// port; here one CivetServer (Debian libcivetweb, the server Exposer itself runs on) serves
// /metrics through prometheus-cpp's TextSerializer and the pages beside it.
//
// What is measured: metrics are *collected at scrape time* wherever a server already keeps the
// figure (the monitor host's counters, the driver's state): a Collector callback turns them into
// metric families on each GET /metrics, so nothing is added to the hot path. Figures that exist
// nowhere else (RPC counts and durations from rpc_observer.h, latency histograms) live in the
// endpoint's prometheus::Registry; prometheus::Histogram::Observe takes a short mutex and does
// not allocate.
//
// Threading: civetweb answers on its own threads (kHttpThreads), calling the collectors and page
// bodies concurrently with the server's work: they must be thread-safe. AddCollector/AddPage may
// be called at any time; what they register must outlive the MetricsServer (destroy it first).
//
//   service::MetricsOptions m;  service::AddMetricsFlags(app, &m);   // in main
//   PMON_ASSIGN_OR_RETURN(auto metrics, service::MetricsServer::Start(m.listen));
//   metrics->AddCollector([&](service::Families& out) {
//     service::AddGauge(out, "pmon_scorbot_episode", "Episodes since start", driver.episode());
//   });

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "prometheus/metric_family.h"
#include "prometheus/registry.h"

namespace CLI {
class App;
}

namespace pmon::service {

struct MetricsOptions {
  std::string listen;  // HOST:PORT; port 0 picks a free one; empty: no endpoint
};

// Adds --metrics-listen HOST:PORT to `app`.
void AddMetricsFlags(CLI::App& app, MetricsOptions* options);

using Families = std::vector<prometheus::MetricFamily>;
using Labels = std::vector<std::pair<std::string, std::string>>;

// Appends one sample to `out` under the family `name` (created on first use, with `help` and
// the type). Counter values must only grow over the process's life.
void AddCounter(Families& out, std::string_view name, std::string_view help, double value,
                const Labels& labels = {});
void AddGauge(Families& out, std::string_view name, std::string_view help, double value,
              const Labels& labels = {});

// Bucket upper bounds, seconds, for latencies from 10 µs to 100 s (1-2-5 per decade).
std::vector<double> LatencyBucketsSeconds();

class MetricsServer {
 public:
  static constexpr int kHttpThreads = 2;

  // Binds `listen` (HOST:PORT, port 0 picks one). INVALID_ARGUMENT for a value that is not
  // HOST:PORT, UNAVAILABLE when it cannot be bound.
  static absl::StatusOr<std::unique_ptr<MetricsServer>> Start(std::string_view listen);
  ~MetricsServer();  // stops serving (waits for the requests in progress)
  MetricsServer(const MetricsServer&) = delete;
  MetricsServer& operator=(const MetricsServer&) = delete;

  const std::string& address() const { return address_; }  // HOST:PORT with the bound port
  prometheus::Registry& registry() { return *registry_; }

  using Collector = std::function<void(Families& out)>;
  void AddCollector(Collector collect);
  // GET `path` answers 200 with `content_type` and body(); an empty body is 404. Paths are exact
  // ("/" is the root only).
  void AddPage(std::string path, std::string content_type, std::function<std::string()> body);

  // The /metrics text: the registry's families, then each collector's.
  std::string Scrape() const;

 private:
  MetricsServer();
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::shared_ptr<prometheus::Registry> registry_;
  std::string address_;
};

}  // namespace pmon::service
