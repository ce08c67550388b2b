// security.h and client_security.h: the role table against the services' descriptors, the token
// file, the per-call decision, the listen rule, and a real gRPC server on 127.0.0.1 with the
// throwaway CA's certificate (TLS, mutual TLS, tokens over TLS and over the loopback-only local
// credentials, a client that trusts another CA).
#include "pmon/service/security.h"

#include <google/protobuf/descriptor.h>
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>

#include "pmon/service/client_security.h"
#include "pmon/service/throwaway_ca.h"
#include "pmon/v1/controller.grpc.pb.h"
#include "pmon/v1/monitor.grpc.pb.h"
#include "pmon/v1/scorbot.grpc.pb.h"

namespace pmon::service {
namespace {

namespace fs = std::filesystem;
namespace v1 = pmon::v1;

TEST(RoleTableTest, EveryMethodOfEveryServiceHasARowAndEveryPmonRowAMethod) {
  std::set<std::string> methods;
  int services = 0;
  // Every service of the three service files (proto/pmon/v1/{monitor,scorbot,controller}.proto).
  for (const google::protobuf::FileDescriptor* f :
       {v1::MonitorRequest::descriptor()->file(), v1::ScorbotBatch::descriptor()->file(),
        v1::RunTaskRequest::descriptor()->file()}) {
    for (int k = 0; k < f->service_count(); ++k, ++services) {
      const google::protobuf::ServiceDescriptor* s = f->service(k);
      ASSERT_GT(s->method_count(), 0) << s->full_name();
      for (int i = 0; i < s->method_count(); ++i) {
        const std::string full = "/" + s->full_name() + "/" + s->method(i)->name();
        methods.insert(full);
        EXPECT_TRUE(RequiredRole(full).has_value()) << full << " has no row in the role table";
      }
    }
  }
  EXPECT_EQ(services, 3);
  for (const MethodRole& r : MethodRoles()) {
    const std::string m(r.method);
    if (m.rfind("/pmon.", 0) == 0) {
      EXPECT_EQ(methods.count(m), 1u) << m << ": a row for a method no service has";
    }
  }
  EXPECT_EQ(RequiredRole("/pmon.v1.MonitorService/Nope"), std::nullopt);
}

TEST(RoleTableTest, ReadingIsObserveAndChangingIsOperate) {
  for (const char* m : {"/pmon.v1.MonitorService/Monitor", "/pmon.v1.MonitorService/Recognize",
                        "/pmon.v1.MonitorService/GetStats", "/pmon.v1.MonitorService/ListPlugins",
                        "/pmon.v1.ScorbotService/StreamSensors", "/pmon.v1.ScorbotService/GetState",
                        "/grpc.health.v1.Health/Check"}) {
    EXPECT_EQ(RequiredRole(m), Role::kObserve) << m;
  }
  for (const char* m :
       {"/pmon.v1.MonitorService/LoadPlugin", "/pmon.v1.MonitorService/Train",
        "/pmon.v1.MonitorService/PutModel", "/pmon.v1.MonitorService/Calibrate",
        "/pmon.v1.ScorbotService/Home", "/pmon.v1.ScorbotService/ServoOn",
        "/pmon.v1.ScorbotService/StreamVelocity", "/pmon.v1.ScorbotService/MoveTo",
        "/pmon.v1.ScorbotService/InjectFault", "/pmon.v1.ControllerService/RunTask"}) {
    EXPECT_EQ(RequiredRole(m), Role::kOperate) << m;
  }
}

std::string Text(std::initializer_list<std::pair<Role, std::string>> tokens) {
  std::string t = "# ROLE SHA256\n\n";
  for (const auto& [role, token] : tokens) t += TokenFileLine(role, token);
  return t;
}

TEST(TokenTableTest, ReadsRolesAndHashesAndFindsTokens) {
  auto t = TokenTable::FromText(Text({{Role::kObserve, "eyes"}, {Role::kOperate, "hands"}}), "f");
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_EQ(t->size(), 2u);
  EXPECT_EQ(t->Count(Role::kObserve), 1);
  EXPECT_EQ(t->Find("eyes"), Role::kObserve);
  EXPECT_EQ(t->Find("hands"), Role::kOperate);
  EXPECT_EQ(t->Find("hand"), std::nullopt);
  EXPECT_EQ(t->Find(""), std::nullopt);
  // The file holds the SHA-256 (here of "abc", the FIPS 180-2 example), not the token.
  EXPECT_EQ(TokenFileLine(Role::kObserve, "abc"),
            "observe ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad\n");
}

TEST(TokenTableTest, BadLinesNameTheFileTheLineAndTheRule) {
  const std::string hash(64, 'a');
  struct Case {
    std::string text, where, rule;
  };
  for (const Case& c : std::vector<Case>{
           {"admin " + hash, "tokens.txt:2", "observe or operate"},
           {"observe " + hash.substr(1), "tokens.txt:2", "64 hexadecimal digits"},
           {"observe " + hash.substr(1) + "g", "tokens.txt:2", "64 hexadecimal digits"},
           {"observe", "tokens.txt:2", "two fields"},
           {"observe " + hash + " extra", "tokens.txt:2", "two fields"},
           {"observe " + hash + "\noperate " + hash, "tokens.txt:3", "listed twice"}}) {
    auto t = TokenTable::FromText("# c\n" + c.text, "tokens.txt");
    ASSERT_TRUE(absl::IsInvalidArgument(t.status())) << c.text;
    const auto& rule = c.rule;
    EXPECT_NE(t.status().message().find(c.where), std::string_view::npos) << t.status();
    EXPECT_NE(t.status().message().find(rule), std::string_view::npos) << t.status();
  }
  EXPECT_TRUE(absl::IsInvalidArgument(TokenTable::FromText("# only\n\n", "x").status()));
  EXPECT_TRUE(absl::IsNotFound(TokenTable::FromFile("/nonexistent/tokens").status()));
}

TEST(AuthorizeTest, CodesAsGrpcMeansThem) {
  auto t = TokenTable::FromText(Text({{Role::kObserve, "eyes"}, {Role::kOperate, "hands"}}), "f");
  ASSERT_TRUE(t.ok());
  const std::string train = "/pmon.v1.MonitorService/Train", mon = "/pmon.v1.MonitorService/Monitor";
  EXPECT_TRUE(absl::IsUnauthenticated(Authorize(*t, train, std::nullopt).status()));
  EXPECT_TRUE(absl::IsUnauthenticated(Authorize(*t, train, "hands").status()));  // no "Bearer "
  EXPECT_TRUE(absl::IsUnauthenticated(Authorize(*t, train, "Basic hands").status()));
  EXPECT_TRUE(absl::IsUnauthenticated(Authorize(*t, train, "Bearer ").status()));
  EXPECT_TRUE(absl::IsUnauthenticated(Authorize(*t, train, "Bearer feet").status()));
  const auto denied = Authorize(*t, train, "Bearer eyes");
  EXPECT_TRUE(absl::IsPermissionDenied(denied.status()));
  EXPECT_NE(denied.status().message().find("needs the operate role"), std::string_view::npos);
  EXPECT_EQ(*Authorize(*t, train, "Bearer hands"), Role::kOperate);
  EXPECT_EQ(*Authorize(*t, mon, "Bearer eyes"), Role::kObserve);
  EXPECT_EQ(*Authorize(*t, mon, "Bearer hands"), Role::kOperate);
  EXPECT_TRUE(absl::IsPermissionDenied(
      Authorize(*t, "/pmon.v1.MonitorService/Unlisted", "Bearer hands").status()));
  // An unknown token on an unlisted method is still unauthenticated (who before what).
  EXPECT_TRUE(absl::IsUnauthenticated(
      Authorize(*t, "/pmon.v1.MonitorService/Unlisted", "Bearer feet").status()));
}

TEST(ListenRuleTest, LoopbackAddresses) {
  for (const char* a : {"127.0.0.1:0", "127.1.2.3:50051", "localhost:5", "[::1]:0",
                        "unix:/tmp/pmon.sock"}) {
    EXPECT_TRUE(IsLoopbackListen(a)) << a;
  }
  for (const char* a : {"0.0.0.0:0", "[::]:0", "10.0.0.5:1", "128.0.0.1:1", "127.0.0:1",
                        "pmon.example.org:443", "127.0.0.1.example.org:1", "[::ffff:1.2.3.4]:1"}) {
    EXPECT_FALSE(IsLoopbackListen(a)) << a;
  }
}

class SecureServerTest : public ::testing::Test {
 protected:
  // Abort answers OK: an operate method with a handler to reach.
  class Controller final : public v1::ControllerService::Service {
    grpc::Status Abort(grpc::ServerContext*, const v1::ControllerAbortRequest*,
                       v1::ControllerAbortResponse*) override {
      return grpc::Status::OK;
    }
  };

  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("pmon_security_" + std::to_string(getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    auto s = WriteThrowawaySecurity(dir_ / "tls");
    ASSERT_TRUE(s.ok()) << s.status();
    sec_ = *s;
  }
  void TearDown() override {
    if (server_) server_->Shutdown(std::chrono::system_clock::now());
    fs::remove_all(dir_);
  }

  absl::Status Start(const SecurityOptions& o, const std::string& listen = "127.0.0.1:0") {
    auto security = MakeServerSecurity(o, listen, "security_test");
    if (!security.ok()) return security.status();
    grpc::EnableDefaultHealthCheckService(true);
    grpc::ServerBuilder b;
    b.AddListeningPort(listen, security->credentials, &port_);
    b.RegisterService(&controller_);
    server_ = b.BuildAndStart();
    if (!server_ || port_ == 0) return absl::UnavailableError("cannot listen");
    return absl::OkStatus();
  }

  grpc::StatusCode Abort(const ClientSecurity& c, const std::string& host = "127.0.0.1") {
    auto stub = v1::ControllerService::NewStub(c.Channel(host + ":" + std::to_string(port_)));
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
    v1::ControllerAbortResponse out;
    return stub->Abort(&ctx, {}, &out).error_code();
  }
  grpc::StatusCode Health(const ClientSecurity& c) {
    grpc::GenericStub stub(c.Channel("127.0.0.1:" + std::to_string(port_)));
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
    grpc::CompletionQueue cq;
    grpc::ByteBuffer request, response;  // an empty HealthCheckRequest: service ""
    grpc::Slice empty;
    request = grpc::ByteBuffer(&empty, 1);
    auto call = stub.PrepareUnaryCall(&ctx, "/grpc.health.v1.Health/Check", request, &cq);
    call->StartCall();
    grpc::Status status;
    call->Finish(&response, &status, reinterpret_cast<void*>(1));
    void* tag = nullptr;
    bool ok = false;
    cq.Next(&tag, &ok);
    return status.error_code();
  }

  fs::path dir_;
  ThrowawaySecurity sec_;
  Controller controller_;
  std::unique_ptr<grpc::Server> server_;
  int port_ = 0;
};

TEST_F(SecureServerTest, TlsAndTokensDecidePerCall) {
  ASSERT_TRUE(Start(sec_.Server()).ok());
  EXPECT_EQ(Abort(ClientSecurity::FromPem(sec_.ca_pem, "")), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(Abort(ClientSecurity::FromPem(sec_.ca_pem, "not-a-token")),
            grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(Abort(sec_.Client(Role::kObserve)), grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(Abort(sec_.Client(Role::kOperate)), grpc::StatusCode::OK);
  EXPECT_EQ(Abort(sec_.Client(Role::kOperate), "localhost"), grpc::StatusCode::OK);
  EXPECT_EQ(Health(sec_.Client(Role::kObserve)), grpc::StatusCode::OK);
  EXPECT_EQ(Health(ClientSecurity::FromPem(sec_.ca_pem, "")), grpc::StatusCode::UNAUTHENTICATED);
  // Plaintext to a TLS server, and TLS that trusts another CA, never get to the call.
  EXPECT_EQ(Abort(ClientSecurity::Insecure()), grpc::StatusCode::UNAVAILABLE);
  auto other = ThrowawayCa::Create("another CA");
  ASSERT_TRUE(other.ok());
  EXPECT_EQ(Abort(ClientSecurity::FromPem(other->cert_pem(), sec_.operate_token)),
            grpc::StatusCode::UNAVAILABLE);
}

TEST_F(SecureServerTest, MutualTlsNeedsAClientCertificateOfTheCa) {
  ASSERT_TRUE(Start(sec_.Server(/*mutual=*/true)).ok());
  EXPECT_EQ(Abort(sec_.Client(Role::kOperate)), grpc::StatusCode::UNAVAILABLE);
  EXPECT_EQ(Abort(sec_.Client(Role::kOperate, /*mutual=*/true)), grpc::StatusCode::OK);
  auto other = ThrowawayCa::Create("another CA");
  ASSERT_TRUE(other.ok());
  auto stranger = other->Issue("stranger", {"localhost"}, {"127.0.0.1"});
  ASSERT_TRUE(stranger.ok());
  EXPECT_EQ(Abort(ClientSecurity::FromPem(sec_.ca_pem, sec_.operate_token, stranger->cert_pem,
                                          stranger->key_pem)),
            grpc::StatusCode::UNAVAILABLE);
}

TEST_F(SecureServerTest, TokensWithoutTlsOnLoopback) {
  SecurityOptions o;
  o.auth_tokens = sec_.tokens;
  ASSERT_TRUE(Start(o).ok());
  EXPECT_EQ(Abort(ClientSecurity::Insecure()), grpc::StatusCode::UNAUTHENTICATED);
  EXPECT_EQ(Abort(ClientSecurity::FromPem("", sec_.observe_token)),
            grpc::StatusCode::PERMISSION_DENIED);
  EXPECT_EQ(Abort(ClientSecurity::FromPem("", sec_.operate_token)), grpc::StatusCode::OK);
}

TEST_F(SecureServerTest, NonLoopbackNeedsTlsAndTokensOrInsecure) {
  SecurityOptions o;
  const auto refused = MakeServerSecurity(o, "0.0.0.0:0", "security_test");
  EXPECT_TRUE(absl::IsFailedPrecondition(refused.status())) << refused.status();
  EXPECT_NE(refused.status().message().find("--insecure"), std::string_view::npos);
  o.tls_cert = sec_.cert;
  o.tls_key = sec_.key;
  EXPECT_TRUE(absl::IsFailedPrecondition(MakeServerSecurity(o, "[::]:0", "t").status()));
  o.auth_tokens = sec_.tokens;
  EXPECT_TRUE(MakeServerSecurity(o, "0.0.0.0:0", "t").ok());
  SecurityOptions tokens_only;
  tokens_only.auth_tokens = sec_.tokens;
  tokens_only.insecure = true;
  EXPECT_TRUE(absl::IsInvalidArgument(MakeServerSecurity(tokens_only, "0.0.0.0:0", "t").status()));
  SecurityOptions insecure;
  insecure.insecure = true;
  EXPECT_TRUE(MakeServerSecurity(insecure, "0.0.0.0:0", "t").ok());
}

TEST_F(SecureServerTest, FlagMistakesNameTheFlag) {
  SecurityOptions o;
  o.tls_cert = sec_.cert;
  auto s = MakeServerSecurity(o, "127.0.0.1:0", "t");
  EXPECT_TRUE(absl::IsInvalidArgument(s.status()));
  EXPECT_NE(s.status().message().find("--tls-key"), std::string_view::npos);
  o = {};
  o.tls_client_ca = sec_.ca;
  EXPECT_TRUE(absl::IsInvalidArgument(MakeServerSecurity(o, "127.0.0.1:0", "t").status()));
  o = sec_.Server();
  o.tls_key = dir_ / "missing.key";
  s = MakeServerSecurity(o, "127.0.0.1:0", "t");
  EXPECT_TRUE(absl::IsNotFound(s.status()));
  EXPECT_NE(s.status().message().find("--tls-key"), std::string_view::npos);

  ClientSecurityOptions c;
  c.token_file = dir_ / "empty.token";
  std::ofstream(c.token_file) << "\n";
  auto cs = ClientSecurity::Load(c, "--monitor");
  EXPECT_TRUE(absl::IsInvalidArgument(cs.status()));
  EXPECT_NE(cs.status().message().find("--monitor-token-file"), std::string_view::npos);
  c = sec_.ClientFiles(Role::kObserve);
  cs = ClientSecurity::Load(c, "--monitor");
  ASSERT_TRUE(cs.ok()) << cs.status();
  EXPECT_TRUE(cs->tls());
  EXPECT_TRUE(cs->has_token());
}

}  // namespace
}  // namespace pmon::service
