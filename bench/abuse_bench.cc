// abuse_bench: issue 17's abusive clients against a real pmon-monitor process on 127.0.0.1, at
// the server's defaults unless --server-arg says otherwise. Reports the server's resident memory
// (VmRSS now, VmHWM peak, from /proc) and a normal stream's verdict latency.
//
//   1. idle: --idle streams (24) each send one batch of --idle-mb (34 MB) and then stay open, idle.
//      Reports how the server answered the batches and its RSS with the streams still open.
//   2. huge: one normal stream replays recorded windows at 500 Hz in batches of 25 for --seconds
//      alone, then again while --huge-clients (4) clients each send --huge-samples sample batches
//      back to back (by default the largest batch under the 4 MiB message limit, ~74 000
//      samples); reports the normal stream's latency from the send of the batch carrying a
//      window's last sample to the receipt of its verdict (p50, p99, max; and the p99 of the
//      verdicts' own server_ns, the part spent inside the server's reactor) in both runs and the
//      ratio of their p99s, and what the huge batches got (batches written per client, their
//      verdicts, streams ended with RESOURCE_EXHAUSTED by the message limit).
//
// Data: the UCI "Robot Execution Failures" lp1 windows (CC BY 4.0; 88 × 15 samples) played back
// to back and re-stamped at 500 Hz, the centroid test plugin trained on them on the server (the
// setup of monitor_load). The huge batches repeat those samples. Stops by itself.
#include <google/protobuf/text_format.h>
#include <grpcpp/grpcpp.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <thread>

#include "pmon/demo/supervisor.h"
#include "pmon/eval/metrics.h"
#include "pmon/eval/uci.h"
#include "pmon/framework/dataset.h"
#include "pmon/framework/sensor_batch.h"
#include "pmon/v1/monitor.grpc.pb.h"

namespace {
namespace fs = std::filesystem;
namespace v1 = pmon::v1;
using Clock = std::chrono::steady_clock;
constexpr std::int64_t kPeriodNs = 2'000'000;  // 500 Hz
constexpr std::size_t kNormalBatch = 25;       // samples per batch of the normal stream (50 ms)

std::int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
      .count();
}

// VmRSS and VmHWM of a process, MiB.
std::pair<double, double> MemoryMiB(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string key;
  double rss = 0, hwm = 0;
  while (in >> key) {
    double kb = 0;
    if (key == "VmRSS:" && in >> kb) rss = kb / 1024;
    if (key == "VmHWM:" && in >> kb) hwm = kb / 1024;
  }
  return {rss, hwm};
}

std::unique_ptr<grpc::ClientContext> Ctx(int seconds) {
  auto c = std::make_unique<grpc::ClientContext>();
  c->set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(seconds));
  return c;
}

// `n` samples of the recorded stream from `first`, stamped from `stamp0` at 500 Hz.
v1::SensorBatch BatchOf(const std::vector<pmon::Sample>& rec, std::size_t first, std::size_t n,
                        std::int64_t stamp0) {
  std::vector<pmon::Sample> s(n);
  for (std::size_t i = 0; i < n; ++i) {
    s[i] = rec[(first + i) % rec.size()];
    s[i].stamp_ns = stamp0 + static_cast<std::int64_t>(i) * kPeriodNs;
  }
  v1::SensorBatch b;
  pmon::AppendSamples(s, &b);
  return b;
}

struct NormalResult {
  std::uint64_t events = 0, verdicts = 0, lost = 0;
  double p50_ms = 0, p99_ms = 0, max_ms = 0, server_p99_ms = 0, peak_rss_mib = 0;
  void Print(const char* what) const {
    std::printf("normal (%s): %llu events, %llu verdicts (%llu without one); latency p50 %.3f ms, "
                "p99 %.3f ms, max %.3f ms (in the server: p99 %.3f ms); server RSS sampled max "
                "%.1f MiB\n",
                what, (unsigned long long)events, (unsigned long long)verdicts,
                (unsigned long long)lost, p50_ms, p99_ms, max_ms, server_p99_ms, peak_rss_mib);
  }
};

// One normal stream for `seconds`: the recorded samples at 500 Hz in batches of kNormalBatch, each
// verdict's latency from the send of the batch that carries its window's last sample.
NormalResult RunNormal(v1::MonitorService::Stub& stub, const std::vector<pmon::Sample>& rec,
                       double seconds, pid_t server) {
  NormalResult out;
  std::vector<std::int64_t> send_ns, latencies, server_ns;
  auto ctx = Ctx(static_cast<int>(seconds) + 60);
  auto call = stub.Monitor(ctx.get());
  std::mutex mu;
  std::thread reader([&] {
    v1::MonitorResponse r;
    while (call->Read(&r)) {
      const std::int64_t now = NowNs();
      std::lock_guard<std::mutex> l(mu);
      if (r.has_event()) ++out.events;
      if (r.has_verdict()) {
        ++out.verdicts;
        const std::size_t b = static_cast<std::size_t>(
            (r.verdict().window_end_stamp_ns() / kPeriodNs - 1) / kNormalBatch);
        if (b < send_ns.size()) latencies.push_back(now - send_ns[b]);
        server_ns.push_back(r.verdict().timings().server_ns());
      }
    }
  });
  const auto t0 = Clock::now();
  const std::size_t rounds = static_cast<std::size_t>(seconds * 1e9 / (kNormalBatch * kPeriodNs));
  for (std::size_t j = 0; j < rounds; ++j) {
    std::this_thread::sleep_until(t0 + std::chrono::nanoseconds(j * kNormalBatch * kPeriodNs));
    v1::MonitorRequest req;
    *req.mutable_batch() = BatchOf(rec, j * kNormalBatch, kNormalBatch,
                                   static_cast<std::int64_t>(j * kNormalBatch + 1) * kPeriodNs);
    {
      std::lock_guard<std::mutex> l(mu);
      send_ns.push_back(NowNs());
    }
    if (!call->Write(req)) break;
    if (j % 50 == 0) out.peak_rss_mib = std::max(out.peak_rss_mib, MemoryMiB(server).first);
  }
  call->WritesDone();
  reader.join();
  const grpc::Status s = call->Finish();
  if (!s.ok()) std::printf("normal: the stream ended with %s\n", s.error_message().c_str());
  out.lost = out.events - std::min(out.events, out.verdicts);
  std::sort(latencies.begin(), latencies.end());
  std::vector<double> ms(latencies.begin(), latencies.end());
  for (double& v : ms) v *= 1e-6;
  if (!ms.empty()) {
    out.p50_ms = pmon::eval::PercentileOfSorted(ms, 0.5);
    out.p99_ms = pmon::eval::PercentileOfSorted(ms, 0.99);
    out.max_ms = ms.back();
    std::sort(server_ns.begin(), server_ns.end());
    std::vector<double> sms(server_ns.begin(), server_ns.end());
    for (double& v : sms) v *= 1e-6;
    out.server_p99_ms = pmon::eval::PercentileOfSorted(sms, 0.99);
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"abuse_bench: issue 17's abusive clients against a real pmon-monitor; reports "
               "server memory and a normal stream's verdict latency"};
  std::string server_bin = PMON_MONITOR_BIN, plugin_dir = PMON_TEST_PLUGIN_DIR,
              data = std::string(PMON_SOURCE_DIR) +
                     "/../shared/data/uci-robot-execution-failures/lp1.data";
  std::vector<std::string> server_args;
  int idle = 24, huge_clients = 4;
  double idle_mb = 34, seconds = 10;
  std::size_t huge_samples = 0, message_bytes = std::size_t{4} << 20;
  int holdoff = 50;
  app.add_option("--server", server_bin, "pmon-monitor binary");
  app.add_option("--uci", data, "UCI lp*.data file whose recorded windows are replayed");
  app.add_option("--server-arg", server_args,
                 "Extra pmon-monitor argument, repeatable (e.g. --server-arg=--max-message-bytes "
                 "--server-arg=67108864 for the old limit)");
  app.add_option("--idle", idle, "Streams that send one large batch and stay idle");
  app.add_option("--idle-mb", idle_mb, "Size of that batch, MB");
  app.add_option("--huge-clients", huge_clients, "Clients sending huge batches back to back");
  app.add_option("--huge-samples", huge_samples,
                 "Samples per huge batch; 0: the largest batch under --message-bytes (issue 17's "
                 "probe was 1000000, which the default limit refuses)");
  app.add_option("--message-bytes", message_bytes,
                 "The server's --max-message-bytes (its default unless --server-arg changes it), "
                 "for --huge-samples 0");
  app.add_option("--holdoff", holdoff,
                 "Detector hold-off, samples (>= 15, the window): bounds a stream's verdicts/s");
  app.add_option("--seconds", seconds, "Duration of the huge-batch phase");
  CLI11_PARSE(app, argc, argv);

  const fs::path dir = fs::temp_directory_path() / ("pmon_abuse_bench_" + std::to_string(getpid()));
  fs::create_directories(dir);
  auto uci = pmon::eval::ImportUci(data);
  if (!uci.ok()) {
    std::cerr << "abuse_bench: " << uci.status() << "\n";
    return 2;
  }
  auto task = pmon::eval::ClassificationTask(uci->dataset.header);
  if (!task.ok()) {
    std::cerr << "abuse_bench: " << task.status() << "\n";
    return 2;
  }
  // The recorded stream (windows back to back) and the training set: each window re-stamped.
  std::vector<pmon::Sample> rec;
  pmon::Dataset train;
  train.header = uci->dataset.header;
  train.header.set_sample_rate_hz(1e9 / kPeriodNs);
  for (const auto& ex : uci->dataset.examples) {
    std::vector<pmon::Sample> w = pmon::ToSamples(ex.samples());
    for (std::size_t t = 0; t < w.size(); ++t) w[t].stamp_ns = (t + 1) * kPeriodNs;
    auto& out = train.examples.emplace_back(ex);
    out.clear_samples();
    pmon::AppendSamples(w, out.mutable_samples());
    rec.insert(rec.end(), w.begin(), w.end());
  }
  std::string task_text;
  google::protobuf::TextFormat::PrintToString(task->proto(), &task_text);
  std::ofstream(dir / "task.textproto") << task_text;
  if (auto s = pmon::WriteDataset(dir / "train.pmds", train); !s.ok()) {
    std::cerr << "abuse_bench: " << s << "\n";
    return 2;
  }
  std::vector<std::string> argv_server = {
      server_bin, "--listen", "127.0.0.1:0", "--plugin-dir", plugin_dir, "--data-dir",
      dir.string(), "--task", (dir / "task.textproto").string(), "--features",
      R"({"type":"raw","mode":"samples","frames":15})", "--detector",
      R"({"delta_t_s":0.002,"delta_f":10000,"holdoff_samples":)" + std::to_string(holdoff) + "}",
      "--plugin", "centroid"};
  argv_server.insert(argv_server.end(), server_args.begin(), server_args.end());
  pmon::demo::ChildProcess server;
  if (auto st = server.Start(argv_server, dir / "pmon-monitor.log", 30.0); !st.ok()) {
    std::cerr << "abuse_bench: " << st.message() << "\n";
    return 2;
  }
  auto channel = grpc::CreateChannel(server.address(), grpc::InsecureChannelCredentials());
  auto stub = v1::MonitorService::NewStub(channel);
  {
    auto ctx = Ctx(60);
    auto t = stub->Train(ctx.get());
    v1::TrainRequest req;
    req.mutable_start()->set_plugin("centroid");
    req.mutable_start()->set_dataset_path((dir / "train.pmds").string());
    t->Write(req);
    t->WritesDone();
    v1::TrainProgress p;
    while (t->Read(&p)) {
    }
    if (grpc::Status s = t->Finish(); !s.ok()) {
      std::cerr << "abuse_bench: Train: " << s.error_message() << "\n";
      return 2;
    }
  }
  const double rss0 = MemoryMiB(server.pid()).first;
  std::printf("abuse_bench: server %s (pid %d), trained; RSS %.1f MiB\n", server.address().c_str(),
              static_cast<int>(server.pid()), rss0);

  // 1. Idle streams after one large batch each.
  {
    const std::size_t bytes_per_sample = BatchOf(rec, 0, 1000, 0).ByteSizeLong() / 1000 + 1;
    const std::size_t n = static_cast<std::size_t>(idle_mb * 1e6) / bytes_per_sample;
    v1::MonitorRequest big;
    *big.mutable_batch() = BatchOf(rec, 0, n, kPeriodNs);
    struct Idle {
      std::unique_ptr<grpc::ClientContext> ctx;
      std::unique_ptr<grpc::ClientReaderWriter<v1::MonitorRequest, v1::MonitorResponse>> call;
      std::thread reader;
      std::atomic<bool> ended{false};
    };
    std::vector<std::unique_ptr<Idle>> streams;
    for (int i = 0; i < idle; ++i) {
      auto s = std::make_unique<Idle>();
      s->ctx = Ctx(600);
      s->call = stub->Monitor(s->ctx.get());
      s->call->Write(big);
      Idle* raw = s.get();
      s->reader = std::thread([raw] {
        v1::MonitorResponse r;
        while (raw->call->Read(&r)) {
        }
        raw->ended = true;
      });
      streams.push_back(std::move(s));
    }
    std::this_thread::sleep_for(std::chrono::seconds(3));  // the batches are processed
    int ended = 0;
    for (auto& s : streams) ended += s->ended ? 1 : 0;
    const auto [rss, hwm] = MemoryMiB(server.pid());
    std::printf("idle: %d streams sent one %.1f MB batch (%zu samples) each; %d ended by the "
                "server (refused), %d still open; server RSS %.1f MiB (peak %.1f MiB)\n",
                idle, big.ByteSizeLong() / 1e6, n, ended, idle - ended, rss, hwm);
    std::string first_status;
    for (auto& s : streams) {
      s->call->WritesDone();
      s->reader.join();
      const grpc::Status st = s->call->Finish();
      if (first_status.empty()) {
        first_status = st.ok() ? "OK" : std::to_string(st.error_code()) + " " + st.error_message();
      }
    }
    std::printf("idle: first stream's status: %s\n", first_status.c_str());
  }

  // 2. A normal stream's latency alone, then while huge batches arrive (one server, one run:
  // compare the two as a ratio).
  std::atomic<bool> stop{false};
  std::atomic<std::uint64_t> refused{0};
  std::vector<std::atomic<std::uint64_t>> written(static_cast<std::size_t>(huge_clients)),
      huge_verdicts(static_cast<std::size_t>(huge_clients));
  if (huge_samples == 0) {  // the largest batch under the message limit, with 8-byte stamps
    const std::size_t probe = 10000;
    const std::size_t bytes = BatchOf(rec, 0, probe, std::int64_t{1} << 55).ByteSizeLong();
    huge_samples = static_cast<std::size_t>(0.98 * message_bytes / (bytes / double(probe)));
  }
  const NormalResult alone = RunNormal(*stub, rec, seconds, server.pid());
  alone.Print("alone");
  std::vector<std::thread> abusers;
  const v1::SensorBatch huge = BatchOf(rec, 0, huge_samples, kPeriodNs);
  std::printf("huge: %d clients, batches of %zu samples (%.2f MB)\n", huge_clients, huge_samples,
              huge.ByteSizeLong() / 1e6);
  for (int c = 0; c < huge_clients; ++c) {
    abusers.emplace_back([&, c] {
      grpc::ChannelArguments args;
      args.SetInt("pmon.bench.abuser", c);  // its own connection
      args.SetMaxSendMessageSize(-1);
      args.SetMaxReceiveMessageSize(-1);
      auto ch = grpc::CreateCustomChannel(server.address(), grpc::InsecureChannelCredentials(),
                                          args);
      auto s = v1::MonitorService::NewStub(ch);
      v1::MonitorRequest req;
      *req.mutable_batch() = huge;
      std::int64_t stamp0 = kPeriodNs;
      while (!stop) {
        auto ctx = Ctx(static_cast<int>(seconds) + 60);
        auto call = s->Monitor(ctx.get());
        std::thread drain([&] {
          v1::MonitorResponse r;
          while (call->Read(&r)) {
            if (r.has_verdict()) ++huge_verdicts[static_cast<std::size_t>(c)];
          }
        });
        while (!stop && call->Write(req)) {
          ++written[static_cast<std::size_t>(c)];
          stamp0 += static_cast<std::int64_t>(huge_samples) * kPeriodNs;
          auto* st = req.mutable_batch()->mutable_stamp_ns();
          for (int i = 0; i < st->size(); ++i) st->Set(i, stamp0 + i * kPeriodNs);
        }
        call->WritesDone();
        drain.join();
        const grpc::Status fin = call->Finish();
        if (fin.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED) ++refused;
      }
    });
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the abusers are under way
  const NormalResult abused = RunNormal(*stub, rec, seconds, server.pid());
  abused.Print("abused");
  stop = true;
  for (auto& t : abusers) t.join();
  std::uint64_t w_sum = 0, w_min = ~0ull, w_max = 0, v_sum = 0;
  for (int c = 0; c < huge_clients; ++c) {
    const std::uint64_t w = written[static_cast<std::size_t>(c)];
    w_sum += w;
    w_min = std::min(w_min, w);
    w_max = std::max(w_max, w);
    v_sum += huge_verdicts[static_cast<std::size_t>(c)];
  }
  if (huge_clients == 0) w_min = 0;
  const auto [rss1, hwm1] = MemoryMiB(server.pid());
  std::printf("huge: batches written %llu (per client %llu..%llu), their verdicts %llu, huge "
              "streams ended RESOURCE_EXHAUSTED %llu; server RSS %.1f MiB (peak %.1f)\n",
              (unsigned long long)w_sum, (unsigned long long)w_min, (unsigned long long)w_max,
              (unsigned long long)v_sum, (unsigned long long)refused.load(), rss1, hwm1);
  std::printf("huge: normal stream p99 abused/alone %.2f; p99 %.3f ms %s the 5 ms target\n",
              alone.p99_ms > 0 ? abused.p99_ms / alone.p99_ms : 0.0, abused.p99_ms,
              abused.p99_ms < 5.0 ? "meets" : "misses");
  server.Stop();
  fs::remove_all(dir);
  return 0;
}
