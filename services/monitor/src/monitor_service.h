#pragma once
// pmon.v1.MonitorService over a MonitorHost. Each handler validates and converts at the edge
// (proto_convert.h), calls the host, and maps its absl::Status onto gRPC (service/status.h);
// the work is the host's. Unary calls and Train run on gRPC's synchronous thread pool, Monitor on
// the callback API (monitor_stream.h) with the service's SliceScheduler for its large batches.

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <cstdint>

#include "pmon/monitor/monitor_host.h"
#include "pmon/service/limits.h"
#include "pmon/v1/monitor.grpc.pb.h"
#include "slice_scheduler.h"

namespace pmon::monitor {

// The bytes of examples all streamed Train calls hold at once (MonitorLimits::max_train_bytes is
// its cap). A Hold is one call's share, given back when the call ends.
class TrainBudget {
 public:
  class Hold {
   public:
    explicit Hold(TrainBudget* b) : budget_(b) {}
    ~Hold() { budget_->held_.fetch_sub(bytes_); }
    Hold(const Hold&) = delete;
    Hold& operator=(const Hold&) = delete;
    // Takes `bytes` more unless the total would pass `max` (then nothing changes).
    bool Add(std::int64_t bytes, std::int64_t max);

   private:
    TrainBudget* budget_;
    std::int64_t bytes_ = 0;
  };
  std::int64_t held() const { return held_.load(); }

 private:
  std::atomic<std::int64_t> held_{0};
};

class MonitorServiceImpl final
    : public v1::MonitorService::WithCallbackMethod_Monitor<v1::MonitorService::Service> {
 public:
  explicit MonitorServiceImpl(MonitorHost* host)
      : host_(host),
        calls_("calls", "--max-calls-per-client", host->config().limits.max_calls_per_client),
        slices_(host->config().limits.slice_workers, host->config().max_streams,
                host->config().limits.slice_nice) {}

  grpc::Status ListPlugins(grpc::ServerContext*, const v1::ListPluginsRequest*,
                           v1::ListPluginsResponse* out) override;
  grpc::Status LoadPlugin(grpc::ServerContext*, const v1::LoadPluginRequest* req,
                          v1::PluginStatus* out) override;
  grpc::Status UnloadPlugin(grpc::ServerContext*, const v1::UnloadPluginRequest* req,
                            v1::UnloadPluginResponse*) override;
  grpc::Status Train(
      grpc::ServerContext* ctx,
      grpc::ServerReaderWriter<v1::TrainProgress, v1::TrainRequest>* stream) override;
  grpc::Status Calibrate(grpc::ServerContext*, const v1::CalibrateRequest* req,
                         v1::CalibrateResponse* out) override;
  grpc::Status GetModel(grpc::ServerContext*, const v1::GetModelRequest* req,
                        v1::GetModelResponse* out) override;
  grpc::Status PutModel(grpc::ServerContext*, const v1::PutModelRequest* req,
                        v1::PluginStatus* out) override;
  grpc::Status Recognize(grpc::ServerContext*, const v1::RecognizeRequest* req,
                         v1::Verdict* out) override;
  grpc::ServerBidiReactor<v1::MonitorRequest, v1::MonitorResponse>* Monitor(
      grpc::CallbackServerContext* ctx) override;
  grpc::Status GetStats(grpc::ServerContext*, const v1::GetStatsRequest*, v1::Stats* out) override;

 private:
  MonitorHost* host_;
  service::CallLimit calls_;  // per client: Train, Recognize, GetModel, PutModel
  TrainBudget train_bytes_;
  SliceScheduler slices_;  // the Monitor streams' large batches (monitor_stream.h)
};

}  // namespace pmon::monitor
