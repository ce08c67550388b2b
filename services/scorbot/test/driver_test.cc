#include "pmon/scorbot/driver.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "absl/strings/str_cat.h"
#include "pmon/scorbot/replay_backend.h"
#include "test_backends.h"

namespace pmon::scorbot {
namespace {

using pmon::v1::DRIVER_STATE_MOVING;
using pmon::v1::DRIVER_STATE_READY;

TaskModel LoadTask() {
  auto t = TaskModel::FromTextFile("tasks/l_shape_planar.textproto");
  EXPECT_TRUE(t.ok()) << t.status();
  return *std::move(t);
}

// A replay of `n` samples whose fx is the sample index.
std::unique_ptr<Driver> ReplayDriver(int n = 1000, DriverOptions options = {}) {
  std::vector<Sample> samples(n);
  for (int i = 0; i < n; ++i) {
    samples[i].wrench = {double(i), 0, 0, 0, 0, 0};
  }
  auto b = ReplayBackend::FromSamples(LoadTask(), std::move(samples), {});
  EXPECT_TRUE(b.ok()) << b.status();
  return std::make_unique<Driver>(*std::move(b), options);
}

std::unique_ptr<Driver> KinematicDriver(testing::KinematicBackend** backend = nullptr) {
  auto b = std::make_unique<testing::KinematicBackend>(LoadTask(), Pose{0.0, 0.2, 0.0},
                                                       /*wall_y=*/0.1, /*wall_stiffness=*/2e4);
  if (backend) *backend = b.get();
  return std::make_unique<Driver>(std::move(b), DriverOptions{});
}

void Steps(Driver& d, int n) {
  std::vector<StepRecord> r(n);
  ASSERT_EQ(d.Step(r), n);
}

void HomeNow(Driver& d) {
  ASSERT_TRUE(d.Boot().ok());
  ASSERT_TRUE(d.ServoOn().ok());
  ASSERT_TRUE(d.Home().ok());
  for (int i = 0; i < 100 && d.state() == State::kHoming; ++i) Steps(d, 1);
  ASSERT_EQ(d.state(), State::kReady);
}

pmon::v1::Twist2 Twist(double vx, double vy, double wz) {
  pmon::v1::Twist2 t;
  t.set_vx(vx);
  t.set_vy(vy);
  t.set_wz(wz);
  return t;
}

TEST(ScorbotDriverTest, BootHomeAndHomingTakesTheBackEndsTime) {
  auto d = KinematicDriver();
  EXPECT_EQ(d->state(), State::kBoot);
  ASSERT_TRUE(d->Boot().ok());
  EXPECT_EQ(d->state(), State::kUnhomed);
  absl::Status no_servo = d->Home();
  EXPECT_EQ(no_servo.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(std::string(no_servo.message()),
            "Home refused in state UNHOMED: servo is off (call ServoOn)");
  ASSERT_TRUE(d->ServoOn().ok());
  ASSERT_TRUE(d->Home().ok());
  EXPECT_EQ(d->state(), State::kHoming);
  Steps(*d, testing::KinematicBackend::kHomingSteps - 1);
  EXPECT_EQ(d->state(), State::kHoming);
  Steps(*d, 1);
  EXPECT_EQ(d->state(), State::kReady);
  const auto s = d->GetState();
  EXPECT_TRUE(s.homed());
  EXPECT_EQ(s.last_stop(), pmon::v1::STOP_REASON_HOMED);
}

TEST(ScorbotDriverTest, MovingWhileUnhomedOrServoOffIsFailedPrecondition) {
  auto d = ReplayDriver();
  ASSERT_TRUE(d->Boot().ok());
  ASSERT_TRUE(d->ServoOn().ok());
  absl::Status v = d->SetVelocity(1, Twist(0.01, 0, 0));
  EXPECT_EQ(v.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(std::string(v.message()),
            "StartMotion refused in state UNHOMED: the arm is not homed (call Home)");
  pmon::v1::MoveToRequest m;
  m.mutable_target()->set_y(0.1);
  m.set_speed(0.05);
  EXPECT_EQ(d->MoveTo(m).code(), absl::StatusCode::kFailedPrecondition);

  ASSERT_TRUE(d->Home().ok());
  Steps(*d, 1);
  ASSERT_TRUE(d->ServoOff().ok());
  absl::Status off = d->SetVelocity(1, Twist(0.01, 0, 0));
  EXPECT_EQ(off.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(std::string(off.message()),
            "StartMotion refused in state READY: servo is off (call ServoOn)");
  EXPECT_EQ(d->state(), State::kReady);
}

TEST(ScorbotDriverTest, WatchdogStopsTheArmAfterTheTimeoutOnTheSimulationClock) {
  DriverOptions o;
  o.watchdog_timeout_s = 0.1;  // 50 samples
  auto d = ReplayDriver(1000, o);
  HomeNow(*d);
  ASSERT_TRUE(d->SetVelocity(7, Twist(0.01, 0, 0)).ok());
  EXPECT_EQ(d->state(), State::kMoving);
  // The command is stamped with the newest sample; the arm keeps moving for 100 ms after it.
  Steps(*d, 50);
  EXPECT_EQ(d->state(), State::kMoving);
  Steps(*d, 1);
  EXPECT_EQ(d->state(), State::kReady);
  auto s = d->GetState();
  EXPECT_EQ(s.last_stop(), pmon::v1::STOP_REASON_WATCHDOG);
  EXPECT_EQ(s.watchdog_trips(), 1u);
  EXPECT_EQ(s.setpoint().vx(), 0.0);
  // A fresh command starts it again; commands every 50 samples keep it moving.
  for (int k = 0; k < 5; ++k) {
    ASSERT_TRUE(d->SetVelocity(7, Twist(0.01, 0, 0)).ok());
    Steps(*d, 50);
    EXPECT_EQ(d->state(), State::kMoving);
  }
  EXPECT_EQ(d->GetState().watchdog_trips(), 1u);
}

TEST(ScorbotDriverTest, HeldTwistFeedsTheWatchdogEverySample) {
  auto d = ReplayDriver();
  HomeNow(*d);
  ASSERT_TRUE(d->SetVelocity(3, Twist(0.0, -0.01, 0)).ok());
  std::vector<StepRecord> r(400);
  const HeldTwist hold{3};
  ASSERT_EQ(d->Step(r, &hold), 400);
  for (const auto& rec : r) ASSERT_EQ(rec.state, State::kMoving);
  d->ReleaseVelocity(3, pmon::v1::STOP_REASON_STREAM_CLOSED);
  EXPECT_EQ(d->state(), State::kReady);
  EXPECT_EQ(d->GetState().last_stop(), pmon::v1::STOP_REASON_STREAM_CLOSED);
}

TEST(ScorbotDriverTest, BadVelocityCommandsNameTheFieldAndStopTheArm) {
  auto d = ReplayDriver();
  HomeNow(*d);
  ASSERT_TRUE(d->SetVelocity(1, Twist(0.01, 0, 0)).ok());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  absl::Status s = d->SetVelocity(1, Twist(nan, 0, 0));
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(s.message()),
            "VelocityCommand.twist.vx = nan. Violated constraint: finite");
  EXPECT_EQ(d->state(), State::kReady);
  EXPECT_EQ(d->GetState().last_stop(), pmon::v1::STOP_REASON_BAD_COMMAND);
  s = d->SetVelocity(1, Twist(0, 0, -inf));
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(s.message()),
            "VelocityCommand.twist.wz = -inf. Violated constraint: finite");
  s = d->SetVelocity(1, Twist(0.3, 0.4, 0));
  EXPECT_EQ(s.code(), absl::StatusCode::kOutOfRange);
  EXPECT_EQ(std::string(s.message()),
            "VelocityCommand.twist |(vx, vy)| = 0.5 m/s. Violated constraint: <= 0.25 m/s (the "
            "arm's limit)");
  EXPECT_EQ(d->state(), State::kReady);
}

TEST(ScorbotDriverTest, OnlyOneMotionAtATime) {
  auto d = ReplayDriver();
  HomeNow(*d);
  ASSERT_TRUE(d->SetVelocity(1, Twist(0.01, 0, 0)).ok());
  absl::Status other = d->SetVelocity(2, Twist(0.01, 0, 0));
  EXPECT_EQ(other.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(std::string(other.message()),
            "VelocityCommand refused in state MOVING: another velocity stream drives the arm");
  pmon::v1::MoveToRequest m;
  m.mutable_target()->set_y(0.1);
  m.set_speed(0.05);
  absl::Status move = d->MoveTo(m);
  EXPECT_EQ(move.code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(std::string(move.message()),
            "StartMotion refused in state MOVING: the arm is already moving (call Abort first)");
  ASSERT_TRUE(d->Abort().ok());
  EXPECT_EQ(d->state(), State::kReady);
  EXPECT_EQ(d->GetState().last_stop(), pmon::v1::STOP_REASON_ABORT);
  EXPECT_TRUE(d->SetVelocity(2, Twist(0.01, 0, 0)).ok());
}

TEST(ScorbotDriverTest, MoveToValidatesEveryFieldAndTheWorkspace) {
  auto d = ReplayDriver();
  HomeNow(*d);
  pmon::v1::MoveToRequest m;
  EXPECT_EQ(std::string(d->MoveTo(m).message()),
            "MoveToRequest.target: missing (a pose x, y, theta)");
  m.mutable_target()->set_x(std::numeric_limits<double>::quiet_NaN());
  m.set_speed(0.05);
  EXPECT_EQ(std::string(d->MoveTo(m).message()),
            "MoveToRequest.target.x = nan. Violated constraint: finite");
  m.mutable_target()->set_x(0.0);
  m.set_speed(0.0);
  absl::Status speed = d->MoveTo(m);
  EXPECT_EQ(speed.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(speed.message()),
            "MoveToRequest.speed = 0. Violated constraint: finite and > 0 (m/s)");
  m.set_speed(1.0);
  EXPECT_EQ(d->MoveTo(m).code(), absl::StatusCode::kOutOfRange);
  m.set_speed(0.05);
  m.mutable_target()->set_x(5.0);
  absl::Status ws = d->MoveTo(m);
  EXPECT_EQ(ws.code(), absl::StatusCode::kOutOfRange);
  // The replay's workspace: the fixture's bounding box, widened (replay_backend.h).
  double min_x = 1e9, max_x = -1e9;
  for (const auto& body : d->task().proto().fixture()) {
    for (const auto& v : body.vertices()) {
      min_x = std::min(min_x, v.p().x());
      max_x = std::max(max_x, v.p().x());
    }
  }
  EXPECT_EQ(std::string(ws.message()),
            absl::StrCat("MoveToRequest.target.x = 5. Violated constraint: in [",
                         min_x - ReplayBackend::kWorkspaceMarginX, ", ",
                         max_x + ReplayBackend::kWorkspaceMarginX, "] m (workspace)"));
  EXPECT_EQ(d->state(), State::kReady);
}

TEST(ScorbotDriverTest, ReplayAcknowledgesAPointMoveWithoutMoving) {
  auto d = ReplayDriver();
  HomeNow(*d);
  pmon::v1::MoveToRequest m;
  m.mutable_target()->set_y(0.1);
  m.set_speed(0.05);
  ASSERT_TRUE(d->MoveTo(m).ok());
  EXPECT_EQ(d->state(), State::kMoving);
  Steps(*d, 1);
  EXPECT_EQ(d->state(), State::kReady);
  EXPECT_EQ(d->GetState().last_stop(), pmon::v1::STOP_REASON_ACKNOWLEDGED_ONLY);
}

TEST(ScorbotDriverTest, PointMoveArrivesWithinTolerance) {
  testing::KinematicBackend* b = nullptr;
  auto d = KinematicDriver(&b);
  HomeNow(*d);
  pmon::v1::MoveToRequest m;
  m.mutable_target()->set_x(0.05);
  m.mutable_target()->set_y(0.25);
  m.mutable_target()->set_theta(0.1);
  m.set_speed(0.05);
  ASSERT_TRUE(d->MoveTo(m).ok());
  std::vector<StepRecord> r(1);
  double peak_speed = 0.0;
  int steps = 0;
  while (d->state() == State::kMoving && steps < 5000) {
    d->Step(r);
    peak_speed = std::max(peak_speed, std::hypot(r[0].sample.motion[kVx], r[0].sample.motion[kVy]));
    ++steps;
  }
  ASSERT_EQ(d->state(), State::kReady);
  EXPECT_EQ(d->GetState().last_stop(), pmon::v1::STOP_REASON_ARRIVED);
  EXPECT_NEAR(b->pose().x, 0.05, Driver::kArrivalPosition);
  EXPECT_NEAR(b->pose().y, 0.25, Driver::kArrivalPosition);
  EXPECT_NEAR(b->pose().theta, 0.1, Driver::kArrivalAngle);
  // The speed saturates at the move's speed (exactly: the loop scales the twist to it).
  EXPECT_LE(peak_speed, 0.05 + 1e-12);
  // 0.0707 m at 0.05 m/s is 1.41 s (707 samples) plus the exponential tail of the P loop.
  EXPECT_GT(steps, 707);
  EXPECT_LT(steps, 1200);
}

TEST(ScorbotDriverTest, PointMoveIntoAWallFaultsOnForce) {
  testing::KinematicBackend* b = nullptr;
  auto d = KinematicDriver(&b);
  HomeNow(*d);
  // Into the wall at y = 0.1 (k = 2e4 N/m): the force limit of 250 N is 12.5 mm in.
  pmon::v1::MoveToRequest m;
  m.mutable_target()->set_y(0.05);
  m.set_speed(0.05);
  ASSERT_TRUE(d->MoveTo(m).ok());
  std::vector<StepRecord> r(1);
  for (int i = 0; i < 5000 && d->state() == State::kMoving; ++i) d->Step(r);
  ASSERT_EQ(d->state(), State::kFault);
  const auto s = d->GetState();
  EXPECT_EQ(s.last_stop(), pmon::v1::STOP_REASON_FAULT);
  EXPECT_NE(s.fault().find("protective stop: |F| = "), std::string::npos) << s.fault();
  EXPECT_GT(r[0].sample.wrench[kFy], 250.0);
  // FAULT refuses motion until cleared; the homing survives.
  EXPECT_EQ(d->SetVelocity(1, Twist(0, 0.01, 0)).code(), absl::StatusCode::kFailedPrecondition);
  ASSERT_TRUE(d->ClearFault().ok());
  EXPECT_EQ(d->state(), State::kReady);
  EXPECT_EQ(d->GetState().fault(), "");
}

TEST(ScorbotDriverTest, PointMoveThatCannotArriveTimesOut) {
  auto d = KinematicDriver();
  HomeNow(*d);
  pmon::v1::MoveToRequest m;
  m.mutable_target()->set_x(0.2);
  m.mutable_target()->set_y(0.2);
  m.set_speed(0.01);
  m.set_timeout_s(0.1);  // 50 samples; the move needs 20 s
  ASSERT_TRUE(d->MoveTo(m).ok());
  Steps(*d, 49);
  EXPECT_EQ(d->state(), State::kMoving);
  Steps(*d, 1);
  EXPECT_EQ(d->state(), State::kReady);
  EXPECT_EQ(d->GetState().last_stop(), pmon::v1::STOP_REASON_MOVE_TIMEOUT);
}

// Issue 17: a timeout far beyond any move (1e300 s overflowed the nanosecond deadline) is refused.
TEST(ScorbotDriverTest, AnAbsurdMoveTimeoutIsRefused) {
  auto d = KinematicDriver();
  HomeNow(*d);
  pmon::v1::MoveToRequest m;
  m.mutable_target()->set_x(0.0);
  m.mutable_target()->set_y(0.15);
  m.set_speed(0.01);
  for (double t : {1e300, 3600.5, -1.0}) {
    m.set_timeout_s(t);
    const absl::Status s = d->MoveTo(m);
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << t;
    EXPECT_EQ(std::string(s.message()),
              absl::StrCat("MoveToRequest.timeout_s = ", t,
                           ". Violated constraint: finite, >= 0 and <= 3600 (s; 0 means "
                           "distance / speed + 2 s)"));
    EXPECT_EQ(d->state(), State::kReady);
  }
  m.set_timeout_s(3600);
  EXPECT_TRUE(d->MoveTo(m).ok());
}

// Issue 17: a leased point move stops when its client is no longer heard (the service leases each
// move to the caller's connection); a heard client keeps it going; an unleased move has no lease.
TEST(ScorbotDriverTest, APointMoveStopsWhenItsClientIsNotHeard) {
  DriverOptions o;
  o.move_lease_s = 0.1;  // 50 samples
  auto b = std::make_unique<testing::KinematicBackend>(LoadTask(), Pose{0.0, 0.2, 0.0}, 0.1, 2e4);
  Driver d(std::move(b), o);
  HomeNow(d);
  pmon::v1::MoveToRequest m;
  m.mutable_target()->set_x(0.2);
  m.mutable_target()->set_y(0.2);
  m.set_speed(0.01);  // 20 s to arrive
  ASSERT_TRUE(d.MoveTo(m, /*client=*/7).ok());
  for (int i = 0; i < 10; ++i) {  // 200 samples, heard every 40
    Steps(d, 40);
    d.Heard(7);
    d.Heard(8);  // another client changes nothing
  }
  EXPECT_EQ(d.state(), State::kMoving);
  const auto trips = d.GetState().watchdog_trips();
  Steps(d, 50);
  EXPECT_EQ(d.state(), State::kMoving);  // exactly the lease: still alive
  Steps(d, 1);
  EXPECT_EQ(d.state(), State::kReady);
  EXPECT_EQ(d.GetState().last_stop(), pmon::v1::STOP_REASON_WATCHDOG);
  EXPECT_EQ(d.GetState().watchdog_trips(), trips + 1);

  ASSERT_TRUE(d.MoveTo(m).ok());  // no client: no lease
  Steps(d, 500);
  EXPECT_EQ(d.state(), State::kMoving);
}

TEST(ScorbotDriverTest, LeavingTheWorkspaceUnderVelocityControlFaults) {
  auto d = KinematicDriver();
  HomeNow(*d);
  ASSERT_TRUE(d->SetVelocity(1, Twist(0.2, 0, 0)).ok());
  std::vector<StepRecord> r(1);
  const HeldTwist hold{1};
  int steps = 0;
  while (d->state() == State::kMoving && steps < 2000) {
    d->Step(r, &hold);
    ++steps;
  }
  ASSERT_EQ(d->state(), State::kFault);
  EXPECT_NE(d->GetState().fault().find("workspace limit"), std::string::npos);
  // The first sample past x = 0.3 m, integrated as the back end does.
  double x = 0.0;
  int expected = 0;
  while (x <= testing::KinematicBackend::kHalfWidth) {
    x += 0.2 * testing::KinematicBackend::kPeriod;
    ++expected;
  }
  EXPECT_EQ(steps, expected);
}

TEST(ScorbotDriverTest, ResetValidatesTheScenarioAndRestartsTheClock) {
  auto d = ReplayDriver(100);
  HomeNow(*d);
  Steps(*d, 10);
  pmon::v1::ResetScenarioRequest r;
  (*r.mutable_scenario()->mutable_extra())["wobble"] = 1.0;
  absl::Status unknown = d->Reset(r);
  EXPECT_EQ(unknown.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(unknown.message()),
            "scenario.extra[\"wobble\"] = 1. Violated constraint: a key the back end knows (replay "
            "knows none)");
  r.mutable_scenario()->clear_extra();
  r.mutable_scenario()->set_friction(std::numeric_limits<double>::quiet_NaN());
  absl::Status nan = d->Reset(r);
  EXPECT_EQ(nan.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(nan.message()),
            "scenario.friction = nan. Violated constraint: finite and >= 0 (0 means nominal)");
  EXPECT_EQ(d->GetState().samples(), 11u);  // nothing changed

  pmon::v1::ResetScenarioRequest ok;
  ok.set_replay_start(40);
  ASSERT_TRUE(d->Reset(ok).ok());
  EXPECT_EQ(d->state(), State::kReady);  // the homing survives a reset
  std::vector<StepRecord> rec(3);
  ASSERT_EQ(d->Step(rec), 3);
  EXPECT_EQ(rec[0].sample.stamp_ns, 0);
  EXPECT_EQ(rec[2].sample.stamp_ns, 2 * kSamplePeriodNs);
  EXPECT_EQ(rec[0].sample.wrench[kFx], 40.0);
  // The replay ends: fewer samples, and exhausted.
  std::vector<StepRecord> rest(100);
  EXPECT_EQ(d->Step(rest), 57);
  EXPECT_TRUE(d->exhausted());
  pmon::v1::ResetScenarioRequest past;
  past.set_replay_start(100);
  EXPECT_EQ(d->Reset(past).code(), absl::StatusCode::kOutOfRange);
}

TEST(ScorbotDriverTest, InjectedFaultsChangeTheSampleStream) {
  auto d = ReplayDriver();
  HomeNow(*d);
  pmon::v1::InjectFaultRequest f;
  f.set_kind(pmon::v1::FAULT_KIND_DROPOUT);
  f.add_axes("fy");
  f.set_duration_samples(3);
  ASSERT_TRUE(d->InjectFault(f).ok());
  std::vector<StepRecord> r(4);
  ASSERT_EQ(d->Step(r), 4);
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(std::isnan(r[i].sample.wrench[kFy]));
  EXPECT_EQ(r[3].sample.wrench[kFy], 0.0);
  EXPECT_EQ(r[0].sample.wrench[kFx], 1.0);  // other axes untouched (sample 0 went to homing)
  EXPECT_EQ(d->GetState().injected_faults_size(), 0);
}

}  // namespace
}  // namespace pmon::scorbot
