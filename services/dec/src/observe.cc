#include "observe.h"

#include <string>

#include "pmon/service/logging.h"
#include "prometheus/counter.h"
#include "prometheus/family.h"
#include "prometheus/gauge.h"
#include "prometheus/histogram.h"

namespace pmon::dec {
namespace {

namespace v1 = pmon::v1;
using service::Log;
using service::LogLevel;

// "STEP_OUTCOME_MATCH" → "match".
std::string Lower(std::string name, std::string_view prefix) {
  if (name.rfind(prefix, 0) == 0) name = name.substr(prefix.size());
  for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return name;
}

}  // namespace

TrialObserver::TrialObserver(service::MetricsServer* metrics) {
  if (metrics == nullptr) return;
  prometheus::Registry& r = metrics->registry();
  steps_ = &prometheus::BuildCounter()
                .Name("pmon_dec_steps_total")
                .Help(
                    "Primitives executed, by outcome (match, mismatch, low_confidence, timeout, "
                    "fault)")
                .Register(r);
  trials_ = &prometheus::BuildCounter()
                 .Name("pmon_dec_trials_total")
                 .Help("Trials ended, by outcome (reached_goal, safe_stop, aborted_by_user)")
                 .Register(r);
  latency_ = &prometheus::BuildHistogram()
                  .Name("pmon_dec_event_to_verdict_seconds")
                  .Help("Event-to-verdict latency as in real time (window + verdict wall time), s")
                  .Register(r)
                  .Add({}, service::LatencyBucketsSeconds());
  running_ = &prometheus::BuildGauge()
                  .Name("pmon_dec_trial_running")
                  .Help("1 while a trial runs")
                  .Register(r)
                  .Add({});
}

void TrialObserver::OnStart(const v1::RunTaskRequest& request) {
  if (running_) running_->Set(1);
  Log(LogLevel::kInfo, "trial_start",
      {{"seed", request.seed()},
       {"events", request.events_size()},
       {"disturbances", request.disturbances_size()}});
}

void TrialObserver::OnProgress(const v1::TaskProgress& p) {
  if (p.has_step()) {
    const v1::StepProgress& s = p.step();
    const std::string outcome = Lower(v1::StepOutcome_Name(s.outcome()), "STEP_OUTCOME_");
    if (steps_) steps_->Add({{"outcome", outcome}}).Increment();
    if (latency_ && s.timings().latency_ms() > 0)
      latency_->Observe(s.timings().latency_ms() * 1e-3);
    Log(s.outcome() == v1::STEP_OUTCOME_MATCH ? LogLevel::kInfo : LogLevel::kWarn, "step",
        {{"step", s.step()},
         {"from_state", s.from_state()},
         {"desired_event", s.desired_event()},
         {"recognised_event", s.recognised_event()},
         {"new_state", s.new_state()},
         {"confidence", s.confidence()},
         {"outcome", outcome},
         {"latency_ms", s.timings().latency_ms()},
         {"note", s.note()}});
  }
  if (p.done()) {
    const std::string outcome = Lower(v1::TaskOutcome_Name(p.outcome()), "TASK_OUTCOME_");
    if (trials_) trials_->Add({{"outcome", outcome}}).Increment();
    if (running_) running_->Set(0);
    Log(p.outcome() == v1::TASK_OUTCOME_REACHED_GOAL ? LogLevel::kInfo : LogLevel::kWarn,
        "trial_done",
        {{"outcome", outcome},
         {"reason", p.reason()},
         {"final_state", p.final_state()},
         {"steps", p.steps()},
         {"mismatches", p.mismatches()},
         {"recoveries", p.recoveries()},
         {"wall_s", p.wall_s()}});
  }
}

}  // namespace pmon::dec
