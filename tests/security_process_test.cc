// The servers as processes on 127.0.0.1 with a throwaway CA's certificate and token file
// (docs/security.md): pmon-monitor over TLS + tokens (no token → UNAUTHENTICATED, an observe
// token on Train → PERMISSION_DENIED, an operate token trains; a client trusting another CA or
// speaking plaintext gets nowhere; the files Train may name), pmon-scorbot over mutual TLS (the
// arm moves only for operate), and the listen rule (a non-loopback --listen without TLS and
// tokens is refused, and served with --insecure, which the log says).
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>

#include "pmon/demo/supervisor.h"
#include "pmon/framework/dataset.h"
#include "pmon/service/throwaway_ca.h"
#include "pmon/v1/monitor.grpc.pb.h"
#include "pmon/v1/scorbot.grpc.pb.h"
#include "uci_lp1.h"

namespace pmon {
namespace {

namespace fs = std::filesystem;
namespace v1 = pmon::v1;
using service::ClientSecurity;
using service::Role;

constexpr double kStartS = 30;

std::chrono::system_clock::time_point Deadline(int s = 20) {
  return std::chrono::system_clock::now() + std::chrono::seconds(s);
}

std::string Exact(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  return s.str();
}

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

class SecurityProcessTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("pmon_security_proc_" + std::to_string(getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_ / "data");
    auto s = service::WriteThrowawaySecurity(dir_ / "tls");
    ASSERT_TRUE(s.ok()) << s.status();
    sec_ = *s;
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::vector<std::string> Tls(bool mutual = false) const {
    std::vector<std::string> a = {"--tls-cert", sec_.cert.string(), "--tls-key", sec_.key.string(),
                                  "--auth-tokens", sec_.tokens.string()};
    if (mutual) a.insert(a.end(), {"--tls-client-ca", sec_.ca.string()});
    return a;
  }

  // Starts pmon-monitor with the lp1 task and the hmm plugin, datasets in dir_/data.
  void StartMonitor(demo::ChildProcess& child) {
    std::ofstream(dir_ / "task.textproto") << monitor::testing::UciTaskText(PMON_SOURCE_DIR);
    ASSERT_TRUE(WriteDataset(dir_ / "data" / "lp1.pmds", monitor::testing::ReadUciLp1(PMON_SOURCE_DIR)).ok());
    std::vector<std::string> argv = {PMON_MONITOR_BINARY,
                                     "--listen",
                                     "127.0.0.1:0",
                                     "--plugin-dir",
                                     PMON_PLUGIN_OUTPUT_DIR,
                                     "--task",
                                     (dir_ / "task.textproto").string(),
                                     "--features",
                                     R"({"type":"raw","mode":"samples","frames":15})",
                                     "--detector",
                                     R"({"holdoff_samples": 30})",
                                     "--sample-rate",
                                     Exact(monitor::testing::kUciRateHz),
                                     "--plugin",
                                     "hmm",
                                     "--data-dir",
                                     (dir_ / "data").string()};
    for (const auto& a : Tls()) argv.push_back(a);
    ASSERT_TRUE(child.Start(argv, dir_ / "monitor.log", kStartS).ok()) << ReadAll(dir_ / "monitor.log");
  }

  // One Train call on a dataset file the server opens; its final status.
  static grpc::Status Train(const ClientSecurity& c, const std::string& address,
                            const std::string& dataset_path) {
    auto stub = v1::MonitorService::NewStub(c.Channel(address));
    grpc::ClientContext ctx;
    ctx.set_deadline(Deadline(60));
    auto t = stub->Train(&ctx);
    v1::TrainRequest req;
    req.mutable_start()->set_plugin("hmm");
    req.mutable_start()->set_dataset_path(dataset_path);
    t->Write(req);
    t->WritesDone();
    v1::TrainProgress p;
    while (t->Read(&p)) {
    }
    return t->Finish();
  }
  static grpc::Status GetStats(const ClientSecurity& c, const std::string& address) {
    auto stub = v1::MonitorService::NewStub(c.Channel(address));
    grpc::ClientContext ctx;
    ctx.set_deadline(Deadline(10));
    v1::Stats out;
    return stub->GetStats(&ctx, {}, &out);
  }

  fs::path dir_;
  service::ThrowawaySecurity sec_;
};

TEST_F(SecurityProcessTest, MonitorOverTlsWithTokens) {
  demo::ChildProcess monitor;
  StartMonitor(monitor);
  const std::string& a = monitor.address();
  const ClientSecurity no_token = ClientSecurity::FromPem(sec_.ca_pem, "");
  const ClientSecurity observe = sec_.Client(Role::kObserve), operate = sec_.Client(Role::kOperate);

  EXPECT_EQ(GetStats(no_token, a).error_code(), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(GetStats(ClientSecurity::FromPem(sec_.ca_pem, "0123"), a).error_code(),
            grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_TRUE(GetStats(observe, a).ok());
  const grpc::Status denied = Train(observe, a, "lp1.pmds");
  EXPECT_EQ(denied.error_code(), grpc::StatusCode::PERMISSION_DENIED) << denied.error_message();
  EXPECT_NE(denied.error_message().find("/pmon.v1.MonitorService/Train needs the operate role"),
            std::string::npos)
      << denied.error_message();
  EXPECT_EQ(Train(no_token, a, "lp1.pmds").error_code(), grpc::StatusCode::UNAUTHENTICATED);
  const grpc::Status trained = Train(operate, a, "lp1.pmds");
  EXPECT_TRUE(trained.ok()) << trained.error_message();
  EXPECT_TRUE(Train(operate, a, (dir_ / "data" / "lp1.pmds").string()).ok());

  // Files outside --data-dir, escapes, links and FIFOs: one answer, the same as a missing file.
  fs::create_symlink("/etc/passwd", dir_ / "data" / "passwd");
  ASSERT_EQ(mkfifo((dir_ / "data" / "fifo.pmds").c_str(), 0600), 0);
  for (const std::string name : {"/etc/shadow", "../../../etc/passwd", "../../..", "passwd",
                                 "fifo.pmds", "no_such.pmds"}) {
    const grpc::Status s = Train(operate, a, name);
    EXPECT_EQ(s.error_code(), grpc::StatusCode::NOT_FOUND) << name;
    EXPECT_EQ(s.error_message(), "TrainStart.dataset_path = '" + name +
                                     "': no regular file of that name in the data directories "
                                     "(--data-dir)");
  }

  // TLS that trusts another CA, and plaintext, never reach a handler.
  auto other = service::ThrowawayCa::Create("another CA");
  ASSERT_TRUE(other.ok());
  EXPECT_EQ(GetStats(ClientSecurity::FromPem(other->cert_pem(), sec_.operate_token), a).error_code(),
            grpc::StatusCode::UNAVAILABLE);
  EXPECT_EQ(GetStats(ClientSecurity::Insecure(), a).error_code(), grpc::StatusCode::UNAVAILABLE);
  EXPECT_TRUE(monitor.CheckAlive().ok());
  monitor.Stop();
  EXPECT_NE(ReadAll(dir_ / "monitor.log")
                .find("TLS, 2 tokens (1 observe, 1 operate)"),
            std::string::npos)
      << ReadAll(dir_ / "monitor.log");
}

TEST_F(SecurityProcessTest, ScorbotOverMutualTlsMovesOnlyForOperate) {
  demo::ChildProcess scorbot;
  std::vector<std::string> argv = {PMON_SCORBOT_BINARY, "--listen", "127.0.0.1:0", "--backend",
                                   "sim", "--clock", "on-demand"};
  for (const auto& a : Tls(/*mutual=*/true)) argv.push_back(a);
  ASSERT_TRUE(scorbot.Start(argv, dir_ / "scorbot.log", kStartS).ok()) << ReadAll(dir_ / "scorbot.log");
  auto call = [&](const ClientSecurity& c, bool servo) {
    auto stub = v1::ScorbotService::NewStub(c.Channel(scorbot.address()));
    grpc::ClientContext ctx;
    ctx.set_deadline(Deadline(10));
    v1::RobotState st;
    return servo ? stub->ServoOn(&ctx, {}, &st).error_code()
                 : stub->GetState(&ctx, {}, &st).error_code();
  };
  EXPECT_EQ(call(sec_.Client(Role::kOperate), true), grpc::StatusCode::UNAVAILABLE);  // no cert
  EXPECT_EQ(call(sec_.Client(Role::kObserve, true), false), grpc::StatusCode::OK);
  EXPECT_EQ(call(sec_.Client(Role::kObserve, true), true), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(call(sec_.Client(Role::kOperate, true), true), grpc::StatusCode::OK);
  EXPECT_EQ(call(ClientSecurity::FromPem(sec_.ca_pem, "", sec_.cert_pem, sec_.key_pem), true),
            grpc::StatusCode::UNAUTHENTICATED);
}

TEST_F(SecurityProcessTest, NonLoopbackListenNeedsTlsAndTokensOrInsecure) {
  // pmon-dec connects lazily, so it starts without its peers.
  const std::vector<std::string> base = {PMON_DEC_BINARY, "--listen", "0.0.0.0:0", "--scorbot",
                                         "127.0.0.1:9", "--monitor", "127.0.0.1:9"};
  {
    demo::ChildProcess dec;
    const absl::Status refused = dec.Start(base, dir_ / "refused.log", kStartS);
    EXPECT_TRUE(absl::IsUnavailable(refused)) << refused;  // exited before serving
    const std::string log = ReadAll(dir_ / "refused.log");
    EXPECT_NE(log.find("is not a loopback address: refusing to serve it without TLS and tokens"),
              std::string::npos)
        << log;
  }
  {
    demo::ChildProcess dec;
    std::vector<std::string> argv = base;
    argv.push_back("--insecure");
    ASSERT_TRUE(dec.Start(argv, dir_ / "insecure.log", kStartS).ok()) << ReadAll(dir_ / "insecure.log");
    EXPECT_EQ(dec.address().rfind("0.0.0.0:", 0), 0u) << dec.address();
    dec.Stop();
    EXPECT_NE(ReadAll(dir_ / "insecure.log")
                  .find("--insecure: serving 0.0.0.0:0 without TLS or tokens"),
              std::string::npos)
        << ReadAll(dir_ / "insecure.log");
  }
  {
    demo::ChildProcess dec;
    std::vector<std::string> argv = base;
    for (const auto& a : Tls()) argv.push_back(a);
    ASSERT_TRUE(dec.Start(argv, dir_ / "tls.log", kStartS).ok()) << ReadAll(dir_ / "tls.log");
  }
}

}  // namespace
}  // namespace pmon
