// The gRPC service in-process on 127.0.0.1:0, with the replay back end: every call has a deadline.
#include "pmon/scorbot/server.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <random>
#include <thread>

#include "absl/strings/str_cat.h"
#include "grpcpp/client_context.h"
#include "grpcpp/create_channel.h"
#include "pmon/scorbot/replay_backend.h"

namespace pmon::scorbot {
namespace {

using pmon::v1::ScorbotService;

// Long enough that a stream of it cannot fit in gRPC's flow-control window (OneStreamHolds…).
constexpr int kLogSamples = 100'000;
constexpr auto kDeadline = std::chrono::seconds(10);

TaskModel LoadTask() {
  auto t = TaskModel::FromTextFile("tasks/l_shape_planar.textproto");
  EXPECT_TRUE(t.ok()) << t.status();
  return *std::move(t);
}

class ScorbotServerTest : public ::testing::TestWithParam<ClockMode> {
 protected:
  void SetUp() override {
    std::mt19937_64 rng(42);
    std::normal_distribution<double> g(0.0, 3.0);
    samples_.resize(kLogSamples);
    states_.resize(kLogSamples);
    for (int i = 0; i < kLogSamples; ++i) {
      for (double& v : samples_[i].wrench) v = g(rng);
      samples_[i].motion = {0.01 * i, 0.1, 0.0, 0.0, 0.0, 0.0};
      states_[i] = (i / 300) % 3;  // g1, g2, g3 in runs of 300
    }
    auto b = ReplayBackend::FromSamples(LoadTask(), samples_, states_);
    ASSERT_TRUE(b.ok());
    DriverOptions o;
    o.watchdog_timeout_s = 0.05;
    auto s =
        ScorbotServer::Start(std::make_unique<Driver>(*std::move(b), o), GetParam(), "127.0.0.1:0");
    ASSERT_TRUE(s.ok()) << s.status();
    server_ = *std::move(s);
    stub_ = ScorbotService::NewStub(
        grpc::CreateChannel(server_->address(), grpc::InsecureChannelCredentials()));
  }

  std::unique_ptr<grpc::ClientContext> Ctx() {
    auto c = std::make_unique<grpc::ClientContext>();
    c->set_deadline(std::chrono::system_clock::now() + kDeadline);
    return c;
  }

  pmon::v1::RobotState State() {
    pmon::v1::RobotState s;
    EXPECT_TRUE(stub_->GetState(Ctx().get(), {}, &s).ok());
    return s;
  }

  // Streams `n` samples as fast as possible; returns the batches.
  std::vector<pmon::v1::ScorbotBatch> Fast(std::uint64_t n, grpc::Status* status,
                                           std::uint32_t batch = 25) {
    pmon::v1::StreamSensorsRequest r;
    r.set_as_fast_as_possible(true);
    r.set_max_samples(n);
    r.set_batch_size(batch);
    auto ctx = Ctx();
    auto reader = stub_->StreamSensors(ctx.get(), r);
    std::vector<pmon::v1::ScorbotBatch> out;
    pmon::v1::ScorbotBatch b;
    while (reader->Read(&b)) out.push_back(b);
    *status = reader->Finish();
    return out;
  }

  void ServoOnAndHome() {
    pmon::v1::RobotState s;
    ASSERT_TRUE(stub_->ServoOn(Ctx().get(), {}, &s).ok());
    ASSERT_TRUE(stub_->Home(Ctx().get(), {}, &s).ok());
    EXPECT_EQ(s.state(), pmon::v1::DRIVER_STATE_HOMING);
    grpc::Status st;
    Fast(1, &st);  // homing completes at the replay's next sample
    ASSERT_TRUE(st.ok()) << st.error_message();
    ASSERT_EQ(State().state(), pmon::v1::DRIVER_STATE_READY);
  }

  std::vector<Sample> samples_;
  std::vector<int> states_;
  std::unique_ptr<ScorbotServer> server_;
  std::unique_ptr<ScorbotService::Stub> stub_;
};

TEST_P(ScorbotServerTest, BadCommandsGetClearErrorsAndTheServerKeepsServing) {
  pmon::v1::RobotState s;
  pmon::v1::MoveToRequest move;
  move.mutable_target()->set_y(0.1);
  move.set_speed(0.05);
  grpc::Status st = stub_->MoveTo(Ctx().get(), move, &s);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_EQ(st.error_message(),
            "StartMotion refused in state UNHOMED: the arm is not homed (call Home)");
  EXPECT_EQ(State().state(), pmon::v1::DRIVER_STATE_UNHOMED);

  ServoOnAndHome();

  {
    auto ctx = Ctx();
    pmon::v1::StreamVelocityResponse resp;
    auto w = stub_->StreamVelocity(ctx.get(), &resp);
    pmon::v1::VelocityCommand c;
    c.mutable_twist()->set_vx(0.01);
    ASSERT_TRUE(w->Write(c));
    c.mutable_twist()->set_vy(std::nan(""));
    w->Write(c);
    w->WritesDone();
    st = w->Finish();
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_EQ(st.error_message(),
              "command 1: VelocityCommand.twist.vy = nan. Violated constraint: finite");
  }
  s = State();
  EXPECT_EQ(s.state(), pmon::v1::DRIVER_STATE_READY);
  // With the on-demand clock nothing ran between the two commands; in real time the 50 ms
  // watchdog may have stopped the arm first on a loaded machine.
  if (GetParam() == ClockMode::kOnDemand) {
    EXPECT_EQ(s.last_stop(), pmon::v1::STOP_REASON_BAD_COMMAND);
  }

  move.mutable_target()->set_y(2.0);
  st = stub_->MoveTo(Ctx().get(), move, &s);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::OUT_OF_RANGE);
  double min_y = 1e9, max_y = -1e9;
  for (const auto& body : server_->driver().task().proto().fixture()) {
    for (const auto& v : body.vertices()) {
      min_y = std::min(min_y, v.p().y());
      max_y = std::max(max_y, v.p().y());
    }
  }
  EXPECT_EQ(st.error_message(),
            absl::StrCat("MoveToRequest.target.y = 2. Violated constraint: in [", min_y, ", ",
                         max_y + ReplayBackend::kWorkspaceHeight, "] m (workspace)"));

  pmon::v1::ResetScenarioRequest reset;
  (*reset.mutable_scenario()->mutable_extra())["gravity"] = 0.0;
  st = stub_->ResetScenario(Ctx().get(), reset, &s);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(st.error_message(),
            "scenario.extra[\"gravity\"] = 0. Violated constraint: a key the back end knows "
            "(replay knows none)");

  pmon::v1::InjectFaultRequest fault;
  fault.set_kind(pmon::v1::FAULT_KIND_SPIKE);
  fault.set_magnitude(-1.0);
  fault.set_period_samples(1);
  pmon::v1::InjectFaultResponse fr;
  st = stub_->InjectFault(Ctx().get(), fault, &fr);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(st.error_message(),
            "InjectFaultRequest.magnitude = -1. Violated constraint: finite and > 0");

  pmon::v1::StreamSensorsRequest big;
  big.set_batch_size(501);
  {
    auto ctx = Ctx();
    auto reader = stub_->StreamSensors(ctx.get(), big);
    pmon::v1::ScorbotBatch b;
    EXPECT_FALSE(reader->Read(&b));
    st = reader->Finish();
    EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_EQ(st.error_message(),
              "StreamSensorsRequest.batch_size = 501. Violated constraint: <= 500 (0 means 25)");
  }
  Fast(0, &st);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(st.error_message(),
            "StreamSensorsRequest.max_samples = 0. Violated constraint: > 0 when "
            "as_fast_as_possible is set");

  // Still serving, and still homed.
  s = State();
  EXPECT_EQ(s.state(), pmon::v1::DRIVER_STATE_READY);
  EXPECT_TRUE(s.homed());
  EXPECT_EQ(s.backend(), "replay");
}

TEST_P(ScorbotServerTest, ReplayReproducesTheRecordedSamplesExactly) {
  pmon::v1::RobotState s;
  ASSERT_TRUE(stub_->ResetScenario(Ctx().get(), {}, &s).ok());
  grpc::Status st;
  const auto batches = Fast(kLogSamples, &st, 25);
  // In real time the ticker may have played some samples first: the stream then reaches the
  // log's end before kLogSamples and says so.
  if (GetParam() == ClockMode::kOnDemand || st.ok()) {
    ASSERT_TRUE(st.ok()) << st.error_message();
  } else {
    ASSERT_EQ(st.error_code(), grpc::StatusCode::OUT_OF_RANGE) << st.error_message();
  }
  // In real-time mode the ticker may have played a few samples between the reset and the stream;
  // the stamps say which recorded sample each one is.
  ASSERT_FALSE(batches.empty());
  const std::int64_t first = batches[0].batch().stamp_ns(0) / kSamplePeriodNs;
  if (GetParam() == ClockMode::kOnDemand) {
    EXPECT_EQ(first, 0);
  }
  std::int64_t k = first;
  int transitions = 0;
  for (const auto& b : batches) {
    const auto& c = b.batch();
    ASSERT_EQ(c.fx_size(), c.stamp_ns_size());
    ASSERT_EQ(c.x_size(), c.stamp_ns_size());
    ASSERT_EQ(b.contact_state_size(), c.stamp_ns_size());
    for (int i = 0; i < c.stamp_ns_size(); ++i, ++k) {
      ASSERT_EQ(c.stamp_ns(i), k * kSamplePeriodNs);
      ASSERT_EQ(c.fx(i), samples_[k].wrench[kFx]) << k;
      ASSERT_EQ(c.fy(i), samples_[k].wrench[kFy]) << k;
      ASSERT_EQ(c.fz(i), samples_[k].wrench[kFz]) << k;
      ASSERT_EQ(c.tx(i), samples_[k].wrench[kTx]) << k;
      ASSERT_EQ(c.ty(i), samples_[k].wrench[kTy]) << k;
      ASSERT_EQ(c.tz(i), samples_[k].wrench[kTz]) << k;
      ASSERT_EQ(c.x(i), samples_[k].motion[kPx]) << k;
      ASSERT_EQ(b.contact_state(i), states_[k]) << k;
    }
    for (const auto& t : b.transitions()) {
      const std::int64_t at = t.stamp_ns() / kSamplePeriodNs;
      EXPECT_EQ(at % 300, 0) << at;
      EXPECT_EQ(t.to(), "g" + std::to_string(states_[at] + 1));
      EXPECT_EQ(t.from(), "g" + std::to_string(states_[at - 1] + 1));
      ++transitions;
    }
  }
  EXPECT_EQ(k, kLogSamples);
  EXPECT_EQ(transitions, (kLogSamples - 1) / 300 - first / 300);
  // The log is exhausted: a further stream says so.
  Fast(10, &st);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::OUT_OF_RANGE);
  EXPECT_EQ(st.error_message(), "the replay log is exhausted (ResetScenario restarts it)");
  pmon::v1::ResetScenarioRequest again;
  again.set_replay_start(1990);
  ASSERT_TRUE(stub_->ResetScenario(Ctx().get(), again, &s).ok());
  EXPECT_EQ(s.samples(), 0u);
}

TEST_P(ScorbotServerTest, InjectedFaultsShowInTheStream) {
  pmon::v1::RobotState s;
  ASSERT_TRUE(stub_->ResetScenario(Ctx().get(), {}, &s).ok());
  pmon::v1::InjectFaultRequest drop;
  drop.set_kind(pmon::v1::FAULT_KIND_DROPOUT);
  drop.add_axes("fy");
  pmon::v1::InjectFaultRequest sat;
  sat.set_kind(pmon::v1::FAULT_KIND_SATURATION);
  sat.add_axes("fx");
  sat.set_magnitude(1.0);
  pmon::v1::InjectFaultResponse r;
  ASSERT_TRUE(stub_->InjectFault(Ctx().get(), drop, &r).ok());
  ASSERT_TRUE(stub_->InjectFault(Ctx().get(), sat, &r).ok());
  ASSERT_EQ(r.active_size(), 2);
  EXPECT_EQ(r.active(1), "FAULT_KIND_SATURATION on fx at ±1");
  grpc::Status st;
  const auto batches = Fast(100, &st);
  ASSERT_TRUE(st.ok());
  for (const auto& b : batches) {
    for (int i = 0; i < b.batch().stamp_ns_size(); ++i) {
      const std::int64_t k = b.batch().stamp_ns(i) / kSamplePeriodNs;
      EXPECT_TRUE(std::isnan(b.batch().fy(i)));
      EXPECT_EQ(b.batch().fx(i), std::clamp(samples_[k].wrench[kFx], -1.0, 1.0));
      EXPECT_EQ(b.batch().fz(i), samples_[k].wrench[kFz]);
    }
  }
  ASSERT_TRUE(stub_->ClearInjectedFaults(Ctx().get(), {}, &r).ok());
  EXPECT_EQ(State().injected_faults_size(), 0);
}

TEST_P(ScorbotServerTest, WatchdogStopsTheArmWhenCommandsStop) {
  ServoOnAndHome();
  auto ctx = Ctx();
  pmon::v1::StreamVelocityResponse resp;
  auto w = stub_->StreamVelocity(ctx.get(), &resp);
  pmon::v1::VelocityCommand c;
  c.mutable_twist()->set_vx(0.01);
  ASSERT_TRUE(w->Write(c));
  // Wait (bounded) until the server has taken the command.
  for (int i = 0; i < 500 && State().velocity_commands() == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ASSERT_EQ(State().velocity_commands(), 1u);
  // Let the cell run 0.2 s (4 watchdog timeouts) with no further command.
  pmon::v1::StreamSensorsRequest r;
  r.set_max_samples(100);
  if (GetParam() == ClockMode::kOnDemand) r.set_as_fast_as_possible(true);
  {
    auto sctx = Ctx();
    auto reader = stub_->StreamSensors(sctx.get(), r);
    pmon::v1::ScorbotBatch b;
    while (reader->Read(&b)) {
    }
    ASSERT_TRUE(reader->Finish().ok());
    EXPECT_EQ(b.state(), pmon::v1::DRIVER_STATE_READY);
  }
  auto s = State();
  EXPECT_EQ(s.state(), pmon::v1::DRIVER_STATE_READY);
  EXPECT_EQ(s.last_stop(), pmon::v1::STOP_REASON_WATCHDOG);
  EXPECT_EQ(s.watchdog_trips(), 1u);
  w->WritesDone();
  ASSERT_TRUE(w->Finish().ok());
  EXPECT_EQ(resp.commands(), 1u);
}

TEST_P(ScorbotServerTest, HeldTwistKeepsTheArmMovingForTheWholeStream) {
  ServoOnAndHome();
  pmon::v1::StreamSensorsRequest r;
  r.set_as_fast_as_possible(true);
  r.set_max_samples(500);
  r.mutable_hold()->mutable_twist()->set_vy(-0.01);
  auto ctx = Ctx();
  auto reader = stub_->StreamSensors(ctx.get(), r);
  pmon::v1::ScorbotBatch b;
  int n = 0;
  while (reader->Read(&b)) {
    EXPECT_EQ(b.state(), pmon::v1::DRIVER_STATE_MOVING);
    EXPECT_EQ(b.mode(), pmon::v1::MOTION_MODE_VELOCITY);
    n += b.batch().stamp_ns_size();
  }
  ASSERT_TRUE(reader->Finish().ok());
  EXPECT_EQ(n, 500);
  auto s = State();
  EXPECT_EQ(s.state(), pmon::v1::DRIVER_STATE_READY);
  EXPECT_EQ(s.last_stop(), pmon::v1::STOP_REASON_STREAM_CLOSED);
  EXPECT_EQ(s.watchdog_trips(), 0u);
}

TEST_P(ScorbotServerTest, OneStreamHoldsTheClockAtATime) {
  pmon::v1::StreamSensorsRequest r;
  r.set_as_fast_as_possible(true);
  r.set_max_samples(kLogSamples);
  r.set_batch_size(1);
  auto ctx = Ctx();
  auto reader = stub_->StreamSensors(ctx.get(), r);
  pmon::v1::ScorbotBatch b;
  ASSERT_TRUE(reader->Read(&b));  // the first stream holds the clock now
  grpc::Status st;
  Fast(10, &st);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  ctx->TryCancel();
  while (reader->Read(&b)) {
  }
  reader->Finish();
}

// Issue 17: sensor streams are capped (each holds a server thread); the one beyond the cap is
// RESOURCE_EXHAUSTED naming the flag, and a slot is free again once a stream ends.
TEST_P(ScorbotServerTest, SensorStreamsBeyondTheCapAreRefused) {
  auto b = ReplayBackend::FromSamples(LoadTask(), samples_, states_);
  ASSERT_TRUE(b.ok());
  ServiceLimits limits;
  limits.max_sensor_streams = 1;
  auto capped = ScorbotServer::Start(std::make_unique<Driver>(*std::move(b), DriverOptions{}),
                                     GetParam(), "127.0.0.1:0", {}, {}, limits);
  ASSERT_TRUE(capped.ok()) << capped.status();
  auto stub = ScorbotService::NewStub(
      grpc::CreateChannel((*capped)->address(), grpc::InsecureChannelCredentials()));
  pmon::v1::StreamSensorsRequest r;  // real time, until cancelled
  auto ctx = Ctx();
  auto first = stub->StreamSensors(ctx.get(), r);
  pmon::v1::ScorbotBatch batch;
  ASSERT_TRUE(first->Read(&batch));  // it holds the slot now
  pmon::v1::StreamSensorsRequest ten;
  ten.set_max_samples(10);
  auto read_all = [&] {
    auto c = Ctx();
    auto reader = stub->StreamSensors(c.get(), ten);
    pmon::v1::ScorbotBatch x;
    while (reader->Read(&x)) {
    }
    return reader->Finish();
  };
  const grpc::Status refused = read_all();
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_EQ(refused.error_message(), "1 sensor streams already open (--max-sensor-streams = 1)");
  ctx->TryCancel();
  while (first->Read(&batch)) {
  }
  first->Finish();
  grpc::Status again;
  for (int i = 0; i < 100; ++i) {  // the first stream's handler returns within a read slice
    again = read_all();
    if (again.error_code() != grpc::StatusCode::RESOURCE_EXHAUSTED) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_TRUE(again.ok()) << again.error_message();
}

TEST_P(ScorbotServerTest, RealTimeStreamIsPacedAtTheSensorRate) {
  pmon::v1::StreamSensorsRequest r;
  r.set_max_samples(100);
  auto ctx = Ctx();
  const auto t0 = std::chrono::steady_clock::now();
  auto reader = stub_->StreamSensors(ctx.get(), r);
  pmon::v1::ScorbotBatch b;
  std::vector<std::int64_t> stamps;
  while (reader->Read(&b)) {
    EXPECT_EQ(b.dropped(), 0u);
    EXPECT_EQ(b.batch().stamp_ns_size(), 25);
    stamps.insert(stamps.end(), b.batch().stamp_ns().begin(), b.batch().stamp_ns().end());
  }
  ASSERT_TRUE(reader->Finish().ok());
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(stamps.size(), 100u);
  for (std::size_t i = 1; i < stamps.size(); ++i)
    ASSERT_EQ(stamps[i] - stamps[i - 1], kSamplePeriodNs);
  // 100 samples at 500 Hz cannot arrive in less than 99 periods (a lower bound, not a speed test).
  EXPECT_GE(elapsed, 99 * 2e-3);
}

TEST_P(ScorbotServerTest, ResetDuringARealTimeStreamEndsItWithAborted) {
  pmon::v1::StreamSensorsRequest r;  // real time, until cancelled
  auto ctx = Ctx();
  auto reader = stub_->StreamSensors(ctx.get(), r);
  pmon::v1::ScorbotBatch b;
  ASSERT_TRUE(reader->Read(&b));
  pmon::v1::RobotState s;
  ASSERT_TRUE(stub_->ResetScenario(Ctx().get(), {}, &s).ok());
  std::int64_t last = b.batch().stamp_ns(b.batch().stamp_ns_size() - 1);
  while (reader->Read(&b)) {
    // Whatever still arrives belongs to the old episode: the stamps keep increasing.
    ASSERT_GT(b.batch().stamp_ns(0), last);
    last = b.batch().stamp_ns(b.batch().stamp_ns_size() - 1);
  }
  const grpc::Status st = reader->Finish();
  EXPECT_EQ(st.error_code(), grpc::StatusCode::ABORTED);
  EXPECT_EQ(st.error_message(), "ResetScenario restarted the clock; open a new stream");
  EXPECT_EQ(State().state(), pmon::v1::DRIVER_STATE_UNHOMED);
}

INSTANTIATE_TEST_SUITE_P(Clocks, ScorbotServerTest,
                         ::testing::Values(ClockMode::kOnDemand, ClockMode::kRealTime),
                         [](const auto& info) {
                           return info.param == ClockMode::kOnDemand ? "OnDemand" : "RealTime";
                         });

}  // namespace
}  // namespace pmon::scorbot
