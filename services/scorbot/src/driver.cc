#include "pmon/scorbot/driver.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "absl/strings/str_cat.h"
#include "pmon/framework/status.h"
#include "pmon/service/logging.h"

namespace pmon::scorbot {

using pmon::v1::MotionMode;
using pmon::v1::StopReason;

namespace {

double WrapAngle(double a) { return std::remainder(a, 2.0 * std::numbers::pi); }

absl::Status CheckFinite(std::string_view field, double v) {
  if (!std::isfinite(v)) return InvalidField(field, v, "finite");
  return absl::OkStatus();
}

}  // namespace

pmon::v1::DriverState ToProto(State s) {
  switch (s) {
    case State::kBoot:
      return pmon::v1::DRIVER_STATE_BOOT;
    case State::kUnhomed:
      return pmon::v1::DRIVER_STATE_UNHOMED;
    case State::kHoming:
      return pmon::v1::DRIVER_STATE_HOMING;
    case State::kReady:
      return pmon::v1::DRIVER_STATE_READY;
    case State::kMoving:
      return pmon::v1::DRIVER_STATE_MOVING;
    case State::kFault:
      return pmon::v1::DRIVER_STATE_FAULT;
  }
  return pmon::v1::DRIVER_STATE_UNSPECIFIED;
}

absl::Status DriverOptions::Validate() const {
  const std::pair<const char*, double> fields[] = {
      {"DriverOptions.watchdog_timeout_s", watchdog_timeout_s},
      {"DriverOptions.max_linear_speed", max_linear_speed},
      {"DriverOptions.max_angular_speed", max_angular_speed},
      {"DriverOptions.force_limit_n", force_limit_n},
      {"DriverOptions.default_angular_speed", default_angular_speed},
      {"DriverOptions.move_lease_s", move_lease_s}};
  for (const auto& [name, v] : fields) {
    if (!std::isfinite(v) || v <= 0.0) return InvalidField(name, v, "finite and > 0");
  }
  return absl::OkStatus();
}

Driver::Driver(std::unique_ptr<Backend> backend, DriverOptions options)
    : backend_(std::move(backend)),
      options_(options),
      watchdog_ns_(static_cast<std::int64_t>(std::llround(options.watchdog_timeout_s * 1e9))),
      move_lease_ns_(static_cast<std::int64_t>(std::llround(options.move_lease_s * 1e9))) {}

absl::Status Driver::Apply(Trigger t) {
  PMON_ASSIGN_OR_RETURN(State next, Transition(state_, t, servo_on_, homed_));
  state_ = next;
  return absl::OkStatus();
}

void Driver::Stop(StopReason reason) {
  const bool was_moving = state_ == State::kMoving;
  setpoint_ = {};
  backend_->SetTwist(setpoint_);
  if (mode_ != pmon::v1::MOTION_MODE_NONE) last_stop_ = reason;
  mode_ = pmon::v1::MOTION_MODE_NONE;
  velocity_owner_ = 0;
  move_client_ = 0;
  if (was_moving) state_ = State::kReady;
}

void Driver::EnterFault(std::string why) {
  service::Log(service::LogLevel::kWarn, "driver_fault", {{"reason", why}, {"stamp_ns", now_ns_}});
  Stop(pmon::v1::STOP_REASON_FAULT);
  state_ = State::kFault;
  fault_ = std::move(why);
}

absl::Status Driver::Boot() {
  std::lock_guard lock(mu_);
  if (state_ != State::kBoot) return Apply(Trigger::kBootOk);  // refused: names the state
  if (absl::Status st = backend_->Reset(Episode{}); !st.ok()) {
    state_ = State::kFault;
    fault_ = absl::StrCat("boot: ", st.message());
    return st;
  }
  return Apply(Trigger::kBootOk);
}

absl::Status Driver::ServoOn() {
  std::lock_guard lock(mu_);
  if (state_ == State::kBoot) {
    return absl::FailedPreconditionError(
        "ServoOn refused in state BOOT: the back end has not started");
  }
  servo_on_ = true;
  return absl::OkStatus();
}

absl::Status Driver::ServoOff() {
  std::lock_guard lock(mu_);
  const State before = state_;
  PMON_RETURN_IF_ERROR(Apply(Trigger::kServoOff));
  const State after = state_;
  state_ = before;
  Stop(pmon::v1::STOP_REASON_SERVO_OFF);
  state_ = after;
  servo_on_ = false;
  return absl::OkStatus();
}

absl::Status Driver::Home() {
  std::lock_guard lock(mu_);
  PMON_RETURN_IF_ERROR(Apply(Trigger::kHome));
  setpoint_ = {};
  backend_->SetTwist(setpoint_);
  mode_ = pmon::v1::MOTION_MODE_HOMING;
  homed_ = false;
  backend_->BeginHoming();
  return absl::OkStatus();
}

absl::Status Driver::Abort() {
  std::lock_guard lock(mu_);
  const State before = state_;
  PMON_RETURN_IF_ERROR(Apply(Trigger::kAbort));
  const State after = state_;
  state_ = before;
  Stop(pmon::v1::STOP_REASON_ABORT);
  state_ = after;
  return absl::OkStatus();
}

absl::Status Driver::ClearFault() {
  std::lock_guard lock(mu_);
  const bool was_fault = state_ == State::kFault;
  PMON_RETURN_IF_ERROR(Apply(Trigger::kClearFault));
  if (was_fault) fault_.clear();
  return absl::OkStatus();
}

absl::Status Driver::ValidateTwist(const pmon::v1::Twist2& t, const std::string& what) const {
  PMON_RETURN_IF_ERROR(CheckFinite(absl::StrCat(what, ".vx"), t.vx()));
  PMON_RETURN_IF_ERROR(CheckFinite(absl::StrCat(what, ".vy"), t.vy()));
  PMON_RETURN_IF_ERROR(CheckFinite(absl::StrCat(what, ".wz"), t.wz()));
  const double speed = std::hypot(t.vx(), t.vy());
  if (speed > options_.max_linear_speed) {
    return absl::OutOfRangeError(absl::StrCat(
        what, " |(vx, vy)| = ", speed, " m/s. Violated constraint: <= ", options_.max_linear_speed,
        " m/s (the arm's limit)"));
  }
  if (std::abs(t.wz()) > options_.max_angular_speed) {
    return absl::OutOfRangeError(absl::StrCat(
        what, ".wz = ", t.wz(), " rad/s. Violated constraint: |wz| <= ", options_.max_angular_speed,
        " rad/s (the arm's limit)"));
  }
  return absl::OkStatus();
}

absl::Status Driver::SetVelocity(std::uint64_t owner, const pmon::v1::Twist2& twist) {
  std::lock_guard lock(mu_);
  const bool owns = state_ == State::kMoving && mode_ == pmon::v1::MOTION_MODE_VELOCITY &&
                    velocity_owner_ == owner;
  if (absl::Status st = ValidateTwist(twist, "VelocityCommand.twist"); !st.ok()) {
    if (owns) Stop(pmon::v1::STOP_REASON_BAD_COMMAND);
    return st;
  }
  if (!owns) {
    if (state_ == State::kMoving) {
      return absl::FailedPreconditionError(
          mode_ == pmon::v1::MOTION_MODE_VELOCITY
              ? "VelocityCommand refused in state MOVING: another velocity stream drives the arm"
              : "VelocityCommand refused in state MOVING: a point move is in progress (call Abort "
                "first)");
    }
    PMON_RETURN_IF_ERROR(Apply(Trigger::kStartMotion));
    mode_ = pmon::v1::MOTION_MODE_VELOCITY;
    velocity_owner_ = owner;
  }
  setpoint_ = {twist.vx(), twist.vy(), twist.wz()};
  backend_->SetTwist(setpoint_);
  last_command_ns_ = now_ns_;
  ++velocity_commands_;
  return absl::OkStatus();
}

void Driver::ReleaseVelocity(std::uint64_t owner, StopReason reason) {
  std::lock_guard lock(mu_);
  if (state_ == State::kMoving && mode_ == pmon::v1::MOTION_MODE_VELOCITY &&
      velocity_owner_ == owner) {
    Stop(reason);
  }
}

void Driver::Heard(std::uint64_t client) {
  std::lock_guard lock(mu_);
  if (client != 0 && client == move_client_) move_heard_ns_ = now_ns_;
}

absl::Status Driver::MoveTo(const pmon::v1::MoveToRequest& r, std::uint64_t client) {
  std::lock_guard lock(mu_);
  if (!r.has_target()) {
    return absl::InvalidArgumentError("MoveToRequest.target: missing (a pose x, y, theta)");
  }
  PMON_RETURN_IF_ERROR(CheckFinite("MoveToRequest.target.x", r.target().x()));
  PMON_RETURN_IF_ERROR(CheckFinite("MoveToRequest.target.y", r.target().y()));
  PMON_RETURN_IF_ERROR(CheckFinite("MoveToRequest.target.theta", r.target().theta()));
  if (!std::isfinite(r.speed()) || r.speed() <= 0.0) {
    return InvalidField("MoveToRequest.speed", r.speed(), "finite and > 0 (m/s)");
  }
  if (!std::isfinite(r.angular_speed()) || r.angular_speed() < 0.0) {
    return InvalidField("MoveToRequest.angular_speed", r.angular_speed(),
                        "finite and >= 0 (rad/s; 0 means the default)");
  }
  if (!std::isfinite(r.timeout_s()) || r.timeout_s() < 0.0 || r.timeout_s() > kMaxMoveTimeoutS) {
    return InvalidField("MoveToRequest.timeout_s", r.timeout_s(),
                        absl::StrCat("finite, >= 0 and <= ", kMaxMoveTimeoutS,
                                     " (s; 0 means distance / speed + 2 s)"));
  }
  if (r.speed() > options_.max_linear_speed) {
    return absl::OutOfRangeError(absl::StrCat(
        "MoveToRequest.speed = ", r.speed(),
        ". Violated constraint: <= ", options_.max_linear_speed, " m/s (the arm's limit)"));
  }
  if (r.angular_speed() > options_.max_angular_speed) {
    return absl::OutOfRangeError(absl::StrCat(
        "MoveToRequest.angular_speed = ", r.angular_speed(),
        ". Violated constraint: <= ", options_.max_angular_speed, " rad/s (the arm's limit)"));
  }
  // The state first (a move is refused while unhomed whatever the target), then the workspace.
  PMON_ASSIGN_OR_RETURN(State next, Transition(state_, Trigger::kStartMotion, servo_on_, homed_));
  const Pose target{r.target().x(), r.target().y(), r.target().theta()};
  if (absl::Status st = backend_->CheckWorkspace(target); !st.ok()) {
    return absl::Status(st.code(), absl::StrCat("MoveToRequest.", st.message()));
  }
  state_ = next;
  mode_ = pmon::v1::MOTION_MODE_POINT_MOVE;
  target_ = target;
  move_speed_ = r.speed();
  move_angular_speed_ =
      r.angular_speed() > 0.0 ? r.angular_speed() : options_.default_angular_speed;
  double timeout_s = r.timeout_s();
  if (timeout_s == 0.0) {
    const Pose p = backend_->pose();
    const double dist = std::isfinite(p.x) ? std::hypot(target.x - p.x, target.y - p.y) : 0.0;
    const double turn = std::isfinite(p.theta) ? std::abs(WrapAngle(target.theta - p.theta)) : 0.0;
    timeout_s = std::max(dist / move_speed_, turn / move_angular_speed_) + 2.0;
  }
  // A default timeout of a move across a workspace of metres stays far below int64 nanoseconds;
  // capped anyway at the longest a client may ask for.
  timeout_s = std::min(timeout_s, kMaxMoveTimeoutS);
  move_deadline_ns_ = now_ns_ + static_cast<std::int64_t>(std::llround(timeout_s * 1e9));
  move_client_ = client;
  move_heard_ns_ = now_ns_;
  return absl::OkStatus();
}

absl::Status Driver::Reset(const pmon::v1::ResetScenarioRequest& r) {
  std::lock_guard lock(mu_);
  Episode e;
  if (r.has_initial_pose()) {
    PMON_RETURN_IF_ERROR(CheckFinite("ResetScenarioRequest.initial_pose.x", r.initial_pose().x()));
    PMON_RETURN_IF_ERROR(CheckFinite("ResetScenarioRequest.initial_pose.y", r.initial_pose().y()));
    PMON_RETURN_IF_ERROR(
        CheckFinite("ResetScenarioRequest.initial_pose.theta", r.initial_pose().theta()));
    e.has_initial_pose = true;
    e.initial_pose = {r.initial_pose().x(), r.initial_pose().y(), r.initial_pose().theta()};
  }
  if (r.has_scenario()) {
    const auto& s = r.scenario();
    PMON_RETURN_IF_ERROR(CheckFinite("scenario.approach_angle_rad", s.approach_angle_rad()));
    const std::pair<const char*, double> nonneg[] = {
        {"scenario.speed_scale", s.speed_scale()},
        {"scenario.friction", s.friction()},
        {"scenario.stiffness_scale", s.stiffness_scale()},
        {"scenario.noise_scale", s.noise_scale()}};
    for (const auto& [name, v] : nonneg) {
      if (!std::isfinite(v) || v < 0.0) {
        return InvalidField(name, v, "finite and >= 0 (0 means nominal)");
      }
    }
    for (const auto& [key, v] : s.extra()) {
      PMON_RETURN_IF_ERROR(CheckFinite(absl::StrCat("scenario.extra[\"", key, "\"]"), v));
    }
    e.has_scenario = true;
    e.scenario = s;
  }
  e.seed = r.seed() != 0 ? r.seed() : (r.has_scenario() ? r.scenario().seed() : 0);
  e.replay_start = r.replay_start();
  PMON_ASSIGN_OR_RETURN(State next, Transition(state_, Trigger::kReset, servo_on_, homed_));
  if (e.has_initial_pose) {
    if (absl::Status st = backend_->CheckWorkspace(e.initial_pose); !st.ok()) {
      return absl::Status(st.code(),
                          absl::StrCat("ResetScenarioRequest.initial_pose: ", st.message()));
    }
  }
  PMON_RETURN_IF_ERROR(backend_->Reset(e));
  const bool homing = state_ == State::kHoming;
  Stop(pmon::v1::STOP_REASON_RESET);
  if (homing) homed_ = false;
  state_ = next;
  fault_.clear();
  faults_.Clear();
  samples_ = 0;
  now_ns_ = -backend_->sample_period_ns();
  last_command_ns_ = now_ns_;
  watchdog_trips_ = 0;
  velocity_commands_ = 0;
  exhausted_ = false;
  contact_state_ = -1;
  ++episode_;
  return absl::OkStatus();
}

absl::Status Driver::InjectFault(const pmon::v1::InjectFaultRequest& request) {
  std::lock_guard lock(mu_);
  return faults_.Add(request);
}

void Driver::ClearInjectedFaults() {
  std::lock_guard lock(mu_);
  faults_.Clear();
}

int Driver::Step(std::span<StepRecord> out, const HeldTwist* hold, std::uint64_t episode) {
  std::lock_guard lock(mu_);
  int made = 0;
  if (episode != kAnyEpisode && episode != episode_) return 0;
  for (StepRecord& rec : out) {
    if (exhausted_) break;
    const std::int64_t stamp = now_ns_ + backend_->sample_period_ns();
    // Commands for this sample.
    if (state_ == State::kMoving && mode_ == pmon::v1::MOTION_MODE_VELOCITY) {
      if (hold != nullptr && hold->owner == velocity_owner_) last_command_ns_ = now_ns_;
      if (stamp - last_command_ns_ > watchdog_ns_) {
        Stop(pmon::v1::STOP_REASON_WATCHDOG);
        ++watchdog_trips_;
        service::Log(service::LogLevel::kWarn, "watchdog_trip",
                     {{"stamp_ns", stamp},
                      {"silent_ms", (stamp - last_command_ns_) * 1e-6},
                      {"trips", watchdog_trips_}});
      }
    } else if (state_ == State::kMoving && mode_ == pmon::v1::MOTION_MODE_POINT_MOVE &&
               move_client_ != 0 && stamp - move_heard_ns_ > move_lease_ns_) {
      Stop(pmon::v1::STOP_REASON_WATCHDOG);  // the move's client vanished
      ++watchdog_trips_;
    } else if (state_ == State::kMoving && mode_ == pmon::v1::MOTION_MODE_POINT_MOVE &&
               backend_->motion_changes_signal()) {
      const Pose p = backend_->pose();
      const double ex = target_.x - p.x, ey = target_.y - p.y;
      const double et = WrapAngle(target_.theta - p.theta);
      double vx = kMoveGain * ex, vy = kMoveGain * ey;
      const double v = std::hypot(vx, vy);
      if (v > move_speed_) {
        vx *= move_speed_ / v;
        vy *= move_speed_ / v;
      }
      const double wz = std::clamp(kMoveGain * et, -move_angular_speed_, move_angular_speed_);
      setpoint_ = {vx, vy, wz};
      backend_->SetTwist(setpoint_);
    }
    int contact = -1;
    if (!backend_->Step(&rec.sample, &contact)) {
      exhausted_ = true;
      Stop(pmon::v1::STOP_REASON_NONE);
      break;
    }
    now_ns_ = stamp;
    ++samples_;
    rec.sample.stamp_ns = stamp;
    contact_state_ = contact;

    if (state_ == State::kHoming && backend_->HomingComplete()) {
      homed_ = true;
      mode_ = pmon::v1::MOTION_MODE_NONE;
      last_stop_ = pmon::v1::STOP_REASON_HOMED;
      state_ = State::kReady;
    }
    if (state_ == State::kMoving && mode_ == pmon::v1::MOTION_MODE_POINT_MOVE) {
      if (!backend_->motion_changes_signal()) {
        Stop(pmon::v1::STOP_REASON_ACKNOWLEDGED_ONLY);
      } else {
        const Pose p = backend_->pose();
        if (std::hypot(target_.x - p.x, target_.y - p.y) < kArrivalPosition &&
            std::abs(WrapAngle(target_.theta - p.theta)) < kArrivalAngle) {
          Stop(pmon::v1::STOP_REASON_ARRIVED);
        } else if (now_ns_ >= move_deadline_ns_) {
          Stop(pmon::v1::STOP_REASON_MOVE_TIMEOUT);
        }
      }
    }
    if (backend_->motion_changes_signal() &&
        (state_ == State::kMoving || state_ == State::kHoming)) {
      const auto& w = rec.sample.wrench;
      const double force = std::sqrt(w[kFx] * w[kFx] + w[kFy] * w[kFy] + w[kFz] * w[kFz]);
      if (force > options_.force_limit_n) {
        EnterFault(absl::StrCat("protective stop: |F| = ", force, " N > force_limit_n = ",
                                options_.force_limit_n, " N at t = ", now_ns_ * 1e-9, " s"));
      } else if (state_ == State::kMoving) {
        const Pose p = backend_->pose();
        if (absl::Status st = backend_->CheckWorkspace(p); !st.ok()) {
          EnterFault(absl::StrCat("workspace limit at t = ", now_ns_ * 1e-9, " s: ", st.message()));
        }
      }
    }
    faults_.Apply(&rec.sample);
    rec.contact_state = contact;
    rec.state = state_;
    rec.mode = mode_;
    ++made;
  }
  return made;
}

pmon::v1::RobotState Driver::GetState() const {
  std::lock_guard lock(mu_);
  pmon::v1::RobotState s;
  s.set_state(ToProto(state_));
  s.set_servo_on(servo_on_);
  s.set_homed(homed_);
  s.set_mode(mode_);
  s.set_stamp_ns(std::max<std::int64_t>(now_ns_, 0));
  const Pose p = backend_->pose();
  s.mutable_pose()->set_x(p.x);
  s.mutable_pose()->set_y(p.y);
  s.mutable_pose()->set_theta(p.theta);
  s.mutable_setpoint()->set_vx(setpoint_.vx);
  s.mutable_setpoint()->set_vy(setpoint_.vy);
  s.mutable_setpoint()->set_wz(setpoint_.wz);
  if (contact_state_ >= 0) s.set_contact_state(backend_->task().state(contact_state_).name());
  for (auto& c : backend_->contacts()) s.add_contacts(std::move(c));
  s.set_fault(fault_);
  s.set_last_stop(last_stop_);
  s.set_watchdog_trips(watchdog_trips_);
  s.set_samples(samples_);
  s.set_backend(std::string(backend_->name()));
  s.set_motion_changes_signal(backend_->motion_changes_signal());
  s.set_watchdog_timeout_s(options_.watchdog_timeout_s);
  for (auto& d : faults_.Describe()) s.add_injected_faults(std::move(d));
  s.set_velocity_commands(velocity_commands_);
  return s;
}

State Driver::state() const {
  std::lock_guard lock(mu_);
  return state_;
}

bool Driver::exhausted() const {
  std::lock_guard lock(mu_);
  return exhausted_;
}

std::int64_t Driver::now_ns() const {
  std::lock_guard lock(mu_);
  return now_ns_;
}

std::uint64_t Driver::episode() const {
  std::lock_guard lock(mu_);
  return episode_;
}

}  // namespace pmon::scorbot
