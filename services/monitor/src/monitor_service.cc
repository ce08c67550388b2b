#include "monitor_service.h"

#include "monitor_stream.h"
#include "pmon/framework/dataset.h"
#include "pmon/framework/sensor_batch.h"
#include "pmon/framework/status.h"
#include "pmon/service/status.h"
#include "proto_convert.h"

namespace pmon::monitor {

using service::ToGrpcStatus;

// A per-client call slot (service/limits.h) for this handler, or its RESOURCE_EXHAUSTED.
#define PMON_GRPC_ASSIGN_SLOT(slot, limit, ctx)                                   \
  absl::StatusOr<service::CallLimit::Slot> slot = (limit).Acquire((ctx)->peer()); \
  if (!slot.ok()) return ToGrpcStatus(slot.status())

bool TrainBudget::Hold::Add(std::int64_t bytes, std::int64_t max) {
  std::int64_t now = budget_->held_.load();
  do {
    if (now + bytes > max) return false;
  } while (!budget_->held_.compare_exchange_weak(now, now + bytes));
  bytes_ += bytes;
  return true;
}

grpc::Status MonitorServiceImpl::ListPlugins(grpc::ServerContext*, const v1::ListPluginsRequest*,
                                             v1::ListPluginsResponse* out) {
  for (const PluginReport& p : host_->ListLoaded()) ToProto(p, out->add_loaded());
  for (const auto& n : host_->Available()) out->add_available(n);
  return grpc::Status::OK;
}

grpc::Status MonitorServiceImpl::LoadPlugin(grpc::ServerContext*,
                                            const v1::LoadPluginRequest* req,
                                            v1::PluginStatus* out) {
  auto s = host_->Load(req->name(), req->config());
  if (!s.ok()) return ToGrpcStatus(s.status());
  ToProto(*s, out);
  return grpc::Status::OK;
}

grpc::Status MonitorServiceImpl::UnloadPlugin(grpc::ServerContext*,
                                              const v1::UnloadPluginRequest* req,
                                              v1::UnloadPluginResponse*) {
  return ToGrpcStatus(host_->Unload(req->name()));
}

grpc::Status MonitorServiceImpl::Train(
    grpc::ServerContext* ctx,
    grpc::ServerReaderWriter<v1::TrainProgress, v1::TrainRequest>* stream) {
  PMON_GRPC_ASSIGN_SLOT(slot, calls_, ctx);
  v1::TrainRequest req;
  if (!stream->Read(&req) || !req.has_start()) {
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                        "Train: the first request must be a TrainStart");
  }
  const v1::TrainStart start = req.start();
  if (start.plugin().empty()) {
    return ToGrpcStatus(InvalidField("TrainStart.plugin", "''",
                                     "a loaded plugin (calibration is the Calibrate RPC)"));
  }
  if (absl::Status s = host_->CheckLoaded(start.plugin()); !s.ok()) return ToGrpcStatus(s);
  Dataset dataset;
  TrainBudget::Hold held(&train_bytes_);  // the streamed examples' bytes, until the call ends
  if (!start.dataset_path().empty()) {
    auto d = host_->ReadClientDataset("TrainStart.dataset_path", start.dataset_path());
    if (!d.ok()) return ToGrpcStatus(d.status());
    dataset = std::move(*d);
  } else {
    const TaskModel& task = host_->task();
    dataset.header.set_sample_rate_hz(host_->config().sample_rate_hz);
    dataset.header.set_task(task.name());
    for (int k = 0; k < task.num_events(); ++k) dataset.header.add_event_names(task.event(k).name());
    const MonitorLimits& limits = host_->config().limits;
    while (stream->Read(&req)) {
      if (!req.has_example()) {
        return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                            "Train: only the first request may be a TrainStart");
      }
      if (static_cast<std::int64_t>(dataset.examples.size()) >= limits.max_train_examples) {
        return ToGrpcStatus(absl::ResourceExhaustedError(
            "Train: more than " + std::to_string(limits.max_train_examples) +
            " examples in one call (--max-train-examples = " +
            std::to_string(limits.max_train_examples) + ")"));
      }
      if (!held.Add(static_cast<std::int64_t>(req.example().ByteSizeLong()),
                    limits.max_train_bytes)) {
        return ToGrpcStatus(absl::ResourceExhaustedError(
            "Train: example " + std::to_string(dataset.examples.size()) + " would take the " +
            "examples held by all Train calls past " + std::to_string(limits.max_train_bytes) +
            " bytes (--max-train-bytes = " + std::to_string(limits.max_train_bytes) + ")"));
      }
      if (absl::Status s = ValidateExample(req.example(), dataset.header); !s.ok()) {
        return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT,
                            "example " + std::to_string(dataset.examples.size()) + ": " +
                                std::string(s.message()));
      }
      dataset.examples.push_back(std::move(*req.mutable_example()));
    }
  }
  if (ctx->IsCancelled()) return grpc::Status(grpc::StatusCode::CANCELLED, "cancelled");
  if (dataset.examples.empty()) {
    return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, "Train: no examples");
  }
  v1::TrainProgress received;
  received.set_stage("received");
  received.set_examples(static_cast<int>(dataset.examples.size()));
  received.set_message(std::to_string(dataset.examples.size()) + " examples");
  stream->Write(received);
  auto progress = [&](const TrainStep& step) {
    v1::TrainProgress p;
    ToProto(step, &p);
    stream->Write(p);
  };
  auto done = host_->Train(start.plugin(), dataset, start.save_model(), progress,
                           [ctx] { return ctx->IsCancelled(); });
  if (!done.ok()) return ToGrpcStatus(done.status());
  progress(*done);
  return grpc::Status::OK;
}

grpc::Status MonitorServiceImpl::Calibrate(grpc::ServerContext*, const v1::CalibrateRequest* req,
                                           v1::CalibrateResponse* out) {
  auto r = host_->Calibrate(FromProto(*req));
  if (!r.ok()) return ToGrpcStatus(r.status());
  ToProto(*r, host_->Fusion(), out);
  return grpc::Status::OK;
}

grpc::Status MonitorServiceImpl::GetModel(grpc::ServerContext* ctx, const v1::GetModelRequest* req,
                                          v1::GetModelResponse* out) {
  PMON_GRPC_ASSIGN_SLOT(slot, calls_, ctx);
  auto m = host_->GetModel(req->plugin());
  if (!m.ok()) return ToGrpcStatus(m.status());
  out->set_plugin(req->plugin());
  out->set_model(std::move(*m));
  return grpc::Status::OK;
}

grpc::Status MonitorServiceImpl::PutModel(grpc::ServerContext* ctx, const v1::PutModelRequest* req,
                                          v1::PluginStatus* out) {
  PMON_GRPC_ASSIGN_SLOT(slot, calls_, ctx);
  auto s = host_->PutModel(req->plugin(), req->model(), req->save_model());
  if (!s.ok()) return ToGrpcStatus(s.status());
  ToProto(*s, out);
  return grpc::Status::OK;
}

grpc::Status MonitorServiceImpl::Recognize(grpc::ServerContext* ctx, const v1::RecognizeRequest* req,
                                           v1::Verdict* out) {
  PMON_GRPC_ASSIGN_SLOT(slot, calls_, ctx);
  const std::int64_t t0 = SteadyNowNs();
  const TaskModel& task = host_->task();
  const int state = task.StateIndex(req->state());
  if (state < 0) {
    return ToGrpcStatus(
        InvalidField("state", "'" + req->state() + "'", "a state of task '" + task.name() + "'"));
  }
  if (absl::Status s = ValidateBatch(req->window()); !s.ok()) {
    return ToGrpcStatus(absl::InvalidArgumentError("window: " + std::string(s.message())));
  }
  if (absl::Status s = CheckBatchFrame(req->window(), task); !s.ok()) {
    return ToGrpcStatus(absl::InvalidArgumentError("window: " + std::string(s.message())));
  }
  if (absl::Status s = CheckStampRate(req->window(), host_->config().sample_rate_hz); !s.ok()) {
    return ToGrpcStatus(absl::Status(s.code(), "window: " + std::string(s.message())));
  }
  const int n = req->window().stamp_ns_size();
  if (req->onset_index() < 0 || req->onset_index() >= std::max(n, 1)) {
    return ToGrpcStatus(InvalidField("onset_index", req->onset_index(),
                                     "0 <= onset_index < samples (" + std::to_string(n) + ")"));
  }
  auto stage = host_->MakeStage();
  if (!stage.ok()) return ToGrpcStatus(stage.status());
  if (req->onset_index() < (*stage)->samples_before()) {
    return ToGrpcStatus(
        InvalidField("onset_index", req->onset_index(),
                     ">= " + std::to_string((*stage)->samples_before()) +
                         " (the samples the feature stage reads before the onset)"));
  }
  if (n - req->onset_index() < (*stage)->samples_needed()) {
    return ToGrpcStatus(InvalidField(
        "window.stamp_ns size from onset_index", n - req->onset_index(),
        ">= " + std::to_string((*stage)->samples_needed()) + " (the feature stage's window)"));
  }
  if (absl::Status s = host_->ReadyToRecognize(); !s.ok()) return ToGrpcStatus(s);
  const std::vector<Sample> samples = ToSamples(req->window());
  std::vector<std::shared_ptr<GuardedMonitor>> guards;
  for (const auto& e : host_->Current()->monitors) {
    guards.push_back(std::make_shared<GuardedMonitor>(e.plugin));
  }
  std::vector<double> features(static_cast<std::size_t>((*stage)->frames()) * (*stage)->dim());
  PipelineVerdict v;
  HostFusion fusion;  // the installed fusion, as of this call
  fusion.Refresh(host_->CurrentFusion());
  RecognizeWindow(task, state, samples, req->onset_index(), host_->config().sample_rate_hz,
                  **stage, guards, fusion, features, v);
  const std::int64_t server_ns = SteadyNowNs() - t0;
  host_->Record(v, server_ns, samples);
  ToProto(task, v, server_ns, out);
  return grpc::Status::OK;
}

grpc::ServerBidiReactor<v1::MonitorRequest, v1::MonitorResponse>* MonitorServiceImpl::Monitor(
    grpc::CallbackServerContext* ctx) {
  return new MonitorStream(host_, &slices_, ctx);
}

grpc::Status MonitorServiceImpl::GetStats(grpc::ServerContext*, const v1::GetStatsRequest*,
                                          v1::Stats* out) {
  ToProto(host_->Stats(), host_->task(), out);
  return grpc::Status::OK;
}

}  // namespace pmon::monitor
