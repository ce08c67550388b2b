#include "pmon/service/metrics.h"

#include <CivetServer.h>

#include <CLI/CLI.hpp>
#include <map>
#include <mutex>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "pmon/service/logging.h"
#include "pmon/service/serve.h"
#include "prometheus/text_serializer.h"

namespace pmon::service {
namespace {

constexpr char kMetricsContentType[] = "text/plain; version=0.0.4; charset=utf-8";

prometheus::MetricFamily& FamilyFor(Families& out, std::string_view name, std::string_view help,
                                    prometheus::MetricType type) {
  for (auto& f : out) {
    if (f.name == name) return f;
  }
  out.push_back({std::string(name), std::string(help), type, {}});
  return out.back();
}

prometheus::ClientMetric& Sample(prometheus::MetricFamily& f, const Labels& labels) {
  prometheus::ClientMetric& m = f.metric.emplace_back();
  for (const auto& [k, v] : labels) m.label.push_back({k, v});
  return m;
}

}  // namespace

void AddMetricsFlags(CLI::App& app, MetricsOptions* o) {
  app.add_option("--metrics-listen", o->listen,
                 "HOST:PORT to serve Prometheus metrics on (GET /metrics; port 0 picks a free one, "
                 "logged as metrics_listening); default: no metrics endpoint");
}

void AddCounter(Families& out, std::string_view name, std::string_view help, double value,
                const Labels& labels) {
  Sample(FamilyFor(out, name, help, prometheus::MetricType::Counter), labels).counter.value = value;
}

void AddGauge(Families& out, std::string_view name, std::string_view help, double value,
              const Labels& labels) {
  Sample(FamilyFor(out, name, help, prometheus::MetricType::Gauge), labels).gauge.value = value;
}

std::vector<double> LatencyBucketsSeconds() {
  std::vector<double> b;
  for (double decade = 1e-5; decade < 100; decade *= 10) {
    for (double m : {1.0, 2.0, 5.0}) b.push_back(m * decade);
  }
  b.push_back(100);
  return b;
}

struct MetricsServer::Impl final : public CivetHandler {
  const MetricsServer* owner = nullptr;
  mutable std::mutex mu;  // collectors and pages
  std::vector<Collector> collectors;
  struct Page {
    std::string content_type;
    std::function<std::string()> body;
  };
  std::map<std::string, Page, std::less<>> pages;
  std::unique_ptr<CivetServer> civet;

  bool handleGet(CivetServer*, mg_connection* conn) override {
    const mg_request_info* info = mg_get_request_info(conn);
    const std::string_view path = info && info->local_uri ? info->local_uri : "";
    std::string body, type;
    if (path == "/metrics") {
      body = owner->Scrape();
      type = kMetricsContentType;
    } else {
      std::function<std::string()> make;
      {
        std::lock_guard<std::mutex> l(mu);
        if (auto it = pages.find(path); it != pages.end()) {
          make = it->second.body;
          type = it->second.content_type;
        }
      }
      if (make) body = make();
    }
    if (body.empty()) {
      mg_send_http_error(conn, 404, "%s", "not found");
      return true;
    }
    mg_printf(conn,
              "HTTP/1.1 200 OK\r\nContent-Type: %s\r\nContent-Length: %zu\r\n"
              "Cache-Control: no-store\r\nConnection: close\r\n\r\n",
              type.c_str(), body.size());
    mg_write(conn, body.data(), body.size());
    return true;
  }
};

MetricsServer::MetricsServer()
    : impl_(std::make_unique<Impl>()), registry_(std::make_shared<prometheus::Registry>()) {
  impl_->owner = this;
}

MetricsServer::~MetricsServer() {
  if (impl_->civet) impl_->civet->close();
}

absl::StatusOr<std::unique_ptr<MetricsServer>> MetricsServer::Start(std::string_view listen_view) {
  const std::string listen(listen_view);
  const auto colon = listen.rfind(':');
  if (colon == std::string_view::npos || colon == 0 || colon + 1 == listen.size()) {
    return absl::InvalidArgumentError(
        absl::StrCat("--metrics-listen = '", listen, "'. Violated constraint: HOST:PORT"));
  }
  std::unique_ptr<MetricsServer> s(new MetricsServer());
  const std::vector<std::string> options = {"listening_ports",   listen,
                                            "num_threads",       std::to_string(kHttpThreads),
                                            "enable_keep_alive", "no"};
  try {
    s->impl_->civet = std::make_unique<CivetServer>(options);
  } catch (const std::exception& e) {
    return absl::UnavailableError(
        absl::StrCat("--metrics-listen = '", listen, "': cannot serve there (", e.what(), ")"));
  }
  const std::vector<int> ports = s->impl_->civet->getListeningPorts();
  if (ports.empty() || ports[0] <= 0) {
    return absl::UnavailableError(absl::StrCat("--metrics-listen = '", listen, "': no port bound"));
  }
  s->address_ = BoundAddress(listen, ports[0]);
  s->impl_->civet->addHandler("/", s->impl_.get());
  Log(LogLevel::kInfo, "metrics_listening", {{"address", s->address_}});
  return s;
}

void MetricsServer::AddCollector(Collector collect) {
  std::lock_guard<std::mutex> l(impl_->mu);
  impl_->collectors.push_back(std::move(collect));
}

void MetricsServer::AddPage(std::string path, std::string content_type,
                            std::function<std::string()> body) {
  std::lock_guard<std::mutex> l(impl_->mu);
  impl_->pages[std::move(path)] = {std::move(content_type), std::move(body)};
}

std::string MetricsServer::Scrape() const {
  Families families = registry_->Collect();
  std::vector<Collector> collectors;
  {
    std::lock_guard<std::mutex> l(impl_->mu);
    collectors = impl_->collectors;
  }
  for (const auto& c : collectors) c(families);
  std::ostringstream out;
  prometheus::TextSerializer().Serialize(out, families);
  return out.str();
}

}  // namespace pmon::service
