#include "pmon/service/rpc_observer.h"

#include <grpcpp/support/server_interceptor.h>

#include <atomic>
#include <chrono>
#include <string>

#include "absl/strings/str_cat.h"
#include "pmon/service/logging.h"
#include "pmon/service/metrics.h"
#include "prometheus/counter.h"
#include "prometheus/family.h"
#include "prometheus/gauge.h"
#include "prometheus/histogram.h"

namespace pmon::service {
namespace {

using grpc::experimental::InterceptionHookPoints;
using grpc::experimental::ServerRpcInfo;
using Clock = std::chrono::steady_clock;

constexpr std::string_view kHealthPrefix = "/grpc.health.v1.Health/";

const char* CodeName(grpc::StatusCode c) {
  switch (c) {
    case grpc::StatusCode::OK:
      return "OK";
    case grpc::StatusCode::CANCELLED:
      return "CANCELLED";
    case grpc::StatusCode::UNKNOWN:
      return "UNKNOWN";
    case grpc::StatusCode::INVALID_ARGUMENT:
      return "INVALID_ARGUMENT";
    case grpc::StatusCode::DEADLINE_EXCEEDED:
      return "DEADLINE_EXCEEDED";
    case grpc::StatusCode::NOT_FOUND:
      return "NOT_FOUND";
    case grpc::StatusCode::ALREADY_EXISTS:
      return "ALREADY_EXISTS";
    case grpc::StatusCode::PERMISSION_DENIED:
      return "PERMISSION_DENIED";
    case grpc::StatusCode::RESOURCE_EXHAUSTED:
      return "RESOURCE_EXHAUSTED";
    case grpc::StatusCode::FAILED_PRECONDITION:
      return "FAILED_PRECONDITION";
    case grpc::StatusCode::ABORTED:
      return "ABORTED";
    case grpc::StatusCode::OUT_OF_RANGE:
      return "OUT_OF_RANGE";
    case grpc::StatusCode::UNIMPLEMENTED:
      return "UNIMPLEMENTED";
    case grpc::StatusCode::INTERNAL:
      return "INTERNAL";
    case grpc::StatusCode::UNAVAILABLE:
      return "UNAVAILABLE";
    case grpc::StatusCode::DATA_LOSS:
      return "DATA_LOSS";
    case grpc::StatusCode::UNAUTHENTICATED:
      return "UNAUTHENTICATED";
    default:
      return "UNKNOWN";
  }
}

const std::vector<double>& Buckets() {
  static const std::vector<double> b = LatencyBucketsSeconds();
  return b;
}

class CallInterceptor final : public grpc::experimental::Interceptor {
 public:
  CallInterceptor(ServerRpcInfo* info, const RpcObserver::Families* families)
      : info_(info), families_(families), start_(Clock::now()), method_(info->method()) {
    const auto slash = method_.rfind('/');
    service_ =
        slash == std::string::npos || slash == 0 ? std::string() : method_.substr(1, slash - 1);
    short_method_ = slash == std::string::npos ? method_ : method_.substr(slash + 1);
    streaming_ = info->type() != ServerRpcInfo::Type::UNARY;
    quiet_ = std::string_view(method_).substr(0, kHealthPrefix.size()) == kHealthPrefix;
    if (families_->active) {
      active_ = &families_->active->Add({{"service", service_}, {"method", short_method_}});
      active_->Increment();
    }
  }

  ~CallInterceptor() override {
    if (!finished_) Finish(grpc::StatusCode::CANCELLED, "the call ended without a status");
  }

  void Intercept(grpc::experimental::InterceptorBatchMethods* m) override {
    if (m->QueryInterceptionHookPoint(InterceptionHookPoints::POST_RECV_INITIAL_METADATA)) {
      peer_ = info_->server_context()->peer();
      if (streaming_) {
        Log(LogLevel::kDebug, "stream_start",
            {{"peer", peer_}, {"method", method_}});
      }
    }
    if (m->QueryInterceptionHookPoint(InterceptionHookPoints::POST_RECV_MESSAGE) &&
        m->GetRecvMessage() != nullptr) {
      received_.fetch_add(1, std::memory_order_relaxed);
    }
    if (m->QueryInterceptionHookPoint(InterceptionHookPoints::PRE_SEND_MESSAGE)) {
      sent_.fetch_add(1, std::memory_order_relaxed);
    }
    if (m->QueryInterceptionHookPoint(InterceptionHookPoints::PRE_SEND_STATUS) && !finished_) {
      const grpc::Status s = m->GetSendStatus();
      Finish(s.error_code(), s.error_message());
    }
    m->Proceed();
  }

 private:
  void Finish(grpc::StatusCode code, const std::string& message) {
    finished_ = true;
    const double seconds = std::chrono::duration<double>(Clock::now() - start_).count();
    const char* code_name = CodeName(code);
    const std::uint64_t in = received_.load(), out = sent_.load();
    if (active_) active_->Decrement();
    if (families_->handled) {
      families_->handled
          ->Add({{"service", service_}, {"method", short_method_}, {"code", code_name}})
          .Increment();
      families_->duration->Add({{"service", service_}, {"method", short_method_}}, Buckets())
          .Observe(seconds);
      if (in)
        families_->received->Add({{"service", service_}, {"method", short_method_}}).Increment(in);
      if (out)
        families_->sent->Add({{"service", service_}, {"method", short_method_}}).Increment(out);
    }
    const LogLevel level = code != grpc::StatusCode::OK
                               ? LogLevel::kWarn
                               : (quiet_ ? LogLevel::kDebug : LogLevel::kInfo);
    if (!LogEnabled(level)) return;
    if (peer_.empty()) peer_ = info_->server_context()->peer();
    const double ms = seconds * 1e3;
    if (code == grpc::StatusCode::OK && !streaming_) {
      Log(level, "rpc",
          {{"peer", peer_}, {"method", method_}, {"code", code_name}, {"duration_ms", ms}});
    } else if (code == grpc::StatusCode::OK) {
      Log(level, "rpc",
          {{"peer", peer_},
           {"method", method_},
           {"code", code_name},
           {"duration_ms", ms},
           {"messages_in", in},
           {"messages_out", out}});
    } else {
      Log(level, "rpc",
          {{"peer", peer_},
           {"method", method_},
           {"code", code_name},
           {"duration_ms", ms},
           {"messages_in", in},
           {"messages_out", out},
           {"message", message}});
    }
  }

  ServerRpcInfo* info_;
  const RpcObserver::Families* families_;
  Clock::time_point start_;
  std::string method_, service_, short_method_, peer_;
  bool streaming_ = false, quiet_ = false, finished_ = false;
  prometheus::Gauge* active_ = nullptr;
  std::atomic<std::uint64_t> received_{0}, sent_{0};
};

class Factory final : public grpc::experimental::ServerInterceptorFactoryInterface {
 public:
  explicit Factory(const RpcObserver::Families* f) : families_(f) {}
  grpc::experimental::Interceptor* CreateServerInterceptor(ServerRpcInfo* info) override {
    return new CallInterceptor(info, families_);
  }

 private:
  const RpcObserver::Families* families_;
};

}  // namespace

RpcObserver::RpcObserver(MetricsServer* metrics) {
  if (metrics == nullptr) return;
  prometheus::Registry& r = metrics->registry();
  families_.handled = &prometheus::BuildCounter()
                           .Name("pmon_rpc_handled_total")
                           .Help("RPCs ended, by service, method and status code")
                           .Register(r);
  families_.duration = &prometheus::BuildHistogram()
                            .Name("pmon_rpc_duration_seconds")
                            .Help("RPC duration from arrival to status, seconds")
                            .Register(r);
  families_.received = &prometheus::BuildCounter()
                            .Name("pmon_rpc_messages_received_total")
                            .Help("Request messages received, by service and method")
                            .Register(r);
  families_.sent = &prometheus::BuildCounter()
                        .Name("pmon_rpc_messages_sent_total")
                        .Help("Response messages sent, by service and method")
                        .Register(r);
  families_.active = &prometheus::BuildGauge()
                          .Name("pmon_rpc_active")
                          .Help("RPCs open now (e.g. streams), by service and method")
                          .Register(r);
}

void RpcObserver::Install(grpc::ServerBuilder& builder) {
  std::vector<std::unique_ptr<grpc::experimental::ServerInterceptorFactoryInterface>> f;
  f.push_back(std::make_unique<Factory>(&families_));
  builder.experimental().SetInterceptorCreators(std::move(f));
}

}  // namespace pmon::service
