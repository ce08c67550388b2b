// Logging payloads (text quoting, JSON escaping), the metrics endpoint (/metrics, pages, 404,
// bad addresses) and the RPC interceptor's counters on a real gRPC server (health checks through
// a generic stub, so no generated client is needed).
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <limits>
#include <nlohmann/json.hpp>

#include "http_get.h"
#include "pmon/service/logging.h"
#include "pmon/service/metrics.h"
#include "pmon/service/rpc_observer.h"
#include "pmon/service/serve.h"

namespace pmon::service {
namespace {

TEST(LoggingTest, TextQuotesValuesThatWouldSplitAndJsonEscapes) {
  const std::string text = FormatEvent(false, "rpc",
                                       {{"peer", "ipv4:127.0.0.1:5"},
                                        {"msg", "two words"},
                                        {"eq", "a=b"},
                                        {"empty", ""},
                                        {"n", 42},
                                        {"u", std::uint64_t{7}},
                                        {"ms", 0.25},
                                        {"ok", true},
                                        {"nan", std::numeric_limits<double>::quiet_NaN()}});
  EXPECT_EQ(text,
            "rpc peer=ipv4:127.0.0.1:5 msg=\"two words\" eq=\"a=b\" empty=\"\" n=42 u=7 ms=0.25 "
            "ok=true nan=nan");
  const std::string json =
      FormatEvent(true, "rpc",
                  {{"msg", "quote \" backslash \\ newline \n tab \t bell \x07"},
                   {"n", -3},
                   {"inf", std::numeric_limits<double>::infinity()},
                   {"ok", false}});
  // The payload is the object's members; wrapped it parses, with the values unchanged.
  const auto j = nlohmann::json::parse("{" + json + "}");
  EXPECT_EQ(j["event"], "rpc");
  EXPECT_EQ(j["msg"], "quote \" backslash \\ newline \n tab \t bell \x07");
  EXPECT_EQ(j["n"], -3);
  EXPECT_TRUE(j["inf"].is_null());
  EXPECT_EQ(j["ok"], false);
  EXPECT_EQ(json.find('\n'), std::string::npos);  // one line
}

TEST(LoggingTest, LevelsAndFormatsAreCheckedAndNamed) {
  LogLevel l = LogLevel::kInfo;
  EXPECT_TRUE(ParseLogLevel("debug", &l).ok());
  EXPECT_EQ(l, LogLevel::kDebug);
  const absl::Status bad = ParseLogLevel("verbose", &l);
  EXPECT_EQ(bad.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.message().find("'verbose'"), std::string::npos) << bad;
  EXPECT_NE(bad.message().find("trace, debug, info, warn, error, off"), std::string::npos);
  LoggingOptions o;
  o.format = "xml";
  const absl::Status f = InitLogging(o, "observe_test");
  EXPECT_EQ(f.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(f.message().find("--log-format = 'xml'"), std::string::npos) << f;
  // --quiet is warn unless a level is given.
  o.format = "text";
  o.quiet = true;
  ASSERT_TRUE(InitLogging(o, "observe_test").ok());
  EXPECT_FALSE(LogEnabled(LogLevel::kInfo));
  EXPECT_TRUE(LogEnabled(LogLevel::kWarn));
  o.level = "debug";
  o.level_given = true;
  ASSERT_TRUE(InitLogging(o, "observe_test").ok());
  EXPECT_TRUE(LogEnabled(LogLevel::kDebug));
  EXPECT_FALSE(LogEnabled(LogLevel::kTrace));
  ASSERT_TRUE(InitLogging(LoggingOptions(), "observe_test").ok());
}

TEST(MetricsServerTest, ServesMetricsPagesAnd404) {
  auto m = MetricsServer::Start("127.0.0.1:0");
  ASSERT_TRUE(m.ok()) << m.status();
  MetricsServer& s = **m;
  ASSERT_EQ(s.address().rfind("127.0.0.1:", 0), 0u) << s.address();
  int scrapes = 0;
  s.AddCollector([&scrapes](Families& out) {
    ++scrapes;
    AddCounter(out, "pmon_test_things_total", "Things", 3, {{"kind", "a"}});
    AddCounter(out, "pmon_test_things_total", "Things", 4, {{"kind", "b"}});
    AddGauge(out, "pmon_test_level", "Level", 0.5);
  });
  s.AddPage("/hello.json", "application/json", [] { return std::string("{\"hi\":1}"); });
  const auto metrics = testing::HttpGet(s.address(), "/metrics");
  ASSERT_EQ(metrics.status, 200) << metrics.headers;
  EXPECT_NE(metrics.headers.find("text/plain; version=0.0.4"), std::string::npos);
  EXPECT_NE(metrics.body.find("# TYPE pmon_test_things_total counter"), std::string::npos);
  EXPECT_NE(metrics.body.find("pmon_test_things_total{kind=\"a\"} 3"), std::string::npos)
      << metrics.body;
  EXPECT_NE(metrics.body.find("pmon_test_things_total{kind=\"b\"} 4"), std::string::npos);
  EXPECT_NE(metrics.body.find("pmon_test_level 0.5"), std::string::npos);
  EXPECT_EQ(scrapes, 1);
  const auto page = testing::HttpGet(s.address(), "/hello.json");
  EXPECT_EQ(page.status, 200);
  EXPECT_NE(page.headers.find("application/json"), std::string::npos);
  EXPECT_EQ(page.body, "{\"hi\":1}");
  EXPECT_EQ(testing::HttpGet(s.address(), "/").status, 404);
  EXPECT_EQ(testing::HttpGet(s.address(), "/hello.json/x").status, 404);
}

TEST(MetricsServerTest, BadOrTakenAddressesAreNamed) {
  const auto bad = MetricsServer::Start("localhost");
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("--metrics-listen = 'localhost'"), std::string::npos);
  auto first = MetricsServer::Start("127.0.0.1:0");
  ASSERT_TRUE(first.ok());
  const auto taken = MetricsServer::Start((*first)->address());
  EXPECT_EQ(taken.status().code(), absl::StatusCode::kUnavailable) << taken.status();
  EXPECT_NE(taken.status().message().find((*first)->address()), std::string::npos);
}

TEST(RpcObserverTest, CountsEveryCallByServiceMethodAndCode) {
  auto m = MetricsServer::Start("127.0.0.1:0");
  ASSERT_TRUE(m.ok()) << m.status();
  RpcObserver observer(m->get());
  EnableHealthAndReflection();
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort("127.0.0.1:0", grpc::InsecureServerCredentials(), &port);
  observer.Install(builder);
  auto server = builder.BuildAndStart();
  ASSERT_TRUE(server && port > 0);
  SetServing(server.get(), {}, true);
  auto channel =
      grpc::CreateChannel("127.0.0.1:" + std::to_string(port), grpc::InsecureChannelCredentials());
  grpc::GenericStub stub(channel);
  auto call = [&](const std::string& method, const std::string& payload) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
    grpc::Slice slice(payload);
    grpc::ByteBuffer req(&slice, 1), resp;
    grpc::Status status;
    std::mutex mu;
    std::condition_variable cv;
    bool done = false;
    stub.UnaryCall(&ctx, method, grpc::StubOptions(), &req, &resp, [&](grpc::Status s) {
      std::lock_guard<std::mutex> l(mu);
      status = s;
      done = true;
      cv.notify_one();
    });
    std::unique_lock<std::mutex> l(mu);
    cv.wait(l, [&] { return done; });
    return status;
  };
  // HealthCheckRequest{service: "nope"} = field 1, length 4: NOT_FOUND; {} = the server: OK.
  EXPECT_TRUE(call("/grpc.health.v1.Health/Check", "").ok());
  EXPECT_TRUE(call("/grpc.health.v1.Health/Check", "").ok());
  EXPECT_EQ(call("/grpc.health.v1.Health/Check", std::string("\x0a\x04nope", 6)).error_code(),
            grpc::StatusCode::NOT_FOUND);
  const std::string text = (*m)->Scrape();
  const std::string labels = "method=\"Check\",service=\"grpc.health.v1.Health\"";
  EXPECT_NE(text.find("pmon_rpc_handled_total{code=\"OK\"," + labels + "} 2"), std::string::npos)
      << text;
  EXPECT_NE(text.find("pmon_rpc_handled_total{code=\"NOT_FOUND\"," + labels + "} 1"),
            std::string::npos);
  EXPECT_NE(text.find("pmon_rpc_duration_seconds_count{" + labels + "} 3"), std::string::npos);
  EXPECT_NE(text.find("pmon_rpc_active{" + labels + "} 0"), std::string::npos);
  server->Shutdown();
}

}  // namespace
}  // namespace pmon::service
