#include "pmon/scorbot/server.h"

#include <algorithm>
#include <functional>
#include <iostream>
#include <vector>

#include "absl/strings/str_cat.h"
#include "grpcpp/server_builder.h"
#include "pmon/framework/sensor_batch.h"
#include "pmon/framework/status.h"
#include "pmon/service/serve.h"
#include "pmon/service/status.h"
#include "pmon/scorbot/replay_backend.h"
#ifdef PMON_SCORBOT_HAVE_SIM
#include "pmon/scorbot/sim_backend.h"
#endif

namespace pmon::scorbot {

using grpc::ServerContext;
using service::ToGrpcStatus;

namespace {

// How long a real-time subscriber waits for a batch before it checks for cancellation.
constexpr std::chrono::milliseconds kReadSlice{100};

grpc::Status NewEpisode() {
  return grpc::Status(grpc::StatusCode::ABORTED,
                      "ResetScenario restarted the clock; open a new stream");
}

grpc::Status Exhausted() {
  return grpc::Status(grpc::StatusCode::OUT_OF_RANGE,
                      "the replay log is exhausted (ResetScenario restarts it)");
}

// A caller's id for the point-move lease (driver.h): its connection, never 0.
std::uint64_t ClientOf(const ServerContext* ctx) {
  return std::hash<std::string>{}(ctx->peer()) | 1;
}

grpc::Status WithState(const absl::Status& st, const Driver& d, pmon::v1::RobotState* out) {
  if (st.ok()) *out = d.GetState();
  return ToGrpcStatus(st);
}

}  // namespace

void FillBatch(std::span<const StepRecord> records, const TaskModel& task, int* previous_state,
               pmon::v1::ScorbotBatch* out) {
  // Field by field: ScorbotBatch::Clear() would delete the SensorBatch with its capacity.
  pmon::v1::SensorBatch* b = out->mutable_batch();
  ClearSamples(b);
  out->clear_contact_state();
  out->clear_transitions();
  out->set_dropped(0);
  if (b->frame_id() != kFrameId) b->set_frame_id(kFrameId);
  bool motion = false;
  for (const StepRecord& r : records) motion = motion || r.sample.has_motion();
  auto name = [&](int s) -> const std::string& {
    static const std::string kNone;
    return s >= 0 ? task.state(s).name() : kNone;
  };
  for (std::size_t i = 0; i < records.size(); ++i) {
    const StepRecord& r = records[i];
    AppendSample(r.sample, motion, b);
    out->add_contact_state(r.contact_state);
    if (*previous_state != -2 && r.contact_state != *previous_state) {
      auto* t = out->add_transitions();
      t->set_index(static_cast<std::uint32_t>(i));
      t->set_stamp_ns(r.sample.stamp_ns);
      t->set_from(name(*previous_state));
      t->set_to(name(r.contact_state));
    }
    *previous_state = r.contact_state;
  }
  if (!records.empty()) {
    out->set_state(ToProto(records.back().state));
    out->set_mode(records.back().mode);
    out->set_contact_state_name(name(records.back().contact_state));
  }
}

grpc::Status ScorbotServiceImpl::GetState(ServerContext* ctx, const pmon::v1::GetStateRequest*,
                                          pmon::v1::RobotState* out) {
  driver_->Heard(ClientOf(ctx));
  *out = driver_->GetState();
  out->set_clock_overruns(clock_->overruns());
  return grpc::Status::OK;
}

grpc::Status ScorbotServiceImpl::Home(ServerContext*, const pmon::v1::HomeRequest*,
                                      pmon::v1::RobotState* out) {
  return WithState(driver_->Home(), *driver_, out);
}

grpc::Status ScorbotServiceImpl::ServoOn(ServerContext*, const pmon::v1::ServoRequest*,
                                         pmon::v1::RobotState* out) {
  return WithState(driver_->ServoOn(), *driver_, out);
}

grpc::Status ScorbotServiceImpl::ServoOff(ServerContext*, const pmon::v1::ServoRequest*,
                                          pmon::v1::RobotState* out) {
  return WithState(driver_->ServoOff(), *driver_, out);
}

grpc::Status ScorbotServiceImpl::MoveTo(ServerContext* ctx, const pmon::v1::MoveToRequest* r,
                                        pmon::v1::RobotState* out) {
  return WithState(driver_->MoveTo(*r, ClientOf(ctx)), *driver_, out);
}

grpc::Status ScorbotServiceImpl::Abort(ServerContext*, const pmon::v1::AbortRequest*,
                                       pmon::v1::RobotState* out) {
  return WithState(driver_->Abort(), *driver_, out);
}

grpc::Status ScorbotServiceImpl::ClearFault(ServerContext*, const pmon::v1::ClearFaultRequest*,
                                            pmon::v1::RobotState* out) {
  return WithState(driver_->ClearFault(), *driver_, out);
}

grpc::Status ScorbotServiceImpl::ResetScenario(ServerContext*,
                                               const pmon::v1::ResetScenarioRequest* r,
                                               pmon::v1::RobotState* out) {
  return WithState(driver_->Reset(*r), *driver_, out);
}

grpc::Status ScorbotServiceImpl::InjectFault(ServerContext*, const pmon::v1::InjectFaultRequest* r,
                                             pmon::v1::InjectFaultResponse* out) {
  if (absl::Status st = driver_->InjectFault(*r); !st.ok()) return ToGrpcStatus(st);
  const pmon::v1::RobotState state = driver_->GetState();
  for (const auto& d : state.injected_faults()) out->add_active(d);
  return grpc::Status::OK;
}

grpc::Status ScorbotServiceImpl::ClearInjectedFaults(ServerContext*,
                                                     const pmon::v1::ClearInjectedFaultsRequest*,
                                                     pmon::v1::InjectFaultResponse*) {
  driver_->ClearInjectedFaults();
  return grpc::Status::OK;
}

grpc::Status ScorbotServiceImpl::StreamVelocity(ServerContext* ctx,
                                                grpc::ServerReader<pmon::v1::VelocityCommand>* in,
                                                pmon::v1::StreamVelocityResponse* out) {
  const std::uint64_t owner = NewOwner();
  pmon::v1::VelocityCommand cmd;
  std::uint64_t accepted = 0;
  while (in->Read(&cmd)) {
    if (absl::Status st = driver_->SetVelocity(owner, cmd.twist()); !st.ok()) {
      driver_->ReleaseVelocity(owner, pmon::v1::STOP_REASON_BAD_COMMAND);
      return ToGrpcStatus(
          absl::Status(st.code(), absl::StrCat("command ", accepted, ": ", st.message())));
    }
    ++accepted;
  }
  driver_->ReleaseVelocity(owner, pmon::v1::STOP_REASON_STREAM_CLOSED);
  out->set_commands(accepted);
  *out->mutable_state() = driver_->GetState();
  if (ctx->IsCancelled()) return grpc::Status(grpc::StatusCode::CANCELLED, "client cancelled");
  return grpc::Status::OK;
}

grpc::Status ScorbotServiceImpl::StreamSensors(ServerContext* ctx,
                                               const pmon::v1::StreamSensorsRequest* r,
                                               grpc::ServerWriter<pmon::v1::ScorbotBatch>* w) {
  if (r->batch_size() > kMaxBatchSize) {
    return ToGrpcStatus(
        InvalidField("StreamSensorsRequest.batch_size", r->batch_size(),
                     absl::StrCat("<= ", kMaxBatchSize, " (0 means ", kDefaultBatchSize, ")")));
  }
  if (r->as_fast_as_possible() && r->max_samples() == 0) {
    return ToGrpcStatus(
        InvalidField("StreamSensorsRequest.max_samples", 0, "> 0 when as_fast_as_possible is set"));
  }
  if (r->has_hold() && !r->as_fast_as_possible()) {
    return ToGrpcStatus(absl::InvalidArgumentError(
        "StreamSensorsRequest.hold: only with as_fast_as_possible (real-time clients stream "
        "VelocityCommand instead)"));
  }
  absl::StatusOr<service::CallLimit::Slot> slot = sensor_streams_.Acquire();
  if (!slot.ok()) return ToGrpcStatus(slot.status());
  const std::size_t batch = r->batch_size() == 0 ? kDefaultBatchSize : r->batch_size();
  std::vector<StepRecord> records(batch);
  pmon::v1::ScorbotBatch msg;
  int previous_state = -2;
  std::uint64_t remaining = r->max_samples() == 0 ? UINT64_MAX : r->max_samples();
  const TaskModel& task = driver_->task();
  const std::uint64_t owner = NewOwner();
  const std::uint64_t client = ClientOf(ctx);

  const bool owns_clock = r->as_fast_as_possible() || clock_->mode() == ClockMode::kOnDemand;
  if (!owns_clock) {
    // A subscriber of the real-time ticker.
    CellClock::Cursor cursor = clock_->Subscribe();
    std::uint64_t dropped_total = 0;
    std::size_t filled = 0;
    while (remaining > 0) {
      if (ctx->IsCancelled()) return grpc::Status(grpc::StatusCode::CANCELLED, "client cancelled");
      const std::size_t want = std::min<std::uint64_t>(batch, remaining);
      int n = 0;
      std::uint64_t dropped = 0;
      const auto result =
          clock_->Read(&cursor, std::span(records).subspan(filled, want - filled), want - filled,
                       std::chrono::steady_clock::now() + kReadSlice, &n, &dropped);
      filled += n;
      dropped_total += dropped;
      const bool flush = filled == want || (result != CellClock::ReadResult::kOk &&
                                            result != CellClock::ReadResult::kTimeout && filled);
      if (flush) {
        FillBatch(std::span(records).first(filled), task, &previous_state, &msg);
        msg.set_dropped(dropped_total);
        dropped_total = 0;
        if (!w->Write(msg)) return grpc::Status(grpc::StatusCode::CANCELLED, "client went away");
        driver_->Heard(client);
        remaining -= filled;
        filled = 0;
      }
      if (result == CellClock::ReadResult::kNewEpisode) return NewEpisode();
      if (result == CellClock::ReadResult::kExhausted) return Exhausted();
    }
    return grpc::Status::OK;
  }

  if (absl::Status st = clock_->Acquire(owner); !st.ok()) return ToGrpcStatus(st);
  struct Releaser {
    CellClock* c;
    Driver* d;
    std::uint64_t o;
    bool held;
    ~Releaser() {
      if (held) d->ReleaseVelocity(o, pmon::v1::STOP_REASON_STREAM_CLOSED);
      c->Release(o);
    }
  } releaser{clock_, driver_, owner, r->has_hold()};
  if (r->has_hold()) {
    if (absl::Status st = driver_->SetVelocity(owner, r->hold().twist()); !st.ok()) {
      return ToGrpcStatus(
          absl::Status(st.code(), absl::StrCat("StreamSensorsRequest.hold: ", st.message())));
    }
  }
  const HeldTwist hold{owner};
  const HeldTwist* held = r->has_hold() ? &hold : nullptr;
  const std::uint64_t episode = driver_->episode();
  auto next = std::chrono::steady_clock::now();
  while (remaining > 0) {
    if (ctx->IsCancelled()) return grpc::Status(grpc::StatusCode::CANCELLED, "client cancelled");
    const std::size_t want = std::min<std::uint64_t>(batch, remaining);
    std::size_t made = 0;
    if (r->as_fast_as_possible()) {
      made = clock_->StepOwned(owner, std::span(records).first(want), held, episode);
    } else {
      // On-demand clock, real-time pacing: one sample per period.
      for (; made < want; ++made) {
        if (clock_->StepOwned(owner, std::span(records).subspan(made, 1), held, episode) != 1) {
          break;
        }
        next += std::chrono::nanoseconds(driver_->sample_period_ns());
        const auto now = std::chrono::steady_clock::now();
        if (now - next > CellClock::kMaxLag) next = now;  // stalled: resynchronise, no burst
        std::this_thread::sleep_until(next);
      }
    }
    if (made > 0) {
      FillBatch(std::span(records).first(made), task, &previous_state, &msg);
      if (!w->Write(msg)) return grpc::Status(grpc::StatusCode::CANCELLED, "client went away");
      driver_->Heard(client);
      remaining -= made;
    }
    if (made < want) {
      if (driver_->episode() != episode) return NewEpisode();
      return Exhausted();
    }
  }
  return grpc::Status::OK;
}

absl::StatusOr<std::unique_ptr<ScorbotServer>> ScorbotServer::Start(
    std::unique_ptr<Driver> driver, ClockMode clock, const std::string& listen,
    const service::SecurityOptions& security, const service::MetricsOptions& metrics,
    ServiceLimits limits) {
  PMON_ASSIGN_OR_RETURN(service::ServerSecurity sec,
                        service::MakeServerSecurity(security, listen, "pmon-scorbot"));
  std::unique_ptr<ScorbotServer> s(new ScorbotServer());
  s->driver_ = std::move(driver);
  PMON_RETURN_IF_ERROR(s->driver_->Boot());
  s->clock_ = std::make_unique<CellClock>(s->driver_.get(), clock);
  s->service_ = std::make_unique<ScorbotServiceImpl>(s->driver_.get(), s->clock_.get(), limits);
  if (!metrics.listen.empty()) {
    PMON_ASSIGN_OR_RETURN(s->metrics_, service::MetricsServer::Start(metrics.listen));
    AddDriverMetrics(*s->metrics_, *s->driver_);
  }
  s->observer_ = std::make_unique<service::RpcObserver>(s->metrics_.get());
  service::EnableHealthAndReflection();
  grpc::ServerBuilder builder;
  builder.AddListeningPort(listen, sec.credentials, &s->port_);
  builder.RegisterService(s->service_.get());
  s->observer_->Install(builder);
  s->server_ = builder.BuildAndStart();
  if (s->server_ == nullptr || s->port_ == 0) {
    return absl::UnavailableError(absl::StrCat("--listen = ", listen, ": cannot bind"));
  }
  s->address_ = service::BoundAddress(listen, s->port_);
  service::SetServing(s->server_.get(), {"pmon.v1.ScorbotService"}, true);
  return s;
}

ScorbotServer::~ScorbotServer() { Shutdown(); }

void ScorbotServer::Shutdown() {
  if (server_ != nullptr) {
    // Streams that never end on their own (real-time sensor streams) are cut after a grace time.
    server_->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(1));
    server_->Wait();
    server_.reset();
  }
}

void ScorbotServer::Wait() {
  if (server_ != nullptr) server_->Wait();
}

absl::StatusOr<std::unique_ptr<Backend>> MakeBackend(const RunOptions& o) {
  PMON_ASSIGN_OR_RETURN(TaskModel task, TaskModel::FromTextFile(o.task));
  if (o.backend == "replay") {
    if (o.replay.empty()) {
      return absl::InvalidArgumentError(
          "--replay: required with --backend replay (a .pmds or CSV file)");
    }
    PMON_ASSIGN_OR_RETURN(auto b, ReplayBackend::Open(o.replay, std::move(task)));
    return std::unique_ptr<Backend>(std::move(b));
  }
  if (o.backend == "sim") {
#ifdef PMON_SCORBOT_HAVE_SIM
    const sim::CellOptions cell;
    if (o.driver.max_linear_speed > cell.control.max_speed) {
      return InvalidField(
          "--max-speed", o.driver.max_linear_speed,
          absl::StrCat("<= ", cell.control.max_speed, " m/s (the sim cell's limit)"));
    }
    if (o.driver.max_angular_speed > cell.control.max_rate) {
      return InvalidField(
          "--max-angular-speed", o.driver.max_angular_speed,
          absl::StrCat("<= ", cell.control.max_rate, " rad/s (the sim cell's limit)"));
    }
    PMON_ASSIGN_OR_RETURN(auto b, SimBackend::Create(std::move(task), cell));
    return std::unique_ptr<Backend>(std::move(b));
#else
    return absl::UnimplementedError(
        "--backend = sim: this build has no pmon_sim (the MuJoCo cell); use --backend replay");
#endif
  }
  return InvalidField("--backend", o.backend, "one of sim, replay");
}

absl::Status RunServer(const RunOptions& o) {
  PMON_RETURN_IF_ERROR(o.driver.Validate());
  PMON_ASSIGN_OR_RETURN(auto backend, MakeBackend(o));
  const service::StopSignals stop;  // before the server's threads exist
  PMON_ASSIGN_OR_RETURN(auto server,
                        ScorbotServer::Start(std::make_unique<Driver>(std::move(backend), o.driver),
                                             o.clock, o.listen, o.security, o.metrics, o.limits));
  service::ServeUntilStopped(stop, "pmon-scorbot", server->address(), [&] { server->Shutdown(); });
  return absl::OkStatus();
}

}  // namespace pmon::scorbot
