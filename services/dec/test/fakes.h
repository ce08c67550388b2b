#pragma once
// A fake driver and a fake monitor for the DEC's state machine tests: no MuJoCo, no gRPC.
//
// FakeCell is both. As a driver it integrates the commanded grasp-point twist into the workpiece
// pose (kinematics only: nothing resists a press, so tests run transfers with press = 0) and
// stamps samples at the options' rate. As a monitor it "detects" an event once a primitive's
// exact twist (the task file's Event.primitive) has been held for kTriggerAfter samples, and
// answers with a verdict once the stream has passed the trigger by `verdict_after_s`. What each
// verdict says comes from `script` in order (then: the commanded event at confidence 0.99).
// Faults: `fault_after_samples` puts the driver in FAULT; `never_trigger`, `never_verdict`.
// Early verdicts: with `provisional_after_s` ≥ 0 each trigger also gets a provisional verdict
// that long after it (from `provisional_script`, then the commanded event). Transfer events:
// while `transfer_script` is not empty, a transfer (a twist that is no primitive's) triggers once
// after kTriggerAfter samples, and its verdict says the script's next entry.

#include <cmath>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pmon/dec/links.h"
#include "pmon/framework/task_model.h"
#include "pmon/geometry/planar.h"

namespace pmon::dec::testing {

namespace v1 = pmon::v1;

// What the monitor answers for one trigger.
struct ScriptedVerdict {
  std::string event;  // "" : no event
  double confidence = 0.99;
  std::vector<std::string> admissible;  // with log_posterior: the fused result
  std::vector<double> log_posterior;
  bool unknown = false;  // the monitor's "none of these" (novelty 1 > threshold 0.99)
};

inline constexpr int kTransferRun = -2;  // FakeCell's run key of a transfer's twists

class FakeCell {
 public:
  static constexpr int kTriggerAfter = 50;  // samples of a primitive's twist before the trigger

  FakeCell(const TaskModel* task, double rate_hz) : task_(task), period_ns_(std::llround(1e9 / rate_hz)) {
    const auto& g = task->proto().workpiece().grasp();
    grasp_ = {g.x(), g.y()};
  }

  // Script and faults.
  std::deque<ScriptedVerdict> script;
  double verdict_after_s = 0.512;
  double provisional_after_s = -1.0;
  std::deque<ScriptedVerdict> provisional_script;
  std::deque<ScriptedVerdict> transfer_script;
  bool never_trigger = false, never_verdict = false;
  std::int64_t fault_after_samples = -1;

  // What happened.
  int aborts = 0;
  std::int64_t samples = 0;
  std::int64_t rest_samples = 0;  // streamed with no twist (settle, holds)
  std::vector<std::string> state_updates;  // ContactStateUpdate.state, in order
  // MotionStart.primitive, in order, with the samples streamed before it (all, and at rest).
  struct MotionStartSeen {
    std::string what;
    std::int64_t samples = 0, rest_samples = 0;
  };
  std::vector<MotionStartSeen> motion_starts;
  int triggers = 0;

  // --- driver side
  absl::StatusOr<v1::RobotState> State() {
    v1::RobotState s;
    s.set_state(faulted_ ? v1::DRIVER_STATE_FAULT : v1::DRIVER_STATE_READY);
    s.set_servo_on(servo_);
    s.set_homed(homed_);
    s.mutable_pose()->set_x(pose_.x);
    s.mutable_pose()->set_y(pose_.y);
    s.mutable_pose()->set_theta(pose_.theta);
    if (faulted_) s.set_fault("joint 2 over its torque limit (fake)");
    return s;
  }
  void ServoOn() { servo_ = true; }
  void Home() { homed_ = true; }
  void Reset(const v1::ResetScenarioRequest& r) {
    pose_ = {r.initial_pose().x(), r.initial_pose().y(), r.initial_pose().theta()};
    stamp_ = 0;
  }
  absl::Status Stream(const v1::Twist2* twist, int n,
                      const std::function<bool(v1::ScorbotBatch&)>& on_batch) {
    geometry::Twist t;
    if (twist) t = {twist->vx(), twist->vy(), twist->wz()};
    int matched = twist ? MatchPrimitive(*twist) : -1;
    if (twist && matched < 0) matched = kTransferRun;
    if (matched != run_event_) {
      run_event_ = matched;
      run_samples_ = 0;
      fired_ = false;
    }
    v1::ScorbotBatch b;
    auto* batch = b.mutable_batch();
    const double dt = static_cast<double>(period_ns_) * 1e-9;
    for (int i = 0; i < n; ++i) {
      // The body origin moves at the grasp twist shifted back from the grasp point.
      const geometry::Vec2 r = geometry::Rotate(grasp_, pose_.theta);
      const geometry::Twist o = geometry::ShiftTwist(t, {-r.x, -r.y});
      pose_.x += o.vx * dt;
      pose_.y += o.vy * dt;
      pose_.theta += o.wz * dt;
      stamp_ += period_ns_;
      ++samples;
      if (!twist) ++rest_samples;
      if (fault_after_samples >= 0 && samples >= fault_after_samples) faulted_ = true;
      if (run_event_ >= 0 && ++run_samples_ == kTriggerAfter && !fired_ && !never_trigger) {
        fired_ = true;
        pending_.push_back({++event_id_, stamp_, run_event_});
      } else if (run_event_ == kTransferRun && !transfer_script.empty() &&
                 ++run_samples_ == kTriggerAfter && !fired_) {
        fired_ = true;
        pending_.push_back({++event_id_, stamp_, -1});
        pending_.back().says = transfer_script.front();
        transfer_script.pop_front();
      }
      batch->add_stamp_ns(stamp_);
      for (auto* col : {batch->mutable_fx(), batch->mutable_fy(), batch->mutable_fz(),
                        batch->mutable_tx(), batch->mutable_ty(), batch->mutable_tz()}) {
        col->Add(0.0);
      }
      batch->add_x(pose_.x);
      batch->add_y(pose_.y);
      batch->add_theta(pose_.theta);
      b.add_contact_state(-1);
    }
    b.set_state(faulted_ ? v1::DRIVER_STATE_FAULT : v1::DRIVER_STATE_MOVING);
    on_batch(b);
    return absl::OkStatus();
  }

  // --- monitor side
  bool Write(const v1::MonitorRequest& r) {
    if (r.has_state()) {
      state_updates.push_back(r.state().state());
      return true;
    }
    if (r.has_motion()) {
      motion_starts.push_back({r.motion().primitive(), samples, rest_samples});
      return true;
    }
    const auto& stamps = r.batch().stamp_ns();
    if (stamps.empty()) return true;
    const std::int64_t last = stamps[stamps.size() - 1];
    for (auto it = pending_.begin(); it != pending_.end();) {
      if (!it->announced && last >= it->stamp) {
        it->announced = true;
        ++triggers;
        MonitorItem item;
        item.response.mutable_event()->set_event_id(it->id);
        item.response.mutable_event()->set_trigger_stamp_ns(it->stamp);
        item.received = Clock::now();
        queue_.push_back(item);
      }
      const std::int64_t early = it->stamp + std::llround(provisional_after_s * 1e9);
      if (it->announced && provisional_after_s >= 0 && !it->provisional_sent && !never_verdict &&
          last >= early && it->event >= 0) {
        it->provisional_sent = true;
        queue_.push_back(VerdictFor(*it, early, /*provisional=*/true));
      }
      const std::int64_t due = it->stamp + std::llround(verdict_after_s * 1e9);
      if (it->announced && !never_verdict && last >= due) {
        queue_.push_back(VerdictFor(*it, due));
        it = pending_.erase(it);
      } else {
        ++it;
      }
    }
    return true;
  }
  std::vector<MonitorItem> Drain() {
    std::vector<MonitorItem> out(queue_.begin(), queue_.end());
    queue_.clear();
    return out;
  }

 private:
  struct Pending {
    std::uint64_t id;
    std::int64_t stamp;
    int event;  // the commanded event (-1: a transfer)
    bool announced = false;
    bool provisional_sent = false;
    std::optional<ScriptedVerdict> says;  // a transfer trigger's verdict
  };

  int MatchPrimitive(const v1::Twist2& t) const {
    for (int k = 0; k < task_->num_events(); ++k) {
      const auto& p = task_->event(k).primitive();
      if (p.vx() == t.vx() && p.vy() == t.vy() && p.wz() == t.wz() &&
          (p.vx() != 0 || p.vy() != 0 || p.wz() != 0)) {
        return k;
      }
    }
    return -1;
  }

  MonitorItem VerdictFor(const Pending& p, std::int64_t window_end, bool provisional = false) {
    ScriptedVerdict s;
    std::deque<ScriptedVerdict>& from = provisional ? provisional_script : script;
    if (p.says) {
      s = *p.says;
    } else if (!from.empty()) {
      s = from.front();
      from.pop_front();
    } else {
      s.event = task_->event(p.event).name();
    }
    MonitorItem item;
    v1::Verdict* v = item.response.mutable_verdict();
    v->set_event_id(p.id);
    v->set_event(s.event);
    v->set_confidence(s.confidence);
    if (s.unknown) {
      v->set_novelty_calibrated(true);
      v->set_novelty(1.0);
      v->set_novelty_threshold(0.99);
      v->set_unknown(true);
    }
    for (const auto& a : s.admissible) v->add_admissible(a);
    for (double lp : s.log_posterior) v->mutable_fused()->add_log_posterior(lp);
    v->set_trigger_stamp_ns(p.stamp);
    v->set_window_end_stamp_ns(window_end);
    v->set_window_start_stamp_ns(p.stamp);
    v->set_provisional(provisional);
    v->set_samples_used(static_cast<int>((window_end - p.stamp) / period_ns_) + 1);
    item.received = Clock::now();
    return item;
  }

  const TaskModel* task_;
  std::int64_t period_ns_;
  geometry::Vec2 grasp_;
  geometry::Pose pose_;
  std::int64_t stamp_ = 0;
  bool servo_ = false, homed_ = false, faulted_ = false;
  int run_event_ = -1, run_samples_ = 0;
  bool fired_ = false;
  std::uint64_t event_id_ = 0;
  std::vector<Pending> pending_;
  std::deque<MonitorItem> queue_;
};

// The DriverLink and MonitorLink faces of a FakeCell (owned by the test).
class FakeDriver final : public DriverLink {
 public:
  explicit FakeDriver(FakeCell* cell) : cell_(cell) {}
  absl::StatusOr<v1::RobotState> GetState() override { return cell_->State(); }
  absl::StatusOr<v1::RobotState> ClearFault() override { return cell_->State(); }
  absl::StatusOr<v1::RobotState> ServoOn() override {
    cell_->ServoOn();
    return cell_->State();
  }
  absl::StatusOr<v1::RobotState> Home() override {
    cell_->Home();
    return cell_->State();
  }
  absl::StatusOr<v1::RobotState> ResetScenario(const v1::ResetScenarioRequest& r) override {
    cell_->Reset(r);
    return cell_->State();
  }
  absl::Status Stream(const v1::Twist2* twist, int samples,
                      const std::function<bool(v1::ScorbotBatch&)>& on_batch) override {
    return cell_->Stream(twist, samples, on_batch);
  }
  void Abort() override { ++cell_->aborts; }

 private:
  FakeCell* cell_;
};

class FakeMonitor final : public MonitorLink {
 public:
  explicit FakeMonitor(FakeCell* cell) : cell_(cell) {}
  std::unique_ptr<MonitorSession> Open(double) override {
    return std::make_unique<Session>(cell_);
  }

 private:
  class Session final : public MonitorSession {
   public:
    explicit Session(FakeCell* cell) : cell_(cell) {}
    bool Write(const v1::MonitorRequest& r) override { return cell_->Write(r); }
    std::vector<MonitorItem> Drain() override { return cell_->Drain(); }
    void WaitFor(std::chrono::microseconds) override {}
    bool closed() override { return false; }
    absl::Status Close() override { return absl::OkStatus(); }

   private:
    FakeCell* cell_;
  };
  FakeCell* cell_;
};

}  // namespace pmon::dec::testing
