#pragma once
// The soak's actors and its judge (bench/soak.cc says what the soak does and the rules): the
// reaper that ends normal streams and tallies them, the fault injector, the streamed Train and
// PutModel calls, the huge and malformed streams, and Judge, which turns the tallies into the
// pass/fail checks. Each actor is a blocking function called from one thread of soak.cc
// (soak_parts.cc; the judge is soak_report.cc); Results is shared and guarded by its mutex
// (StreamTotals by its own).
//
//   pmon::soak::Reaper reaper(&results.streams);
//   reaper.Push(std::move(client));   // half-closes, waits, tallies (its own thread)
//   reaper.Finish();
//   auto checks = pmon::soak::Judge(results, options);
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "pmon/framework/dataset.h"
#include "pmon/v1/monitor.grpc.pb.h"
#include "stream_client.h"

namespace pmon::soak {

struct Options {
  double minutes = 2, life_min_s = 5, life_max_s = 30;
  int streams = 100, channels = 4;
  double huge_every_s = 20, huge_fraction = 0.9, malformed_every_s = 5, fault_every_s = 10,
         train_every_s = 4;
  double back_within_s = 5, p99_ms = 5, flat_tolerance = 0.10;
  bool no_latency_target = false, tls = false;
  int max_message_bytes = 0;  // 0: the server's default
  std::uint64_t seed = 17;
};

// The normal streams, tallied as they end (bench/soak.cc "verdicts").
class StreamTotals {
 public:
  void Add(const bench::StreamClient& c, bool finished);
  // Events without a verdict whose window could have completed, given the longest
  // window-end − trigger seen (after every stream was added).
  std::uint64_t Unexcused() const;
  std::string Brief() const;  // "events … verdicts …" so far

  mutable std::mutex mu;
  std::uint64_t streams = 0, failed = 0, events = 0, verdicts = 0, duplicates = 0, orphans = 0,
                unanswered = 0, degraded = 0, error_verdicts = 0, late = 0;
  std::int64_t max_window_after_trigger_ns = 0;
  std::vector<std::int64_t> latencies_ns, received_ns;  // per verdict, same order
  std::vector<std::string> failures;                    // the first few streams' statuses
  struct Open {
    std::int64_t trigger_stamp_ns, last_sent_ns;
  };
  std::vector<Open> unanswered_events;
};

// Ends normal streams on a thread of its own: CloseWrites, WaitDone (20 s, then cancel and 10 s
// more), tally.
class Reaper {
 public:
  explicit Reaper(StreamTotals* totals);
  ~Reaper();
  void Push(std::unique_ptr<bench::StreamClient> c);
  void Finish();  // ends every stream pushed so far, then the thread

 private:
  void Run();
  StreamTotals* totals_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::unique_ptr<bench::StreamClient>> queue_;
  bool finishing_ = false;
  std::thread thread_;
};

struct ResourceSample {
  double t_s, rss_mib;
  int threads, children, streams;
};

// The fault windows: a recorded 20-sample window as is (clean) and with one fz lifted past
// T1 (segv) or past T2 (hang), for a Recognize in `state`.
struct Windows {
  v1::RecognizeRequest clean, segv, hang;
};
Windows MakeWindows(const bench::Recorded& rec, const std::string& state, double t1, double t2);

enum class FaultKind { kSegv, kHang };
struct FaultRecord {
  std::string kind;
  std::int64_t start_ns = 0, end_ns = 0;  // poisoned call sent .. the last faulted plugin back
  bool answered = false;  // the poisoned Recognize answered from the others with the right codes
  std::string detail;     // what was wrong, when something was
  double back_ms = -1;    // the slowest faulted plugin's time to "ok" again; -1: not back
};
// SEGV: crashy must be "unavailable", centroid and steady "ok". HANG: steady
// "deadline_exceeded", crashy "unavailable", centroid "ok". Then polls until each is "ok" again
// (an "ok" answer once ListPlugins counts a restart more than before the fault; gives up after
// 3 × back_within_s).
FaultRecord InjectFault(v1::MonitorService::Stub* stub, const Windows& w, FaultKind kind,
                        double back_within_s);

struct ModelCall {
  std::string what;
  bool ok;
  double ms;
  std::string error;
};
grpc::Status PutModel(v1::MonitorService::Stub* stub, const std::string& plugin,
                      const std::string& model);
// A Train whose examples are streamed (TrainStart without a dataset path).
grpc::Status StreamedTrain(v1::MonitorService::Stub* stub, const std::string& plugin,
                           const pmon::Dataset& examples);
grpc::Status GetAndPutModel(v1::MonitorService::Stub* stub, const std::string& plugin);

// The malformed requests, each after two good batches on a fresh stream, and the code each
// must end the stream with (docs/bad-input.md, services/monitor/src/monitor_stream.cc).
enum class BadKind {
  kShortColumn,    // fy one value short: INVALID_ARGUMENT
  kRepeatedStamp,  // two equal stamps in a batch: INVALID_ARGUMENT
  kNanValue,       // a NaN among fx's numbers: INVALID_ARGUMENT
  kStampGoesBack,  // a batch starting before the previous one ended: INVALID_ARGUMENT
  kInt64Extremes,  // stamps INT64_MIN, 0, INT64_MAX: FAILED_PRECONDITION
  kEmptyRequest,   // a MonitorRequest with neither batch nor state: INVALID_ARGUMENT
  kOverLimit,      // a batch 10 % past the message limit: RESOURCE_EXHAUSTED
};
constexpr int kBadKinds = 7;
struct AbuseRecord {
  std::string kind;
  std::int64_t start_ns = 0, end_ns = 0;
  bool ok = false;
  std::string expected, got;
  std::size_t bytes = 0;
  double ms = 0;
  std::uint64_t events = 0, verdicts = 0;
};
AbuseRecord Malformed(v1::MonitorService::Stub* stub, const bench::Recorded& rec, BadKind kind,
                      int max_message_bytes);
// One batch of `fraction` of the limit on a fresh stream; must end OK.
AbuseRecord HugeBatch(v1::MonitorService::Stub* stub, const bench::Recorded& rec,
                      int max_message_bytes, double fraction);

// When an actor was at work (bench::NowNs), to tell which verdicts it may have delayed.
struct Interval {
  std::int64_t start_ns, end_ns;
};

struct Results {
  std::mutex mu;  // guards the vectors below while the actors run
  StreamTotals streams;
  std::vector<Interval> fault_spans, abuse_spans, model_spans;
  std::vector<ResourceSample> samples;
  std::vector<FaultRecord> faults;
  std::vector<ModelCall> model_calls;
  std::vector<AbuseRecord> abuse;
  double seconds = 0, pacer_lag_ms = 0, server_p99_us = 0;
  bool server_alive = false;
  std::string server_end;
  std::vector<std::string> plugins;  // ListPlugins at the end: faults and last fault of each
};

struct Check {
  std::string name, measured, rule;
  bool pass;
  bool judged = true;  // false: reported only (the run too short, or the target switched off)
};
std::vector<Check> Judge(Results& r, const Options& o);
// p99 of the normal-stream verdicts whose [send, receipt] overlapped a fault (from the poisoned
// call to the plugin's return), a huge or malformed stream, a Train or PutModel, or none of them.
std::string LatencyBreakdown(Results& r);
void PrintReport(Results& r, const std::vector<Check>& checks, std::FILE* out);
std::string ToJson(Results& r, const Options& o, const std::vector<Check>& checks);

}  // namespace pmon::soak
