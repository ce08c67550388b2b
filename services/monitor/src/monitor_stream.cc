#include "monitor_stream.h"

#include "pmon/framework/dataset.h"
#include "pmon/framework/sensor_batch.h"
#include "pmon/framework/status.h"
#include "pmon/service/status.h"
#include "proto_convert.h"

namespace pmon::monitor {
namespace {
constexpr std::size_t kMaxMotionName = 64;  // MotionStart.primitive, bytes
}  // namespace

MonitorStream::MonitorStream(MonitorHost* host, SliceScheduler* slices,
                             grpc::CallbackServerContext* ctx)
    : host_(host), slices_(slices), ctx_(ctx) {
  counters_ = host_->OpenStream(ctx->peer());
  if (!counters_) {
    Finish(grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                        "too many concurrent Monitor streams (max_streams = " +
                            std::to_string(host_->config().max_streams) + ")"));
    return;
  }
  auto stage = host_->MakeStage();
  absl::StatusOr<belief::WindowBelief> b = belief::WindowBelief::Create(host_->task(), {});
  if (!b.ok()) {
    Finish(service::ToGrpcStatus(b.status()));
    return;
  }
  belief_.emplace(*std::move(b));
  Refresh();
  absl::StatusOr<std::unique_ptr<Pipeline>> p =
      stage.ok()
          ? Pipeline::Create(
                &host_->task(), host_->detector(), std::move(*stage),
                [h = host_] { return h->Current(); }, &fusion_, host_->task().initial_state(),
                &*belief_)
          : absl::StatusOr<std::unique_ptr<Pipeline>>(stage.status());
  if (!p.ok()) {
    Finish(service::ToGrpcStatus(p.status()));
    return;
  }
  pipeline_ = std::move(*p);
  Refresh();  // again, now that the pipeline is there: its early policy
  counters_->state = pipeline_->state();
  sink_.on_event = [this](const EventNotice& n) {
    v1::MonitorResponse r;
    ToProto(host_->task(), n, r.mutable_event());
    counters_->events.fetch_add(1);
    host_->CountEvent();
    Enqueue(std::move(r));
  };
  sink_.on_verdict = [this](PipelineVerdict&& v) {
    const std::int64_t server_ns = SteadyNowNs() - batch_received_ns_;
    if (v.provisional) {
      v1::MonitorResponse r;
      ToProto(host_->task(), v, server_ns, r.mutable_verdict());
      Enqueue(std::move(r));
      return;
    }
    host_->Record(v, server_ns, pipeline_->last_window(), counters_->id);
    counters_->unknown = belief_->unknown_count();
    counters_->worst_novelty = belief_->worst_novelty();
    v1::MonitorResponse r;
    ToProto(host_->task(), v, server_ns, r.mutable_verdict());
    counters_->verdicts.fetch_add(1);
    Enqueue(std::move(r));
  };
  StartRead(&request_);
}

void MonitorStream::OnReadDone(bool ok) {
  if (!ok) {  // the client half-closed (or the call is gone): flush and finish
    FinishWhenDrained(grpc::Status::OK);
    return;
  }
  batch_received_ns_ = SteadyNowNs();
  if (request_.has_batch() &&
      request_.batch().stamp_ns_size() > host_->config().limits.slice_samples) {
    checked_ = false;
    slices_->Submit(this);  // RunSlice from here; no read until the batch is done
    return;
  }
  absl::Status s = Handle();
  if (!s.ok()) {
    FinishWhenDrained(service::ToGrpcStatus(s));
    return;
  }
  Push(samples_.size());
  ReadNext();
}

bool MonitorStream::RunSlice() {
  if (!checked_) {  // the first turn checks the batch whole, as a small one is
    absl::Status s = Handle();
    if (!s.ok()) {
      FinishWhenDrained(service::ToGrpcStatus(s));  // the stream may be gone after this
      return false;
    }
    checked_ = true;
    request_ = v1::MonitorRequest();  // the batch is in samples_: free its message now, not after
  } else if (Abandoned()) {
    next_ = samples_.size();  // nobody will read the rest's verdicts; the next read ends the call
  } else {
    Push(std::min(samples_.size(),
                  next_ + static_cast<std::size_t>(host_->config().limits.slice_samples)));
  }
  if (next_ < samples_.size()) {
    std::lock_guard<std::mutex> l(mu_);
    if (static_cast<int>(queue_.size()) < host_->config().max_queued_responses) return true;
    slices_paused_ = true;  // OnWriteDone submits it again once the client has read them all
    return false;
  }
  ReadNext();  // the stream may be gone after this
  return false;
}

bool MonitorStream::Abandoned() {
  std::lock_guard<std::mutex> l(mu_);
  return broken_ || ctx_->IsCancelled();
}

void MonitorStream::ReadNext() {
  ReleaseLargeBuffers();
  std::lock_guard<std::mutex> l(mu_);
  if (static_cast<int>(queue_.size()) < host_->config().max_queued_responses) {
    StartRead(&request_);
  } else {
    read_paused_ = true;
  }
}

void MonitorStream::OnWriteDone(bool ok) {
  std::lock_guard<std::mutex> l(mu_);
  queue_.pop_front();
  counters_->queued = queue_.size();
  writing_ = false;
  if (!ok) {  // the call is cancelled or broken; nothing more will be delivered
    queue_.clear();
    broken_ = true;
  }
  if (!queue_.empty()) {
    writing_ = true;
    StartWrite(&queue_.front());
    return;
  }
  if (finishing_ && !finished_) {
    finished_ = true;
    Finish(finish_status_);
    return;
  }
  if (slices_paused_) {
    slices_paused_ = false;
    slices_->Submit(this);
    return;
  }
  if (read_paused_ && !finishing_) {
    read_paused_ = false;
    StartRead(&request_);
  }
}

void MonitorStream::OnDone() {
  if (counters_) host_->CloseStream(counters_->id);
  delete this;
}

absl::Status MonitorStream::Handle() {
  samples_.clear();  // keeps its capacity (ReleaseLargeBuffers bounds it)
  next_ = 0;
  if (request_.has_state()) {
    const int st = host_->task().StateIndex(request_.state().state());
    if (st < 0) {
      return InvalidField("state.state", "'" + request_.state().state() + "'",
                          "a state of task '" + host_->task().name() + "'");
    }
    PMON_RETURN_IF_ERROR(pipeline_->SetState(st));
    counters_->state = st;
    return absl::OkStatus();
  }
  if (request_.has_motion()) {
    if (request_.motion().primitive().size() > kMaxMotionName) {
      return InvalidField("motion.primitive",
                          std::to_string(request_.motion().primitive().size()) + " bytes",
                          "at most " + std::to_string(kMaxMotionName) + " bytes");
    }
    // A primitive is named by its event (pmon-dec sends "transfer" and "press" for the others).
    pipeline_->NotifyMotionStart(host_->task().EventIndex(request_.motion().primitive()) >= 0);
    counters_->motion_starts.fetch_add(1);
    return absl::OkStatus();
  }
  if (!request_.has_batch()) return absl::InvalidArgumentError("empty MonitorRequest");
  const v1::SensorBatch& b = request_.batch();
  const std::uint64_t index = counters_->batches.fetch_add(1);
  const std::string where = "batch " + std::to_string(index) + ": ";
  if (absl::Status s = ValidateBatch(b); !s.ok()) {
    return absl::InvalidArgumentError(where + std::string(s.message()));
  }
  if (absl::Status s = CheckBatchFrame(b, host_->task()); !s.ok()) {
    return absl::InvalidArgumentError(where + std::string(s.message()));
  }
  if (b.stamp_ns_size() == 0) return absl::OkStatus();
  if (has_last_stamp_ && b.stamp_ns(0) <= last_stamp_ns_) {
    return absl::InvalidArgumentError(
        where + "sample 0: stamp_ns = " + std::to_string(b.stamp_ns(0)) +
        ". Violated constraint: greater than the previous batch's last stamp (" +
        std::to_string(last_stamp_ns_) + ")");
  }
  if (absl::Status s = CheckStampRate(b, host_->config().sample_rate_hz); !s.ok()) {
    return absl::Status(s.code(), where + std::string(s.message()));
  }
  last_stamp_ns_ = b.stamp_ns(b.stamp_ns_size() - 1);
  has_last_stamp_ = true;
  ToSamples(b, &samples_);
  counters_->samples.fetch_add(samples_.size());
  return absl::OkStatus();
}

void MonitorStream::Push(std::size_t end) {
  if (end <= next_) return;
  // A newly installed fusion takes effect between pushes (the pipeline reads it per window).
  if (!pipeline_->window_open()) Refresh();
  pipeline_->Push(std::span<const Sample>(samples_).subspan(next_, end - next_), sink_);
  next_ = end;
  counters_->state = pipeline_->state();
  counters_->gaps = pipeline_->gaps();
  counters_->missing = pipeline_->missing_samples();
}

void MonitorStream::Refresh() {
  const std::shared_ptr<const InstalledFusion> f = host_->CurrentFusion();
  fusion_.Refresh(f);
  if (belief_->novelty() != (f ? f->novelty.get() : nullptr)) {
    belief_->SetNovelty(f ? f->novelty : nullptr);
  }
  if (early_.rule() != (f ? f->early.get() : nullptr)) early_.Refresh(f ? f->early : nullptr);
  if (pipeline_) pipeline_->SetEarlyPolicy(early_.rule() ? &early_ : nullptr);
}

void MonitorStream::ReleaseLargeBuffers() {
  // Repeated fields and vectors keep their capacity: after one huge batch an idle stream would
  // hold it for its life (issue 17: ~95 MB per stream after a 34 MB batch).
  const auto keep = static_cast<std::size_t>(host_->config().limits.stream_keep_samples);
  if (samples_.capacity() <= keep) return;
  std::vector<Sample>().swap(samples_);
  request_ = v1::MonitorRequest();
}

void MonitorStream::Enqueue(v1::MonitorResponse r) {
  std::lock_guard<std::mutex> l(mu_);
  if (broken_) return;
  queue_.push_back(std::move(r));
  counters_->queued = queue_.size();
  if (!writing_) {
    writing_ = true;
    StartWrite(&queue_.front());
  }
}

void MonitorStream::FinishWhenDrained(grpc::Status status) {
  std::lock_guard<std::mutex> l(mu_);
  if (finishing_) return;
  finishing_ = true;
  finish_status_ = std::move(status);
  if (!writing_ && !finished_) {
    finished_ = true;
    Finish(finish_status_);
  }
}

}  // namespace pmon::monitor
