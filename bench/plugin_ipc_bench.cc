// plugin_ipc_bench: what running a plugin out of process costs, and how fast it comes back
// (docs/isolation.md). Prints three tables:
//
//   1. transport: one Recognize-sized round trip (a 320-sample window with 4×30 features out,
//      three scores back) between two processes, over a socketpair (what pmon uses) and over
//      shared memory with a futex doorbell (the alternative issue 17 names);
//   2. Recognize: the "steady" test plugin (almost no compute, so the figure is the overhead)
//      called in process through GuardedMonitor and through PluginProxy;
//   3. recovery: "crashy" segfaulting in Recognize, N times: fault → serving again, with its
//      model reloaded.
//
// Run: build/bin/plugin_ipc_bench [--calls 20000] [--crashes 20]
#include <linux/futex.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <thread>
#include <vector>

#include "plugin_proxy.h"
#include "pmon/framework/guarded_monitor.h"
#include "pmon/monitor/plugin_isolation.h"
#include "pmon/plugin_host/wire.h"

namespace pmon {
namespace {
using plugin_host::SteadyNs;

constexpr std::size_t kRequestBytes = 320 * sizeof(Sample) + 4 * 30 * sizeof(double) + 128;
constexpr std::size_t kReplyBytes = 3 * sizeof(double) + 32;

struct Summary {
  double p50_us, p99_us, max_us;
};
Summary Summarise(std::vector<std::int64_t> ns) {
  std::sort(ns.begin(), ns.end());
  auto q = [&](double f) {
    return static_cast<double>(ns[std::min(ns.size() - 1, static_cast<std::size_t>(f * ns.size()))]) * 1e-3;
  };
  return {q(0.5), q(0.99), static_cast<double>(ns.back()) * 1e-3};
}
void Row(const char* what, const Summary& s) {
  std::printf("  %-44s p50 %8.1f us   p99 %8.1f us   max %9.1f us\n", what, s.p50_us, s.p99_us,
              s.max_us);
}

Summary SocketRoundTrip(int calls) {
  int sv[2];
  socketpair(AF_UNIX, SOCK_STREAM, 0, sv);
  const pid_t child = fork();
  if (child == 0) {
    close(sv[0]);
    std::vector<char> in, out(kReplyBytes);
    plugin_host::Op op{};
    for (;;) {
      if (plugin_host::ReadFrame(sv[1], &op, &in, 0) != plugin_host::IoResult::kOk) _exit(0);
      std::vector<char> reply;
      plugin_host::Writer w(&reply, op);
      w.Raw(out.data(), out.size());
      plugin_host::WriteFrame(sv[1], reply, 0);
    }
  }
  close(sv[1]);
  std::vector<char> payload(kRequestBytes, 1), in, frame;
  std::vector<std::int64_t> ns;
  for (int i = 0; i < calls; ++i) {
    const std::int64_t t0 = SteadyNs();
    plugin_host::Writer w(&frame, plugin_host::Op::kRecognize);
    w.Raw(payload.data(), payload.size());
    plugin_host::WriteFrame(sv[0], frame, 0);
    plugin_host::Op op{};
    plugin_host::ReadFrame(sv[0], &op, &in, 0);
    ns.push_back(SteadyNs() - t0);
  }
  close(sv[0]);
  waitpid(child, nullptr, 0);
  return Summarise(ns);
}

// Shared memory: the request and reply in a shared mapping, two futex words as doorbells.
struct Shm {
  std::atomic<std::uint32_t> request{0}, reply{0};
  char req[kRequestBytes];
  char rep[kReplyBytes];
};
void FutexWait(std::atomic<std::uint32_t>* w, std::uint32_t seen) {
  syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(w), FUTEX_WAIT, seen, nullptr, nullptr, 0);
}
void FutexWake(std::atomic<std::uint32_t>* w) {
  syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(w), FUTEX_WAKE, 1, nullptr, nullptr, 0);
}

Summary ShmRoundTrip(int calls) {
  auto* shm = static_cast<Shm*>(
      mmap(nullptr, sizeof(Shm), PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0));
  new (shm) Shm();
  const pid_t child = fork();
  if (child == 0) {
    std::vector<char> local(kRequestBytes);
    for (std::uint32_t seen = 0;;) {
      std::uint32_t r;
      while ((r = shm->request.load()) == seen) FutexWait(&shm->request, seen);
      if (r == ~0u) _exit(0);
      seen = r;
      std::memcpy(local.data(), shm->req, kRequestBytes);  // as the host would decode it
      std::memset(shm->rep, 2, kReplyBytes);
      shm->reply.store(r);
      FutexWake(&shm->reply);
    }
  }
  std::vector<char> payload(kRequestBytes, 1), reply(kReplyBytes);
  std::vector<std::int64_t> ns;
  for (std::uint32_t i = 1; i <= static_cast<std::uint32_t>(calls); ++i) {
    const std::int64_t t0 = SteadyNs();
    std::memcpy(shm->req, payload.data(), kRequestBytes);
    shm->request.store(i);
    FutexWake(&shm->request);
    std::uint32_t r;
    while ((r = shm->reply.load()) != i) FutexWait(&shm->reply, r);
    std::memcpy(reply.data(), shm->rep, kReplyBytes);
    ns.push_back(SteadyNs() - t0);
  }
  shm->request.store(~0u);
  FutexWake(&shm->request);
  waitpid(child, nullptr, 0);
  munmap(shm, sizeof(Shm));
  return Summarise(ns);
}

const TaskModel& Task() {
  static const TaskModel* t = [] {
    auto m = TaskModel::FromTextFile(std::string(PMON_SOURCE_DIR) + "/tasks/l_shape_planar.textproto");
    if (!m.ok()) {
      std::fprintf(stderr, "%s\n", m.status().ToString().c_str());
      std::exit(1);
    }
    return new TaskModel(*m);
  }();
  return *t;
}

monitor::IsolationOptions Options() {
  monitor::IsolationOptions o;
  o.host_binary = PMON_PLUGIN_HOST_BINARY;
  return o;
}

struct Window {
  std::vector<Sample> samples = std::vector<Sample>(320);
  std::vector<double> features = std::vector<double>(4 * 30, 0.5);
  EventWindow view;
  explicit Window(double fz) {
    for (std::size_t i = 0; i < samples.size(); ++i) {
      samples[i].stamp_ns = static_cast<std::int64_t>(i) * 2'000'000;
      samples[i].wrench = {2.5, 0.5, fz, 0, 0, 0.1};
    }
    view.samples = samples;
    view.sample_rate_hz = 500;
    view.features = FeatureView{features.data(), 4, 30};
  }
};

std::shared_ptr<MonitorPlugin> Ready(const char* name, const char* json, bool in_process) {
  PluginLoader loader({PMON_ISOLATION_PLUGIN_DIR});
  monitor::IsolationOptions o = Options();
  if (in_process) o.mode = monitor::IsolationMode::kInProcess;
  auto lp = monitor::LoadPluginInstance(loader, name, o);
  if (!lp.ok() || !lp->plugin->Configure(json, Task()).ok() ||
      !lp->plugin->LoadModel("crashy-model 1 2").ok()) {
    std::fprintf(stderr, "cannot start %s: %s\n", name, lp.status().ToString().c_str());
    std::exit(1);
  }
  return lp->plugin;
}

Summary RecognizeCost(bool in_process, int calls) {
  auto plugin = Ready("steady", "{}", in_process);
  GuardedMonitor g(plugin);
  Window w(0);
  const std::vector<int> adm = {0, 1, 2};
  std::vector<double> scores(3);
  std::vector<std::int64_t> ns;
  for (int i = 0; i < calls; ++i) {
    Recognition r{scores};
    const std::int64_t t0 = SteadyNs();
    if (g.Recognize(w.view, adm, r) != RecognizeCode::kOk) std::exit(1);
    ns.push_back(SteadyNs() - t0);
  }
  return Summarise(ns);
}

// Each crash on a fresh proxy: the recovery of one crash, at the minimum back-off (a crash loop
// doubles the back-off up to its maximum; docs/isolation.md).
Summary Recovery(int crashes) {
  Window poison(5000), good(0);
  const std::vector<int> adm = {0, 1, 2};
  std::vector<double> scores(3);
  std::vector<std::int64_t> ns;
  for (int i = 0; i < crashes; ++i) {
    auto plugin = Ready("crashy", R"({"recognize_fault":"SEGV"})", false);
    Recognition r{scores};
    const std::int64_t t0 = SteadyNs();
    if (plugin->Recognize(poison.view, adm, r) != RecognizeCode::kUnavailable) std::exit(1);
    // Serving again: the first ok answer of the restarted host (model reloaded).
    while (plugin->Recognize(good.view, adm, r) != RecognizeCode::kOk) {
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
    ns.push_back(SteadyNs() - t0);
  }
  return Summarise(ns);
}

}  // namespace
}  // namespace pmon

int main(int argc, char** argv) {
  CLI::App app{"plugin_ipc_bench: the cost of a plugin out of process, and its recovery"};
  int calls = 20000, crashes = 20;
  app.add_option("--calls", calls, "Round trips per measurement");
  app.add_option("--crashes", crashes, "Segfaults for the recovery figure");
  CLI11_PARSE(app, argc, argv);
  std::printf("1. transport, one Recognize-sized round trip (%zu bytes out, %zu back), %d calls\n",
              pmon::kRequestBytes, pmon::kReplyBytes, calls);
  pmon::Row("socketpair (AF_UNIX stream)", pmon::SocketRoundTrip(calls));
  pmon::Row("shared memory + futex", pmon::ShmRoundTrip(calls));
  std::printf("2. Recognize of the steady test plugin, %d calls\n", calls);
  pmon::Row("in process (GuardedMonitor)", pmon::RecognizeCost(true, calls));
  pmon::Row("out of process (PluginProxy, socketpair)", pmon::RecognizeCost(false, calls));
  std::printf("3. recovery after a segfault in Recognize, %d crashes (each on a fresh proxy)\n",
              crashes);
  const pmon::Summary s = pmon::Recovery(crashes);
  std::printf("  fault -> serving again with its model:  p50 %.1f ms   max %.1f ms\n",
              s.p50_us * 1e-3, s.max_us * 1e-3);
  return 0;
}
