#pragma once
// One gRPC server interceptor that every pmon server installs: each call (unary or stream, health
// and reflection included) is logged when it ends and, with a metrics endpoint, counted.
//
// Log (logging.h): event "rpc" at info when the call ends — peer, method (the full
// "/package.Service/Method" path), code (OK, INVALID_ARGUMENT, …), duration_ms; streams add
// messages_in and messages_out. A streaming call also logs "stream_start" (peer, method) at debug
// when it opens (the DEC opens a sensor stream per control chunk). A non-OK code is logged at warn with its message. Health checks are logged at
// debug (probes would drown everything else).
//
// Metrics (metrics.h), labels service ("pmon.v1.MonitorService") and method ("GetStats"):
//   pmon_rpc_handled_total{service,method,code}   counter, calls ended
//   pmon_rpc_duration_seconds{service,method}     histogram, call start → status sent
//   pmon_rpc_messages_received_total{service,method}, pmon_rpc_messages_sent_total{…}
//   pmon_rpc_active{service,method}               gauge, calls open now (e.g. Monitor streams)
//
// Duration is from the interceptor's creation (the call's arrival) to PRE_SEND_STATUS; a call
// that ends without sending a status (cancelled, server shut down) is recorded when it is
// destroyed, code CANCELLED.
//
// Hot path: per message the interceptor only increments a plain counter of its own call; the
// log line and the metric updates happen once per call.
//
//   service::RpcObserver observer(metrics.get());   // metrics may be null; outlives the server
//   grpc::ServerBuilder builder;  observer.Install(builder);  ... builder.BuildAndStart();

#include <grpcpp/server_builder.h>

#include <memory>

namespace prometheus {
template <typename T>
class Family;
class Counter;
class Gauge;
class Histogram;
}  // namespace prometheus

namespace pmon::service {

class MetricsServer;

class RpcObserver {
 public:
  // `metrics` null: log only. Otherwise it must outlive the observer.
  explicit RpcObserver(MetricsServer* metrics);
  RpcObserver(const RpcObserver&) = delete;  // the interceptors point into it
  RpcObserver& operator=(const RpcObserver&) = delete;
  // Sets `builder`'s interceptors (experimental API; replaces any set before). The observer must
  // outlive every server built from `builder`.
  void Install(grpc::ServerBuilder& builder);

  struct Families {
    prometheus::Family<prometheus::Counter>* handled = nullptr;
    prometheus::Family<prometheus::Histogram>* duration = nullptr;
    prometheus::Family<prometheus::Counter>* received = nullptr;
    prometheus::Family<prometheus::Counter>* sent = nullptr;
    prometheus::Family<prometheus::Gauge>* active = nullptr;
  };

 private:
  Families families_;  // all null without metrics
};

}  // namespace pmon::service
