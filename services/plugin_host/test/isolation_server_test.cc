// A live pmon-monitor process with two plugins, "steady" and "crashy" (plugins/crashy_plugin.cc),
// asked over gRPC on loopback. With --plugin-isolation process a crash or hang of crashy in
// Recognize costs crashy only: the server answers the same call from steady, keeps serving, and
// crashy is back with its model within issue 17's 5 s (a generous bound here; bench/ measures).
// With --plugin-isolation in-process the same request takes the server down — the contrast.
#include <fcntl.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "crash_signals.h"
#include "pmon/framework/sensor_batch.h"
#include "pmon/v1/monitor.grpc.pb.h"

extern char** environ;

namespace pmon {
namespace {
namespace fs = std::filesystem;
namespace v1 = pmon::v1;
using namespace std::chrono_literals;

constexpr auto kBackWithin = 5s;
const std::string kModel = "crashy-model 1 2";

// pmon-monitor on a free loopback port; stdout read for its "listening on" line.
class Server {
 public:
  explicit Server(std::vector<std::string> extra) {
    std::vector<std::string> args = {PMON_MONITOR_BINARY,
                                     "--listen",
                                     "127.0.0.1:0",
                                     "--plugin-dir",
                                     PMON_ISOLATION_PLUGIN_DIR,
                                     "--task",
                                     std::string(PMON_SOURCE_DIR) + "/tasks/l_shape_planar.textproto"};
    args.insert(args.end(), extra.begin(), extra.end());
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    int out[2];
    if (pipe(out) != 0) return;
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_adddup2(&fa, out[1], 1);
    posix_spawn_file_actions_addclose(&fa, out[0]);
    if (posix_spawn(&pid_, argv[0], &fa, nullptr, argv.data(), environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&fa);
    close(out[1]);
    FILE* f = fdopen(out[0], "r");
    char line[256] = {};
    if (pid_ > 0 && fgets(line, sizeof line, f) != nullptr) {
      const std::string l(line);
      if (l.rfind("listening on ", 0) == 0) address_ = l.substr(13, l.find('\n') - 13);
    }
    fclose(f);
    if (!address_.empty()) {
      stub_ = v1::MonitorService::NewStub(
          grpc::CreateChannel(address_, grpc::InsecureChannelCredentials()));
    }
  }
  ~Server() {
    if (pid_ > 0 && !waited_) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  bool ok() const { return stub_ != nullptr; }
  v1::MonitorService::Stub& stub() { return *stub_; }
  // The wait status once the process ended within `within`, else -1.
  int WaitExit(std::chrono::milliseconds within) {
    const auto t0 = std::chrono::steady_clock::now();
    while (std::chrono::steady_clock::now() - t0 < within) {
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        waited_ = true;
        return status;
      }
      std::this_thread::sleep_for(10ms);
    }
    return -1;
  }
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  bool waited_ = false;
  std::string address_;
  std::unique_ptr<v1::MonitorService::Stub> stub_;
};

std::unique_ptr<grpc::ClientContext> Ctx(std::chrono::seconds s = 10s) {
  auto c = std::make_unique<grpc::ClientContext>();
  c->set_deadline(std::chrono::system_clock::now() + s);
  return c;
}

// A 300-sample window (the default spectral stage reads 256) at fx ≈ 2.5; fz = 5000 trips crashy.
v1::RecognizeRequest Window(double fz) {
  std::vector<Sample> s(300);
  for (int i = 0; i < 300; ++i) {
    s[i].stamp_ns = 1'000'000'000 + std::int64_t{i} * 2'000'000;
    s[i].wrench = {2.5 + 0.3 * std::sin(0.2 * i), 0.5 + 0.1 * std::cos(0.3 * i), fz, 0, 0,
                   0.1 + 0.01 * std::sin(0.1 * i)};
  }
  v1::RecognizeRequest req;
  req.set_state("g1");
  AppendSamples(s, req.mutable_window());
  return req;
}

const v1::MonitorScore* Score(const v1::Verdict& v, const std::string& plugin) {
  for (const auto& m : v.monitors()) {
    if (m.plugin() == plugin) return &m;
  }
  return nullptr;
}

void PutModels(Server& server, std::vector<std::string> names = {"steady", "crashy"}) {
  for (const std::string& name : names) {
    v1::PutModelRequest req;
    req.set_plugin(name);
    req.set_model(kModel);
    v1::PluginStatus st;
    auto ctx = Ctx();
    const grpc::Status s = server.stub().PutModel(ctx.get(), req, &st);
    ASSERT_TRUE(s.ok()) << name << ": " << s.error_message();
    EXPECT_TRUE(st.trained());
  }
}

struct Case {
  const char* fault;
  const char* code;      // crashy's code in the verdict of the poisoned window
  const char* in_fault;  // in crashy's last_fault afterwards
};

class IsolatedServerTest : public ::testing::TestWithParam<Case> {};

TEST_P(IsolatedServerTest, TheServerStaysUpTheGoodPluginAnswersTheCrashedOneComesBack) {
  Server server({"--plugin-isolation", "process", "--plugin-deadline-ms", "300", "--plugin",
                 "steady", "--plugin", "crashy", "--plugin-config", "{}", "--plugin-config",
                 std::string(R"({"recognize_fault":")") + GetParam().fault + "\"}"});
  ASSERT_TRUE(server.ok());
  PutModels(server);

  v1::Verdict before;
  {
    auto ctx = Ctx();
    const grpc::Status s = server.stub().Recognize(ctx.get(), Window(0), &before);
    ASSERT_TRUE(s.ok()) << s.error_message();
  }
  ASSERT_NE(Score(before, "crashy"), nullptr);
  ASSERT_EQ(Score(before, "crashy")->code(), "ok");
  ASSERT_EQ(Score(before, "steady")->code(), "ok");

  // The poisoned window: crashy faults, the verdict comes from steady alone.
  v1::Verdict hit;
  {
    auto ctx = Ctx();
    const grpc::Status s = server.stub().Recognize(ctx.get(), Window(5000), &hit);
    ASSERT_TRUE(s.ok()) << s.error_message();
  }
  const auto t_fault = std::chrono::steady_clock::now();
  EXPECT_EQ(Score(hit, "crashy")->code(), GetParam().code);
  EXPECT_EQ(Score(hit, "steady")->code(), "ok");
  EXPECT_EQ(hit.event(), Score(hit, "steady")->best_event());
  EXPECT_EQ(hit.fused().monitors_used(), 1);
  {
    v1::Stats stats;
    auto ctx = Ctx();
    EXPECT_TRUE(server.stub().GetStats(ctx.get(), {}, &stats).ok());
  }

  // Back within the target, with its model (an "ok" answer, not "not_trained").
  std::string last;
  for (;;) {
    v1::Verdict v;
    auto ctx = Ctx();
    ASSERT_TRUE(server.stub().Recognize(ctx.get(), Window(0), &v).ok());
    EXPECT_EQ(Score(v, "steady")->code(), "ok");
    last = Score(v, "crashy")->code();
    if (last == "ok" || std::chrono::steady_clock::now() - t_fault > 3 * kBackWithin) {
      EXPECT_EQ(v.event(), before.event());
      EXPECT_EQ(v.confidence(), before.confidence());
      break;
    }
    EXPECT_EQ(last, "unavailable");
    std::this_thread::sleep_for(5ms);
  }
  EXPECT_EQ(last, "ok");
  const auto back = std::chrono::steady_clock::now() - t_fault;
  EXPECT_LT(back, kBackWithin);
  RecordProperty("back_after_ms",
                 static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(back).count()));

  v1::ListPluginsResponse list;
  {
    auto ctx = Ctx();
    ASSERT_TRUE(server.stub().ListPlugins(ctx.get(), {}, &list).ok());
  }
  ASSERT_EQ(list.loaded_size(), 2);
  for (const auto& p : list.loaded()) {
    // Both out of process: the host's state as fields.
    ASSERT_TRUE(p.has_isolation()) << p.name();
    EXPECT_TRUE(p.isolation().up()) << p.name();
    EXPECT_GT(p.isolation().pid(), 0) << p.name();
    EXPECT_GT(p.isolation().round_trips(), 0u) << p.name();
    // The host's namespaces, or why it has none (a container may forbid them).
    EXPECT_TRUE(p.isolation().namespaces() == "user, net, ipc" ||
                p.isolation().namespaces().rfind("none: unshare: ", 0) == 0)
        << p.isolation().namespaces();
    if (p.name() != "crashy") {
      EXPECT_EQ(p.isolation().restarts(), 0u);
      EXPECT_EQ(p.isolation().last_fault(), "");
      continue;
    }
    RecordProperty("crashy_last_fault", p.last_fault());
    EXPECT_NE(p.last_fault().find(GetParam().in_fault), std::string::npos) << p.last_fault();
    EXPECT_NE(p.last_fault().find("restarts 1"), std::string::npos) << p.last_fault();
    EXPECT_GE(p.faults(), 1u);
    EXPECT_EQ(p.isolation().restarts(), 1u);
    EXPECT_NE(p.isolation().last_fault().find(GetParam().in_fault), std::string::npos)
        << p.isolation().last_fault();
    EXPECT_GT(p.isolation().last_recovery_ms(), 0.0);
  }
  EXPECT_EQ(server.WaitExit(0ms), -1);  // still running
}

INSTANTIATE_TEST_SUITE_P(
    Faults, IsolatedServerTest,
    ::testing::Values(Case{"SEGV", "unavailable", "signal 11 (Segmentation fault)"},
                      Case{"ABORT", "unavailable", "signal 6 (Aborted)"},
                      Case{"HANG", "deadline_exceeded", "exceeded its deadline of 300 ms"}),
    [](const auto& info) { return std::string(info.param.fault); });

// crashy alone: steady and crashy register the same options message with protobuf, so in one
// process the second library's load would abort (out of process each has its own).
TEST(InProcessServerTest, TheSameSegfaultTakesTheWholeServerDown) {
  Server server({"--plugin-isolation", "in-process", "--plugin", "crashy", "--plugin-config",
                 R"({"recognize_fault":"SEGV"})"});
  ASSERT_TRUE(server.ok());
  PutModels(server, {"crashy"});
  v1::Verdict v;
  auto ctx = Ctx();
  const grpc::Status s = server.stub().Recognize(ctx.get(), Window(5000), &v);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAVAILABLE) << s.error_message();
  const int status = server.WaitExit(10'000ms);
  ASSERT_NE(status, -1);
  EXPECT_TRUE(WIFSIGNALED(status)) << "wait status " << status;
  EXPECT_EQ(WTERMSIG(status), SIGSEGV);
}

TEST(LoadPluginProcessTest, AConstructorAbortFailsTheLoadAndTheServerServesOn) {
  Server server({"--plugin-isolation", "process", "--plugin", "steady"});
  ASSERT_TRUE(server.ok());
  v1::LoadPluginRequest req;
  req.set_name("ctor_abort");
  v1::PluginStatus st;
  auto ctx = Ctx();
  const grpc::Status s = server.stub().LoadPlugin(ctx.get(), req, &st);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAVAILABLE) << s.error_message();
  EXPECT_NE(s.error_message().find("signal 6 (Aborted) while loading"), std::string::npos)
      << s.error_message();
  v1::ListPluginsResponse list;
  auto ctx2 = Ctx();
  ASSERT_TRUE(server.stub().ListPlugins(ctx2.get(), {}, &list).ok());
  ASSERT_EQ(list.loaded_size(), 1);
  EXPECT_EQ(list.loaded(0).name(), "steady");
  EXPECT_TRUE(list.loaded(0).has_isolation());
}

}  // namespace
}  // namespace pmon
