#include "pmon/dec/grpc_links.h"

#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>

#include "absl/strings/str_cat.h"
#include "grpcpp/grpcpp.h"
#include "pmon/service/status.h"

namespace pmon::dec {
namespace {

namespace v1 = pmon::v1;

std::chrono::system_clock::time_point Deadline(double s) {
  return std::chrono::system_clock::now() +
         std::chrono::microseconds(static_cast<std::int64_t>(s * 1e6));
}

using service::FromGrpcStatus;

std::shared_ptr<grpc::Channel> Channel(const std::string& address,
                                       const service::ClientSecurity& security) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(64 << 20);
  args.SetMaxSendMessageSize(64 << 20);
  return security.Channel(address, args);
}

// Reads the Monitor stream's responses on its own thread into a queue.
class GrpcMonitorSession final : public MonitorSession {
 public:
  GrpcMonitorSession(v1::MonitorService::Stub* stub, double deadline_s) {
    ctx_.set_deadline(Deadline(deadline_s));
    stream_ = stub->Monitor(&ctx_);
    reader_ = std::thread([this] {
      v1::MonitorResponse r;
      while (stream_->Read(&r)) {
        std::lock_guard<std::mutex> l(mu_);
        queue_.push_back({r, Clock::now()});
        cv_.notify_all();
      }
      std::lock_guard<std::mutex> l(mu_);
      closed_ = true;
      cv_.notify_all();
    });
  }
  ~GrpcMonitorSession() override { (void)Close(); }

  bool Write(const v1::MonitorRequest& r) override { return stream_->Write(r); }

  std::vector<MonitorItem> Drain() override {
    std::lock_guard<std::mutex> l(mu_);
    std::vector<MonitorItem> out(queue_.begin(), queue_.end());
    queue_.clear();
    return out;
  }
  void WaitFor(std::chrono::microseconds wait) override {
    std::unique_lock<std::mutex> l(mu_);
    cv_.wait_for(l, wait, [this] { return !queue_.empty() || closed_; });
  }
  bool closed() override {
    std::lock_guard<std::mutex> l(mu_);
    return closed_;
  }

  absl::Status Close() override {
    if (finished_) return finish_status_;
    finished_ = true;
    stream_->WritesDone();
    // Responses after the half-close are not needed; cancel rather than wait for the server.
    ctx_.TryCancel();
    if (reader_.joinable()) reader_.join();
    grpc::Status s = stream_->Finish();
    if (!s.ok() && s.error_code() != grpc::StatusCode::CANCELLED) {
      finish_status_ = FromGrpcStatus(s, "Monitor stream");
    }
    return finish_status_;
  }

 private:
  grpc::ClientContext ctx_;
  std::unique_ptr<grpc::ClientReaderWriter<v1::MonitorRequest, v1::MonitorResponse>> stream_;
  std::thread reader_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<MonitorItem> queue_;
  bool closed_ = false, finished_ = false;
  absl::Status finish_status_;
};

}  // namespace

GrpcDriverLink::GrpcDriverLink(const std::string& address, double rpc_deadline_s,
                               const service::ClientSecurity& security)
    : stub_(v1::ScorbotService::NewStub(Channel(address, security))),
      deadline_s_(rpc_deadline_s) {}

namespace {
// A unary call with its own deadline; the RPC's status (the caller names the call).
template <typename Request, typename Call>
absl::StatusOr<v1::RobotState> Unary(double deadline_s, const Request& request, Call call) {
  grpc::ClientContext c;
  c.set_deadline(Deadline(deadline_s));
  v1::RobotState st;
  if (grpc::Status s = call(&c, request, &st); !s.ok()) return FromGrpcStatus(s, "");
  return st;
}
}  // namespace

absl::StatusOr<v1::RobotState> GrpcDriverLink::GetState() {
  return Unary(deadline_s_, v1::GetStateRequest(),
               [this](auto* c, const auto& r, auto* st) { return stub_->GetState(c, r, st); });
}
absl::StatusOr<v1::RobotState> GrpcDriverLink::ClearFault() {
  return Unary(deadline_s_, v1::ClearFaultRequest(),
               [this](auto* c, const auto& r, auto* st) { return stub_->ClearFault(c, r, st); });
}
absl::StatusOr<v1::RobotState> GrpcDriverLink::ServoOn() {
  return Unary(deadline_s_, v1::ServoRequest(),
               [this](auto* c, const auto& r, auto* st) { return stub_->ServoOn(c, r, st); });
}
absl::StatusOr<v1::RobotState> GrpcDriverLink::Home() {
  return Unary(deadline_s_, v1::HomeRequest(),
               [this](auto* c, const auto& r, auto* st) { return stub_->Home(c, r, st); });
}
absl::StatusOr<v1::RobotState> GrpcDriverLink::ResetScenario(const v1::ResetScenarioRequest& r) {
  return Unary(deadline_s_, r, [this](auto* c, const auto& q, auto* st) {
    return stub_->ResetScenario(c, q, st);
  });
}

absl::Status GrpcDriverLink::Stream(const v1::Twist2* twist, int samples,
                                    const std::function<bool(v1::ScorbotBatch&)>& on_batch) {
  grpc::ClientContext c;
  c.set_deadline(Deadline(deadline_s_));
  v1::StreamSensorsRequest r;
  r.set_as_fast_as_possible(true);
  r.set_max_samples(static_cast<std::uint64_t>(samples));
  r.set_batch_size(static_cast<std::uint32_t>(samples));
  if (twist != nullptr) *r.mutable_hold()->mutable_twist() = *twist;
  auto reader = stub_->StreamSensors(&c, r);
  v1::ScorbotBatch b;
  while (reader->Read(&b)) {
    if (!on_batch(b)) {
      c.TryCancel();
      while (reader->Read(&b)) {
      }
      (void)reader->Finish();
      return absl::OkStatus();
    }
  }
  return FromGrpcStatus(reader->Finish(), "");
}

void GrpcDriverLink::Abort() {
  grpc::ClientContext c;
  c.set_deadline(Deadline(deadline_s_));
  v1::RobotState st;
  (void)stub_->Abort(&c, v1::AbortRequest(), &st);
}

GrpcMonitorLink::GrpcMonitorLink(const std::string& address,
                                 const service::ClientSecurity& security)
    : stub_(v1::MonitorService::NewStub(Channel(address, security))) {}

std::unique_ptr<MonitorSession> GrpcMonitorLink::Open(double deadline_s) {
  return std::make_unique<GrpcMonitorSession>(stub_.get(), deadline_s);
}

}  // namespace pmon::dec
