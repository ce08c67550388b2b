// The shared service scaffolding: the status mapping both ways for every canonical code, the
// listening line, and the stop-signal path of a real gRPC server (signal → graceful shutdown).
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <pthread.h>
#include <signal.h>

#include <atomic>
#include <chrono>
#include <sstream>
#include <thread>

#include "pmon/service/limits.h"
#include "pmon/service/serve.h"
#include "pmon/service/status.h"

namespace pmon::service {
namespace {

TEST(StatusMappingTest, EveryCanonicalCodeMapsOntoTheSameGrpcCodeAndBack) {
  for (int c = 1; c <= 16; ++c) {
    const auto code = static_cast<absl::StatusCode>(c);
    const absl::Status s(code, "what went wrong");
    const grpc::Status g = ToGrpcStatus(s);
    EXPECT_EQ(static_cast<int>(g.error_code()), c);
    EXPECT_EQ(g.error_message(), "what went wrong");
    const absl::Status back = FromGrpcStatus(g);
    EXPECT_EQ(back.code(), code);
    EXPECT_EQ(back.message(), "what went wrong");
  }
  EXPECT_TRUE(ToGrpcStatus(absl::OkStatus()).ok());
  EXPECT_TRUE(FromGrpcStatus(grpc::Status::OK, "ignored").ok());
  const absl::Status named =
      FromGrpcStatus(grpc::Status(grpc::StatusCode::NOT_FOUND, "no plugin 'x'"), "LoadPlugin");
  EXPECT_EQ(named.code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(named.message(), "LoadPlugin: no plugin 'x'");
}

TEST(ListeningLineTest, PrintsAndParsesTheBoundAddress) {
  EXPECT_EQ(BoundAddress("127.0.0.1:0", 50123), "127.0.0.1:50123");
  EXPECT_EQ(BoundAddress("[::1]:0", 7), "[::1]:7");
  std::ostringstream out;
  PrintListening(out, "127.0.0.1:50123");
  EXPECT_EQ(out.str(), "listening on 127.0.0.1:50123\n");
  EXPECT_EQ(*ParseListening(out.str()), "127.0.0.1:50123");
  EXPECT_TRUE(absl::IsNotFound(ParseListening("pmon-monitor: bad flag").status()));
}

TEST(ListeningLine, ParsesTheServicesLine) {
  EXPECT_EQ(*ParseListening("listening on 127.0.0.1:40123"), "127.0.0.1:40123");
  EXPECT_EQ(*ParseListening("  listening on localhost:5\r"), "localhost:5");
  EXPECT_EQ(*ParseListening("listening on [::1]:65535\n"), "[::1]:65535");
}

TEST(ListeningLine, OtherOutputIsNotFound) {
  EXPECT_TRUE(absl::IsNotFound(ParseListening("loaded plugin hmm").status()));
  EXPECT_TRUE(absl::IsNotFound(ParseListening("").status()));
  EXPECT_TRUE(absl::IsNotFound(ParseListening("not listening on 1.2.3.4:5").status()));
}

TEST(ListeningLine, MalformedAddressesNameTheRule) {
  for (const char* line :
       {"listening on 127.0.0.1", "listening on 127.0.0.1:", "listening on :80",
        "listening on 127.0.0.1:0", "listening on 127.0.0.1:65536", "listening on host:80x",
        "listening on ::1:80", "listening on [::1:80", "listening on a b:80"}) {
    const auto r = ParseListening(line);
    EXPECT_TRUE(absl::IsInvalidArgument(r.status())) << line << ": " << r.status();
    EXPECT_NE(r.status().message().find(line), std::string_view::npos) << r.status();
  }
}


TEST(StopSignalsTest, ASignalShutsARealServerDownGracefully) {
  StopSignals stop;  // this thread, and the server's threads started below, block SIGTERM
  EnableHealthAndReflection();
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  ASSERT_NE(server, nullptr);
  ASSERT_GT(port, 0);
  SetServing(server.get(), {"pmon.v1.TestService"}, true);
  ASSERT_NE(server->GetHealthCheckService(), nullptr);

  const pthread_t waiter = pthread_self();
  std::thread sender([waiter] {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    pthread_kill(waiter, SIGTERM);  // directed at the waiting thread: never the default action
  });
  std::atomic<bool> shut{false};
  const auto t0 = std::chrono::steady_clock::now();
  const int sig = ServeUntilStopped(stop, "service_common_test", BoundAddress("127.0.0.1:0", port),
                                    [&] {
                                      server->Shutdown(std::chrono::system_clock::now() +
                                                       std::chrono::milliseconds(200));
                                      server->Wait();
                                      shut = true;
                                    });
  sender.join();
  EXPECT_EQ(sig, SIGTERM);
  EXPECT_TRUE(shut);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(5));
}

TEST(VersionTest, NamesTheProgramAndTheProjectVersion) {
  const std::string v = VersionLine("pmon-monitor");
  EXPECT_EQ(v.rfind("pmon-monitor ", 0), 0u) << v;
  EXPECT_GT(v.size(), std::string("pmon-monitor ").size());
}


TEST(CallLimitTest, RefusesBeyondTheCapNamingTheFlagAndFreesOnRelease) {
  CallLimit all("sensor streams", "--max-sensor-streams", 2);
  {
    auto a = all.Acquire();
    auto b = all.Acquire();
    ASSERT_TRUE(a.ok() && b.ok());
    const auto c = all.Acquire();
    EXPECT_EQ(c.status().code(), absl::StatusCode::kResourceExhausted);
    EXPECT_EQ(c.status().message(), "2 sensor streams already open (--max-sensor-streams = 2)");
    EXPECT_EQ(all.open(), 2);
  }
  EXPECT_EQ(all.open(), 0);
  EXPECT_TRUE(all.Acquire().ok());

  CallLimit per("calls", "--max-calls-per-client", 1);
  auto x = per.Acquire("ipv4:127.0.0.1:1");
  ASSERT_TRUE(x.ok());
  EXPECT_TRUE(per.Acquire("ipv4:127.0.0.1:2").ok());  // another client
  const auto y = per.Acquire("ipv4:127.0.0.1:1");
  EXPECT_EQ(y.status().message(), "1 calls already open for this client (--max-calls-per-client = 1)");
  CallLimit::Slot moved = std::move(*x);  // a moved slot releases once
  EXPECT_EQ(per.open("ipv4:127.0.0.1:1"), 1);
}

}  // namespace
}  // namespace pmon::service
