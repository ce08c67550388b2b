#pragma once
// What the benches that drive a live pmon-monitor share (monitor_load, soak): the recorded UCI
// windows as a 500 Hz stream and the server's files for them, a paced Monitor stream client that
// times each verdict and keeps the per-event bookkeeping, training from a server-side dataset,
// and /proc readings of a process.
//
// Data: recorded windows only, never a formula per event. The UCI "Robot Execution Failures" lp1
// windows (CC BY 4.0, Seabra Lopes & Camarinha-Matos; 88 × 15 samples, recorded at 47.6 Hz) are
// played back to back and re-stamped at the bench's rate; each stream starts at its own offset.
//
// Threading: StreamClient's SendNext/CloseWrites come from one pacing thread, its callbacks from
// gRPC's; the public counters may be read only after WaitDone returned true. Everything else is
// plain functions. Allocation: a bench, not a hot path — the client allocates per batch and
// verdict.
//
//   auto setup = pmon::bench::WriteUciSetup(uci_file, 500, /*spectral=*/false, 500, scratch);
//   pmon::bench::StreamShared shared{&setup->rec, 25, 2'000'000};
//   pmon::bench::StreamClient c(stub.get(), &shared, /*offset=*/0, /*max_batches=*/400);
//   for (...) c.SendNext();              // one batch per 50 ms tick
//   c.CloseWrites();
//   if (c.WaitDone(std::chrono::seconds(20))) use(c.events_, c.verdicts_, c.latencies_);
#include <grpcpp/grpcpp.h>
#include <sys/types.h>

#include <array>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <mutex>
#include <string>
#include <unordered_map>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/framework/dataset.h"
#include "pmon/service/throwaway_ca.h"
#include "pmon/v1/monitor.grpc.pb.h"

namespace pmon::bench {

// steady_clock, ns.
std::int64_t NowNs();

// CPU time (user + system) of a process / of this process, s.
double ProcessCpuSeconds(pid_t pid);
double SelfCpuSeconds();

// From /proc/PID/status: VmRSS and VmHWM (MiB) and Threads; all 0 when the process is gone.
struct ProcStatus {
  double rss_mib = 0, hwm_mib = 0;
  int threads = 0;
};
ProcStatus ReadProcStatus(pid_t pid);
// Processes whose parent is `pid` (a scan of /proc).
int ChildProcessCount(pid_t pid);

// A recorded stream: windows back to back, their labels in order.
struct Recorded {
  std::vector<std::string> labels;
  std::vector<std::array<double, 6>> values;  // fx fy fz tx ty tz per sample
};
void AppendRecord(const pmon::Dataset& d, Recorded& rec);

// The UCI windows for a server: the stream, and in `dir` the classification task
// (task.textproto) and the windows as the training set (lp1.pmds, re-stamped at `rate_hz`; with
// `spectral` each example holds the 256 samples of the looped stream from its start, for cost
// only), plus the default detector JSON (one-sample ΔT, a 20-count step, hold-off `holdoff`).
// `training` is what lp1.pmds holds, for a client that streams it.
struct UciSetup {
  Recorded rec;
  std::filesystem::path task, train;
  std::string detector_json;
  pmon::Dataset training;
  std::string initial_state;  // the task's initial state
};
absl::StatusOr<UciSetup> WriteUciSetup(const std::string& uci_file, double rate_hz, bool spectral,
                                       int holdoff, const std::filesystem::path& dir);

// TLS + bearer tokens for a bench's server: a throwaway CA, certificate and token file in `dir`,
// their flags appended to `server_argv`; the client side, with the operate role's token.
absl::StatusOr<pmon::service::ClientSecurity> AddThrowawayTls(
    const std::filesystem::path& dir, std::vector<std::string>* server_argv);

// Train `plugin` on a dataset file the server may read; the call's status.
grpc::Status TrainFromPath(pmon::v1::MonitorService::Stub* stub, const std::string& plugin,
                           const std::string& path, std::chrono::seconds deadline);

// What the clients of one run share: the recorded stream, samples per batch, sample period.
struct StreamShared {
  const Recorded* data;
  int batch;
  std::int64_t period_ns;
};

// One Monitor stream replaying the recorded stream from `offset`, a batch per SendNext; stamps
// (k + 1) · period for sample k. It times each verdict from the send of the batch that carried
// its window's last sample (the first `max_batches` batches) and keeps, per event id, the
// trigger stamp and how many verdicts answered it. With `reset_state` set, the stream sends a
// ContactStateUpdate to that state before the first batch after each verdict (as a controller
// would), so that every event is judged from the same state; its batch follows at once.
class StreamClient final
    : public grpc::ClientBidiReactor<pmon::v1::MonitorRequest, pmon::v1::MonitorResponse> {
 public:
  StreamClient(pmon::v1::MonitorService::Stub* stub, const StreamShared* shared, std::size_t offset,
               std::size_t max_batches, std::chrono::seconds deadline = std::chrono::minutes(5),
               std::string reset_state = "");

  // Sends the next batch, unless the previous write is still in flight (then it counts as late
  // and is sent at the next tick).
  void SendNext();
  // Half-closes once the write in flight (if any) is done (waits up to 5 s for it; after that
  // the write's completion half-closes).
  void CloseWrites();
  // Cancels the call (a stream that did not end in time).
  void Cancel() { ctx_.TryCancel(); }
  bool WaitDone(std::chrono::seconds timeout);

  void OnWriteDone(bool ok) override;
  void OnReadDone(bool ok) override;
  void OnDone(const grpc::Status& s) override;

  // After WaitDone.
  std::vector<std::int64_t> latencies_;
  std::vector<std::int64_t> received_ns_;  // NowNs at each latency's verdict, same order
  std::uint64_t events_ = 0, verdicts_ = 0, late_ = 0, errors_ = 0;
  grpc::Status status_;
  // An event still open when the stream ends gets no verdict.
  std::uint64_t open_at_end() const { return events_ - verdicts_; }

  // Per-event bookkeeping (after WaitDone).
  struct EventRecord {
    std::int64_t trigger_stamp_ns = 0;
    int verdicts = 0;
  };
  std::unordered_map<std::uint64_t, EventRecord> by_event_;
  std::uint64_t orphan_verdicts_ = 0;    // a verdict whose event_id no EventDetected announced
  std::uint64_t degraded_verdicts_ = 0;  // a verdict in which some monitor's code was not "ok"
  std::int64_t max_window_after_trigger_ns_ = 0;  // window_end - trigger, over its verdicts
  std::int64_t last_stamp_sent_ns() const { return next_ * shared_->period_ns; }

 private:
  const StreamShared* shared_;
  std::size_t offset_;
  grpc::ClientContext ctx_;
  std::string reset_state_;
  pmon::v1::MonitorRequest req_, state_req_;
  pmon::v1::MonitorResponse resp_;
  bool reset_due_ = false, batch_after_state_ = false;
  std::mutex mu_;
  std::condition_variable cv_;
  bool writing_ = false, done_writing_ = false, finished_ = false;
  std::int64_t next_ = 0;
  std::vector<std::int64_t> send_ns_;
};

}  // namespace pmon::bench
