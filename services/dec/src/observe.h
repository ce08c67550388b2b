#pragma once
// What pmon-dec logs and counts about its trials (docs/observability.md), from the TaskProgress
// messages RunTask streams: one "step" line per executed primitive (desired and recognised event,
// confidence, outcome, latency), one "trial_done" line per trial; with a metrics endpoint the
// families pmon_dec_steps_total{outcome}, pmon_dec_trials_total{outcome},
// pmon_dec_event_to_verdict_seconds (histogram of StepTimings.latency_ms) and
// pmon_dec_trial_running.
//
// Threading: OnProgress from RunTask's thread (one trial at a time); metrics are prometheus-cpp's
// thread-safe types.

#include "pmon/service/metrics.h"
#include "pmon/v1/controller.pb.h"

namespace prometheus {
class Gauge;
class Histogram;
template <typename T>
class Family;
class Counter;
}  // namespace prometheus

namespace pmon::dec {

class TrialObserver {
 public:
  explicit TrialObserver(service::MetricsServer* metrics);  // null: log only; else outlives this
  void OnStart(const pmon::v1::RunTaskRequest& request);
  void OnProgress(const pmon::v1::TaskProgress& progress);

 private:
  prometheus::Family<prometheus::Counter>* steps_ = nullptr;
  prometheus::Family<prometheus::Counter>* trials_ = nullptr;
  prometheus::Histogram* latency_ = nullptr;
  prometheus::Gauge* running_ = nullptr;
};

}  // namespace pmon::dec
