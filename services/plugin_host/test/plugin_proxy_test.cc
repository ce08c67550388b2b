// PluginProxy (services/monitor/src/plugin_proxy.h) against real pmon-plugin-host processes and
// the test plugins of this folder: answers identical to in process, every fault of issue 17's
// table contained (segfault, abort, bus error, hang, throw, constructor abort, truncated file),
// restarts with the model reloaded. Time bounds are generous (a loaded CI machine); the measured
// figures are bench/plugin_ipc_bench's.
#include "plugin_proxy.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <thread>

#include "crash_signals.h"
#include "pmon/framework/guarded_monitor.h"
#include "pmon/monitor/plugin_isolation.h"
#include "pmon/plugin_host/address_space.h"

namespace pmon::monitor {
namespace {
namespace fs = std::filesystem;
using namespace std::chrono_literals;

const fs::path kDir = PMON_ISOLATION_PLUGIN_DIR;
constexpr auto kBackWithin = 5s;  // issue 17's target, as a generous bound

const TaskModel& Task() {
  static const TaskModel* t = [] {
    auto m = TaskModel::FromTextFile(fs::path(PMON_SOURCE_DIR) / "tasks/l_shape_planar.textproto");
    EXPECT_TRUE(m.ok()) << m.status();
    return new TaskModel(*m);
  }();
  return *t;
}

IsolationOptions Options() {
  IsolationOptions o;
  o.mode = IsolationMode::kProcess;
  o.host_binary = PMON_PLUGIN_HOST_BINARY;
  o.recognize_deadline_ms = 300;
  return o;
}

// A window of `n` samples with fx = `fx`; `fz` on every sample (above 1000 trips the fault).
struct Window {
  std::vector<Sample> samples;
  EventWindow view;
  Window(double fx, double fz, int n = 64) : samples(n) {
    for (int i = 0; i < n; ++i) {
      samples[i].stamp_ns = i * 2'000'000;
      samples[i].wrench = {fx + 0.01 * i, 0.5, fz, 0, 0, 0.1};
    }
    view.samples = samples;
    view.sample_rate_hz = 500;
  }
};

struct Answer {
  RecognizeCode code;
  std::vector<double> scores;
  int best;
  double confidence;
};
// `M`: a plugin or a GuardedMonitor.
template <typename M>
Answer Ask(const M& m, const Window& w) {
  const std::vector<int> adm = {0, 1, 2};
  Answer a{RecognizeCode::kInternal, std::vector<double>(3, 0.0), -1, 0};
  Recognition r{a.scores};
  a.code = m.Recognize(w.view, adm, r);
  a.best = r.best;
  a.confidence = r.confidence;
  return a;
}

std::shared_ptr<PluginProxy> StartProxy(const std::string& name, IsolationOptions o = Options()) {
  PluginLoader loader({kDir});
  auto lp = LoadPluginInstance(loader, name, o);
  EXPECT_TRUE(lp.ok()) << lp.status();
  if (!lp.ok()) return nullptr;
  return std::dynamic_pointer_cast<PluginProxy>(lp->plugin);
}

// Trains on windows of fx 1 and 3: mean 2.
absl::Status TrainIt(MonitorPlugin& m) {
  Window a(1, 0), b(3, 0);
  std::vector<LabelledWindow> ex = {{a.view, 0}, {b.view, 1}};
  return m.Train(TrainingSet{ex}).status();
}

// Waits until the proxy serves again after `restarts_before` restarts; the time it took.
std::chrono::steady_clock::duration WaitBack(const PluginProxy& p, std::uint64_t restarts_before) {
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t0 < 3 * kBackWithin) {
    const IsolationReport r = p.Report();
    if (r.up && r.restarts > restarts_before) break;
    std::this_thread::sleep_for(5ms);
  }
  return std::chrono::steady_clock::now() - t0;
}

TEST(PluginProxyTest, AnswersBitForBitAsInProcessAndKeepsTheLifecycle) {
  PluginLoader loader({kDir});
  auto local = loader.LoadByName("steady");
  ASSERT_TRUE(local.ok()) << local.status();
  auto proxy = StartProxy("steady");
  ASSERT_TRUE(proxy);
  EXPECT_EQ(proxy->Info().name, "steady");
  EXPECT_EQ(proxy->Info().description, local->info.description);
  EXPECT_FALSE(proxy->trained());

  // The host's lifecycle guard still applies around the proxy.
  GuardedMonitor g(proxy);
  Window w(2.7, 0);
  std::vector<double> s(3);
  Recognition r{s};
  EXPECT_EQ(g.Recognize(w.view, std::vector<int>{0, 1, 2}, r), RecognizeCode::kNotTrained);
  EXPECT_EQ(g.Train({}).status().code(), absl::StatusCode::kFailedPrecondition);

  // A bad option is the plugin's own error, field named, across the process boundary.
  const absl::Status bad = proxy->Configure(R"({"trigger_fz":"high"})", Task());
  EXPECT_EQ(bad.code(), absl::StatusCode::kInvalidArgument) << bad;
  EXPECT_NE(bad.message().find("trigger_fz"), std::string::npos) << bad;

  ASSERT_TRUE(local->plugin->Configure("{}", Task()).ok());
  ASSERT_TRUE(proxy->Configure("{}", Task()).ok());
  ASSERT_TRUE(TrainIt(*local->plugin).ok());
  ASSERT_TRUE(TrainIt(*proxy).ok());
  EXPECT_TRUE(proxy->trained());
  for (double fx : {-4.0, 0.0, 2.7, 1e6}) {
    const Answer a = Ask(*local->plugin, Window(fx, 0)), b = Ask(*proxy, Window(fx, 0));
    EXPECT_EQ(a.code, RecognizeCode::kOk);
    EXPECT_EQ(b.code, a.code);
    EXPECT_EQ(b.scores, a.scores);  // doubles cross as raw bytes: exactly equal
    EXPECT_EQ(b.best, a.best);
    EXPECT_EQ(b.confidence, a.confidence);
  }
  auto blob = proxy->SaveModel();
  ASSERT_TRUE(blob.ok()) << blob.status();
  EXPECT_EQ(*blob, *local->plugin->SaveModel());
  EXPECT_EQ(proxy->LoadModel("garbage").code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(proxy->LoadModel(*blob).ok());
}

TEST(PluginProxyTest, APrefetchScoresSeveralSetsInOneTripAndAnswersAsOneAtATime) {
  // "steady" in process beside its proxy, both trained alike.
  auto local = PluginLoader({kDir}).LoadByName("steady");
  ASSERT_TRUE(local.ok()) << local.status();
  auto proxy = StartProxy("steady");
  ASSERT_TRUE(proxy);
  for (MonitorPlugin* m : {local->plugin.get(), static_cast<MonitorPlugin*>(proxy.get())}) {
    ASSERT_TRUE(m->Configure("{}", Task()).ok());
    ASSERT_TRUE(TrainIt(*m).ok());
  }
  const std::vector<std::vector<int>> sets = {{0, 1, 2}, {1}, {2, 0}, {0, 1, 2}};
  const std::vector<std::span<const int>> views(sets.begin(), sets.end());
  auto ask = [](const MonitorPlugin& m, const Window& w, const std::vector<int>& set) {
    Answer a{RecognizeCode::kInternal, std::vector<double>(set.size(), 0.0), -1, 0};
    Recognition r{a.scores};
    a.code = m.Recognize(w.view, set, r);
    a.best = r.best;
    a.confidence = r.confidence;
    return a;
  };
  Window w(2.7, 0);
  const std::uint64_t before = proxy->Report().round_trips;
  proxy->Prefetch(w.view, views);
  for (const auto& set : sets) {
    const Answer a = ask(*local->plugin, w, set), b = ask(*proxy, w, set);
    EXPECT_EQ(b.code, RecognizeCode::kOk);
    EXPECT_EQ(b.scores, a.scores);
    EXPECT_EQ(b.best, a.best);
    EXPECT_EQ(b.confidence, a.confidence);
  }
  EXPECT_EQ(proxy->Report().round_trips - before, 1u) << "one kRecognizeMany for four sets";
  // Each answer is given once: the same set again is a round trip of its own.
  ask(*proxy, w, sets[1]);
  EXPECT_EQ(proxy->Report().round_trips - before, 2u);
  // Another window (same buffer, other stamps) is never answered from the prefetch.
  proxy->Prefetch(w.view, views);
  Window v(-4.0, 0);
  std::copy(v.samples.begin(), v.samples.end(), w.samples.begin());
  for (Sample& s : w.samples) s.stamp_ns += 1'000'000'000;
  const Answer fresh = ask(*proxy, w, sets[0]);
  EXPECT_EQ(fresh.scores, ask(*local->plugin, w, sets[0]).scores);
  EXPECT_EQ(proxy->Report().round_trips - before, 4u);
  // Dropped answers are gone.
  proxy->Prefetch(w.view, views);
  proxy->DropPrefetch();
  ask(*proxy, w, sets[0]);
  EXPECT_EQ(proxy->Report().round_trips - before, 6u);
}

TEST(PluginProxyTest, APrefetchThatMeetsACrashKeepsNothingAndTheCallsFailAsUsual) {
  auto proxy = StartProxy("crashy");
  ASSERT_TRUE(proxy);
  ASSERT_TRUE(proxy->Configure(R"({"recognize_fault":"SEGV"})", Task()).ok());
  ASSERT_TRUE(TrainIt(*proxy).ok());
  const std::vector<int> set = {0, 1, 2};
  const std::vector<std::span<const int>> views = {set, set};
  Window poisoned(2.5, 5000);
  proxy->Prefetch(poisoned.view, views);  // the host dies in it
  EXPECT_EQ(Ask(*proxy, poisoned).code, RecognizeCode::kUnavailable);
  EXPECT_LT(WaitBack(*proxy, 0), kBackWithin);
  EXPECT_EQ(Ask(*proxy, Window(2.5, 0)).code, RecognizeCode::kOk);
}

TEST(PluginProxyTest, ConcurrentRecognizeOverSeveralChannels) {
  IsolationOptions o = Options();
  o.channels = 3;
  auto proxy = StartProxy("steady", o);
  ASSERT_TRUE(proxy);
  ASSERT_TRUE(proxy->Configure("{}", Task()).ok());
  ASSERT_TRUE(TrainIt(*proxy).ok());
  const Answer want = Ask(*proxy, Window(5, 0));
  std::atomic<int> same{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 6; ++t) {
    threads.emplace_back([&] {
      for (int i = 0; i < 200; ++i) {
        const Answer a = Ask(*proxy, Window(5, 0));
        if (a.code == RecognizeCode::kOk && a.scores == want.scores) ++same;
      }
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(same.load(), 6 * 200);
  EXPECT_EQ(proxy->Report().restarts, 0u);
}

struct CrashCase {
  const char* fault;
  const char* signal;  // in the fault description
};

class CrashTest : public ::testing::TestWithParam<CrashCase> {};

TEST_P(CrashTest, CrashInRecognizeCostsThatCallThenThePluginIsBackWithItsModel) {
  auto proxy = StartProxy("crashy");
  ASSERT_TRUE(proxy);
  ASSERT_TRUE(
      proxy->Configure(std::string(R"({"recognize_fault":")") + GetParam().fault + "\"}", Task()).ok());
  ASSERT_TRUE(TrainIt(*proxy).ok());
  const Answer good = Ask(*proxy, Window(2.5, 0));
  ASSERT_EQ(good.code, RecognizeCode::kOk);
  const int pid = proxy->Report().pid;

  EXPECT_EQ(Ask(*proxy, Window(2.5, 5000)).code, RecognizeCode::kUnavailable);
  // While it is down, calls fail at once (no deadline to wait out).
  const auto t0 = std::chrono::steady_clock::now();
  const Answer during = Ask(*proxy, Window(2.5, 0));
  if (during.code != RecognizeCode::kOk) {
    EXPECT_EQ(during.code, RecognizeCode::kUnavailable);
    EXPECT_LT(std::chrono::steady_clock::now() - t0, 100ms);
  }
  EXPECT_LT(WaitBack(*proxy, 0), kBackWithin);
  const IsolationReport rep = proxy->Report();
  EXPECT_TRUE(rep.up);
  EXPECT_EQ(rep.restarts, 1u);
  EXPECT_NE(rep.pid, pid);
  EXPECT_NE(rep.last_fault.find(GetParam().signal), std::string::npos) << rep.last_fault;
  EXPECT_NE(rep.last_fault.find("Recognize"), std::string::npos) << rep.last_fault;
  EXPECT_GT(rep.last_recovery_ms, 0.0);
  // The model was reloaded: the same answer as before the crash, not kNotTrained.
  const Answer after = Ask(*proxy, Window(2.5, 0));
  EXPECT_EQ(after.code, RecognizeCode::kOk);
  EXPECT_EQ(after.scores, good.scores);
  EXPECT_TRUE(proxy->trained());
}

INSTANTIATE_TEST_SUITE_P(Faults, CrashTest,
                         ::testing::Values(CrashCase{"SEGV", "signal 11 (Segmentation fault)"},
                                           CrashCase{"ABORT", "signal 6 (Aborted)"},
                                           CrashCase{"BUS", "signal 7 (Bus error)"}),
                         [](const auto& info) { return std::string(info.param.fault); });

TEST(PluginProxyTest, HangInRecognizeMeetsTheDeadlineAndTheHostIsReplaced) {
  auto proxy = StartProxy("crashy");
  ASSERT_TRUE(proxy);
  ASSERT_TRUE(proxy->Configure(R"({"recognize_fault":"HANG"})", Task()).ok());
  ASSERT_TRUE(TrainIt(*proxy).ok());
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(Ask(*proxy, Window(2.5, 5000)).code, RecognizeCode::kDeadlineExceeded);
  const auto waited = std::chrono::steady_clock::now() - t0;
  EXPECT_GE(waited, 300ms);  // the deadline
  EXPECT_LT(waited, 3s);
  EXPECT_LT(WaitBack(*proxy, 0), kBackWithin);
  EXPECT_NE(proxy->Report().last_fault.find("exceeded its deadline of 300 ms"), std::string::npos)
      << proxy->Report().last_fault;
  EXPECT_NE(proxy->Report().last_fault.find("signal 9 (Killed)"), std::string::npos)
      << proxy->Report().last_fault;
  EXPECT_EQ(Ask(*proxy, Window(2.5, 0)).code, RecognizeCode::kOk);
}

TEST(PluginProxyTest, HangInTrainIsDeadlineExceededAndAThrowIsInternal) {
  IsolationOptions o = Options();
  o.train_deadline_ms = 400;
  auto proxy = StartProxy("crashy", o);
  ASSERT_TRUE(proxy);
  ASSERT_TRUE(proxy->Configure(R"({"train_fault":"HANG"})", Task()).ok());
  const absl::Status s = TrainIt(*proxy);
  EXPECT_EQ(s.code(), absl::StatusCode::kDeadlineExceeded) << s;
  EXPECT_NE(s.message().find("Train did not finish within 400 ms"), std::string::npos) << s;
  EXPECT_FALSE(proxy->trained());
  EXPECT_LT(WaitBack(*proxy, 0), kBackWithin);
  // Configured again on restart (the last Configure is replayed, so Train hangs again), untrained
  // as before.
  EXPECT_FALSE(proxy->trained());
  EXPECT_EQ(TrainIt(*proxy).code(), absl::StatusCode::kDeadlineExceeded);
  EXPECT_LT(WaitBack(*proxy, 1), kBackWithin);

  ASSERT_TRUE(proxy->Configure(R"({"recognize_fault":"THROW"})", Task()).ok());
  ASSERT_TRUE(TrainIt(*proxy).ok());
  // A throw is caught in the host and thrown again by the proxy: the server's guard marks the
  // plugin faulted with the plugin's own message, as in process, and the process lives on.
  GuardedMonitor g(proxy);
  EXPECT_EQ(Ask(g, Window(2.5, 5000)).code, RecognizeCode::kInternal);
  EXPECT_TRUE(g.faulted());
  EXPECT_EQ(g.fault(), "Recognize threw: crashy was told to throw");
  EXPECT_EQ(proxy->Report().restarts, 2u);
  EXPECT_TRUE(proxy->Report().up);
}

// A sanitizer build maps terabytes of shadow memory at start, so no address-space limit can
// apply (the host says so and leaves it off); the test process is built with the same flags.
bool SanitizerShadowMapped() { return plugin_host::MappedBytes() > (std::uint64_t{1} << 40); }

TEST(PluginProxyTest, AnAllocationPastTheMemoryLimitFailsThatCallNotTheHost) {
  if (SanitizerShadowMapped()) GTEST_SKIP() << "sanitizer build: no address-space limit applies";
  IsolationOptions o = Options();
  o.memory_limit_mb = 384;          // crashy's ALLOC asks for up to 4 GiB
  o.recognize_deadline_ms = 20'000;  // touching the memory takes time on a loaded machine
  auto proxy = StartProxy("crashy", o);
  ASSERT_TRUE(proxy);
  ASSERT_TRUE(proxy->Configure(R"({"recognize_fault":"ALLOC"})", Task()).ok());
  ASSERT_TRUE(TrainIt(*proxy).ok());
  const int pid = proxy->Report().pid;
  GuardedMonitor g(proxy);
  EXPECT_EQ(Ask(g, Window(2.5, 5000)).code, RecognizeCode::kInternal);
  EXPECT_TRUE(g.faulted());
  EXPECT_EQ(g.fault(), "Recognize threw: std::bad_alloc");
  // The same host, which freed what the plugin held as the call unwound, answers the next window.
  EXPECT_TRUE(proxy->Report().up) << proxy->Report().last_fault;
  EXPECT_EQ(proxy->Report().pid, pid);
  EXPECT_EQ(proxy->Report().restarts, 0u);
  EXPECT_EQ(Ask(*proxy, Window(2.5, 0)).code, RecognizeCode::kOk);
}

TEST(PluginProxyTest, TheSyscallFilterRefusesFilesAndProcessesAndTheHostServesOn) {
  // crashy tries, in Recognize, to open a file by name or to start a process, and throws what
  // happened. With the filter (the default) both are EPERM; without it both work.
  struct Case {
    const char* fault;
    const char* refused;
    const char* allowed;
  };
  for (const Case& c : {Case{"OPEN", "open /proc/self/status: Operation not permitted",
                             "open /proc/self/status: opened"},
                        Case{"SPAWN", "fork: Operation not permitted", "fork: started"}}) {
    for (bool filter : {true, false}) {
      IsolationOptions o = Options();
      o.syscall_filter = filter;
      EXPECT_TRUE(Options().syscall_filter);
      auto proxy = StartProxy("crashy", o);
      ASSERT_TRUE(proxy);
      ASSERT_TRUE(
          proxy->Configure(std::string(R"({"recognize_fault":")") + c.fault + "\"}", Task()).ok());
      ASSERT_TRUE(TrainIt(*proxy).ok());
      const int pid = proxy->Report().pid;
      GuardedMonitor g(proxy);
      EXPECT_EQ(Ask(g, Window(2.5, 5000)).code, RecognizeCode::kInternal);
      EXPECT_EQ(g.fault(), std::string("Recognize threw: ") + (filter ? c.refused : c.allowed))
          << c.fault << " filter " << filter;
      // The plugin saw an error; its process is the same and answers the next window.
      EXPECT_EQ(Ask(*proxy, Window(2.5, 0)).code, RecognizeCode::kOk);
      EXPECT_EQ(proxy->Report().pid, pid);
      EXPECT_EQ(proxy->Report().restarts, 0u);
    }
  }
}

TEST(PluginProxyTest, AHostInItsOwnNetworkNamespaceReachesNoListener) {
  // A listener of this process on 127.0.0.1. crashy, with the syscall filter off so that its
  // socket opens, connects to it in Recognize: from the host's own network namespace (the
  // default) the loopback is down; with namespaces off it connects. Where the kernel or a
  // container forbids the namespaces, the report says so and the host connects like without.
  const int l = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  ASSERT_GE(l, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(l, reinterpret_cast<const sockaddr*>(&a), sizeof a), 0);
  ASSERT_EQ(::listen(l, 8), 0);
  socklen_t len = sizeof a;
  ASSERT_EQ(::getsockname(l, reinterpret_cast<sockaddr*>(&a), &len), 0);
  const int port = ntohs(a.sin_port);
  const std::string where = "connect 127.0.0.1:" + std::to_string(port) + ": ";
  EXPECT_TRUE(Options().namespaces);
  for (bool namespaces : {true, false}) {
    IsolationOptions o = Options();
    o.syscall_filter = false;
    o.namespaces = namespaces;
    auto proxy = StartProxy("crashy", o);
    ASSERT_TRUE(proxy);
    const std::string ns = proxy->Report().namespaces;
    ASSERT_TRUE(proxy
                    ->Configure(R"({"recognize_fault":"CONNECT","connect_port":)" +
                                    std::to_string(port) + "}",
                                Task())
                    .ok());
    ASSERT_TRUE(TrainIt(*proxy).ok());
    GuardedMonitor g(proxy);
    EXPECT_EQ(Ask(g, Window(2.5, 5000)).code, RecognizeCode::kInternal);
    if (!namespaces) {
      EXPECT_EQ(ns, "off");
      EXPECT_EQ(g.fault(), "Recognize threw: " + where + "connected");
    } else if (ns == "user, net, ipc") {
      EXPECT_EQ(g.fault(), "Recognize threw: " + where + "Network is unreachable");
    } else {
      EXPECT_EQ(ns.rfind("none: unshare: ", 0), 0u) << ns;
      EXPECT_EQ(g.fault(), "Recognize threw: " + where + "connected");
      std::cerr << "namespaces not available here: " << ns << "\n";
    }
    EXPECT_EQ(Ask(*proxy, Window(2.5, 0)).code, RecognizeCode::kOk);  // and it serves on
  }
  ::close(l);
}

TEST(PluginProxyTest, AConstructorThatAbortsFailsTheLoadNotTheServer) {
  PluginLoader loader({kDir});
  const auto t0 = std::chrono::steady_clock::now();
  auto lp = LoadPluginInstance(loader, "ctor_abort", Options());
  ASSERT_FALSE(lp.ok());
  EXPECT_EQ(lp.status().code(), absl::StatusCode::kUnavailable) << lp.status();
  EXPECT_NE(lp.status().message().find("signal 6 (Aborted) while loading"), std::string::npos)
      << lp.status();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 10s);
}

TEST(PluginProxyTest, ATruncatedLibraryIsRefusedInTheServerBeforeAnyProcessStarts) {
  const fs::path scratch = fs::temp_directory_path() / ("pmon_proxy_trunc_" + std::to_string(::getpid()));
  fs::create_directories(scratch);
  std::ifstream in(kDir / "libpmon_steady.so", std::ios::binary);
  const std::string bytes(std::istreambuf_iterator<char>(in), {});
  std::ofstream(scratch / "libpmon_cut.so", std::ios::binary) << bytes.substr(0, bytes.size() / 3);
  PluginLoader loader({scratch});
  IsolationOptions o = Options();
  o.host_binary = scratch / "no-such-host";  // would be FAILED_PRECONDITION if it got that far
  auto lp = LoadPluginInstance(loader, "cut", o);
  EXPECT_EQ(lp.status().code(), absl::StatusCode::kDataLoss) << lp.status();
  EXPECT_NE(lp.status().message().find("is truncated"), std::string::npos) << lp.status();
  o.mode = IsolationMode::kInProcess;
  EXPECT_EQ(LoadPluginInstance(loader, "cut", o).status().code(), absl::StatusCode::kDataLoss);
  fs::remove_all(scratch);
}

TEST(PluginProxyTest, AMissingHostBinaryIsAClearError) {
  IsolationOptions o = Options();
  o.host_binary = "/nonexistent/pmon-plugin-host";
  PluginLoader loader({kDir});
  auto lp = LoadPluginInstance(loader, "steady", o);
  EXPECT_EQ(lp.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(lp.status().message().find("--plugin-isolation in-process"), std::string::npos);
}

}  // namespace
}  // namespace pmon::monitor
