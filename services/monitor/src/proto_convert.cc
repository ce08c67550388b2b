#include "proto_convert.h"

#include <cstdio>
#include <limits>

namespace pmon::monitor {

namespace {

void AddNeeds(std::uint32_t needs, v1::PluginStatus* out) {
  if (needs & kNeedsWrench) out->add_needs("wrench");
  if (needs & kNeedsMotion) out->add_needs("motion");
  if (needs & kNeedsGeometry) out->add_needs("geometry");
  if (needs & kNeedsFeatures) out->add_needs("features");
}

}  // namespace

void ToProto(const PluginReport& r, v1::PluginStatus* s) {
  s->set_name(r.name);
  s->set_version(r.version);
  s->set_description(r.description);
  AddNeeds(r.needs, s);
  s->set_needs_training(r.needs_training);
  s->set_trained(r.trained);
  *s->mutable_config() = r.config;
  s->set_path(r.path.string());
  s->set_model_path(r.model_path.string());
  s->set_recognitions(r.recognitions);
  s->set_faults(r.faults);
  s->set_last_fault(r.last_fault);
  if (const auto& iso = r.isolation) {
    v1::PluginIsolation* i = s->mutable_isolation();
    i->set_up(iso->up);
    i->set_pid(iso->pid);
    i->set_restarts(iso->restarts);
    i->set_last_fault(iso->last_fault);
    i->set_last_recovery_ms(iso->last_recovery_ms);
    i->set_round_trips(iso->round_trips);
    i->set_namespaces(iso->namespaces);
  }
}

void ToProto(const FusionReport& f, v1::FusionStatus* s) {
  s->set_policy(f.policy);
  s->set_calibrated(f.calibrated);
  s->set_source(f.source);
  s->set_message(f.message);
  for (const auto& n : f.monitors) s->add_monitors(n);
  for (double c : f.mean_compute_us) s->add_mean_compute_us(c);
}

void ToProto(const HostStats& in, const TaskModel& task, v1::Stats* s) {
  s->set_uptime_s(in.uptime_s);
  s->set_task(in.task);
  s->set_feature_stage(in.feature_stage);
  s->set_streams_active(in.streams_active);
  s->set_streams_total(in.streams_total);
  s->set_streams_rejected(in.streams_rejected);
  for (const StreamReport& c : in.streams) {
    auto* st = s->add_streams();
    st->set_id(c.id);
    st->set_peer(c.peer);
    st->set_state(task.state(c.state).name());
    st->set_batches(c.batches);
    st->set_samples(c.samples);
    st->set_events(c.events);
    st->set_verdicts(c.verdicts);
    st->set_gaps(c.gaps);
    st->set_missing_samples(c.missing);
    st->set_queued_responses(c.queued);
    st->set_unknown_verdicts(c.unknown);
    st->set_worst_novelty(c.worst_novelty);
    st->set_motion_starts(c.motion_starts);
  }
  ToProto(in.fusion, s->mutable_fusion());
  s->set_verdicts_total(in.verdicts_total);
  s->set_events_total(in.events_total);
  for (const PluginReport& p : in.plugins) ToProto(p, s->add_plugins());
  if (in.latency) {
    auto* l = s->mutable_server_latency();
    l->set_count(in.latency->count);
    l->set_p50_us(in.latency->p50_us);
    l->set_p99_us(in.latency->p99_us);
    l->set_max_us(in.latency->max_us);
  }
}

void ToProto(const TrainStep& in, v1::TrainProgress* out) {
  out->set_stage(in.stage);
  out->set_message(in.message);
  out->set_examples(in.examples);
  out->set_seconds(in.seconds);
  for (const ModelTrainReport& m : in.models) {
    auto* r = out->add_models();
    r->set_event(m.event);
    r->set_examples(m.examples);
    r->set_iterations(m.iterations);
    r->set_final_score(m.final_score);
    for (double s : m.scores) r->add_scores(s);
    r->set_converged(m.converged);
  }
  out->set_model_path(in.model_path.string());
  out->set_done(in.done);
  out->set_fusion(in.fusion);
}

void ToProto(const CalibrateResult& in, const FusionReport& fusion, v1::CalibrateResponse* out) {
  out->set_fusion(in.fusion);
  out->set_windows(in.windows);
  out->set_summary(in.summary);
  out->set_model_path(in.model_path.string());
  ToProto(fusion, out->mutable_status());
}

void ToProto(const TaskModel& task, const EventNotice& n, v1::EventDetected* e) {
  e->set_event_id(n.event_id);
  e->set_trigger_stamp_ns(n.trigger.stamp_ns);
  e->set_sample_index(n.trigger.sample_index);
  e->set_h2(n.trigger.h2);
  e->set_state(task.state(n.state).name());
}

void ToProto(const TaskModel& task, const PipelineVerdict& v, std::int64_t server_ns,
             v1::Verdict* out) {
  out->set_event_id(v.event_id);
  out->set_from_state(task.state(v.from_state).name());
  for (int k : v.admissible) out->add_admissible(task.event(k).name());
  if (v.event >= 0) out->set_event(task.event(v.event).name());
  out->set_new_state(task.state(v.new_state).name());
  out->set_confidence(v.confidence);
  for (const auto& m : v.monitors) {
    auto* s = out->add_monitors();
    s->set_plugin(m.name);
    s->set_code(RecognizeCodeName(m.code));
    s->set_faulted(m.faulted);
    s->set_fault(m.fault);
    if (m.best >= 0) s->set_best_event(task.event(v.admissible[m.best]).name());
    s->set_confidence(m.confidence);
    for (double x : m.log_scores) s->add_log_scores(x);
    s->set_compute_ns(m.compute_ns);
  }
  auto* f = out->mutable_fused();
  f->set_rule(v.fusion);
  if (v.fused.best >= 0) f->set_best_event(task.event(v.admissible[v.fused.best]).name());
  f->set_confidence(v.fused.confidence);
  for (double x : v.fused.log_posterior) f->add_log_posterior(x);
  f->set_monitors_used(v.fused.monitors_used);
  auto* t = out->mutable_timings();
  t->set_features_ns(v.features_ns);
  t->set_recognize_ns(v.recognize_ns);
  t->set_fusion_ns(v.fusion_ns);
  t->set_server_ns(server_ns);
  out->set_trigger_stamp_ns(v.trigger_stamp_ns);
  out->set_window_start_stamp_ns(v.window_start_stamp_ns);
  out->set_window_end_stamp_ns(v.window_end_stamp_ns);
  out->set_error(v.error);
  const BeliefSummary& b = v.belief;
  if (b.tracked) {
    for (int i = 0; i < b.top_count; ++i) {
      auto* sb = out->add_belief();
      sb->set_state(task.state(b.top[i].state).name());
      sb->set_probability(b.top[i].probability);
    }
    out->set_entropy_bits(b.entropy_bits);
    out->set_belief_state(task.state(b.state).name());
  }
  out->set_novelty_calibrated(b.novelty_calibrated);
  out->set_novelty(b.novelty);
  out->set_novelty_threshold(b.novelty_threshold);
  out->set_unknown(b.unknown);
  out->set_provisional(v.provisional);
  out->set_samples_used(v.samples_used);
  if (v.window_samples > 0) {
    out->set_window_fraction(static_cast<double>(v.samples_used) / v.window_samples);
  }
}

CalibrateRequest FromProto(const v1::CalibrateRequest& in) {
  CalibrateRequest r;
  r.dataset_path = in.dataset_path();
  r.policy = in.policy();
  if (in.has_options()) r.options = in.options();
  r.save_model = in.save_model();
  return r;
}

absl::Status CheckBatchFrame(const v1::SensorBatch& b, const TaskModel& task) {
  const std::string& want = task.proto().wrench_frame();
  if (b.frame_id().empty() || want.empty() || b.frame_id() == want) return absl::OkStatus();
  return absl::InvalidArgumentError("frame_id = '" + b.frame_id() +
                                    "'. Violated constraint: the wrench frame of task '" +
                                    task.name() + "', wrench_frame = '" + want + "'");
}

absl::Status CheckStampRate(const v1::SensorBatch& b, double sample_rate_hz) {
  const int n = b.stamp_ns_size();
  if (n < 2) return absl::OkStatus();
  // Unsigned: stamps anywhere in int64 (validated increasing) differ by at most 2^64 - 1.
  std::uint64_t step = std::numeric_limits<std::uint64_t>::max();
  int at = 1;
  for (int i = 1; i < n; ++i) {
    const std::uint64_t d =
        static_cast<std::uint64_t>(b.stamp_ns(i)) - static_cast<std::uint64_t>(b.stamp_ns(i - 1));
    if (d < step) {
      step = d;
      at = i;
    }
  }
  const double period_ns = 1e9 / sample_rate_hz;
  const double ratio = static_cast<double>(step) / period_ns;
  if (ratio > 1.0 - kRateBand && ratio <= 1.0 + kRateBand) return absl::OkStatus();
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "stamp_ns steps at least %llu ns (sample %d), a %.6g Hz stream, but the server "
                "runs at %.6g Hz (a %.0f ns period). Violated constraint: the smallest step of a "
                "batch more than %g and at most %g periods (resample the stream, or start the "
                "server with --sample-rate)",
                static_cast<unsigned long long>(step), at, 1e9 / static_cast<double>(step),
                sample_rate_hz, period_ns, 1.0 - kRateBand, 1.0 + kRateBand);
  return absl::FailedPreconditionError(buf);
}

}  // namespace pmon::monitor
