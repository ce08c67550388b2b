#pragma once
// One trial of the discrete event controller as an explicit state machine: one method per state,
// each returning the next state. Controller::RunTask (controller.h) validates the request, makes
// a Trial and runs it; tests drive it with a fake driver and a fake monitor (test/trial_test.cc).
//
// Transition table (the only transitions there are; Run() records the path taken):
//
//   state       | condition                                              | next
//   ------------+--------------------------------------------------------+---------------------
//   kPrepare    | driver ready (fault cleared, servo on, homed), reset    | kSettle
//               | at the start pose, Monitor stream opened                |
//               | a driver call failed / homing did not finish           | kSafeStop
//   kSettle     | settle_s at rest streamed (its trigger is ignored)     | kStepStart
//               | stream failure / driver fault / abort                  | kSafeStop / kAborted
//   kStepStart  | disturbances of this step applied; step > 0 and        | kTransfer
//               | transfers on                                           |
//               | step 0, or transfer.max_speed = 0 (an awaited final in | kPrimitive
//               | first, at rest; contradicting: kHold, re-check)        |
//               | a driver call failed (slip reset)                      | kSafeStop
//   kTransfer   | arrived, held transfer.hold_s, quiet_s since the last  | kPrimitive
//               | trigger, its verdict in or overdue, and the final of an |
//               | acted-on provisional verdict in                        |
//               | that final contradicts the provisional                 | kHold (re-check)
//               | a transfer event (listening): replanned                | kStepStart
//               | … and the new plan is empty (belief = goal)            | kDone
//               | … mismatch limit / no path                             | kSafeStop (MISMATCH)
//               | not arrived within transfer.timeout_s, or an awaited   | kSafeStop (TIMEOUT)
//               | final not within window_s + kVerdictGraceS             |
//               | stream failure / driver fault / monitor closed         | kSafeStop (FAULT)
//   kPrimitive  | the verdict of the first trigger since its first sample| kVerdict
//               | (act_on_provisional: its actionable provisional verdict |
//               | once the primitive ran provisional_motion_s after it)  |
//               | no trigger within event_timeout_factor × timeout_s, or | kSafeStop (TIMEOUT)
//               | no verdict within window_s + kVerdictGraceS            |
//               | stream failure / driver fault / monitor closed         | kSafeStop (FAULT)
//   kVerdict    | confidence < min_confidence, no event, or `unknown`    | kHold
//               | match, or mismatch with a replanned path               | kAdvance
//               | mismatch limit / no path to the goal                   | kSafeStop (MISMATCH)
//   kHold       | hold_s at zero velocity streamed                       | kRecheck
//               | stream failure / driver fault                          | kSafeStop
//   kRecheck    | plan-prior posterior ≥ recheck_min_confidence (match/replan) | kAdvance
//               | else, `unknown`, or mismatch limit / no path            | kSafeStop
//   kAdvance    | plan done (belief = goal), an awaited final agreeing   | kDone
//               | plan done, the awaited final contradicting             | kHold (re-check)
//               | more events                                            | kStepStart
//               | the client cancelled (emit returned false)             | kAborted
//   (streaming) | Controller::Abort (checked before every chunk)         | kAborted
//   kSafeStop, kAborted, kDone: terminal (the driver is told Abort unless kDone; the final
//   TaskProgress is emitted unless the client cancelled).
//
// Time: the trial counts simulated time in the driver's stamps (ns); the pace (× real time) is
// kept against the wall clock. The driver's ground truth (MuJoCo's contact state) is never read
// for a decision; it is copied into the progress messages for evaluation only.
//
// Threading: Run() runs on the caller's thread; `aborted` may be set from any thread.
//
//   Trial trial(context, request, plan, emit);
//   TrialResult r = trial.Run();  // r.stop.code == StopCode::kNone: goal reached

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pmon/dec/decide.h"
#include "pmon/dec/links.h"
#include "pmon/dec/options.h"
#include "pmon/dec/stop.h"
#include "pmon/framework/signal.h"
#include "pmon/framework/task_model.h"
#include "pmon/geometry/contact_map.h"
#include "pmon/geometry/planar.h"
#include "pmon/v1/controller.pb.h"

namespace pmon::dec {

enum class TrialState {
  kPrepare,
  kSettle,
  kStepStart,
  kTransfer,
  kPrimitive,
  kVerdict,
  kHold,
  kRecheck,
  kAdvance,
  kSafeStop,
  kAborted,
  kDone,
};
std::string_view TrialStateName(TrialState s);

// What the trial needs from its controller (all outlive the Trial).
struct TrialContext {
  const ControllerOptions* options = nullptr;
  const TaskModel* task = nullptr;
  const geometry::ContactMapper* mapper = nullptr;  // press directions of transfers
  DriverLink* driver = nullptr;
  MonitorLink* monitor = nullptr;
  // Non-empty when an abort was requested: the reason.
  std::function<std::optional<std::string>()> aborted;
};

// The request resolved against the task and the controller's defaults.
struct TrialPlan {
  std::vector<int> events;  // the plan: a path in the contact network
  int goal = -1;
  int max_replans = 4;
  double min_confidence = 0.6;
  double recheck_min_confidence = 0.6;  // ControllerOptions::recheck_min_confidence, resolved
  double event_timeout_factor = 1.5;
};

struct TrialResult {
  Stop stop;                     // code kNone: reached the goal
  std::vector<TrialState> path;  // the states visited, in order
};

class Trial {
 public:
  using Emit = std::function<bool(const pmon::v1::TaskProgress&)>;
  Trial(const TrialContext& context, const pmon::v1::RunTaskRequest& request, TrialPlan plan,
        Emit emit);
  Trial(const Trial&) = delete;
  Trial& operator=(const Trial&) = delete;

  // Runs from kPrepare to a terminal state; emits the step messages and the final message.
  TrialResult Run();

 private:
  // One method per state; each returns the next state.
  TrialState Prepare();
  TrialState Settle();
  TrialState StepStart();
  TrialState Transfer();
  TrialState Primitive();
  TrialState Verdict();
  TrialState Hold();
  TrialState Recheck();
  TrialState Advance();
  // The terminal states' work: driver Abort unless done, close the stream, the final message.
  void Finish(TrialState terminal);

  // Records a stop; emits the current step with `step_outcome` and the reason as its note when
  // that is not UNSPECIFIED. Returns kAborted for the abort codes, else kSafeStop.
  TrialState StopWith(StopCode code, std::string reason,
                      pmon::v1::StepOutcome step_outcome = pmon::v1::STEP_OUTCOME_UNSPECIFIED);
  TrialState StopStep(const Stop& s) { return StopWith(s.code, s.reason, StepOutcomeFor(s.code)); }
  // Streams `n` samples holding `twist` (nullptr: at rest), in chunks, and forwards every batch
  // to the monitor; nullopt when all went through.
  std::optional<Stop> StreamAtRest(int n);
  std::optional<Stop> StreamChunk(const pmon::v1::Twist2* twist, int n);
  std::optional<Stop> CheckAbort();
  // Applies the decision of a verdict (or of its re-check): belief, plan, counters, the step
  // message, the monitor's state.
  TrialState Apply(const Decision& d);
  // Early verdicts: a provisional verdict the DEC may act on (a known event, confident, not
  // unknown); a final that contradicts the provisional event.
  bool Actionable(const pmon::v1::Verdict& v) const;
  bool Contradicts(const pmon::v1::Verdict& final, const std::string& provisional_event) const;
  // The awaited final arrived: completes and emits the acted step; when it contradicts, restores
  // the step's belief and plan and sets up its re-check (sp_, verdict_): true.
  bool ResolveAwaited(const pmon::v1::Verdict& final, Clock::time_point received);
  // At rest until the awaited final is in: nullopt when it agreed, else the next state (kHold
  // for a re-check, kSafeStop when it never came).
  std::optional<TrialState> AwaitFinal();
  // Listening during a transfer: a final verdict of a transfer trigger that names an event out
  // of the believed state updates belief and plan (nullopt: nothing to act on).
  std::optional<TrialState> TransferEvent(const pmon::v1::Verdict& v, Clock::time_point received);
  // Evaluation only: the step's truth_event/onset — the first labelled change from transition
  // `from_transition` on, not before `not_before` — and truth_state.
  void SetTruth(std::size_t from_transition, std::int64_t not_before,
                pmon::v1::StepProgress& step) const;
  // Event-to-verdict latency as for StepTimings.latency_ms; *window_s and *wall_ms its parts.
  double LatencyMs(const pmon::v1::Verdict& v, Clock::time_point received, double* window_s,
                   double* wall_ms) const;
  Decision DecideVerdict() const;
  void SetMonitorState();
  // Tells the monitor a commanded motion starts with the next batch (MotionStart: the server's
  // detector blanks its transient for its motion_blank_s): each primitive, each transfer, and
  // the press that follows a transfer's arrival.
  void SendMotionStart(const std::string& what);
  std::int64_t Ns(double s) const { return static_cast<std::int64_t>(s * 1e9); }
  int Samples(double s) const;

  const TrialContext ctx_;
  const ControllerOptions& o_;
  const TaskModel& task_;
  const pmon::v1::RunTaskRequest& req_;
  TrialPlan plan_;
  Emit emit_;
  const std::int64_t sample_ns_;

  // Trial state.
  std::unique_ptr<MonitorSession> session_;
  Stop stop_;
  int steps_ = 0, mismatches_ = 0, recoveries_ = 0;
  int belief_ = -1;
  int truth_state_ = -1;  // evaluation only: the driver's ground truth
  geometry::Pose pose_;   // the workpiece pose of the last sample received
  bool cancelled_ = false;
  Clock::time_point wall0_;
  pmon::v1::TaskProgress final_;
  pmon::v1::SensorBatch recording_;    // record_samples: every batch, appended (sensor_batch.h)
  std::vector<Sample> recorded_rows_;  // one batch as rows on its way into recording_
  std::vector<std::string> recording_truth_;

  // Streaming state.
  std::int64_t stamp_offset_ = 0;  // added to the driver's stamps (its clock restarts on a reset)
  std::int64_t last_stamp_ = 0;
  std::int64_t sim_elapsed_ns_ = 0;
  Clock::time_point pace_start_;
  struct SentBatch {
    std::int64_t last_stamp;
    Clock::time_point sent;
  };
  std::deque<SentBatch> sent_;
  // Ground-truth transitions seen (evaluation only): stamp, from, to.
  struct Transition {
    std::int64_t stamp;
    int from, to;
  };
  std::vector<Transition> transitions_;
  int truth_prev_ = -2;  // the last sample's ground-truth state (-2: none yet)

  // The current step.
  pmon::v1::StepProgress sp_;
  int desired_ = -1;
  std::int64_t step_start_ = 0;
  std::size_t transitions_before_ = 0;
  std::int64_t trigger_ns_ = 0;
  std::optional<pmon::v1::Verdict> verdict_;  // the one the step acts on
  Clock::time_point verdict_at_;
  std::optional<pmon::v1::Verdict> step_final_;  // its final, when it came within the primitive
  Clock::time_point step_final_at_;
  int disturbed_step_ = -1;  // the step whose disturbances were applied (once, on a replan too)

  // A step that acted on a provisional verdict whose final is still to come.
  struct Awaited {
    std::uint64_t event_id = 0;
    std::string event;            // the provisional verdict's
    int from = -1, desired = -1;  // belief and desired event before the step was applied
    std::vector<int> plan;        // the plan before
    int mismatches = 0, recoveries = 0;
    std::int64_t trigger_ns = 0;
    pmon::v1::StepProgress step;  // the step's message, emitted once the final is in
    bool step_ready = false;      // Advance has filled `step`
  };
  std::optional<Awaited> awaited_;
};

}  // namespace pmon::dec
