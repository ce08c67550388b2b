// The DEC's state machine, transition by transition, against a fake driver and a fake monitor
// (test/fakes.h): success, mismatch → replan, low confidence → hold and re-check, re-check fails
// → safe stop, timeouts → safe stop, driver fault → safe stop, abort, transfer timeout, and the
// window and rate taken from the options. No MuJoCo, no gRPC.
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include "fakes.h"
#include "gtest/gtest.h"
#include "pmon/dec/controller.h"

namespace pmon::dec {
namespace {

using testing::FakeCell;
using testing::FakeDriver;
using testing::FakeMonitor;
using testing::ScriptedVerdict;
using S = TrialState;

class TrialTest : public ::testing::Test {
 protected:
  void SetUp() override {
    options_.task = "tasks/l_shape_planar.textproto";
    options_.pace = 0;
    options_.transfer.max_speed = 0;  // chained primitives unless a test turns transfers on
    auto t = TaskModel::FromTextFile(options_.task);
    ASSERT_TRUE(t.ok()) << t.status();
    task_ = std::make_unique<TaskModel>(std::move(*t));
  }
  // Makes the controller over a FakeCell (after the test set its options and script).
  void Make() {
    cell_ = std::make_unique<FakeCell>(task_.get(), options_.sample_rate_hz);
    auto c = Controller::Create(options_, std::make_unique<FakeDriver>(cell_.get()),
                                std::make_unique<FakeMonitor>(cell_.get()));
    ASSERT_TRUE(c.ok()) << c.status();
    controller_ = std::move(*c);
  }
  TrialResult Run(const v1::RunTaskRequest& req = {}) {
    TrialResult r;
    steps_.clear();
    absl::Status s = controller_->RunTask(
        req,
        [&](const v1::TaskProgress& p) {
          if (p.has_step()) steps_.push_back(p.step());
          if (p.done()) final_ = p;
          return on_progress_ ? on_progress_(p) : true;
        },
        &r);
    EXPECT_TRUE(s.ok()) << s;
    return r;
  }
  // True when `path` holds `seq` as consecutive states.
  static bool Has(const std::vector<S>& path, std::vector<S> seq) {
    return std::search(path.begin(), path.end(), seq.begin(), seq.end()) != path.end();
  }
  int E(const char* n) const { return task_->EventIndex(n); }

  ControllerOptions options_;
  std::unique_ptr<TaskModel> task_;
  std::unique_ptr<FakeCell> cell_;
  std::unique_ptr<Controller> controller_;
  std::vector<v1::StepProgress> steps_;
  v1::TaskProgress final_;
  std::function<bool(const v1::TaskProgress&)> on_progress_;
};

TEST_F(TrialTest, SuccessPathWithTransfersReachesTheGoal) {
  options_.transfer.max_speed = 0.01;
  options_.transfer.press = 0;  // the fake has no contacts to press into
  options_.quiet_s = 0.1;
  Make();
  cell_->script.clear();
  // Fake triggers during transfers happen only on a primitive's exact twist: none here.
  const TrialResult r = Run();
  EXPECT_EQ(r.stop.code, StopCode::kNone) << r.stop.reason;
  EXPECT_EQ(final_.outcome(), v1::TASK_OUTCOME_REACHED_GOAL);
  EXPECT_EQ(final_.final_state(), "g10");
  EXPECT_EQ(cell_->aborts, 0);
  ASSERT_EQ(steps_.size(), task_->trajectory().size());
  for (std::size_t i = 0; i < steps_.size(); ++i) {
    EXPECT_EQ(steps_[i].outcome(), v1::STEP_OUTCOME_MATCH) << i;
    EXPECT_EQ(steps_[i].desired_event(), task_->event(task_->trajectory()[i]).name());
    EXPECT_EQ(steps_[i].timings().transfer_s() > 0, i > 0) << i;
  }
  EXPECT_EQ(r.path.front(), S::kPrepare);
  EXPECT_EQ(r.path.back(), S::kDone);
  EXPECT_TRUE(Has(r.path, {S::kPrepare, S::kSettle, S::kStepStart, S::kPrimitive, S::kVerdict,
                           S::kAdvance, S::kStepStart, S::kTransfer, S::kPrimitive}));
  EXPECT_EQ(std::count(r.path.begin(), r.path.end(), S::kTransfer), 6);
  EXPECT_EQ(std::count(r.path.begin(), r.path.end(), S::kHold), 0);
  // The monitor was told the belief after every step (and the initial state).
  EXPECT_EQ(cell_->state_updates.front(), "g1");
  EXPECT_EQ(cell_->state_updates.back(), "g10");
}

TEST_F(TrialTest, EveryCommandedMotionIsAnnouncedToTheMonitorBeforeItsFirstSample) {
  options_.transfer.max_speed = 0.01;
  options_.transfer.press = 0;
  options_.quiet_s = 0.1;
  Make();
  const TrialResult r = Run();
  ASSERT_EQ(r.stop.code, StopCode::kNone) << r.stop.reason;
  // Per step: the transfer (not before the first primitive), its press on arrival, the primitive.
  std::vector<std::string> want;
  for (std::size_t i = 0; i < task_->trajectory().size(); ++i) {
    if (i > 0) {
      want.push_back("transfer");
      want.push_back("press");
    }
    want.push_back(task_->event(task_->trajectory()[i]).name());
  }
  std::vector<std::string> got;
  for (const auto& m : cell_->motion_starts) got.push_back(m.what);
  EXPECT_EQ(got, want);
  // The first primitive is announced after the settle and before it moves: every sample streamed
  // before it was at rest. Each later one comes after samples of the motion before it.
  ASSERT_FALSE(cell_->motion_starts.empty());
  EXPECT_GT(cell_->motion_starts.front().samples, 0);
  EXPECT_EQ(cell_->motion_starts.front().samples, cell_->motion_starts.front().rest_samples);
  for (std::size_t i = 1; i < cell_->motion_starts.size(); ++i) {
    EXPECT_GT(cell_->motion_starts[i].samples, cell_->motion_starts[i - 1].samples) << i;
  }
}

TEST_F(TrialTest, MismatchReplansFromTheRecognisedState) {
  Make();
  // Desired e1 (g1 → g2); the monitor says e3 (g1 → g6): replan g6 → g10, then the replanned
  // events are recognised as commanded.
  cell_->script.push_back({"e3", 0.95, {}, {}});
  const TrialResult r = Run();
  EXPECT_EQ(r.stop.code, StopCode::kNone) << r.stop.reason;
  ASSERT_GE(steps_.size(), 2u);
  EXPECT_EQ(steps_[0].outcome(), v1::STEP_OUTCOME_MISMATCH);
  EXPECT_EQ(steps_[0].new_state(), "g6");
  EXPECT_EQ(steps_[0].mismatches(), 1);
  auto path = task_->ShortestPath(task_->StateIndex("g6"), task_->StateIndex("g10"));
  ASSERT_TRUE(path.ok());
  ASSERT_EQ(steps_[0].plan_size(), static_cast<int>(path->size()));
  for (std::size_t i = 0; i < path->size(); ++i) {
    EXPECT_EQ(steps_[0].plan(i), task_->event((*path)[i]).name());
  }
  EXPECT_EQ(steps_[1].desired_event(), task_->event(path->front()).name());
  EXPECT_EQ(steps_.size(), 1 + path->size());
  EXPECT_EQ(final_.final_state(), "g10");
  EXPECT_EQ(final_.mismatches(), 1);
}

TEST_F(TrialTest, MismatchLimitSafeStops) {
  options_.max_replans = 0;
  Make();
  cell_->script.push_back({"e3", 0.95, {}, {}});
  const TrialResult r = Run();
  EXPECT_EQ(r.stop.code, StopCode::kMismatchLimit) << r.stop.reason;
  EXPECT_EQ(final_.outcome(), v1::TASK_OUTCOME_SAFE_STOP);
  EXPECT_EQ(r.path.back(), S::kSafeStop);
  EXPECT_EQ(cell_->aborts, 1);
}

TEST_F(TrialTest, LowConfidenceHoldsThenRechecksAndGoesOn) {
  Make();
  // e1 at 0.5 (e2 0.3, e3 0.2): hold, then the plan prior makes it 0.35 / 0.425 = 0.8235.
  cell_->script.push_back(
      {"e1", 0.5, {"e1", "e2", "e3"}, {std::log(0.5), std::log(0.3), std::log(0.2)}});
  const TrialResult r = Run();
  EXPECT_EQ(r.stop.code, StopCode::kNone) << r.stop.reason;
  EXPECT_TRUE(Has(r.path, {S::kPrimitive, S::kVerdict, S::kHold, S::kRecheck, S::kAdvance}));
  EXPECT_EQ(std::count(r.path.begin(), r.path.end(), S::kHold), 1);
  ASSERT_FALSE(steps_.empty());
  EXPECT_EQ(steps_[0].outcome(), v1::STEP_OUTCOME_LOW_CONFIDENCE);
  EXPECT_NEAR(steps_[0].confidence(), 0.35 / (0.35 + 0.045 + 0.03), 1e-12);
  EXPECT_EQ(steps_[0].new_state(), "g2");
  EXPECT_EQ(steps_[0].recoveries(), 1);
  // At rest: the settle (0.6 s) and the hold (0.3 s) at 500 Hz.
  EXPECT_EQ(cell_->rest_samples, 300 + 150);
  EXPECT_EQ(final_.final_state(), "g10");
}

TEST_F(TrialTest, RecheckThatStaysLowSafeStops) {
  Make();
  cell_->script.push_back(
      {"e2", 0.34, {"e1", "e2", "e3"}, {std::log(0.33), std::log(0.34), std::log(0.33)}});
  v1::RunTaskRequest req;
  req.set_min_confidence(0.9);  // the plan prior lifts e1 to 0.697 only
  const TrialResult r = Run(req);
  EXPECT_EQ(r.stop.code, StopCode::kLowConfidence) << r.stop.reason;
  EXPECT_TRUE(Has(r.path, {S::kVerdict, S::kHold, S::kRecheck, S::kSafeStop}));
  EXPECT_EQ(final_.outcome(), v1::TASK_OUTCOME_SAFE_STOP);
  EXPECT_EQ(final_.final_state(), "g1");
  ASSERT_EQ(steps_.size(), 1u);
  EXPECT_EQ(steps_[0].outcome(), v1::STEP_OUTCOME_LOW_CONFIDENCE);
  EXPECT_EQ(cell_->aborts, 1);
}

TEST_F(TrialTest, UnknownAsThePlannedEventHoldsRechecksAndGoesOn) {
  Make();
  // A confident e1 (the planned event) that the monitor calls unknown: hold, re-check with the
  // plan prior, accepted as the planned event.
  ScriptedVerdict v{
      "e1", 0.99, {"e1", "e2", "e3"}, {std::log(0.99), std::log(0.005), std::log(0.005)}};
  v.unknown = true;
  cell_->script.push_back(v);
  const TrialResult r = Run();
  EXPECT_EQ(r.stop.code, StopCode::kNone) << r.stop.reason;
  EXPECT_TRUE(Has(r.path, {S::kPrimitive, S::kVerdict, S::kHold, S::kRecheck, S::kAdvance}));
  ASSERT_FALSE(steps_.empty());
  EXPECT_EQ(steps_[0].outcome(), v1::STEP_OUTCOME_LOW_CONFIDENCE);
  EXPECT_NE(steps_[0].note().find("unknown"), std::string::npos) << steps_[0].note();
  EXPECT_EQ(final_.final_state(), "g10");
}

TEST_F(TrialTest, UnknownHoldsRechecksThenSafeStops) {
  Make();
  // A confident e2 (not the planned e1) that the monitor calls unknown: hold and re-check; the
  // re-check names e2, which an unknown window cannot be taken for, so it stops safely.
  ScriptedVerdict v{
      "e2", 0.99, {"e1", "e2", "e3"}, {std::log(0.005), std::log(0.99), std::log(0.005)}};
  v.unknown = true;
  cell_->script.push_back(v);
  const TrialResult r = Run();
  EXPECT_EQ(r.stop.code, StopCode::kLowConfidence) << r.stop.reason;
  EXPECT_NE(r.stop.reason.find("unknown"), std::string::npos) << r.stop.reason;
  EXPECT_TRUE(Has(r.path, {S::kPrimitive, S::kVerdict, S::kHold, S::kRecheck, S::kSafeStop}));
  EXPECT_EQ(final_.outcome(), v1::TASK_OUTCOME_SAFE_STOP);
  EXPECT_EQ(final_.final_state(), "g1");  // the belief did not follow the unknown window
  ASSERT_EQ(steps_.size(), 1u);
  EXPECT_EQ(steps_[0].outcome(), v1::STEP_OUTCOME_LOW_CONFIDENCE);
  EXPECT_EQ(cell_->aborts, 1);
  // At rest: the settle (0.6 s) and the hold (0.3 s) before the stop.
  EXPECT_EQ(cell_->rest_samples, 300 + 150);
}

// Early verdicts: a provisional verdict 128 ms after each trigger, the final at 512 ms.
class EarlyTrialTest : public TrialTest {
 protected:
  void WithTransfers() {
    options_.transfer.max_speed = 0.01;
    options_.transfer.press = 0;  // the fake has no contacts to press into
    options_.quiet_s = 0.1;
  }
  void MakeEarly() {
    Make();
    cell_->provisional_after_s = 0.128;
  }
};

TEST_F(EarlyTrialTest, ActsOnTheProvisionalVerdictAndItsAgreeingFinalCompletesTheStep) {
  WithTransfers();
  MakeEarly();
  const TrialResult r = Run();
  EXPECT_EQ(r.stop.code, StopCode::kNone) << r.stop.reason;
  EXPECT_EQ(final_.final_state(), "g10");
  EXPECT_EQ(std::count(r.path.begin(), r.path.end(), S::kHold), 0);
  ASSERT_EQ(steps_.size(), task_->trajectory().size());
  for (std::size_t i = 0; i < steps_.size(); ++i) {
    const v1::StepProgress& s = steps_[i];
    EXPECT_EQ(s.step(), static_cast<int>(i));  // emitted in order, each once its final was in
    EXPECT_TRUE(s.provisional()) << i;
    EXPECT_EQ(s.samples_used(), 65);  // 128 ms at 500 Hz, the trigger included
    EXPECT_TRUE(s.final_agrees()) << i;
    EXPECT_EQ(s.final_event(), s.recognised_event());
    EXPECT_EQ(s.outcome(), v1::STEP_OUTCOME_MATCH);
    // Acted on at 128 ms (rounded up to the 10-sample chunk), the final at 512 ms.
    EXPECT_GE(s.timings().latency_ms(), 128.0);
    EXPECT_LT(s.timings().latency_ms(), 128.0 + 20.0 + 50.0);  // chunk + wall time
    EXPECT_GE(s.timings().final_latency_ms(), 512.0);
    EXPECT_EQ(s.kind(), "");
  }
}

TEST_F(EarlyTrialTest, AContradictingFinalIsRecheckedAfterAHoldAndReplanned) {
  WithTransfers();
  MakeEarly();
  // e1 (g1 → g2) is acted on from its provisional verdict; its final, arriving during the
  // transfer to e5's start pose, says e3 (g1 → g6): hold, re-check on the final, replan g6 → g10.
  cell_->script.push_back({"e3", 0.95, {}, {}});
  const TrialResult r = Run();
  EXPECT_EQ(r.stop.code, StopCode::kNone) << r.stop.reason;
  EXPECT_TRUE(Has(r.path, {S::kTransfer, S::kHold, S::kRecheck, S::kAdvance, S::kStepStart}));
  ASSERT_GE(steps_.size(), 3u);
  EXPECT_TRUE(steps_[0].provisional());
  EXPECT_EQ(steps_[0].recognised_event(), "e1");
  EXPECT_EQ(steps_[0].final_event(), "e3");
  EXPECT_FALSE(steps_[0].final_agrees());
  const v1::StepProgress& re = steps_[1];
  EXPECT_EQ(re.kind(), "recheck");
  EXPECT_EQ(re.trigger_ns(), 0);     // no new verdict: not scored twice
  EXPECT_EQ(re.from_state(), "g1");  // the step's belief, restored
  EXPECT_EQ(re.recognised_event(), "e3");
  EXPECT_EQ(re.outcome(), v1::STEP_OUTCOME_MISMATCH);
  EXPECT_EQ(re.new_state(), "g6");
  auto path = task_->ShortestPath(task_->StateIndex("g6"), task_->StateIndex("g10"));
  ASSERT_TRUE(path.ok());
  ASSERT_EQ(re.plan_size(), static_cast<int>(path->size()));
  EXPECT_EQ(steps_[2].desired_event(), task_->event(path->front()).name());
  EXPECT_EQ(final_.final_state(), "g10");
  EXPECT_EQ(final_.mismatches(), 1);
  // The monitor was told the re-checked belief.
  EXPECT_NE(std::find(cell_->state_updates.begin(), cell_->state_updates.end(), "g6"),
            cell_->state_updates.end());
}

TEST_F(EarlyTrialTest, AContradictingUnknownFinalSafeStops) {
  MakeEarly();  // no transfers: the final is awaited at rest before the next primitive
  ScriptedVerdict f{
      "e2", 0.99, {"e1", "e2", "e3"}, {std::log(0.005), std::log(0.99), std::log(0.005)}};
  f.unknown = true;
  cell_->script.push_back(f);
  const TrialResult r = Run();
  EXPECT_EQ(r.stop.code, StopCode::kLowConfidence) << r.stop.reason;
  EXPECT_TRUE(Has(r.path, {S::kAdvance, S::kStepStart, S::kHold, S::kRecheck, S::kSafeStop}));
  EXPECT_EQ(final_.outcome(), v1::TASK_OUTCOME_SAFE_STOP);
  EXPECT_EQ(final_.final_state(), "g1");  // the provisional e1 undone
  ASSERT_GE(steps_.size(), 2u);
  EXPECT_FALSE(steps_[0].final_agrees());
  EXPECT_EQ(steps_[1].kind(), "recheck");
  EXPECT_EQ(cell_->aborts, 1);
}

TEST_F(EarlyTrialTest, OffTheFinalIsActedOn) {
  options_.act_on_provisional = false;
  MakeEarly();
  const TrialResult r = Run();
  EXPECT_EQ(r.stop.code, StopCode::kNone) << r.stop.reason;
  ASSERT_FALSE(steps_.empty());
  for (const v1::StepProgress& s : steps_) {
    EXPECT_FALSE(s.provisional());
    EXPECT_GE(s.timings().latency_ms(), 512.0);
    EXPECT_EQ(s.timings().final_latency_ms(), s.timings().latency_ms());
  }
}

TEST_F(TrialTest, AnEventDuringATransferUpdatesTheBeliefAndThePlan) {
  options_.transfer_events = true;  // off by default (options.h says why)
  options_.transfer.max_speed = 0.01;
  options_.transfer.press = 0;
  options_.quiet_s = 0.1;
  Make();
  // After e1 (belief g2), the transfer to e5's start pose triggers and the monitor recognises e5
  // itself (g2 → g3) before its primitive ran: belief and plan follow it (from g3: e8 …). (e4,
  // back to g1, would do as well, but the fake cannot tell e2 from e1: the same primitive.)
  const int e5 = E("e5");
  ASSERT_EQ(task_->event_from(e5), task_->StateIndex("g2"));
  const int to = task_->event_to(e5);
  auto path = task_->ShortestPath(to, task_->StateIndex("g10"));
  ASSERT_TRUE(path.ok());
  cell_->transfer_script.push_back({"e5", 0.97, {}, {}});
  const TrialResult r = Run();
  EXPECT_EQ(r.stop.code, StopCode::kNone) << r.stop.reason;
  ASSERT_EQ(steps_.size(), 2 + path->size());
  const v1::StepProgress& t = steps_[1];
  EXPECT_EQ(t.kind(), "transfer");
  EXPECT_EQ(t.from_state(), "g2");
  EXPECT_EQ(t.recognised_event(), "e5");
  EXPECT_EQ(t.new_state(), task_->state(to).name());
  EXPECT_EQ(t.outcome(), v1::STEP_OUTCOME_MISMATCH);
  EXPECT_NE(t.trigger_ns(), 0);
  ASSERT_EQ(t.plan_size(), static_cast<int>(path->size()));
  EXPECT_EQ(steps_[2].desired_event(), task_->event(path->front()).name());
  EXPECT_EQ(steps_[2].from_state(), task_->state(to).name());
  EXPECT_EQ(final_.final_state(), "g10");
  EXPECT_EQ(final_.mismatches(), 1);
  EXPECT_TRUE(Has(r.path, {S::kTransfer, S::kStepStart, S::kTransfer, S::kPrimitive}));
  // Off: the same transfer event is counted and ignored, and the plan goes on unchanged.
  options_.transfer_events = false;
  Make();
  cell_->transfer_script.push_back({"e5", 0.97, {}, {}});
  const TrialResult off = Run();
  EXPECT_EQ(off.stop.code, StopCode::kNone) << off.stop.reason;
  ASSERT_EQ(steps_.size(), task_->trajectory().size());
  EXPECT_EQ(steps_[1].transfer_triggers(), 1);
  EXPECT_EQ(final_.mismatches(), 0);
}

TEST_F(TrialTest, NoEventBeforeTheTimeoutSafeStops) {
  Make();
  cell_->never_trigger = true;
  const TrialResult r = Run();
  EXPECT_EQ(r.stop.code, StopCode::kEventTimeout) << r.stop.reason;
  EXPECT_TRUE(Has(r.path, {S::kPrimitive, S::kSafeStop}));
  ASSERT_EQ(steps_.size(), 1u);
  EXPECT_EQ(steps_[0].outcome(), v1::STEP_OUTCOME_TIMEOUT);
  EXPECT_EQ(final_.outcome(), v1::TASK_OUTCOME_SAFE_STOP);
  EXPECT_EQ(cell_->aborts, 1);
  // The bound is event_timeout_factor × the primitive's timeout_s (+ one chunk).
  const double timeout = task_->event(E("e1")).primitive().timeout_s() * 1.5;
  EXPECT_NEAR(static_cast<double>(cell_->samples - 300) / 500.0, timeout, 0.03);
}

TEST_F(TrialTest, NoVerdictAfterTheTriggerSafeStops) {
  Make();
  cell_->never_verdict = true;
  const TrialResult r = Run();
  EXPECT_EQ(r.stop.code, StopCode::kVerdictTimeout) << r.stop.reason;
  ASSERT_EQ(steps_.size(), 1u);
  EXPECT_EQ(steps_[0].outcome(), v1::STEP_OUTCOME_TIMEOUT);
  EXPECT_EQ(cell_->triggers, 1);
}

TEST_F(TrialTest, TheVerdictDeadlineIsTheConfiguredWindowPlusGrace) {
  // The fake monitor answers 1.4 s after the trigger: within 0.512 + 1 s, not within 0.2 + 1 s.
  options_.window_s = 0.512;
  Make();
  cell_->verdict_after_s = 1.4;
  EXPECT_EQ(Run().stop.code, StopCode::kNone);
  options_.window_s = 0.2;
  Make();
  cell_->verdict_after_s = 1.4;
  EXPECT_EQ(Run().stop.code, StopCode::kVerdictTimeout);
}

TEST_F(TrialTest, TheSampleRateComesFromTheOptions) {
  options_.sample_rate_hz = 1000;
  Make();
  cell_->never_trigger = true;
  (void)Run();
  // The settle: 0.6 s at 1 kHz.
  EXPECT_EQ(cell_->rest_samples, 600);
}

TEST_F(TrialTest, DriverFaultSafeStops) {
  Make();
  cell_->fault_after_samples = 400;  // during the first primitive (after the 300-sample settle)
  const TrialResult r = Run();
  EXPECT_EQ(r.stop.code, StopCode::kDriverFault) << r.stop.reason;
  EXPECT_NE(r.stop.reason.find("torque limit"), std::string::npos) << r.stop.reason;
  ASSERT_EQ(steps_.size(), 1u);
  EXPECT_EQ(steps_[0].outcome(), v1::STEP_OUTCOME_FAULT);
  EXPECT_EQ(final_.outcome(), v1::TASK_OUTCOME_SAFE_STOP);
  EXPECT_TRUE(Has(r.path, {S::kPrimitive, S::kSafeStop}));
  EXPECT_EQ(cell_->aborts, 1);
}

TEST_F(TrialTest, TransferThatDoesNotArriveSafeStops) {
  options_.transfer.max_speed = 0.01;
  options_.transfer.timeout_s = 0.05;  // far too short for any start pose
  Make();
  const TrialResult r = Run();
  EXPECT_EQ(r.stop.code, StopCode::kTransferTimeout) << r.stop.reason;
  EXPECT_TRUE(Has(r.path, {S::kStepStart, S::kTransfer, S::kSafeStop}));
  ASSERT_EQ(steps_.size(), 2u);
  EXPECT_EQ(steps_[1].outcome(), v1::STEP_OUTCOME_TIMEOUT);
}

TEST_F(TrialTest, AbortStopsTheRunningTrial) {
  Make();
  on_progress_ = [&](const v1::TaskProgress& p) {
    if (p.has_step()) {
      EXPECT_TRUE(controller_->Abort("operator"));
    }
    return true;
  };
  const TrialResult r = Run();
  EXPECT_EQ(r.stop.code, StopCode::kAbortRequested);
  EXPECT_EQ(r.stop.reason, "operator");
  EXPECT_EQ(r.path.back(), S::kAborted);
  EXPECT_EQ(final_.outcome(), v1::TASK_OUTCOME_ABORTED_BY_USER);
  EXPECT_EQ(steps_.size(), 1u);
}

TEST_F(TrialTest, ACancelledClientGetsNoFinalMessage) {
  Make();
  on_progress_ = [](const v1::TaskProgress&) { return false; };
  const TrialResult r = Run();
  EXPECT_EQ(r.stop.code, StopCode::kClientCancelled);
  EXPECT_FALSE(final_.done());
}

TEST_F(TrialTest, BadRequestsNameTheField) {
  Make();
  v1::RunTaskRequest req;
  req.add_events("e99");
  absl::Status s = controller_->RunTask(req, [](const v1::TaskProgress&) { return true; });
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("RunTaskRequest.events[0]"), std::string::npos) << s;
  v1::RunTaskRequest gap;
  gap.add_events("e1");
  gap.add_events("e8");  // e1 ends in g2, e8 leaves g3
  s = controller_->RunTask(gap, [](const v1::TaskProgress&) { return true; });
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("events[1]"), std::string::npos) << s;
}

// Issue 17: a NaN start pose (or an infinite factor) is refused at the edge, before the cell is
// touched, naming the field.
TEST_F(TrialTest, NonFiniteNumbersAreRefusedBeforeAnyMotion) {
  Make();
  v1::RunTaskRequest req;
  req.mutable_start_pose()->set_x(std::nan(""));
  absl::Status s = controller_->RunTask(req, [](const v1::TaskProgress&) { return true; });
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(s.message(), "RunTaskRequest.start_pose.x = nan. Violated constraint: finite");
  v1::RunTaskRequest factor;
  factor.set_event_timeout_factor(std::numeric_limits<double>::infinity());
  s = controller_->RunTask(factor, [](const v1::TaskProgress&) { return true; });
  EXPECT_EQ(s.message(), "RunTaskRequest.event_timeout_factor = inf. Violated constraint: finite");
  v1::RunTaskRequest slip;
  auto* d = slip.add_disturbances();
  d->set_kind("slip");
  d->set_dtheta(-std::numeric_limits<double>::infinity());
  s = controller_->RunTask(slip, [](const v1::TaskProgress&) { return true; });
  EXPECT_EQ(s.message(),
            "RunTaskRequest.disturbances[0].dtheta = -inf. Violated constraint: finite");
  EXPECT_EQ(cell_->samples, 0);  // nothing ran
  EXPECT_EQ(cell_->aborts, 0);
}

TEST(StopCodeTest, OutcomesOfTheCodes) {
  EXPECT_EQ(StepOutcomeFor(StopCode::kTransferTimeout), v1::STEP_OUTCOME_TIMEOUT);
  EXPECT_EQ(StepOutcomeFor(StopCode::kEventTimeout), v1::STEP_OUTCOME_TIMEOUT);
  EXPECT_EQ(StepOutcomeFor(StopCode::kDriverFault), v1::STEP_OUTCOME_FAULT);
  EXPECT_EQ(StepOutcomeFor(StopCode::kMonitorClosed), v1::STEP_OUTCOME_FAULT);
  EXPECT_EQ(TaskOutcomeFor(StopCode::kNone), v1::TASK_OUTCOME_REACHED_GOAL);
  EXPECT_EQ(TaskOutcomeFor(StopCode::kAbortRequested), v1::TASK_OUTCOME_ABORTED_BY_USER);
  EXPECT_EQ(TaskOutcomeFor(StopCode::kDriverRpc), v1::TASK_OUTCOME_SAFE_STOP);
  EXPECT_EQ(StopCodeName(StopCode::kVerdictTimeout), "verdict_timeout");
}

}  // namespace
}  // namespace pmon::dec
