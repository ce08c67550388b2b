// monitor_load: the monitor server's load benchmark. Starts a real pmon-monitor process on
// 127.0.0.1:0, trains its monitor, then for each K in --streams opens K concurrent Monitor streams
// that each replay a recorded F/T stream in real time at --rate Hz in batches of --batch samples,
// for --seconds. It reports, per K: the latency from the client's send of the batch that carries
// the last sample of an event window to the client's receipt of that window's verdict (p50, p99,
// max), events and verdicts, late batches (a stream whose previous write was still in flight when
// the next batch was due), and CPU per stream (server process and this client process, % of one
// core); and the sustainable K: the largest K up to which every step kept p99 < --p99-ms with
// every verdict delivered and no late batch. Stops by itself after the steps are done; uses only
// 127.0.0.1. With --tls the server serves TLS with bearer tokens (a throwaway CA in the scratch
// folder) and every stream is TLS with a token, checked per call.
//
// Data: recorded windows only, never a formula per event. By default the UCI "Robot Execution
// Failures" lp1 windows (CC BY 4.0, Seabra Lopes & Camarinha-Matos; 88 × 15 samples, recorded at
// 47.6 Hz) played back to back and re-stamped at --rate, so the time base is compressed ~10×;
// each stream starts at a different offset. The detector's hold-off (--holdoff, default 500
// samples = 1 s) bounds the event rate at one per second per stream.
#include <fcntl.h>
#include <grpcpp/grpcpp.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <sstream>
#include <thread>

#include "pmon/demo/supervisor.h"
#include "pmon/eval/metrics.h"
#include "pmon/framework/dataset.h"
#include "pmon/service/throwaway_ca.h"
#include "pmon/v1/monitor.grpc.pb.h"
#include "stream_client.h"

namespace {
namespace fs = std::filesystem;
namespace v1 = pmon::v1;
using Clock = std::chrono::steady_clock;

struct StepResult {
  int streams = 0;
  std::uint64_t events = 0, verdicts = 0, late = 0, failed_streams = 0, missing = 0;
  double p50_ms = 0, p99_ms = 0, max_ms = 0;
  double server_cpu_pct_per_stream = 0, client_cpu_pct_per_stream = 0;
  double server_p99_us = 0;
  double pacer_lag_ms = 0;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "monitor_load: K concurrent 500 Hz Monitor streams against a real pmon-monitor on "
      "127.0.0.1; reports latency from the last sample of an event window to its "
      "verdict, and CPU per stream"};
  std::string server_bin = PMON_MONITOR_BIN, plugin_dir = PMON_TEST_PLUGIN_DIR, plugin = "centroid",
              data = std::string(PMON_SOURCE_DIR) +
                     "/../shared/data/uci-robot-execution-failures/lp1.data";
  std::vector<int> steps = {50, 100, 200, 300, 400};
  double seconds = 6, rate = 500, p99_target_ms = 5;
  int batch = 25, holdoff = 500, channels = 4, nice_value = 0;
  std::string stage = "raw", dataset, train, detector_json,
              task_file = std::string(PMON_SOURCE_DIR) + "/tasks/l_shape_planar.textproto";
  app.add_option("--server", server_bin, "pmon-monitor binary");
  app.add_option("--plugin-dir", plugin_dir,
                 "Plugin directory for the server (the real plugins are in <build>/plugins)");
  app.add_option("--plugin", plugin, "Monitor plugin to load and train");
  app.add_option("--uci", data, "UCI lp*.data file whose recorded windows are replayed");
  app.add_option("--streams", steps, "K values to try, in order (comma-separated)")->delimiter(',');
  app.add_option("--seconds", seconds, "Duration of each step");
  app.add_option("--rate", rate, "Sample rate per stream, Hz");
  app.add_option("--batch", batch, "Samples per batch")->check(CLI::Range(1, 25));
  app.add_option("--holdoff", holdoff, "Detector hold-off in samples (bounds events/s)");
  app.add_option("--channels", channels, "Client TCP connections the streams share");
  app.add_option("--p99-ms", p99_target_ms, "Latency target for the sustainable K");
  app.add_option("--features", stage,
                 "raw: the 15 recorded samples (15 x 6); spectral: eqs. 2-3 over 256 samples "
                 "(4 x 30), the paper's pipeline")
      ->check(CLI::IsMember({"raw", "spectral"}));
  app.add_option("--dataset", dataset,
                 "Replay this .pmds (e.g. from pmon simulate) instead of the UCI windows; "
                 "--rate must be its rate");
  app.add_option("--train", train, "Dataset the server trains on (default: --dataset)");
  app.add_option("--task", task_file, "Task file for --dataset");
  app.add_option("--detector", detector_json,
                 "Detector JSON for the server (default: hold-off --holdoff; for the UCI replay "
                 "also a one-sample ΔT and a 20-count step)");
  app.add_option("--nice", nice_value,
                 "Scheduling niceness of this process and the server it starts (negative needs "
                 "privilege); keeps other work on a shared machine from preempting the run");
  bool tls = false;
  app.add_flag("--tls", tls,
               "TLS + bearer tokens (a throwaway CA) between the streams and the server");
  std::string isolation = "in-process";
  app.add_option("--plugin-isolation", isolation,
                 "How the server runs its plugins: in-process (dlopen) or process (a "
                 "pmon-plugin-host child per plugin), passed to pmon-monitor")
      ->check(CLI::IsMember({"in-process", "process"}))
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  if (nice_value != 0 && setpriority(PRIO_PROCESS, 0, nice_value) != 0) {
    std::perror("monitor_load: setpriority");
    return 2;
  }
  const bool spectral = stage == "spectral";
  const std::int64_t period_ns = std::llround(1e9 / rate);
  const fs::path dir =
      fs::temp_directory_path() / ("pmon_monitor_load_" + std::to_string(getpid()));
  fs::create_directories(dir);
  pmon::bench::Recorded rec;
  fs::path task_path, train_path;
  std::ostringstream detector;
  detector.precision(17);
  if (!dataset.empty()) {
    // A recorded or simulated dataset at its own rate, on its own task: its examples back to back.
    auto d = pmon::ReadDataset(dataset);
    if (!d.ok()) {
      std::cerr << "monitor_load: " << d.status() << "\n";
      return 2;
    }
    if (std::abs(d->header.sample_rate_hz() - rate) > 1e-9 * rate) {
      std::cerr << "monitor_load: " << dataset << " is at " << d->header.sample_rate_hz()
                << " Hz; pass --rate " << d->header.sample_rate_hz() << "\n";
      return 2;
    }
    pmon::bench::AppendRecord(*d, rec);
    task_path = task_file;
    train_path = train.empty() ? dataset : train;
    detector << (detector_json.empty() ? R"({"holdoff_samples":)" + std::to_string(holdoff) + "}"
                                       : detector_json);
  } else {
    // The UCI windows (bench/stream_client.h): the stream, the task and the training set.
    auto setup = pmon::bench::WriteUciSetup(data, rate, spectral, holdoff, dir);
    if (!setup.ok()) {
      std::cerr << "monitor_load: " << setup.status() << "\n";
      return 2;
    }
    rec = std::move(setup->rec);
    task_path = setup->task;
    train_path = setup->train;
    detector << (detector_json.empty() ? setup->detector_json : detector_json);
  }
  std::ostringstream rate_s;
  rate_s.precision(17);
  rate_s << rate;
  // The server's stderr goes to a log in the bench's scratch folder.
  train_path = fs::absolute(train_path);
  std::vector<std::string> server_argv = {
      server_bin, "--config", "paper", "--listen", "127.0.0.1:0", "--plugin-dir", plugin_dir, "--task",
      task_path.string(), "--features",
      spectral ? R"({"type":"spectral"})" : R"({"type":"raw","mode":"samples","frames":15})",
      "--detector", detector.str(), "--sample-rate", rate_s.str(), "--plugin", plugin,
      "--max-streams", "2048", "--data-dir", train_path.parent_path().string(),
      "--plugin-isolation", isolation};
  pmon::service::ClientSecurity client = pmon::service::ClientSecurity::Insecure();
  if (tls) {
    auto sec = pmon::bench::AddThrowawayTls(dir / "tls", &server_argv);
    if (!sec.ok()) {
      std::cerr << "monitor_load: " << sec.status() << "\n";
      return 2;
    }
    client = std::move(*sec);
  }
  pmon::demo::ChildProcess server;
  if (auto st = server.Start(server_argv, dir / "pmon-monitor.log", 30.0); !st.ok()) {
    std::cerr << "monitor_load: " << st.message() << "\n";
    return 2;
  }
  std::vector<std::shared_ptr<grpc::Channel>> chans;
  for (int c = 0; c < channels; ++c) {
    grpc::ChannelArguments args;
    args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
    args.SetInt("pmon.bench.channel", c);  // distinct arguments: distinct connections
    chans.push_back(client.Channel(server.address(), args));
  }
  std::vector<std::unique_ptr<v1::MonitorService::Stub>> stubs;
  for (auto& c : chans) stubs.push_back(v1::MonitorService::NewStub(c));
  if (grpc::Status s = pmon::bench::TrainFromPath(stubs[0].get(), plugin, train_path.string(),
                                                  std::chrono::seconds(60));
      !s.ok()) {
    std::cerr << "monitor_load: Train: " << s.error_message() << "\n";
    return 2;
  }

  std::printf(
      "monitor_load: server %s (pid %d), plugin %s, %g Hz, batches of %d, %g s per step, "
      "hold-off %d samples, %d connections, %u hardware threads, nice %d, features %s, %s\n",
      server.address().c_str(), static_cast<int>(server.pid()), plugin.c_str(), rate, batch,
      seconds, holdoff, channels, std::thread::hardware_concurrency(), nice_value, stage.c_str(),
      tls ? "TLS + tokens" : "plaintext");
  std::printf("%6s %8s %8s %6s %9s %9s %9s %11s %11s %11s %10s  %s\n", "K", "events", "verdicts",
              "late", "p50_ms", "p99_ms", "max_ms", "srv_cpu%/K", "cli_cpu%/K", "srv_p99_us",
              "pacer_ms", "ok");
  const pmon::bench::StreamShared shared{&rec, batch, period_ns};
  const std::int64_t batch_ns = period_ns * batch;
  int sustainable = 0;  // the largest K before the first step that fails
  bool failed = false;
  std::vector<StepResult> results;
  for (int k : steps) {
    const std::size_t rounds = static_cast<std::size_t>(seconds * 1e9 / batch_ns);
    std::vector<std::unique_ptr<pmon::bench::StreamClient>> clients;
    for (int s = 0; s < k; ++s) {
      const std::size_t offset = (static_cast<std::size_t>(s) * 7919) % rec.values.size();
      clients.push_back(std::make_unique<pmon::bench::StreamClient>(stubs[s % stubs.size()].get(), &shared,
                                                       offset, rounds + 1));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // streams open
    const double srv0 = pmon::bench::ProcessCpuSeconds(server.pid()),
                 cli0 = pmon::bench::SelfCpuSeconds();
    const auto t0 = Clock::now();
    std::int64_t pacer_lag_ns = 0;
    // One pacer: stream s sends batch j at t0 + j·batch period + s/K of a period.
    for (std::size_t j = 0; j < rounds; ++j) {
      for (int s = 0; s < k; ++s) {
        const auto due = t0 + std::chrono::nanoseconds(j * batch_ns + s * batch_ns / k);
        std::this_thread::sleep_until(due);
        pacer_lag_ns = std::max<std::int64_t>(
            pacer_lag_ns,
            std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - due).count());
        clients[s]->SendNext();
      }
    }
    const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
    const double srv1 = pmon::bench::ProcessCpuSeconds(server.pid()),
                 cli1 = pmon::bench::SelfCpuSeconds();
    for (auto& c : clients) c->CloseWrites();
    StepResult r;
    r.streams = k;
    r.pacer_lag_ms = pacer_lag_ns * 1e-6;
    std::vector<std::int64_t> lat;
    for (auto& c : clients) {
      if (!c->WaitDone(std::chrono::seconds(20)) || !c->status_.ok()) ++r.failed_streams;
      r.events += c->events_;
      r.verdicts += c->verdicts_;
      r.late += c->late_;
      r.missing += c->events_ - c->verdicts_ > 1 ? c->events_ - c->verdicts_ - 1 : 0;
      lat.insert(lat.end(), c->latencies_.begin(), c->latencies_.end());
    }
    std::sort(lat.begin(), lat.end());
    std::vector<double> lat_ms(lat.begin(), lat.end());
    for (double& v : lat_ms) v *= 1e-6;
    r.p50_ms = lat.empty() ? 0.0 : pmon::eval::PercentileOfSorted(lat_ms, 0.5);
    r.p99_ms = lat.empty() ? 0.0 : pmon::eval::PercentileOfSorted(lat_ms, 0.99);
    r.max_ms = lat.empty() ? 0 : lat.back() * 1e-6;
    r.server_cpu_pct_per_stream = 100.0 * (srv1 - srv0) / wall / k;
    r.client_cpu_pct_per_stream = 100.0 * (cli1 - cli0) / wall / k;
    {
      grpc::ClientContext ctx;
      ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
      v1::Stats st;
      if (stubs[0]->GetStats(&ctx, {}, &st).ok()) r.server_p99_us = st.server_latency().p99_us();
    }
    const bool ok = r.failed_streams == 0 && r.missing == 0 && r.late == 0 && !lat.empty() &&
                    r.p99_ms < p99_target_ms;
    failed = failed || !ok;
    if (!failed) sustainable = k;
    std::printf("%6d %8llu %8llu %6llu %9.3f %9.3f %9.3f %11.3f %11.3f %11.1f %10.2f  %s\n", k,
                (unsigned long long)r.events, (unsigned long long)r.verdicts,
                (unsigned long long)r.late, r.p50_ms, r.p99_ms, r.max_ms,
                r.server_cpu_pct_per_stream, r.client_cpu_pct_per_stream, r.server_p99_us,
                r.pacer_lag_ms, ok ? "yes" : "no");
    std::fflush(stdout);
    results.push_back(r);
  }
  std::printf(
      "sustainable K (every step up to it: p99 < %g ms, every verdict delivered, no late "
      "batch): %d\n",
      p99_target_ms, sustainable);
  server.Stop();
  fs::remove_all(dir);
  return 0;
}
