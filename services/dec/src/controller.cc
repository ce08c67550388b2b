#include "pmon/dec/controller.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <iostream>
#include <limits>
#include <map>
#include <optional>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "pmon/service/serve.h"
#include "pmon/service/status.h"
#include "pmon/sim/generator.h"

namespace pmon::dec {
namespace {

using Clock = std::chrono::steady_clock;
namespace v1 = pmon::v1;

constexpr double kSampleRateHz = 500.0;  // the driver's sensor rate
constexpr std::int64_t kSampleNs = 2'000'000;

std::chrono::system_clock::time_point Deadline(double s) {
  return std::chrono::system_clock::now() +
         std::chrono::microseconds(static_cast<std::int64_t>(s * 1e6));
}

using service::FromGrpcStatus;
using service::ToGrpcStatus;

std::string EventName(const TaskModel& task, int k) {
  return k >= 0 ? task.event(k).name() : std::string();
}
std::string StateName(const TaskModel& task, int s) {
  return s >= 0 ? task.state(s).name() : std::string();
}

// Reads the Monitor stream's responses on its own thread into a queue.
class MonitorLink {
 public:
  MonitorLink(v1::MonitorService::Stub* stub, double deadline_s) {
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
  ~MonitorLink() { Close(); }

  bool Write(const v1::MonitorRequest& r) { return stream_->Write(r); }

  struct Item {
    v1::MonitorResponse response;
    Clock::time_point received;
  };
  // Everything received so far.
  std::vector<Item> Drain() {
    std::lock_guard<std::mutex> l(mu_);
    std::vector<Item> out(queue_.begin(), queue_.end());
    queue_.clear();
    return out;
  }
  // Waits up to `wait` for something to arrive (used when running faster than real time, so that
  // the monitor's answer to a batch can come back before the next chunk moves the arm on).
  void WaitFor(std::chrono::microseconds wait) {
    std::unique_lock<std::mutex> l(mu_);
    cv_.wait_for(l, wait, [this] { return !queue_.empty() || closed_; });
  }
  bool closed() {
    std::lock_guard<std::mutex> l(mu_);
    return closed_;
  }

  absl::Status Close() {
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
  std::deque<Item> queue_;
  bool closed_ = false, finished_ = false;
  absl::Status finish_status_;
};

}  // namespace

Decision Decide(const TaskModel& task, int from, int desired, int goal, int recognised,
                double confidence, const std::vector<int>& admissible,
                const std::vector<double>& log_posterior, int mismatches, int max_replans,
                double min_confidence) {
  Decision d;
  d.confidence = confidence;
  const int desired_to = task.event_to(desired);
  if (recognised < 0 || confidence < min_confidence) {
    // Re-check: combine the verdict's posterior with the plan's prior.
    d.outcome = v1::STEP_OUTCOME_LOW_CONFIDENCE;
    int best = -1;
    double best_p = 0.0;
    if (!admissible.empty() && admissible.size() == log_posterior.size()) {
      const double others = admissible.size() > 1
                                ? (1.0 - kPlanPrior) / static_cast<double>(admissible.size() - 1)
                                : 0.0;
      std::vector<double> lp(admissible.size());
      double mx = -INFINITY;
      for (std::size_t i = 0; i < admissible.size(); ++i) {
        const double prior = admissible[i] == desired ? kPlanPrior : others;
        lp[i] = log_posterior[i] + (prior > 0 ? std::log(prior) : -INFINITY);
        mx = std::max(mx, lp[i]);
      }
      double z = 0.0;
      for (double v : lp) z += std::exp(v - mx);
      for (std::size_t i = 0; i < admissible.size(); ++i) {
        const double p = std::exp(lp[i] - mx) / z;
        if (p > best_p) best_p = p, best = admissible[i];
      }
    }
    if (best < 0 || best_p < min_confidence) {
      d.new_state = from;
      d.stop = true;
      d.reason = absl::StrCat("low confidence ", confidence, " (re-check with the plan prior: ",
                              best < 0 ? std::string("no posterior") : absl::StrCat(best_p), " < ",
                              min_confidence, ")");
      return d;
    }
    d.note = absl::StrCat("re-check: ", EventName(task, best), " at ", best_p,
                          " with the plan prior (verdict ", confidence, ")");
    recognised = best;
    d.confidence = best_p;
  }
  const int to = task.event_to(recognised);
  d.new_state = to;
  if (to == desired_to) {
    if (d.outcome == v1::STEP_OUTCOME_UNSPECIFIED) d.outcome = v1::STEP_OUTCOME_MATCH;
    return d;
  }
  d.outcome = v1::STEP_OUTCOME_MISMATCH;
  if (mismatches + 1 > max_replans) {
    d.stop = true;
    d.reason = absl::StrCat("mismatch limit: ", mismatches + 1, " mismatches > max_replans ",
                            max_replans, " (recognised ", EventName(task, recognised), " → ",
                            StateName(task, to), ", desired ", StateName(task, desired_to), ")");
    return d;
  }
  auto path = task.ShortestPath(to, goal);
  if (!path.ok()) {
    d.stop = true;
    d.reason =
        absl::StrCat("no path from ", StateName(task, to), " to the goal ", StateName(task, goal));
    return d;
  }
  d.plan = *path;
  std::vector<std::string> names;
  for (int k : d.plan) names.push_back(EventName(task, k));
  d.note = absl::StrCat(d.note.empty() ? "" : d.note + "; ", "replanned from ", StateName(task, to),
                        ": ", absl::StrJoin(names, " "));
  return d;
}

Controller::Controller(ControllerOptions options, TaskModel task, pmon::sim::ContactMapper mapper)
    : options_(std::move(options)), task_(std::move(task)), mapper_(std::move(mapper)) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(64 << 20);
  args.SetMaxSendMessageSize(64 << 20);
  scorbot_ = v1::ScorbotService::NewStub(grpc::CreateCustomChannel(
      options_.scorbot_address, grpc::InsecureChannelCredentials(), args));
  monitor_ = v1::MonitorService::NewStub(grpc::CreateCustomChannel(
      options_.monitor_address, grpc::InsecureChannelCredentials(), args));
}

absl::StatusOr<std::unique_ptr<Controller>> Controller::Create(const ControllerOptions& o) {
  auto bad = [](const std::string& field, auto value, const std::string& constraint) {
    return absl::InvalidArgumentError(absl::StrCat("ControllerOptions.", field, " = ", value,
                                                   ". Violated constraint: ", constraint));
  };
  if (o.scorbot_address.empty()) return bad("scorbot_address", "\"\"", "HOST:PORT");
  if (o.monitor_address.empty()) return bad("monitor_address", "\"\"", "HOST:PORT");
  if (!(o.rpc_deadline_s > 0)) return bad("rpc_deadline_s", o.rpc_deadline_s, "> 0");
  if (o.chunk_samples < 1 || o.chunk_samples > 500)
    return bad("chunk_samples", o.chunk_samples, "1..500");
  if (!(o.pace >= 0) || !std::isfinite(o.pace)) return bad("pace", o.pace, ">= 0");
  if (!(o.min_confidence >= 0 && o.min_confidence <= 1))
    return bad("min_confidence", o.min_confidence, "in [0, 1]");
  if (o.max_replans < 0) return bad("max_replans", o.max_replans, ">= 0");
  if (o.after_trigger != "continue" && o.after_trigger != "translate" && o.after_trigger != "stop")
    return bad("after_trigger", o.after_trigger, "continue, translate or stop");
  if (!(o.ramp_s >= 0)) return bad("ramp_s", o.ramp_s, ">= 0");
  if (!(o.event_timeout_factor > 0))
    return bad("event_timeout_factor", o.event_timeout_factor, "> 0");
  if (!(o.transfer.max_speed >= 0)) return bad("transfer.max_speed", o.transfer.max_speed, ">= 0");
  if (!(o.transfer.max_rate > 0)) return bad("transfer.max_rate", o.transfer.max_rate, "> 0");
  if (!(o.transfer.press >= 0)) return bad("transfer.press", o.transfer.press, ">= 0");
  if (!(o.transfer.hold_s >= 0)) return bad("transfer.hold_s", o.transfer.hold_s, ">= 0");
  if (!(o.quiet_s >= 0)) return bad("quiet_s", o.quiet_s, ">= 0");
  auto task = TaskModel::FromTextFile(o.task);
  if (!task.ok()) return task.status();
  auto mapper = pmon::sim::ContactMapper::FromTask(*task);
  if (!mapper.ok()) return mapper.status();
  return std::unique_ptr<Controller>(new Controller(o, std::move(*task), std::move(*mapper)));
}

bool Controller::Abort(const std::string& reason) {
  {
    std::lock_guard<std::mutex> l(abort_mu_);
    abort_reason_ = reason.empty() ? "Abort requested" : reason;
  }
  abort_ = true;
  return running_.load();
}

absl::Status Controller::RunTask(const v1::RunTaskRequest& req,
                                 const std::function<bool(const v1::TaskProgress&)>& emit) {
  std::unique_lock<std::mutex> run_lock(run_mu_, std::try_to_lock);
  if (!run_lock.owns_lock()) {
    return absl::FailedPreconditionError("RunTask: a task is already running (one at a time)");
  }
  running_ = true;
  abort_ = false;
  struct Running {
    std::atomic<bool>* r;
    ~Running() { *r = false; }
  } running_guard{&running_};

  const TaskModel& task = task_;
  // --- Request → plan and limits.
  std::vector<int> plan;
  if (req.events_size() == 0) {
    plan.assign(task.trajectory().begin(), task.trajectory().end());
  } else {
    for (int i = 0; i < req.events_size(); ++i) {
      const int k = task.EventIndex(req.events(i));
      if (k < 0) {
        return absl::InvalidArgumentError(absl::StrCat("RunTaskRequest.events[", i, "] = \"",
                                                       req.events(i),
                                                       "\". Violated constraint: an event of "
                                                       "the task"));
      }
      if (!plan.empty() && task.event_from(k) != task.event_to(plan.back())) {
        return absl::InvalidArgumentError(
            absl::StrCat("RunTaskRequest.events[", i, "] = \"", req.events(i),
                         "\". Violated constraint: starts where the previous event ends (",
                         task.state(task.event_to(plan.back())).name(), ")"));
      }
      plan.push_back(k);
    }
  }
  if (plan.empty()) return absl::InvalidArgumentError("RunTaskRequest.events: empty plan");
  const int goal = task.event_to(plan.back());
  const int max_replans = req.max_replans() > 0 ? req.max_replans() : options_.max_replans;
  const double min_conf = req.min_confidence() > 0 ? req.min_confidence() : options_.min_confidence;
  if (min_conf > 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("RunTaskRequest.min_confidence = ", min_conf, ". Violated constraint: <= 1"));
  }
  const double timeout_factor =
      req.event_timeout_factor() > 0 ? req.event_timeout_factor() : options_.event_timeout_factor;
  for (int i = 0; i < req.disturbances_size(); ++i) {
    const auto& d = req.disturbances(i);
    if (d.kind() != "slip" && d.kind() != "fixture") {
      return absl::InvalidArgumentError(absl::StrCat("RunTaskRequest.disturbances[", i,
                                                     "].kind = \"", d.kind(),
                                                     "\". Violated constraint: slip or fixture"));
    }
  }

  const auto wall0 = Clock::now();
  v1::TaskProgress final_msg;
  final_msg.set_done(true);
  v1::SensorBatch recording;
  std::vector<std::string> recording_truth;
  int steps = 0, mismatches = 0, recoveries = 0;
  int belief = task.event_from(plan.front());
  int truth_state = -1;   // evaluation only: the driver's ground truth
  pmon::sim::Pose2 pose;  // the workpiece pose of the last sample received
  bool cancelled = false;

  auto finish = [&](v1::TaskOutcome outcome, const std::string& reason) -> absl::Status {
    if (outcome != v1::TASK_OUTCOME_REACHED_GOAL) {
      // Safe stop: zero velocity now.
      grpc::ClientContext c;
      c.set_deadline(Deadline(options_.rpc_deadline_s));
      v1::RobotState st;
      (void)scorbot_->Abort(&c, v1::AbortRequest(), &st);
    }
    final_msg.set_outcome(outcome);
    final_msg.set_reason(reason);
    final_msg.set_final_state(StateName(task, belief));
    final_msg.set_final_truth_state(StateName(task, truth_state));
    final_msg.set_steps(steps);
    final_msg.set_mismatches(mismatches);
    final_msg.set_recoveries(recoveries);
    final_msg.set_wall_s(std::chrono::duration<double>(Clock::now() - wall0).count());
    if (req.record_samples()) {
      *final_msg.mutable_samples() = std::move(recording);
      for (auto& s : recording_truth) final_msg.add_truth_state(std::move(s));
    }
    if (!cancelled) emit(final_msg);
    return absl::OkStatus();
  };
  auto unary_fail = [&](const grpc::Status& s, const std::string& what) {
    return finish(v1::TASK_OUTCOME_SAFE_STOP,
                  absl::StrCat("driver: ", what, " failed: ", s.error_message(), " (code ",
                               static_cast<int>(s.error_code()), ")"));
  };

  // --- Driver: servo, homing, reset.
  v1::RobotState st;
  {
    grpc::ClientContext c;
    c.set_deadline(Deadline(options_.rpc_deadline_s));
    if (auto s = scorbot_->GetState(&c, v1::GetStateRequest(), &st); !s.ok())
      return unary_fail(s, "GetState");
  }
  if (st.state() == v1::DRIVER_STATE_FAULT) {
    grpc::ClientContext c;
    c.set_deadline(Deadline(options_.rpc_deadline_s));
    if (auto s = scorbot_->ClearFault(&c, v1::ClearFaultRequest(), &st); !s.ok())
      return unary_fail(s, "ClearFault");
  }
  if (!st.servo_on()) {
    grpc::ClientContext c;
    c.set_deadline(Deadline(options_.rpc_deadline_s));
    if (auto s = scorbot_->ServoOn(&c, v1::ServoRequest(), &st); !s.ok())
      return unary_fail(s, "ServoOn");
  }
  if (!st.homed()) {
    grpc::ClientContext c;
    c.set_deadline(Deadline(options_.rpc_deadline_s));
    if (auto s = scorbot_->Home(&c, v1::HomeRequest(), &st); !s.ok()) return unary_fail(s, "Home");
    // Homing needs the clock to run (on-demand clock): a short stream.
    for (int i = 0; i < 50 && st.state() == v1::DRIVER_STATE_HOMING; ++i) {
      grpc::ClientContext c2;
      c2.set_deadline(Deadline(options_.rpc_deadline_s));
      v1::StreamSensorsRequest r;
      r.set_as_fast_as_possible(true);
      r.set_max_samples(5);
      auto reader = scorbot_->StreamSensors(&c2, r);
      v1::ScorbotBatch b;
      while (reader->Read(&b)) {
      }
      if (auto s = reader->Finish(); !s.ok()) return unary_fail(s, "StreamSensors (homing)");
      grpc::ClientContext c3;
      c3.set_deadline(Deadline(options_.rpc_deadline_s));
      if (auto s = scorbot_->GetState(&c3, v1::GetStateRequest(), &st); !s.ok())
        return unary_fail(s, "GetState");
    }
    if (!st.homed()) return finish(v1::TASK_OUTCOME_SAFE_STOP, "driver: homing did not finish");
  }
  // Start pose: the first primitive's start pose, unless given — where its training examples
  // start (5 mm higher, the free-space approach lasted 0.2 s longer and the first landing, e1,
  // was taken for e3 in 10 of 11 trials with the training set of seed 2).
  v1::Pose2 start;
  if (req.has_start_pose()) {
    start = req.start_pose();
  } else {
    start = task.event(plan.front()).primitive().start_pose();
  }
  for (const auto& d : req.disturbances()) {
    if (d.kind() == "fixture") {
      start.set_x(start.x() + d.dx());
      start.set_y(start.y() + d.dy());
      start.set_theta(start.theta() + d.dtheta());
    }
  }
  auto reset = [&](const v1::Pose2& pose) -> grpc::Status {
    grpc::ClientContext c;
    c.set_deadline(Deadline(options_.rpc_deadline_s));
    v1::ResetScenarioRequest r;
    *r.mutable_initial_pose() = pose;
    if (req.has_scenario()) *r.mutable_scenario() = req.scenario();
    r.set_seed(req.seed());
    return scorbot_->ResetScenario(&c, r, &st);
  };
  if (auto s = reset(start); !s.ok()) return unary_fail(s, "ResetScenario");

  // --- Monitor stream for the trial.
  MonitorLink link(monitor_.get(), options_.trial_deadline_s);
  {
    v1::MonitorRequest m;
    m.mutable_state()->set_state(StateName(task, belief));
    link.Write(m);
  }

  // Streaming state.
  std::int64_t stamp_offset = 0;  // added to the driver's stamps (its clock restarts on a reset)
  std::int64_t last_stamp = -kSampleNs;
  std::int64_t sim_elapsed_ns = 0;
  const auto pace_start = Clock::now();
  struct SentBatch {
    std::int64_t last_stamp;
    Clock::time_point sent;
  };
  std::deque<SentBatch> sent;
  truth_state = st.contact_state().empty() ? -1 : task.StateIndex(st.contact_state());
  // Ground-truth transitions seen (evaluation only): stamp, from, to.
  struct Transition {
    std::int64_t stamp;
    int from, to;
  };
  std::vector<Transition> transitions;
  int truth_prev = -2;  // the last sample's ground-truth state (-2: none yet)

  // Streams `n` samples holding `twist` (nullptr: at rest) and forwards them to the monitor.
  // `stop_when` is polled after each chunk with the responses received; true ends early.
  auto run_chunk = [&](const v1::Twist2* twist, int n, std::string* error) -> bool {
    grpc::ClientContext c;
    c.set_deadline(Deadline(options_.rpc_deadline_s));
    v1::StreamSensorsRequest r;
    r.set_as_fast_as_possible(true);
    r.set_max_samples(static_cast<std::uint64_t>(n));
    r.set_batch_size(static_cast<std::uint32_t>(n));
    if (twist != nullptr) *r.mutable_hold()->mutable_twist() = *twist;
    auto reader = scorbot_->StreamSensors(&c, r);
    v1::ScorbotBatch b;
    while (reader->Read(&b)) {
      v1::SensorBatch* batch = b.mutable_batch();
      for (auto& t : *batch->mutable_stamp_ns()) t += stamp_offset;
      const int m = batch->stamp_ns_size();
      if (m == 0) continue;
      // Ground-truth transitions from the per-sample states, across chunks (the driver's own
      // `transitions` restart with each StreamSensors call, so a change on a chunk's first sample
      // would be lost).
      for (int i = 0; i < b.contact_state_size() && i < m; ++i) {
        const int now = b.contact_state(i);
        if (truth_prev != -2 && now != truth_prev) {
          transitions.push_back({batch->stamp_ns(i), truth_prev, now});
        }
        truth_prev = now;
      }
      if (b.contact_state_size() > 0) truth_state = b.contact_state(b.contact_state_size() - 1);
      last_stamp = batch->stamp_ns(m - 1);
      if (batch->x_size() == m && batch->y_size() == m && batch->theta_size() == m) {
        pose = {batch->x(m - 1), batch->y(m - 1), batch->theta(m - 1)};
      }
      sim_elapsed_ns += static_cast<std::int64_t>(m) * kSampleNs;
      if (req.record_samples()) {
        auto* rec = &recording;
        auto app = [](auto* dst, const auto& src) { dst->Add(src.begin(), src.end()); };
        app(rec->mutable_stamp_ns(), batch->stamp_ns());
        app(rec->mutable_fx(), batch->fx());
        app(rec->mutable_fy(), batch->fy());
        app(rec->mutable_fz(), batch->fz());
        app(rec->mutable_tx(), batch->tx());
        app(rec->mutable_ty(), batch->ty());
        app(rec->mutable_tz(), batch->tz());
        app(rec->mutable_x(), batch->x());
        app(rec->mutable_y(), batch->y());
        app(rec->mutable_theta(), batch->theta());
        for (int i = 0; i < m; ++i) {
          const int s = i < b.contact_state_size() ? b.contact_state(i) : -1;
          recording_truth.push_back(StateName(task, s));
        }
      }
      v1::MonitorRequest mr;
      *mr.mutable_batch() = std::move(*batch);
      sent.push_back({last_stamp, Clock::now()});
      if (sent.size() > 512) sent.pop_front();
      if (!link.Write(mr)) {
        *error = "monitor: the Monitor stream closed";
        c.TryCancel();
        while (reader->Read(&b)) {
        }
        (void)reader->Finish();
        return false;
      }
      if (b.state() == v1::DRIVER_STATE_FAULT) {
        grpc::ClientContext c2;
        c2.set_deadline(Deadline(options_.rpc_deadline_s));
        v1::RobotState fs;
        (void)scorbot_->GetState(&c2, v1::GetStateRequest(), &fs);
        *error = absl::StrCat("driver fault: ", fs.fault());
      }
    }
    grpc::Status s = reader->Finish();
    if (!s.ok()) {
      *error = absl::StrCat("driver: StreamSensors failed: ", s.error_message());
      return false;
    }
    if (!error->empty()) return false;
    if (options_.pace > 0) {
      const auto due = pace_start + std::chrono::nanoseconds(static_cast<std::int64_t>(
                                        static_cast<double>(sim_elapsed_ns) / options_.pace));
      std::this_thread::sleep_until(due);
    } else {
      // As fast as possible: give the monitor a moment to answer this batch (bounded).
      link.WaitFor(std::chrono::microseconds(2000));
    }
    return true;
  };
  // A step that cannot go on: its progress message with `outcome` and the reason, then a safe
  // stop (the caller has closed the Monitor stream).
  auto fail_step = [&](v1::StepProgress& sp, v1::StepOutcome outcome,
                       const std::string& err) -> absl::Status {
    sp.set_outcome(outcome);
    sp.set_note(err);
    v1::TaskProgress m;
    *m.mutable_step() = sp;
    if (!emit(m)) cancelled = true;
    return finish(v1::TASK_OUTCOME_SAFE_STOP, err);
  };
  auto aborted = [&](std::string* reason) {
    if (!abort_) return false;
    std::lock_guard<std::mutex> l(abort_mu_);
    *reason = abort_reason_;
    return true;
  };

  // --- Settle at rest (the detector sees the quiet baseline).
  {
    std::string err;
    const int n = static_cast<int>(std::lround(options_.settle_s * kSampleRateHz));
    for (int done = 0; done < n; done += options_.chunk_samples) {
      if (!run_chunk(nullptr, std::min(options_.chunk_samples, n - done), &err)) {
        link.Close();
        return finish(v1::TASK_OUTCOME_SAFE_STOP, err);
      }
    }
    (void)link.Drain();  // a trigger on the settling reset is ignored
  }

  // --- The plan.
  std::map<std::uint64_t, bool> ignored_events;
  while (!plan.empty()) {
    const int desired = plan.front();
    const auto& prim = task.event(desired).primitive();
    v1::StepProgress sp;
    sp.set_step(steps);
    sp.set_from_state(StateName(task, belief));
    sp.set_desired_event(EventName(task, desired));
    sp.set_desired_state(StateName(task, task.event_to(desired)));
    for (const auto& d : req.disturbances()) {
      if (d.kind() == "slip" && d.at_step() == steps) {
        // The part slips in the gripper: the cell restarts with the workpiece displaced.
        grpc::ClientContext c;
        c.set_deadline(Deadline(options_.rpc_deadline_s));
        v1::RobotState now;
        if (auto s = scorbot_->GetState(&c, v1::GetStateRequest(), &now); !s.ok()) {
          link.Close();
          return unary_fail(s, "GetState");
        }
        v1::Pose2 p = now.pose();
        p.set_x(p.x() + d.dx());
        p.set_y(p.y() + d.dy());
        p.set_theta(p.theta() + d.dtheta());
        if (auto s = reset(p); !s.ok()) {
          link.Close();
          return unary_fail(s, "ResetScenario (slip)");
        }
        stamp_offset = last_stamp + kSampleNs;
        sp.set_disturbance(absl::StrCat("slip (", d.dx() * 1e3, " mm, ", d.dy() * 1e3, " mm, ",
                                        d.dtheta(), " rad)"));
      }
    }
    if (steps == 0) {
      for (const auto& d : req.disturbances()) {
        if (d.kind() == "fixture") {
          sp.set_disturbance(absl::StrCat("fixture offset (", d.dx() * 1e3, " mm, ", d.dy() * 1e3,
                                          " mm, ", d.dtheta(), " rad)"));
        }
      }
    }
    // --- Transfer to the primitive's start pose, then hold (not before the first primitive: the
    // trial starts above it).
    if (steps > 0 && options_.transfer.max_speed > 0) {
      const std::size_t tr0 = transitions.size();
      const pmon::sim::Pose2 target = pmon::sim::PrimitiveStartPose(task, desired);
      const std::int64_t t0 = last_stamp;
      std::int64_t last_trigger = std::numeric_limits<std::int64_t>::min() / 2;
      std::int64_t hold_from = 0;
      int pending = 0;
      bool arrived = false;
      const auto ns = [](double s) { return static_cast<std::int64_t>(s * 1e9); };
      std::string err;
      while (true) {
        std::string why;
        if (aborted(&why)) {
          link.Close();
          return finish(v1::TASK_OUTCOME_ABORTED_BY_USER, why);
        }
        if (!arrived && pmon::sim::TransferArrived(pose, target, options_.transfer)) {
          arrived = true;
          hold_from = last_stamp;
        }
        pmon::sim::Twist2 t;
        if (!arrived) {
          if (last_stamp - t0 > ns(options_.transfer.timeout_s)) {
            err = absl::StrCat("transfer: did not reach ", EventName(task, desired),
                               "'s start pose within ", options_.transfer.timeout_s, " s");
          }
          t = pmon::sim::TransferTwist(mapper_, task, belief, pose, target, options_.transfer);
        } else {
          const pmon::sim::Vec2 d = pmon::sim::PressDirection(mapper_, task, belief, pose);
          t = {options_.transfer.press * d.x, options_.transfer.press * d.y, 0.0};
        }
        v1::Twist2 cmd;
        cmd.set_vx(t.vx);
        cmd.set_vy(t.vy);
        cmd.set_wz(t.wz);
        if (err.empty() && !run_chunk(&cmd, options_.chunk_samples, &err) && err.empty()) {
          err = "driver: stream failed during the transfer";
        }
        if (!err.empty()) {
          link.Close();
          return fail_step(
              sp, err.rfind("transfer", 0) == 0 ? v1::STEP_OUTCOME_TIMEOUT : v1::STEP_OUTCOME_FAULT,
              err);
        }
        for (auto& item : link.Drain()) {
          if (item.response.has_event()) {
            ++pending;
            sp.set_transfer_triggers(sp.transfer_triggers() + 1);
            last_trigger = item.response.event().trigger_stamp_ns();
          }
          if (item.response.has_verdict()) pending = std::max(0, pending - 1);
        }
        if (arrived && last_stamp - hold_from >= ns(options_.transfer.hold_s) &&
            last_stamp - last_trigger >= ns(options_.quiet_s) &&
            (pending == 0 || last_stamp - last_trigger > ns(0.512 + kVerdictGraceS))) {
          break;
        }
      }
      for (std::size_t i = tr0; i < transitions.size(); ++i) {
        if (transitions[i].from == transitions[i].to) continue;
        sp.add_transfer_truth_changes(absl::StrCat(StateName(task, transitions[i].from), "->",
                                                   StateName(task, transitions[i].to)));
      }
      sp.mutable_timings()->set_transfer_s(static_cast<double>(last_stamp - t0) * 1e-9);
      if (sp.transfer_triggers() > 0) {  // the monitor may have moved its state on those verdicts
        v1::MonitorRequest m;
        m.mutable_state()->set_state(StateName(task, belief));
        link.Write(m);
      }
    }
    const std::size_t transitions_before = transitions.size();
    v1::Twist2 twist;
    twist.set_vx(prim.vx());
    twist.set_vy(prim.vy());
    twist.set_wz(prim.wz());
    const std::int64_t step_start = last_stamp + kSampleNs;
    const double timeout_s = (prim.timeout_s() > 0 ? prim.timeout_s() : 5.0) * timeout_factor;
    bool triggered = false;
    std::uint64_t event_id = 0;
    std::int64_t trigger_ns = 0;
    std::optional<v1::Verdict> verdict;
    Clock::time_point verdict_at;
    std::string err;
    while (!verdict) {
      std::string why;
      if (aborted(&why)) {
        link.Close();
        return finish(v1::TASK_OUTCOME_ABORTED_BY_USER, why);
      }
      v1::Twist2 cmd = twist;
      if (triggered) {
        if (options_.after_trigger == "translate" &&
            static_cast<double>(last_stamp + kSampleNs - trigger_ns) * 1e-9 >=
                options_.keep_rotation_s) {
          cmd.set_wz(0.0);
        }
      } else if (options_.ramp_s > 0) {
        const double k =
            std::min(1.0, (static_cast<double>(last_stamp + kSampleNs - step_start) * 1e-9 +
                           options_.chunk_samples / kSampleRateHz) /
                              options_.ramp_s);
        cmd.set_vx(k * twist.vx());
        cmd.set_vy(k * twist.vy());
        cmd.set_wz(k * twist.wz());
      }
      const bool moving = !(triggered && options_.after_trigger == "stop");
      if (!run_chunk(moving ? &cmd : nullptr, options_.chunk_samples, &err)) {
        link.Close();
        return fail_step(sp, v1::STEP_OUTCOME_FAULT, err);
      }
      for (auto& item : link.Drain()) {
        const auto& r = item.response;
        // A trigger from before the primitive's first sample (the transfer's hold; its message
        // can arrive after the hold ended) is no event of this primitive.
        if (r.has_event() && !triggered && r.event().trigger_stamp_ns() >= step_start) {
          triggered = true;
          event_id = r.event().event_id();
          trigger_ns = r.event().trigger_stamp_ns();
        } else if (r.has_verdict() && triggered && r.verdict().event_id() == event_id) {
          verdict = r.verdict();
          verdict_at = item.received;
        }
      }
      if (verdict) break;
      if (link.closed()) {
        err = "monitor: the Monitor stream ended";
      } else if (!triggered && static_cast<double>(last_stamp - step_start) * 1e-9 > timeout_s) {
        err = absl::StrCat("timeout: no event within ", timeout_s, " s of ",
                           EventName(task, desired), "'s primitive");
      } else if (triggered &&
                 static_cast<double>(last_stamp - trigger_ns) * 1e-9 > 0.512 + kVerdictGraceS) {
        err = "timeout: no verdict within the observation window + grace";
      }
      if (!err.empty()) {
        link.Close();
        return fail_step(
            sp, err.rfind("timeout", 0) == 0 ? v1::STEP_OUTCOME_TIMEOUT : v1::STEP_OUTCOME_FAULT,
            err);
      }
    }
    // --- Verdict → decision.
    const int recognised = verdict->event().empty() ? -1 : task.EventIndex(verdict->event());
    std::vector<int> adm;
    for (const auto& a : verdict->admissible()) adm.push_back(task.EventIndex(a));
    std::vector<double> lp(verdict->fused().log_posterior().begin(),
                           verdict->fused().log_posterior().end());
    Decision d = Decide(task, belief, desired, goal, recognised, verdict->confidence(), adm, lp,
                        mismatches, max_replans, min_conf);
    sp.set_recognised_event(verdict->event());
    sp.set_confidence(verdict->confidence());
    sp.set_outcome(d.outcome);
    sp.set_trigger_ns(trigger_ns);
    sp.set_verdict_window_end_ns(verdict->window_end_stamp_ns());
    // Timings.
    auto* tm = sp.mutable_timings();
    tm->set_motion_s(static_cast<double>(trigger_ns - step_start) * 1e-9);
    std::int64_t completing = verdict->window_end_stamp_ns();
    Clock::time_point sent_at = verdict_at;
    for (const auto& sb : sent) {
      if (sb.last_stamp >= verdict->window_end_stamp_ns()) {
        completing = sb.last_stamp;
        sent_at = sb.sent;
        break;
      }
    }
    tm->set_window_s(static_cast<double>(completing - trigger_ns) * 1e-9);
    tm->set_verdict_wall_ms(
        std::chrono::duration<double, std::milli>(verdict_at - sent_at).count());
    tm->set_latency_ms(tm->window_s() * 1e3 + tm->verdict_wall_ms());
    tm->set_server_ms(static_cast<double>(verdict->timings().server_ns()) * 1e-6);
    // Evaluation only: the first labelled transition of this step.
    for (std::size_t i = transitions_before; i < transitions.size(); ++i) {
      const auto& t = transitions[i];
      if (t.from == t.to) continue;
      const int k = t.from >= 0 && t.to >= 0 ? task.EventBetween(t.from, t.to) : -1;
      sp.set_truth_event(k >= 0
                             ? EventName(task, k)
                             : absl::StrCat(StateName(task, t.from), "->", StateName(task, t.to)));
      sp.set_truth_onset_ns(t.stamp);
      break;
    }
    sp.set_truth_state(StateName(task, truth_state));

    ++steps;
    if (d.outcome == v1::STEP_OUTCOME_MISMATCH) ++mismatches;
    if (d.stop) {
      sp.set_new_state(StateName(task, belief));
      sp.set_note(d.reason);
      sp.set_mismatches(mismatches);
      sp.set_recoveries(recoveries);
      v1::TaskProgress m;
      *m.mutable_step() = sp;
      if (!emit(m)) cancelled = true;
      link.Close();
      return finish(v1::TASK_OUTCOME_SAFE_STOP, d.reason);
    }
    if (d.outcome == v1::STEP_OUTCOME_LOW_CONFIDENCE) {
      // Safe hold: zero velocity for hold_s, then the re-check decided above.
      const int n = static_cast<int>(std::lround(options_.hold_s * kSampleRateHz));
      for (int done = 0; done < n; done += options_.chunk_samples) {
        if (!run_chunk(nullptr, std::min(options_.chunk_samples, n - done), &err)) {
          link.Close();
          return finish(v1::TASK_OUTCOME_SAFE_STOP, err);
        }
      }
      (void)link.Drain();
      ++recoveries;
    }
    if (d.outcome == v1::STEP_OUTCOME_MISMATCH) {
      ++recoveries;
      plan = d.plan;
    } else {
      plan.erase(plan.begin());
    }
    belief = d.new_state;
    sp.set_new_state(StateName(task, belief));
    sp.set_confidence(d.confidence);
    sp.set_note(d.note);
    sp.set_mismatches(mismatches);
    sp.set_recoveries(recoveries);
    for (int k : plan) sp.add_plan(EventName(task, k));
    {
      v1::MonitorRequest m;
      m.mutable_state()->set_state(StateName(task, belief));
      link.Write(m);
    }
    v1::TaskProgress m;
    *m.mutable_step() = sp;
    if (!emit(m)) {
      cancelled = true;
      link.Close();
      return finish(v1::TASK_OUTCOME_ABORTED_BY_USER, "the client cancelled RunTask");
    }
    if (belief == goal && plan.empty()) break;
  }
  link.Close();
  return finish(v1::TASK_OUTCOME_REACHED_GOAL, "");
}

grpc::Status ControllerServiceImpl::RunTask(grpc::ServerContext* context,
                                            const v1::RunTaskRequest* request,
                                            grpc::ServerWriter<v1::TaskProgress>* writer) {
  absl::Status s = controller_->RunTask(*request, [&](const v1::TaskProgress& p) {
    if (context->IsCancelled()) return false;
    return writer->Write(p);
  });
  return ToGrpcStatus(s);
}

grpc::Status ControllerServiceImpl::Abort(grpc::ServerContext*,
                                          const v1::ControllerAbortRequest* request,
                                          v1::ControllerAbortResponse* response) {
  response->set_was_running(controller_->Abort(request->reason()));
  return grpc::Status::OK;
}

absl::Status RunServer(const ControllerOptions& options, const std::string& listen) {
  const service::StopSignals stop;  // before any of the server's threads exist
  auto controller = Controller::Create(options);
  if (!controller.ok()) return controller.status();
  ControllerServiceImpl impl(controller->get());
  service::EnableHealthAndReflection();
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort(listen, grpc::InsecureServerCredentials(), &port);
  builder.SetMaxReceiveMessageSize(64 << 20);
  builder.SetMaxSendMessageSize(64 << 20);
  builder.RegisterService(&impl);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (!server || port == 0) {
    return absl::UnavailableError(absl::StrCat("--listen = ", listen,
                                               ". Violated constraint: an address this "
                                               "process can bind"));
  }
  service::SetServing(server.get(), {"pmon.v1.ControllerService"}, true);
  service::ServeUntilStopped(stop, "pmon-dec", service::BoundAddress(listen, port), [&] {
    (*controller)->Abort("pmon-dec shutting down");
    server->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2));
  });
  return absl::OkStatus();
}

}  // namespace pmon::dec
