#include "pmon/demo/run.h"

#include <chrono>
#include <sstream>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "grpcpp/grpcpp.h"
#include "pmon/demo/plan.h"
#include "pmon/demo/supervisor.h"
#include "pmon/framework/dataset.h"
#include "pmon/framework/status.h"
#include "pmon/service/status.h"
#include "pmon/service/throwaway_ca.h"
#include "pmon/sim/generator.h"
#include "pmon/v1/controller.grpc.pb.h"

namespace pmon::demo {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using NoteFn = std::function<void(const std::string&)>;

// Seconds each child has to print its listening line (the monitor loads three plugins).
constexpr double kStartTimeoutS = 20;
// RPC deadlines: one Train call (a plugin on 500 examples, or the calibration) and one trial.
constexpr double kTrainDeadlineS = 240;
constexpr double kTrialDeadlineS = 180;
// Trials stream their recorded samples back: larger than gRPC's 4 MB default.
constexpr int kMaxReceiveBytes = 64 << 20;
// The generator's worker threads (the machine of the published figures has two cores).
constexpr int kSimulationThreads = 2;

std::chrono::system_clock::time_point Deadline(double s) {
  return std::chrono::system_clock::now() +
         std::chrono::microseconds(static_cast<std::int64_t>(s * 1e6));
}

using service::FromGrpcStatus;

double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// One Train stream: the start message, then the server's progress until done.
absl::Status TrainStream(v1::MonitorService::Stub& monitor, const v1::TrainRequest& request,
                         const std::string& label, const NoteFn& note) {
  grpc::ClientContext c;
  c.set_deadline(Deadline(kTrainDeadlineS));
  auto stream = monitor.Train(&c);
  stream->Write(request);
  stream->WritesDone();
  v1::TrainProgress p;
  bool done = false;
  while (stream->Read(&p)) {
    if (note) {
      note(absl::StrCat("  train ", label, ": ", p.stage(), " ", p.message(),
                        p.fusion().empty() ? "" : " — fusion: " + p.fusion()));
    }
    done = done || p.done();
  }
  const grpc::Status s = stream->Finish();
  if (!s.ok())
    return FromGrpcStatus(s, absl::StrCat("Train ", label, " failed"));
  if (!done) return absl::DataLossError(absl::StrCat("Train ", label, " failed: no final message"));
  return absl::OkStatus();
}

// The first dead child's error, if any (after a failed RPC: "pmon-monitor was killed by …").
absl::Status FirstDead(std::initializer_list<ChildProcess*> children) {
  for (ChildProcess* c : children) {
    if (auto st = c->CheckAlive(); absl::IsUnavailable(st)) return st;
  }
  return absl::OkStatus();
}

std::string StepLine(const v1::StepProgress& s) {
  return absl::StrCat(
      "  step ", s.step(), ": ", s.from_state(), " want ", s.desired_event(), " → verdict ",
      s.recognised_event().empty() ? "-" : s.recognised_event(), " (",
      absl::StrFormat("%.3f", s.confidence()), ") truth ",
      s.truth_event().empty() ? "-" : s.truth_event(), ", ", v1::StepOutcome_Name(s.outcome()),
      s.note().empty() ? "" : ": " + s.note(),
      s.timings().transfer_s() > 0
          ? absl::StrFormat(" [transfer %.2f s, %d triggers%s]", s.timings().transfer_s(),
                            s.transfer_triggers(),
                            s.transfer_truth_changes().empty()
                                ? ""
                                : ", truth " + absl::StrJoin(s.transfer_truth_changes(), " "))
          : "");
}

}  // namespace

std::vector<std::string> SplitMonitors(const std::string& list) {
  std::vector<std::string> monitors;
  std::stringstream ss(list);
  std::string m;
  while (std::getline(ss, m, ',')) {
    if (!m.empty()) monitors.push_back(m);
  }
  return monitors;
}

absl::StatusOr<DemoSetup> PrepareDemo(const DemoOptions& o) {
  if (o.trials < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("--trials = ", o.trials, ". Violated constraint: >= 1"));
  }
  std::vector<std::string> monitors = SplitMonitors(o.monitors);
  if (monitors.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("--monitors = '", o.monitors,
                     "'. Violated constraint: a comma-separated list of plugins, e.g. hmm,energy"));
  }
  std::error_code ec;
  const fs::path task_path = fs::absolute(o.task, ec);
  auto task = TaskModel::FromTextFile(task_path);
  if (!task.ok()) {
    return absl::Status(task.status().code(), absl::StrCat("--task: ", task.status().message()));
  }
  const fs::path out = fs::absolute(o.out, ec);
  fs::create_directories(out, ec);
  if (ec) {
    return absl::InvalidArgumentError(absl::StrCat("--out = ", o.out, ": ", ec.message()));
  }
  const fs::path bin = o.bin_dir.empty() ? paths::ExecutableDir() : fs::absolute(o.bin_dir);
  for (const char* b : {"pmon-scorbot", "pmon-monitor", "pmon-dec"}) {
    if (!fs::exists(bin / b)) {
      return absl::NotFoundError(absl::StrCat(
          (bin / b).string(), " not found (build the targets pmon-scorbot pmon-monitor pmon-dec)"));
    }
  }
  const fs::path plugins = o.plugin_dir.empty() ? paths::PluginDir() : fs::absolute(o.plugin_dir);
  const std::string goal = task->state(task->goal_state()).name();
  return DemoSetup{o, *std::move(task), task_path, out, bin, plugins, std::move(monitors), goal};
}

absl::Status TrainMonitor(v1::MonitorService::Stub& monitor, const std::string& plugin,
                          const fs::path& dataset_path, const NoteFn& note) {
  v1::TrainRequest r;
  r.mutable_start()->set_plugin(plugin);
  r.mutable_start()->set_dataset_path(dataset_path.string());
  return TrainStream(monitor, r, plugin, note);
}

absl::Status CalibrateFusion(v1::MonitorService::Stub& monitor, const fs::path& calibration_path,
                             const std::string& fusion_policy, const NoteFn& note,
                             std::string* early_note) {
  grpc::ClientContext c;
  c.set_deadline(Deadline(kTrainDeadlineS));
  v1::CalibrateRequest r;
  r.set_dataset_path(calibration_path.string());
  r.set_policy(fusion_policy);
  v1::CalibrateResponse done;
  if (const grpc::Status s = monitor.Calibrate(&c, r, &done); !s.ok()) {
    return service::FromGrpcStatus(s, "Calibrate failed");
  }
  if (note) note(absl::StrCat("  calibrate: ", done.windows(), " windows — fusion: ", done.fusion()));
  if (early_note) {  // the early verdicts' part of the description (docs/monitor.md)
    const std::size_t at = done.fusion().find("early verdicts");
    *early_note = at == std::string::npos ? "" : done.fusion().substr(at);
  }
  return absl::OkStatus();
}

absl::StatusOr<DemoRun> RunDemo(const DemoSetup& setup, const DemoCallbacks& cb) {
  const DemoOptions& a = setup.options;
  const TaskModel& task = setup.task;
  auto note = [&](const std::string& line) {
    if (cb.note) cb.note(line);
  };
  InstallStopHandler();
  DemoRun run;

  // 1. The training set.
  note(absl::StrCat("simulating the training set: ", a.per_event, " examples × ", task.num_events(),
                    " events (MuJoCo)"));
  sim::GeneratorOptions go;
  go.examples_per_event = a.per_event;
  go.seed = a.seed;
  go.approach_angle_rad = a.approach_angle;
  go.angle_jitter_rad = a.angle_jitter;
  go.record_hold = a.record_hold;
  go.post_s = a.post_s;
  go.hold_s = a.train_hold_s;
  go.threads = kSimulationThreads;
  go.progress = cb.simulated;
  sim::GenerationReport gr;
  auto ds = sim::GenerateDataset(task, go, &gr);
  if (!ds.ok()) {
    return absl::Status(ds.status().code(),
                        absl::StrCat("simulating the training set: ", ds.status().message()));
  }
  run.train_path = setup.out / "train.pmds";
  if (auto st = WriteDataset(run.train_path, *ds); !st.ok()) return st;
  run.training_examples = static_cast<int>(ds->examples.size());
  run.simulation_wall_s = gr.wall_s;
  note(absl::StrCat("training set: ", ds->examples.size(), " examples in ", gr.wall_s, " s"));

  // 2. The services: TLS + tokens of a throwaway CA (the DEC reads the monitor with the observe
  // token and drives the arm with the operate one; this process trains and runs with operate).
  std::vector<std::string> server_tls;
  std::vector<std::string> dec_clients;
  service::ClientSecurity client = service::ClientSecurity::Insecure();
  if (a.tls) {
    PMON_ASSIGN_OR_RETURN(service::ThrowawaySecurity sec,
                          service::WriteThrowawaySecurity(setup.out / "tls"));
    server_tls = {"--tls-cert", sec.cert.string(), "--tls-key", sec.key.string(),
                  "--auth-tokens", sec.tokens.string()};
    dec_clients = {"--monitor-tls-ca", sec.ca.string(), "--monitor-token-file",
                   sec.observe_token_file.string(), "--scorbot-tls-ca", sec.ca.string(),
                   "--scorbot-token-file", sec.operate_token_file.string()};
    client = sec.Client(service::Role::kOperate);
  }
  ChildProcess monitor, scorbot, dec;
  std::vector<std::string> margv = {(setup.bin_dir / "pmon-monitor").string(),
                                    "--listen",
                                    "127.0.0.1:0",
                                    "--task",
                                    setup.task_path.string(),
                                    "--plugin-dir",
                                    setup.plugin_dir.string(),
                                    "--data-dir",
                                    setup.out.string(),
                                    "--detector",
                                    a.detector};
  margv.insert(margv.end(), server_tls.begin(), server_tls.end());
  if (!a.features.empty()) margv.insert(margv.end(), {"--features", a.features});
  margv.insert(margv.end(), {"--train-windows", a.train_windows});
  if (!a.train_window_offsets.empty()) {
    margv.insert(margv.end(), {"--train-window-offsets", a.train_window_offsets});
  }
  for (const auto& m : setup.monitors) margv.insert(margv.end(), {"--plugin", m});
  margv.insert(margv.end(), {"--early-verdicts", a.early_verdicts ? "on" : "off"});
  // The first monitor's (configs pair with plugins by position).
  if (!a.plugin_config.empty()) margv.insert(margv.end(), {"--plugin-config", a.plugin_config});
  if (auto st = monitor.Start(margv, setup.out / "pmon-monitor.log", kStartTimeoutS); !st.ok()) {
    return st;
  }
  std::vector<std::string> sargv = {(setup.bin_dir / "pmon-scorbot").string(),
                                    "--listen",
                                    "127.0.0.1:0",
                                    "--backend",
                                    "sim",
                                    "--clock",
                                    "on-demand",
                                    "--task",
                                    setup.task_path.string()};
  sargv.insert(sargv.end(), server_tls.begin(), server_tls.end());
  if (auto st = scorbot.Start(sargv, setup.out / "pmon-scorbot.log", kStartTimeoutS); !st.ok()) {
    return st;
  }
  std::vector<std::string> dargv = {(setup.bin_dir / "pmon-dec").string(),
                                          "--listen",
                                          "127.0.0.1:0",
                                          "--scorbot",
                                          scorbot.address(),
                                          "--monitor",
                                          monitor.address(),
                                          "--task",
                                          setup.task_path.string(),
                                          "--pace",
                                          absl::StrCat(a.pace),
                                          "--min-confidence",
                                          absl::StrCat(a.min_confidence),
                                          "--recheck-min-confidence",
                                          absl::StrCat(a.recheck_min_confidence),
                                          "--after-trigger",
                                          a.after_trigger,
                                          "--chunk",
                                          absl::StrCat(a.chunk),
                                          "--ramp",
                                          absl::StrCat(a.ramp_s),
                                          "--transfer-speed",
                                          absl::StrCat(a.transfer_speed),
                                          "--act-on-provisional",
                                          a.act_on_provisional ? "on" : "off",
                                          "--provisional-motion",
                                          absl::StrCat(a.provisional_motion_s),
                                          "--transfer-events",
                                          a.transfer_events ? "on" : "off"};
  dargv.insert(dargv.end(), server_tls.begin(), server_tls.end());
  dargv.insert(dargv.end(), dec_clients.begin(), dec_clients.end());
  if (auto st = dec.Start(dargv, setup.out / "pmon-dec.log", kStartTimeoutS); !st.ok()) return st;
  note(absl::StrCat("services: pmon-monitor ", monitor.address(), ", pmon-scorbot ",
                    scorbot.address(), ", pmon-dec ", dec.address(),
                    a.tls ? " (TLS + tokens, throwaway CA in " + (setup.out / "tls").string() + ")"
                          : " (plaintext, no tokens)"));

  // 3. Train through the monitor's Train RPC, then calibrate the fusion.
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(kMaxReceiveBytes);
  auto mon = v1::MonitorService::NewStub(client.Channel(monitor.address(), args));
  const auto train0 = Clock::now();
  for (const auto& m : setup.monitors) {
    if (auto st = TrainMonitor(*mon, m, run.train_path, cb.note); !st.ok()) {
      if (auto dead = FirstDead({&monitor}); !dead.ok()) return dead;
      return st;
    }
  }
  run.train_s = Since(train0);
  note(absl::StrCat("trained ", a.monitors, " in ", run.train_s, " s"));
  run.fusion_note = "none (one monitor)";
  if (setup.monitors.size() > 1) {
    // The calibration set: another seed, the same size as the training set.
    const std::uint64_t cal_seed = CalibrationSetSeed(a.seed);
    note(absl::StrCat("simulating the calibration set (seed ", cal_seed, ")"));
    sim::GeneratorOptions co = go;
    co.seed = cal_seed;
    co.progress = nullptr;
    auto cal = sim::GenerateDataset(task, co);
    if (!cal.ok()) {
      return absl::Status(cal.status().code(),
                          absl::StrCat("simulating the calibration set: ", cal.status().message()));
    }
    run.calibration_path = setup.out / "calibration.pmds";
    if (auto st = WriteDataset(run.calibration_path, *cal); !st.ok()) return st;
    std::string early;
    if (auto st = CalibrateFusion(*mon, run.calibration_path, a.fusion, cb.note, &early);
        !st.ok()) {
      if (auto dead = FirstDead({&monitor}); !dead.ok()) return dead;
      return st;
    }
    run.fusion_note = absl::StrCat(a.fusion, ", calibrated on ", cal->examples.size(),
                                   " simulated examples (seed ", cal_seed, ")",
                                   early.empty() ? "" : "; " + early);
  }

  // 4. Trials.
  auto ctl = v1::ControllerService::NewStub(client.Channel(dec.address(), args));
  for (PlannedTrial& planned : MakeTrialPlan(a.seed, a.trials, a.disturbances)) {
    TrialResult t;
    t.name = std::move(planned.name);
    t.request = std::move(planned.request);
    note(absl::StrCat(t.name, " …"));
    grpc::ClientContext c;
    c.set_deadline(Deadline(kTrialDeadlineS));
    auto reader = ctl->RunTask(&c, t.request);
    v1::TaskProgress p;
    while (reader->Read(&p)) {
      if (p.has_step()) {
        t.steps.push_back(p.step());
        note(StepLine(p.step()));
      }
      if (p.done()) t.final_msg = p;
    }
    t.status = FromGrpcStatus(reader->Finish());
    if (!t.status.ok()) {
      if (auto dead = FirstDead({&monitor, &scorbot, &dec}); !dead.ok()) {
        return absl::UnavailableError(absl::StrCat(t.name, ": ", dead.message()));
      }
    }
    note(absl::StrCat("  ", t.name, ": ", v1::TaskOutcome_Name(t.final_msg.outcome()), " ",
                      t.final_msg.reason(), " (", t.final_msg.steps(), " steps, ",
                      absl::StrFormat("%.1f", t.final_msg.wall_s()), " s)"));
    run.trials.push_back(std::move(t));
  }
  return run;
}

}  // namespace pmon::demo
