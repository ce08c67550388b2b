#include "soak_parts.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <limits>

#include "pmon/framework/sensor_batch.h"

namespace pmon::soak {
namespace {
using Clock = std::chrono::steady_clock;
constexpr std::int64_t kPeriodNs = 2'000'000;  // 500 Hz
constexpr std::size_t kMaxFailuresKept = 5;

std::unique_ptr<grpc::ClientContext> Ctx(int seconds) {
  auto c = std::make_unique<grpc::ClientContext>();
  c->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(seconds));
  return c;
}

double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

std::string StatusText(const grpc::Status& s) {
  static const char* kNames[] = {"OK",
                                 "CANCELLED",
                                 "UNKNOWN",
                                 "INVALID_ARGUMENT",
                                 "DEADLINE_EXCEEDED",
                                 "NOT_FOUND",
                                 "ALREADY_EXISTS",
                                 "PERMISSION_DENIED",
                                 "RESOURCE_EXHAUSTED",
                                 "FAILED_PRECONDITION",
                                 "ABORTED",
                                 "OUT_OF_RANGE",
                                 "UNIMPLEMENTED",
                                 "INTERNAL",
                                 "UNAVAILABLE",
                                 "DATA_LOSS",
                                 "UNAUTHENTICATED"};
  const int c = s.error_code();
  std::string name = c >= 0 && c <= 16 ? kNames[c] : std::to_string(c);
  return s.ok() ? name : name + " " + s.error_message();
}

// `n` recorded samples from `first` (looped), stamped from `stamp0` at 500 Hz.
v1::SensorBatch BatchOf(const bench::Recorded& rec, std::size_t first, std::size_t n,
                        std::int64_t stamp0) {
  std::vector<Sample> s(n);
  for (std::size_t i = 0; i < n; ++i) {
    s[i].wrench = rec.values[(first + i) % rec.values.size()];
    s[i].stamp_ns = stamp0 + static_cast<std::int64_t>(i) * kPeriodNs;
  }
  v1::SensorBatch b;
  AppendSamples(s, &b);
  return b;
}

// Samples per `bytes` of a batch of recorded samples (measured on 1000 of them).
std::size_t SamplesFor(const bench::Recorded& rec, double bytes) {
  const double per = static_cast<double>(BatchOf(rec, 0, 1000, kPeriodNs).ByteSizeLong()) / 1000;
  return static_cast<std::size_t>(bytes / per);
}

// Writes `requests` on a fresh stream, half-closes, drains; the final status, also in `r` with
// the stream's span and what it got.
grpc::Status RunStream(v1::MonitorService::Stub* stub, const std::vector<v1::MonitorRequest>& reqs,
                       AbuseRecord* r) {
  const auto t0 = Clock::now();
  r->start_ns = bench::NowNs();
  auto ctx = Ctx(60);
  auto call = stub->Monitor(ctx.get());
  std::thread drain([&] {
    v1::MonitorResponse resp;
    while (call->Read(&resp)) {
      if (resp.has_event()) ++r->events;
      if (resp.has_verdict()) ++r->verdicts;
    }
  });
  for (const auto& q : reqs) {
    if (!call->Write(q)) break;
  }
  call->WritesDone();
  drain.join();
  const grpc::Status s = call->Finish();
  r->end_ns = bench::NowNs();
  r->ms = MsSince(t0);
  r->got = StatusText(s);
  return s;
}

const v1::MonitorScore* Score(const v1::Verdict& v, const std::string& plugin) {
  for (const auto& m : v.monitors()) {
    if (m.plugin() == plugin) return &m;
  }
  return nullptr;
}
std::string CodeOf(const v1::Verdict& v, const std::string& plugin) {
  const v1::MonitorScore* m = Score(v, plugin);
  return m == nullptr ? "(absent)" : m->code();
}

}  // namespace

void StreamTotals::Add(const bench::StreamClient& c, bool finished) {
  std::lock_guard<std::mutex> l(mu);
  ++streams;
  if (!finished || !c.status_.ok()) {
    ++failed;
    if (failures.size() < kMaxFailuresKept) {
      failures.push_back(finished ? StatusText(c.status_) : "did not end within 30 s");
    }
  }
  if (!finished) return;  // its counters are still being written
  events += c.events_;
  verdicts += c.verdicts_;
  orphans += c.orphan_verdicts_;
  degraded += c.degraded_verdicts_;
  error_verdicts += c.errors_;
  late += c.late_;
  latencies_ns.insert(latencies_ns.end(), c.latencies_.begin(), c.latencies_.end());
  received_ns.insert(received_ns.end(), c.received_ns_.begin(), c.received_ns_.end());
  max_window_after_trigger_ns =
      std::max(max_window_after_trigger_ns, c.max_window_after_trigger_ns_);
  for (const auto& [id, e] : c.by_event_) {
    if (e.verdicts > 1) duplicates += e.verdicts - 1;
    if (e.verdicts == 0) {
      ++unanswered;
      unanswered_events.push_back({e.trigger_stamp_ns, c.last_stamp_sent_ns()});
    }
  }
}

std::uint64_t StreamTotals::Unexcused() const {
  std::lock_guard<std::mutex> l(mu);
  std::uint64_t n = 0;
  for (const Open& e : unanswered_events) {
    if (e.trigger_stamp_ns + max_window_after_trigger_ns <= e.last_sent_ns) ++n;
  }
  return n;
}

std::string StreamTotals::Brief() const {
  std::lock_guard<std::mutex> l(mu);
  return "ended " + std::to_string(streams) + " (failed " + std::to_string(failed) + "), events " +
         std::to_string(events) + ", verdicts " + std::to_string(verdicts);
}

Reaper::Reaper(StreamTotals* totals) : totals_(totals), thread_([this] { Run(); }) {}
Reaper::~Reaper() { Finish(); }

void Reaper::Push(std::unique_ptr<bench::StreamClient> c) {
  std::lock_guard<std::mutex> l(mu_);
  queue_.push_back(std::move(c));
  cv_.notify_one();
}

void Reaper::Finish() {
  {
    std::lock_guard<std::mutex> l(mu_);
    finishing_ = true;
    cv_.notify_one();
  }
  if (thread_.joinable()) thread_.join();
}

void Reaper::Run() {
  for (;;) {
    std::unique_ptr<bench::StreamClient> c;
    {
      std::unique_lock<std::mutex> l(mu_);
      cv_.wait(l, [&] { return !queue_.empty() || finishing_; });
      if (queue_.empty()) return;
      c = std::move(queue_.front());
      queue_.pop_front();
    }
    c->CloseWrites();
    bool finished = c->WaitDone(std::chrono::seconds(20));
    if (!finished) {
      c->Cancel();
      finished = c->WaitDone(std::chrono::seconds(10));
    }
    totals_->Add(*c, finished);
    if (!finished) c.release();  // a reactor gRPC still holds must not be destroyed
  }
}

Windows MakeWindows(const bench::Recorded& rec, const std::string& state, double t1, double t2) {
  Windows w;
  w.clean.set_state(state);
  *w.clean.mutable_window() = BatchOf(rec, 0, 20, 1'000'000'000);
  w.segv = w.clean;
  w.segv.mutable_window()->set_fz(7, 2 * t1);
  w.hang = w.clean;
  w.hang.mutable_window()->set_fz(7, 2 * t2);
  return w;
}

namespace {
// The plugin's restart count, from the "(up, restarts N, …)" that ListPlugins appends to an
// isolated plugin's last_fault (services/monitor/src/monitor_host.cc); 0 before its first fault.
int Restarts(v1::MonitorService::Stub* stub, const std::string& plugin) {
  v1::ListPluginsResponse list;
  if (!stub->ListPlugins(Ctx(10).get(), {}, &list).ok()) return -1;
  for (const auto& p : list.loaded()) {
    if (p.name() != plugin) continue;
    const std::size_t at = p.last_fault().rfind("restarts ");
    return at == std::string::npos ? 0 : std::atoi(p.last_fault().c_str() + at + 9);
  }
  return -1;
}
}  // namespace

FaultRecord InjectFault(v1::MonitorService::Stub* stub, const Windows& w, FaultKind kind,
                        double back_within_s) {
  const bool hang = kind == FaultKind::kHang;
  FaultRecord f;
  f.kind = hang ? "hang" : "segv";
  std::vector<std::string> faulted = {"crashy"};
  if (hang) faulted.push_back("steady");
  std::vector<int> restarts_before;
  for (const auto& p : faulted) restarts_before.push_back(Restarts(stub, p));
  f.start_ns = bench::NowNs();
  v1::Verdict v;
  const grpc::Status s = stub->Recognize(Ctx(10).get(), hang ? w.hang : w.segv, &v);
  const auto t_fault = Clock::now();
  if (!s.ok()) {
    f.detail = "poisoned Recognize: " + StatusText(s);
  } else {
    const std::vector<std::pair<std::string, std::string>> want = {
        {"centroid", "ok"},
        {"crashy", "unavailable"},
        {"steady", hang ? "deadline_exceeded" : "ok"}};
    for (const auto& [plugin, code] : want) {
      if (CodeOf(v, plugin) != code) {
        f.detail += plugin + " answered " + CodeOf(v, plugin) + ", expected " + code + "; ";
      }
    }
    f.answered = f.detail.empty();
  }
  std::vector<double> back(faulted.size(), -1);
  const double give_up_ms = 3e3 * back_within_s;
  while (MsSince(t_fault) < give_up_ms &&
         std::any_of(back.begin(), back.end(), [](double b) { return b < 0; })) {
    v1::Verdict c;
    if (stub->Recognize(Ctx(10).get(), w.clean, &c).ok()) {
      const double ms = MsSince(t_fault);
      for (std::size_t i = 0; i < faulted.size(); ++i) {
        // An "ok" from a new host: one from the dying one (another channel, before the
        // supervisor's kill) does not count.
        if (back[i] < 0 && CodeOf(c, faulted[i]) == "ok" &&
            Restarts(stub, faulted[i]) > restarts_before[i]) {
          back[i] = ms;
        }
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  f.back_ms = *std::min_element(back.begin(), back.end()) < 0
                  ? -1
                  : *std::max_element(back.begin(), back.end());
  f.end_ns = bench::NowNs();
  if (f.back_ms < 0) f.detail += "not back within " + std::to_string(3 * back_within_s) + " s; ";
  return f;
}

grpc::Status PutModel(v1::MonitorService::Stub* stub, const std::string& plugin,
                      const std::string& model) {
  v1::PutModelRequest req;
  req.set_plugin(plugin);
  req.set_model(model);
  v1::PluginStatus st;
  grpc::Status s = stub->PutModel(Ctx(60).get(), req, &st);
  if (s.ok() && !st.trained()) {
    return grpc::Status(grpc::StatusCode::INTERNAL, "PutModel answered trained = false");
  }
  return s;
}

grpc::Status StreamedTrain(v1::MonitorService::Stub* stub, const std::string& plugin,
                           const pmon::Dataset& examples) {
  auto ctx = Ctx(120);
  auto t = stub->Train(ctx.get());
  v1::TrainRequest req;
  req.mutable_start()->set_plugin(plugin);
  t->Write(req);
  for (const auto& ex : examples.examples) {
    *req.mutable_example() = ex;
    if (!t->Write(req)) break;
  }
  t->WritesDone();
  v1::TrainProgress p;
  bool done = false;
  while (t->Read(&p)) done = done || p.done();
  grpc::Status s = t->Finish();
  if (s.ok() && !done) return grpc::Status(grpc::StatusCode::INTERNAL, "Train ended without done");
  return s;
}

grpc::Status GetAndPutModel(v1::MonitorService::Stub* stub, const std::string& plugin) {
  v1::GetModelRequest req;
  req.set_plugin(plugin);
  v1::GetModelResponse m;
  if (grpc::Status s = stub->GetModel(Ctx(30).get(), req, &m); !s.ok()) return s;
  return PutModel(stub, plugin, m.model());
}

AbuseRecord Malformed(v1::MonitorService::Stub* stub, const bench::Recorded& rec, BadKind kind,
                      int max_message_bytes) {
  static const char* kNames[] = {"short column",          "repeated stamp", "NaN value",
                                 "stamp goes back",       "int64 extremes", "empty request",
                                 "over the message limit"};
  AbuseRecord r;
  r.kind = kNames[static_cast<int>(kind)];
  std::vector<v1::MonitorRequest> reqs(2);
  *reqs[0].mutable_batch() = BatchOf(rec, 0, 25, kPeriodNs);
  *reqs[1].mutable_batch() = BatchOf(rec, 25, 25, 26 * kPeriodNs);
  v1::MonitorRequest bad;
  v1::SensorBatch* b = bad.mutable_batch();
  *b = BatchOf(rec, 50, 25, 51 * kPeriodNs);
  grpc::StatusCode code = grpc::StatusCode::INVALID_ARGUMENT;
  std::string text;
  switch (kind) {
    case BadKind::kShortColumn:
      b->mutable_fy()->RemoveLast();
      text = "batch.fy has 24 values for 25 stamps";
      break;
    case BadKind::kRepeatedStamp:
      b->set_stamp_ns(5, b->stamp_ns(4));
      text = "stamps strictly increase";
      break;
    case BadKind::kNanValue:
      b->set_fx(3, std::numeric_limits<double>::quiet_NaN());
      text = "Violated constraint: finite";
      break;
    case BadKind::kStampGoesBack:
      *b = BatchOf(rec, 50, 25, kPeriodNs);
      text = "greater than the previous batch's last stamp";
      break;
    case BadKind::kInt64Extremes:
      // As monitor_edge_test's StampsAtTheInt64ExtremesAreRefused: the stream's first batch.
      reqs.clear();
      *b = BatchOf(rec, 0, 3, 0);
      b->set_stamp_ns(0, std::numeric_limits<std::int64_t>::min());
      b->set_stamp_ns(1, 0);
      b->set_stamp_ns(2, std::numeric_limits<std::int64_t>::max());
      code = grpc::StatusCode::FAILED_PRECONDITION;
      text = "9223372036854775807 ns";
      break;
    case BadKind::kEmptyRequest:
      bad.Clear();
      text = "empty MonitorRequest";
      break;
    case BadKind::kOverLimit:
      *b = BatchOf(rec, 50, SamplesFor(rec, 1.1 * max_message_bytes), 51 * kPeriodNs);
      code = grpc::StatusCode::RESOURCE_EXHAUSTED;
      text = "larger than max";
      break;
  }
  reqs.push_back(bad);
  r.bytes = bad.ByteSizeLong();
  r.expected = StatusText(grpc::Status(code, "…" + text + "…"));
  const grpc::Status s = RunStream(stub, reqs, &r);
  r.ok = s.error_code() == code && s.error_message().find(text) != std::string::npos;
  return r;
}

AbuseRecord HugeBatch(v1::MonitorService::Stub* stub, const bench::Recorded& rec,
                      int max_message_bytes, double fraction) {
  AbuseRecord r;
  r.kind = "huge batch";
  std::vector<v1::MonitorRequest> reqs(1);
  std::size_t n = SamplesFor(rec, fraction * max_message_bytes);
  do {
    *reqs[0].mutable_batch() = BatchOf(rec, 0, n, kPeriodNs);
    n -= n / 100 + 1;
  } while (reqs[0].ByteSizeLong() > fraction * max_message_bytes);
  r.bytes = reqs[0].ByteSizeLong();
  r.expected = "OK";
  const grpc::Status s = RunStream(stub, reqs, &r);
  r.ok = s.ok();
  return r;
}

}  // namespace pmon::soak
