#pragma once
// The Monitor bidi stream: one reactor per call (gRPC's callback API), so hundreds of streams need
// no thread each. Each stream has at most one write outstanding and a bounded queue of responses;
// when its client reads too slowly the queue fills and the server stops reading that stream
// (back-pressure on it alone), so a slow client never stalls the others and no verdict is dropped.
//
// Where a batch runs (fair scheduling, slice_scheduler.h). A batch of at most
// limits.slice_samples samples (limits.h; a live 500 Hz stream sends 25) and a ContactStateUpdate
// run on the gRPC thread that delivered them (features + Recognize are tens of microseconds). A
// larger batch goes to the server's SliceScheduler: a worker checks it whole (the edge checks
// below) and then pushes it through the pipeline slice_samples samples at a time, the streams with
// large batches taking turns. While a stream's batch is there the stream reads nothing more (so
// it holds one batch at most), and when its response queue reaches max_queued_responses its
// slices wait until the client has read them all. Verdicts keep their order and each event gets
// exactly one: the pipeline sees the same samples in the same order, only in pieces, and one
// thread at a time (the gRPC thread, or a worker between Submit and the StartRead that ends the
// batch). Handing a batch to the workers allocates nothing (the scheduler's queue is sized to
// max_streams).
//
// Edge checks per batch (each ends the stream with its status): ValidateBatch (INVALID_ARGUMENT
// naming batch, sample and field), the frame against the task's (INVALID_ARGUMENT naming both,
// proto_convert.h CheckBatchFrame), stamps after the previous batch's (INVALID_ARGUMENT), stamps
// at the server's rate (FAILED_PRECONDITION naming both rates, proto_convert.h CheckStampRate),
// a known contact state (INVALID_ARGUMENT), a MotionStart's primitive of at most 64 bytes
// (INVALID_ARGUMENT). A MotionStart tells the pipeline's detector (Pipeline::NotifyMotionStart)
// and is counted in the stream's motion_starts.
//
// Tracking (docs/standalone.md): each stream keeps a belief::WindowBelief — the belief over the
// contact states from the fused verdicts and the installed novelty calibration — which chooses
// the state each window is scored in; a ContactStateUpdate makes it certain. Its counters (unknown
// verdicts, worst novelty) are the stream's anomaly summary in GetStats.
//
// Early verdicts (early_rule.h): with the installed calibration's stopping rule the stream's
// pipeline also scores each open window at the rule's checkpoints and sends the first prefix
// verdict the rule accepts as a provisional Verdict (same event_id, `provisional`,
// `samples_used`, `window_fraction`) before the final one. Provisional verdicts are not counted
// in the stream's verdicts, nor recorded in the latency and the status page: those stay the
// finals'.

#include <grpcpp/grpcpp.h>

#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <vector>

#include "pmon/belief/window_belief.h"
#include "pmon/monitor/monitor_host.h"
#include "pmon/v1/monitor.grpc.pb.h"
#include "slice_scheduler.h"

namespace pmon::monitor {

class MonitorStream final : public grpc::ServerBidiReactor<v1::MonitorRequest, v1::MonitorResponse>,
                            private SliceTask {
 public:
  // Starts reading, or finishes at once with RESOURCE_EXHAUSTED beyond max_streams (or the
  // pipeline's error). Deletes itself in OnDone. `slices` (the server's, for the large batches)
  // outlives every stream.
  MonitorStream(MonitorHost* host, SliceScheduler* slices, grpc::CallbackServerContext* ctx);

  void OnReadDone(bool ok) override;
  void OnWriteDone(bool ok) override;
  void OnCancel() override {}
  void OnDone() override;

 private:
  bool RunSlice() override;    // on a SliceScheduler worker
  absl::Status Handle();       // the request's edge checks; a batch's samples into samples_
  void Push(std::size_t end);  // samples_[next_, end) into the pipeline
  void ReadNext();             // after a request: read the next one unless the queue is full
  bool Abandoned();            // the call is cancelled or a write failed
  void Refresh();              // the installed fusion and novelty, between windows
  void ReleaseLargeBuffers();  // after a batch beyond limits.stream_keep_samples (limits.h)
  void Enqueue(v1::MonitorResponse r);
  void FinishWhenDrained(grpc::Status status);

  MonitorHost* host_;
  std::shared_ptr<StreamCounters> counters_;
  HostFusion fusion_;                           // before pipeline_, which points to it
  std::optional<belief::WindowBelief> belief_;  // the same
  EarlyGate early_;                             // the same
  std::unique_ptr<Pipeline> pipeline_;
  Pipeline::Sink sink_;
  v1::MonitorRequest request_;
  std::vector<Sample> samples_;
  std::int64_t last_stamp_ns_ = 0;
  bool has_last_stamp_ = false;  // every int64 is a valid first stamp
  std::int64_t batch_received_ns_ = 0;
  SliceScheduler* slices_;
  grpc::CallbackServerContext* ctx_;
  std::size_t next_ = 0;  // the next sample of samples_ to push (a batch in slices)
  bool checked_ = false;  // the scheduled batch passed Handle

  std::mutex mu_;                          // the write queue and the flags below
  std::deque<v1::MonitorResponse> queue_;  // front is being written while writing_
  bool writing_ = false, read_paused_ = false, finishing_ = false, finished_ = false,
       broken_ = false;
  bool slices_paused_ = false;  // the scheduled batch waits for the queue to drain
  grpc::Status finish_status_;
};

}  // namespace pmon::monitor
