// soak: issue 17's soak. A real pmon-monitor on 127.0.0.1 with --plugin-isolation process and
// three plugins — centroid (the normal monitor, trained), crashy (segfaults when a window holds
// fz above T1) and steady (hangs above T2 > T1; both from services/plugin_host/test/plugins) —
// and, for --minutes, all at once:
//
//   streams    --streams K Monitor streams at 500 Hz in batches of 25, replaying the recorded UCI
//              lp1 windows (bench/stream_client.h, as monitor_load) and setting the state back
//              to the task's initial one after each verdict (a controller's ContactStateUpdate),
//              so that every event is scored by all plugins; each lives a random
//              --life-min..--life-max s, then half-closes and a new one opens in its slot (churn)
//   huge       every --huge-every s, a stream sends one batch of --huge-fraction of the message
//              limit and must end OK
//   malformed  every --malformed-every s, a stream sends one of 7 bad requests (docs/bad-input.md)
//              and must end with that request's documented code
//   faults     every --fault-every s, a Recognize of a recorded window with one fz lifted past T1
//              (crashy segfaults) or past T2 (steady hangs, crashy segfaults), alternately; the
//              poisoned verdict must come from the others, and each faulted plugin must answer
//              "ok" again from a restarted host (polled every 20 ms with the unlifted window;
//              ListPlugins counts the restart) within --back-within-s
//   training   every --train-every s, alternately a streamed Train of centroid (the 88 windows as
//              examples) and a GetModel + PutModel of centroid; each must succeed
//   sampling   every second, the server's VmRSS, Threads (/proc/PID/status) and child processes
//
// At the end it asserts (exit 1 when one fails; the table and --json FILE say which):
//   verdicts   on every normal stream, each EventDetected got exactly one Verdict with its
//              event_id, no Verdict came without its EventDetected, and every stream ended OK.
//              The one excuse: an event whose window could not complete before the stream's last
//              sent sample (trigger stamp + the longest window-end − trigger seen in any verdict
//              > the stream's last stamp) gets no verdict, by design
//   flat       after a warm-up of max(10 s, 10 % of the run), the median of the last third of the
//              samples ≤ the median of the first third × (1 + --flat-tolerance) + slack (RSS
//              4 MiB, threads 2, child processes 1); judged only when ≥ 60 s remain after warm-up
//   latency    p99 over all normal-stream verdicts (send of the batch carrying the window's last
//              sample → receipt of the verdict, as monitor_load) < --p99-ms; --no-latency-target
//              reports it without asserting (the ctest smoke run on a shared machine)
//   the rest   every huge and malformed stream, Train and PutModel, fault and recovery as above,
//              and the server alive at the end
#include <grpcpp/grpcpp.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <random>
#include <thread>

#include "pmon/demo/supervisor.h"
#include "pmon/eval/metrics.h"
#include "pmon/framework/sensor_batch.h"
#include "pmon/service/throwaway_ca.h"
#include "pmon/v1/config.pb.h"
#include "soak_parts.h"
#include "stream_client.h"

namespace {
namespace fs = std::filesystem;
namespace v1 = pmon::v1;
using namespace pmon::soak;
using pmon::bench::StreamClient;
using Clock = std::chrono::steady_clock;
constexpr std::int64_t kPeriodNs = 2'000'000;  // 500 Hz
constexpr int kBatch = 25;

// Sleeps until `t` or `stop`, in steps of 50 ms; false when stopped.
bool SleepUntil(Clock::time_point t, const std::atomic<bool>& stop) {
  while (!stop && Clock::now() < t) {
    std::this_thread::sleep_until(std::min(t, Clock::now() + std::chrono::milliseconds(50)));
  }
  return !stop;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "soak: many churning 500 Hz streams, huge and malformed batches, plugin crashes "
      "and hangs, Train and PutModel, for N minutes against a real pmon-monitor; "
      "asserts one verdict per event, flat memory and threads, p99 latency"};
  std::string server_bin = PMON_MONITOR_BIN, json_out,
              data = std::string(PMON_SOURCE_DIR) +
                     "/../shared/data/uci-robot-execution-failures/lp1.data";
  std::vector<std::string> server_args;
  Options o;
  app.add_option("--server", server_bin, "pmon-monitor binary");
  app.add_option("--uci", data, "UCI lp*.data file whose recorded windows are replayed");
  app.add_option("--minutes", o.minutes, "Duration of the soak")->check(CLI::PositiveNumber);
  app.add_option("--streams", o.streams, "Concurrent normal streams (slots)")
      ->check(CLI::Range(1, 1500));
  app.add_option("--life-min", o.life_min_s, "Shortest stream life, s")->check(CLI::PositiveNumber);
  app.add_option("--life-max", o.life_max_s, "Longest stream life, s")->check(CLI::PositiveNumber);
  app.add_option("--channels", o.channels, "Client TCP connections the normal streams share")
      ->check(CLI::Range(1, 64));
  app.add_option("--huge-every", o.huge_every_s, "Seconds between huge batches");
  app.add_option("--huge-fraction", o.huge_fraction, "Size of a huge batch, fraction of the limit")
      ->check(CLI::Range(0.05, 0.98));
  app.add_option("--malformed-every", o.malformed_every_s, "Seconds between malformed requests");
  app.add_option("--fault-every", o.fault_every_s, "Seconds between plugin faults");
  app.add_option("--train-every", o.train_every_s, "Seconds between Train / PutModel (alternate)");
  app.add_option("--back-within-s", o.back_within_s, "Target: a faulted plugin answers again");
  app.add_option("--p99-ms", o.p99_ms, "Target: normal-stream verdict latency p99");
  app.add_flag("--no-latency-target", o.no_latency_target,
               "Report the latency without asserting it (smoke runs on a shared machine)");
  app.add_option("--flat-tolerance", o.flat_tolerance, "Allowed growth of RSS and threads")
      ->check(CLI::Range(0.0, 10.0));
  app.add_option("--max-message-bytes", o.max_message_bytes,
                 "The server's --max-message-bytes (default: the server's own default)");
  app.add_option("--seed", o.seed, "Seed of the stream lives and offsets");
  app.add_flag("--tls", o.tls, "TLS + bearer tokens (a throwaway CA) on every call");
  app.add_option("--server-arg", server_args, "Extra pmon-monitor argument, repeatable");
  app.add_option("--json", json_out, "Write the results as JSON to this file ('-': stdout)");
  CLI11_PARSE(app, argc, argv);
  if (o.life_max_s < o.life_min_s) {
    std::cerr << "soak: --life-max = " << o.life_max_s << ". Violated constraint: >= --life-min ("
              << o.life_min_s << ")\n";
    return 2;
  }
  if (o.max_message_bytes == 0) o.max_message_bytes = v1::ServerConfig().max_message_bytes();

  const fs::path dir = fs::temp_directory_path() / ("pmon_soak_" + std::to_string(getpid()));
  fs::create_directories(dir);
  auto setup = pmon::bench::WriteUciSetup(data, 1e9 / kPeriodNs, false, 500, dir);
  if (!setup.ok()) {
    std::cerr << "soak: " << setup.status() << "\n";
    return 2;
  }
  // The fault triggers: above every recorded |fz|, T2 well above T1.
  double max_fz = 0;
  for (const auto& v : setup->rec.values) max_fz = std::max(max_fz, std::abs(v[2]));
  const double t1 = 10 * (max_fz + 1), t2 = 10 * t1;
  std::vector<std::string> server_argv = {
      server_bin,
      "--config",
      "paper",
      "--listen",
      "127.0.0.1:0",
      "--plugin-dir",
      PMON_TEST_PLUGIN_DIR,
      "--plugin-dir",
      PMON_ISOLATION_PLUGIN_DIR,
      "--task",
      setup->task.string(),
      "--features",
      R"({"type":"raw","mode":"samples","frames":15})",
      "--detector",
      setup->detector_json,
      "--sample-rate",
      "500",
      "--plugin-isolation",
      "process",
      "--plugin",
      "centroid",
      "--plugin",
      "crashy",
      "--plugin",
      "steady",
      "--plugin-config",
      "{}",
      "--plugin-config",
      R"({"recognize_fault":"SEGV","trigger_fz":)" + std::to_string(t1) + "}",
      "--plugin-config",
      R"({"recognize_fault":"HANG","trigger_fz":)" + std::to_string(t2) + "}",
      "--max-streams",
      "2048",
      "--max-message-bytes",
      std::to_string(o.max_message_bytes),
      "--data-dir",
      dir.string()};
  pmon::service::ClientSecurity security = pmon::service::ClientSecurity::Insecure();
  if (o.tls) {
    auto sec = pmon::bench::AddThrowawayTls(dir / "tls", &server_argv);
    if (!sec.ok()) {
      std::cerr << "soak: " << sec.status() << "\n";
      return 2;
    }
    security = std::move(*sec);
  }
  server_argv.insert(server_argv.end(), server_args.begin(), server_args.end());
  pmon::demo::ChildProcess server;
  if (auto st = server.Start(server_argv, dir / "pmon-monitor.log", 30.0); !st.ok()) {
    std::cerr << "soak: " << st.message() << "\n";
    return 2;
  }
  // Connections: `channels` for the normal streams, one each for the other actors.
  auto channel = [&](const std::string& role, int i) {
    grpc::ChannelArguments args;
    args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
    args.SetString("pmon.soak.role", role);  // distinct arguments: distinct connections
    args.SetInt("pmon.soak.index", i);
    args.SetMaxSendMessageSize(-1);
    return security.Channel(server.address(), args);
  };
  std::vector<std::unique_ptr<v1::MonitorService::Stub>> stubs;
  for (int c = 0; c < o.channels; ++c)
    stubs.push_back(v1::MonitorService::NewStub(channel("streams", c)));
  auto control = v1::MonitorService::NewStub(channel("control", 0));
  auto faults_stub = v1::MonitorService::NewStub(channel("faults", 0));
  auto abuse_stub = v1::MonitorService::NewStub(channel("abuse", 0));
  if (grpc::Status s = pmon::bench::TrainFromPath(control.get(), "centroid", setup->train.string(),
                                                  std::chrono::seconds(60));
      !s.ok()) {
    std::cerr << "soak: Train centroid: " << s.error_message() << "\n";
    return 2;
  }
  const std::string crashy_model = "crashy-model 1 0";
  for (const char* name : {"crashy", "steady"}) {
    if (grpc::Status s = PutModel(control.get(), name, crashy_model); !s.ok()) {
      std::cerr << "soak: PutModel " << name << ": " << s.error_message() << "\n";
      return 2;
    }
  }
  const pmon::bench::StreamShared shared{&setup->rec, kBatch, kPeriodNs};
  std::printf(
      "soak: server %s (pid %d), plugin isolation process, plugins centroid + crashy "
      "(segfaults above fz %.0f) + steady (hangs above fz %.0f), %s; %d streams of 500 Hz "
      "living %g..%g s, %g min, message limit %d bytes\n",
      server.address().c_str(), static_cast<int>(server.pid()), t1, t2,
      o.tls ? "TLS + tokens" : "plaintext", o.streams, o.life_min_s, o.life_max_s, o.minutes,
      o.max_message_bytes);
  std::fflush(stdout);

  const auto t_start = Clock::now();
  const auto t_end =
      t_start + std::chrono::milliseconds(static_cast<std::int64_t>(o.minutes * 60e3));
  std::atomic<bool> stop{false};
  std::atomic<int> open_streams{0};
  Results res;
  Reaper reaper(&res.streams);

  std::thread sampler([&] {
    int k = 0;
    // At k + 0.5 s: off the whole seconds at which the other actors start their work.
    while (SleepUntil(t_start + std::chrono::milliseconds(1000 * ++k + 500), stop)) {
      const auto p = pmon::bench::ReadProcStatus(server.pid());
      ResourceSample s{k + 0.5, p.rss_mib, p.threads, pmon::bench::ChildProcessCount(server.pid()),
                       open_streams.load()};
      {
        std::lock_guard<std::mutex> l(res.mu);
        res.samples.push_back(s);
      }
      if (k % 30 == 0) {
        std::printf("  t %4d s  streams %4d  RSS %7.1f MiB  threads %4d  children %2d  %s\n", k,
                    s.streams, s.rss_mib, s.threads, s.children, res.streams.Brief().c_str());
        std::fflush(stdout);
      }
    }
  });
  std::thread faulter([&] {
    const Windows w = MakeWindows(setup->rec, setup->initial_state, t1, t2);
    for (int k = 1; SleepUntil(t_start + std::chrono::milliseconds(
                                             static_cast<std::int64_t>(k * o.fault_every_s * 1e3)),
                               stop);
         ++k) {
      FaultRecord f = InjectFault(
          faults_stub.get(), w, k % 2 == 1 ? FaultKind::kSegv : FaultKind::kHang, o.back_within_s);
      std::lock_guard<std::mutex> l(res.mu);
      res.fault_spans.push_back({f.start_ns, f.end_ns});
      res.faults.push_back(std::move(f));
    }
  });
  std::thread trainer([&] {
    for (int k = 1; SleepUntil(t_start + std::chrono::milliseconds(
                                             static_cast<std::int64_t>(k * o.train_every_s * 1e3)),
                               stop);
         ++k) {
      const bool train = k % 2 == 1;
      const auto t0 = Clock::now();
      const std::int64_t start_ns = pmon::bench::NowNs();
      grpc::Status s = train ? StreamedTrain(control.get(), "centroid", setup->training)
                             : GetAndPutModel(control.get(), "centroid");
      const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
      std::lock_guard<std::mutex> l(res.mu);
      res.model_spans.push_back({start_ns, pmon::bench::NowNs()});
      res.model_calls.push_back(
          {train ? "Train" : "PutModel", s.ok(), ms,
           s.ok() ? "" : std::to_string(s.error_code()) + " " + s.error_message()});
    }
  });
  std::thread abuser([&] {
    auto next_huge =
        t_start + std::chrono::milliseconds(static_cast<std::int64_t>(o.huge_every_s * 1e3));
    auto next_bad =
        t_start + std::chrono::milliseconds(static_cast<std::int64_t>(o.malformed_every_s * 1e3));
    int bad_kind = 0;
    while (SleepUntil(std::min(next_huge, next_bad), stop)) {
      AbuseRecord r;
      if (Clock::now() >= next_huge) {
        r = HugeBatch(abuse_stub.get(), setup->rec, o.max_message_bytes, o.huge_fraction);
        next_huge += std::chrono::milliseconds(static_cast<std::int64_t>(o.huge_every_s * 1e3));
      } else {
        r = Malformed(abuse_stub.get(), setup->rec, static_cast<BadKind>(bad_kind++ % kBadKinds),
                      o.max_message_bytes);
        next_bad += std::chrono::milliseconds(static_cast<std::int64_t>(o.malformed_every_s * 1e3));
      }
      std::lock_guard<std::mutex> l(res.mu);
      res.abuse_spans.push_back({r.start_ns, r.end_ns});
      res.abuse.push_back(std::move(r));
    }
  });

  // The pacer: slot s sends its batch j at t_start + j·50 ms + s/K of 50 ms; a slot whose stream
  // has lived its life hands it to the reaper and opens a new one.
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> life(o.life_min_s, o.life_max_s);
  std::uniform_int_distribution<std::size_t> offset(0, setup->rec.values.size() - 1);
  struct Slot {
    std::unique_ptr<StreamClient> client;
    std::size_t sent = 0, life_batches = 0;
  };
  std::vector<Slot> slots(o.streams);
  const std::int64_t batch_ns = kPeriodNs * kBatch;
  std::int64_t pacer_lag_ns = 0;
  for (std::int64_t j = 0;; ++j) {
    bool done = false;
    for (int s = 0; s < o.streams && !done; ++s) {
      const auto due = t_start + std::chrono::nanoseconds(j * batch_ns + s * batch_ns / o.streams);
      if (due >= t_end) {
        done = true;
        break;
      }
      std::this_thread::sleep_until(due);
      pacer_lag_ns = std::max<std::int64_t>(
          pacer_lag_ns,
          std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - due).count());
      Slot& slot = slots[s];
      if (slot.client && slot.sent >= slot.life_batches) {
        reaper.Push(std::move(slot.client));
        --open_streams;
      }
      if (!slot.client) {
        const double l = life(rng);
        slot.life_batches = static_cast<std::size_t>(l * 1e9 / batch_ns);
        slot.sent = 0;
        slot.client = std::make_unique<StreamClient>(
            stubs[s % stubs.size()].get(), &shared, offset(rng), slot.life_batches + 1,
            std::chrono::seconds(static_cast<int>(l) + 120), setup->initial_state);
        ++open_streams;
      }
      slot.client->SendNext();
      ++slot.sent;
    }
    if (done) break;
  }
  for (Slot& slot : slots) {
    if (slot.client) reaper.Push(std::move(slot.client));
  }
  stop = true;
  for (std::thread* t : {&faulter, &trainer, &abuser}) t->join();
  reaper.Finish();
  sampler.join();
  res.seconds = std::chrono::duration<double>(Clock::now() - t_start).count();
  res.pacer_lag_ms = pacer_lag_ns * 1e-6;
  {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    v1::Stats st;
    if (control->GetStats(&ctx, {}, &st).ok()) res.server_p99_us = st.server_latency().p99_us();
  }
  {
    // What the server says of its plugins: how often each faulted, and its last fault.
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    v1::ListPluginsResponse list;
    if (control->ListPlugins(&ctx, {}, &list).ok()) {
      for (const auto& p : list.loaded()) {
        res.plugins.push_back(p.name() + ": " + std::to_string(p.faults()) + " faulted calls; " +
                              (p.last_fault().empty() ? "no fault" : p.last_fault()));
      }
    }
  }
  const absl::Status alive = server.CheckAlive();
  res.server_alive = alive.ok();
  res.server_end = alive.ok() ? "running" : std::string(alive.message());
  server.Stop();

  const std::vector<Check> checks = Judge(res, o);
  PrintReport(res, checks, stdout);
  if (!json_out.empty()) {
    const std::string j = ToJson(res, o, checks);
    if (json_out == "-") {
      std::printf("%s\n", j.c_str());
    } else {
      std::ofstream(json_out) << j << "\n";
    }
  }
  bool ok = true;
  for (const Check& c : checks) ok = ok && c.pass;
  if (ok) {
    fs::remove_all(dir);
  } else {
    std::printf("soak: kept the server's log for the failed checks: %s\n",
                (dir / "pmon-monitor.log").c_str());
  }
  return ok ? 0 : 1;
}
