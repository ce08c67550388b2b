// pmon demo: the README's main job — closed-loop assembly on the simulated Scorbot with on-line
// recognition (DESIGN §7, docs/demo.md).
//
//   pmon demo [--trials N] [--examples-per-event K] [--disturbances] [--out DIR] [--json]
//
// Starts pmon-scorbot (MuJoCo cell, on-demand clock), pmon-monitor (the hmm, qualitative and
// energy plugins, fused by the calibrated sensory perception controller) and pmon-dec as
// child processes on 127.0.0.1 (binaries beside `pmon`), simulates the training set
// (pmon::sim::GenerateDataset), trains the monitor through its Train RPC, runs the trials through
// the DEC's RunTask and scores every verdict against MuJoCo's ground truth. The children are
// killed on every exit path (normal, error, SIGINT/SIGTERM; PR_SET_PDEATHSIG covers a crash).
#if __has_include("pmon/dec/controller.h") && __has_include("pmon/sim/generator.h") && \
                                                            __has_include("pmon/report/plot.h")
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "commands.h"
#include "grpcpp/grpcpp.h"
#include "pmon/framework/dataset.h"
#include "pmon/framework/task_model.h"
#include "pmon/report/plot.h"
#include "pmon/sim/generator.h"
#include "pmon/v1/controller.grpc.pb.h"
#include "pmon/v1/monitor.grpc.pb.h"

namespace pmon::cli {
namespace {

namespace fs = std::filesystem;
namespace v1 = pmon::v1;
using Clock = std::chrono::steady_clock;

// Children to kill: a fixed array so the signal handler only reads plain ints.
constexpr int kMaxChildren = 8;
volatile sig_atomic_t g_children[kMaxChildren] = {0};

void KillChildren(int sig) {
  for (int i = 0; i < kMaxChildren; ++i) {
    if (g_children[i] > 0) kill(static_cast<pid_t>(g_children[i]), sig);
  }
}
extern "C" void OnStopSignal(int sig) {
  KillChildren(SIGKILL);
  _exit(128 + sig);
}

// A child service: started with its stdout on a pipe; "listening on HOST:PORT" gives the address.
class Child {
 public:
  Child() = default;
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  ~Child() { Stop(); }

  // Starts `argv` with stderr to `log`; waits up to `timeout_s` for the listening line.
  absl::Status Start(const std::vector<std::string>& argv, const fs::path& log, double timeout_s) {
    name_ = fs::path(argv[0]).filename().string();
    int out[2];
    if (pipe(out) != 0) return absl::InternalError("pipe failed");
    const int err = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const pid_t parent = getpid();
    pid_ = fork();
    if (pid_ < 0) return absl::InternalError("fork failed");
    if (pid_ == 0) {
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (getppid() != parent) _exit(127);
      dup2(out[1], STDOUT_FILENO);
      if (err >= 0) dup2(err, STDERR_FILENO);
      close(out[0]);
      std::vector<char*> args;
      for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
      args.push_back(nullptr);
      execv(args[0], args.data());
      _exit(127);
    }
    if (err >= 0) close(err);
    close(out[1]);
    for (int i = 0; i < kMaxChildren; ++i) {
      if (g_children[i] == 0) {
        g_children[i] = pid_;
        slot_ = i;
        break;
      }
    }
    fd_ = out[0];
    std::string buf;
    const auto until = Clock::now() + std::chrono::milliseconds(static_cast<int>(timeout_s * 1e3));
    while (Clock::now() < until) {
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, 100) > 0) {
        char c[256];
        const ssize_t n = read(fd_, c, sizeof c);
        if (n <= 0) break;
        buf.append(c, static_cast<std::size_t>(n));
        const auto pos = buf.find("listening on ");
        const auto nl = pos == std::string::npos ? std::string::npos : buf.find('\n', pos);
        if (nl != std::string::npos) {
          address_ = buf.substr(pos + 13, nl - pos - 13);
          return absl::OkStatus();
        }
      }
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return absl::UnavailableError(
            absl::StrCat(name_, " exited before serving (see ", log.string(), ")"));
      }
    }
    return absl::DeadlineExceededError(absl::StrCat(name_,
                                                    " printed no 'listening on' line within ",
                                                    timeout_s, " s (see ", log.string(), ")"));
  }
  void Stop() {
    if (pid_ > 0) {
      kill(pid_, SIGTERM);
      int status = 0;
      for (int i = 0; i < 30; ++i) {
        if (waitpid(pid_, &status, WNOHANG) == pid_) {
          pid_ = -1;
          break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
      if (pid_ > 0) {
        kill(pid_, SIGKILL);
        waitpid(pid_, &status, 0);
        pid_ = -1;
      }
    }
    if (slot_ >= 0) g_children[slot_] = 0;
    slot_ = -1;
    if (fd_ >= 0) close(fd_);
    fd_ = -1;
  }
  const std::string& address() const { return address_; }

 private:
  std::string name_, address_;
  pid_t pid_ = -1;
  int fd_ = -1, slot_ = -1;
};

struct DemoArgs {
  int trials = 10;
  int per_event = 20;
  std::uint64_t seed = 1;
  std::string task = "tasks/l_shape_planar.textproto";
  std::string out = "demo_report";
  bool disturbances = true;
  bool json = false;
  bool quiet = false;
  double pace = 0.0;
  int chunk = 4;
  double min_confidence = 0.6;
  // ΔF = 20 N/s (the sliding calibration gives ≈ 24; a little below it catches the soft events
  // e5 and e10), hold-off 340 samples (the window plus a margin); the window starts 150 samples
  // (0.3 s) before the trigger, so that it holds the contact before the event for the
  // qualitative and energy monitors.
  std::string detector = R"({"delta_f": 20.0, "holdoff_samples": 340, "pretrigger_samples": 150})";
  // "" = the server's and the plugin's defaults (spectral Fx Fy Mz, the hmm plugin's shrinkage
  // covariance). The off-line evaluation's choice (eval/configs/sim_default.json: Fx Fy Tx Ty Tz,
  // covariance floor 0.1) is better on windows aligned at the labelled onset but worse on-line,
  // where windows start at the detector's trigger (docs/demo.md).
  std::string plugin_config;
  std::string features;
  std::string after_trigger = "translate";
  double ramp_s = 0.0;
  double transfer_speed = 0.01;
  // Monitors the server hosts (plugins), and the fusion policy: with more than one monitor the
  // server is calibrated on a separate simulated set and fuses with this policy. Training and
  // calibration windows are placed by the server's detector over records that start at the reset
  // (record_hold): where the on-line detector places them (docs/demo.md).
  std::string monitors = "hmm,qualitative,energy";
  std::string train_windows = "trigger";  // pmon-monitor --train-windows
  double approach_angle = 0.08;         // the training set's nominal approach angles ±this
  double angle_jitter = 0.02;           // … plus uniform ±this
  bool record_hold = true;              // training records start at the reset (the hold)
  double post_s = 1.0;                  // recorded after the onset
  // The training examples' hold before the primitive (the generator's 0.7 s; 1.2 s, closer to
  // the on-line press of a transfer + hold, measured worse over seeds 1-3: docs/demo.md).
  double train_hold_s = 0.7;
  // pmon-monitor --train-window-offsets: each training window also ±50, ±100 and ±150 ms from
  // where the detector placed it — the on-line trigger of a soft event (e10: 80–270 ms after its
  // onset) wanders by about that much (docs/demo.md: ±100 ms gave 0.966 on seed 1).
  std::string train_window_offsets = "-75,-50,-25,25,50,75";
  std::string fusion = "controller";
};

std::chrono::system_clock::time_point Deadline(double s) {
  return std::chrono::system_clock::now() +
         std::chrono::microseconds(static_cast<std::int64_t>(s * 1e6));
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const auto hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

struct TrialResult {
  std::string name;
  v1::RunTaskRequest request;
  std::vector<v1::StepProgress> steps;
  v1::TaskProgress final_msg;
  absl::Status status;
};

// F/T trace of one recorded trial with triggers, verdicts and ground-truth changes marked.
report::Figure TrialFigure(const TrialResult& t) {
  report::Figure fig;
  fig.title = absl::StrCat(t.name, ": ",
                           t.final_msg.outcome() == v1::TASK_OUTCOME_REACHED_GOAL
                               ? "reached " + t.final_msg.final_state()
                               : "safe stop: " + t.final_msg.reason());
  fig.width = 1100;
  const auto& s = t.final_msg.samples();
  if (s.stamp_ns_size() == 0) return fig;
  const double t0 = static_cast<double>(s.stamp_ns(0));
  report::Series fx{"Fx (N)"}, fy{"Fy (N)"}, mz{"Mz (N·m × 100)"};
  for (int i = 0; i < s.stamp_ns_size(); ++i) {
    const double x = (static_cast<double>(s.stamp_ns(i)) - t0) * 1e-9;
    fx.x.push_back(x), fx.y.push_back(s.fx(i));
    fy.x.push_back(x), fy.y.push_back(s.fy(i));
    mz.x.push_back(x), mz.y.push_back(s.tz(i) * 100.0);
  }
  report::LinePanel ft{"wrist F/T with triggers (dashed: monitor trigger, label = verdict) ",
                       "time (s)", "force (N)"};
  ft.series = {fx, fy, mz};
  report::LinePanel gt{
      "ground truth (MuJoCo contact state index, evaluation only) and the DEC's "
      "desired steps",
      "time (s)", "state"};
  report::Series truth{"ground-truth state (g1 = 1)"};
  for (int i = 0; i < t.final_msg.truth_state_size() && i < s.stamp_ns_size(); ++i) {
    const std::string& n = t.final_msg.truth_state(i);
    truth.x.push_back((static_cast<double>(s.stamp_ns(i)) - t0) * 1e-9);
    truth.y.push_back(n.size() > 1 ? std::stod(n.substr(1)) : NAN);
  }
  gt.series = {truth};
  for (const auto& st : t.steps) {
    if (st.trigger_ns() == 0) continue;
    const bool ok = st.recognised_event() == st.truth_event();
    report::VLine v;
    v.x = (static_cast<double>(st.trigger_ns()) - t0) * 1e-9;
    v.label = absl::StrCat(st.recognised_event(), ok ? "" : " ✗");
    v.color = st.outcome() == v1::STEP_OUTCOME_MATCH      ? "#2a7"
              : st.outcome() == v1::STEP_OUTCOME_MISMATCH ? "#d60"
                                                          : "#c00";
    ft.vlines.push_back(v);
    report::VLine w;
    w.x = (static_cast<double>(st.verdict_window_end_ns()) - t0) * 1e-9;
    w.label = "verdict";
    w.color = "#999";
    ft.vlines.push_back(w);
    if (st.truth_onset_ns() > 0) {
      report::VLine g;
      g.x = (static_cast<double>(st.truth_onset_ns()) - t0) * 1e-9;
      g.label = st.truth_event();
      g.color = "#36c";
      gt.vlines.push_back(g);
    }
  }
  fig.panels = {ft, gt};
  return fig;
}

int RunDemo(const DemoArgs& a) {
  const auto wall0 = Clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - wall0).count(); };
  auto progress = [&](const std::string& msg) {
    if (!a.quiet)
      std::cerr << "[" << std::fixed << std::setprecision(1) << elapsed() << " s] " << msg
                << std::endl;
  };
  if (a.trials < 1) {
    std::cerr << "pmon demo: --trials = " << a.trials << ". Violated constraint: >= 1\n";
    return 2;
  }
  std::error_code ec;
  const fs::path task_path = fs::absolute(a.task, ec);
  auto task = TaskModel::FromTextFile(task_path);
  if (!task.ok()) {
    std::cerr << "pmon demo: --task: " << task.status().message() << "\n";
    return 2;
  }
  std::vector<std::string> monitors;
  {
    std::stringstream ss(a.monitors);
    std::string m;
    while (std::getline(ss, m, ',')) {
      if (!m.empty()) monitors.push_back(m);
    }
    if (monitors.empty()) {
      std::cerr << "pmon demo: --monitors = '" << a.monitors
                << "'. Violated constraint: a comma-separated list of plugins, e.g. hmm,energy\n";
      return 2;
    }
  }
  const fs::path out = fs::absolute(a.out, ec);
  fs::create_directories(out, ec);
  if (ec) {
    std::cerr << "pmon demo: --out = " << a.out << ": " << ec.message() << "\n";
    return 2;
  }
  const fs::path bin = fs::canonical("/proc/self/exe").parent_path();
  for (const char* b : {"pmon-scorbot", "pmon-monitor", "pmon-dec"}) {
    if (!fs::exists(bin / b)) {
      std::cerr << "pmon demo: " << (bin / b).string()
                << " not found (build the targets pmon-scorbot pmon-monitor pmon-dec)\n";
      return 2;
    }
  }
  const fs::path plugins = bin.parent_path() / "plugins";
  struct sigaction sa {};
  sa.sa_handler = OnStopSignal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  // 1. The training set.
  progress(absl::StrCat("simulating the training set: ", a.per_event, " examples × ",
                        task->num_events(), " events (MuJoCo)"));
  sim::GeneratorOptions go;
  go.examples_per_event = a.per_event;
  go.seed = a.seed;
  go.approach_angle_rad = a.approach_angle;
  go.angle_jitter_rad = a.angle_jitter;
  go.record_hold = a.record_hold;
  // 1 s after the onset: a late trigger (a soft separation — e10 triggers up to ~0.27 s after its
  // onset on line) still has the feature stage's 256 samples behind it in the record.
  go.post_s = a.post_s;
  go.hold_s = a.train_hold_s;
  go.threads = 2;
  std::mutex pm;
  int last_pct = -10;
  go.progress = [&](int done, int total) {
    std::lock_guard<std::mutex> l(pm);
    const int pct = 100 * done / std::max(total, 1);
    if (pct >= last_pct + 10) {
      last_pct = pct;
      progress(absl::StrCat("  simulated ", done, "/", total));
    }
  };
  sim::GenerationReport gr;
  auto ds = sim::GenerateDataset(*task, go, &gr);
  if (!ds.ok()) {
    std::cerr << "pmon demo: simulating the training set: " << ds.status().message() << "\n";
    return 1;
  }
  const fs::path train_path = out / "train.pmds";
  if (auto st = WriteDataset(train_path, *ds); !st.ok()) {
    std::cerr << "pmon demo: " << st.message() << "\n";
    return 1;
  }
  const double sim_wall = gr.wall_s;
  progress(absl::StrCat("training set: ", ds->examples.size(), " examples in ", sim_wall, " s"));

  // 2. The services.
  Child monitor, scorbot, dec;
  std::vector<std::string> margv = {(bin / "pmon-monitor").string(),
                                    "--listen",
                                    "127.0.0.1:0",
                                    "--task",
                                    task_path.string(),
                                    "--plugin-dir",
                                    plugins.string(),
                                    "--detector",
                                    a.detector};
  if (!a.features.empty()) {
    margv.push_back("--features");
    margv.push_back(a.features);
  }
  margv.push_back("--train-windows");
  margv.push_back(a.train_windows);
  if (!a.train_window_offsets.empty()) {
    margv.push_back("--train-window-offsets");
    margv.push_back(a.train_window_offsets);
  }
  for (const auto& m : monitors) {
    margv.push_back("--plugin");
    margv.push_back(m);
  }
  if (!a.plugin_config.empty()) {  // the first monitor's (configs pair with plugins by position)
    margv.push_back("--plugin-config");
    margv.push_back(a.plugin_config);
  }
  if (auto st = monitor.Start(margv, out / "pmon-monitor.log", 20); !st.ok()) {
    std::cerr << "pmon demo: " << st.message() << "\n";
    return 1;
  }
  if (auto st =
          scorbot.Start({(bin / "pmon-scorbot").string(), "--listen", "127.0.0.1:0", "--backend",
                         "sim", "--clock", "on-demand", "--task", task_path.string()},
                        out / "pmon-scorbot.log", 20);
      !st.ok()) {
    std::cerr << "pmon demo: " << st.message() << "\n";
    return 1;
  }
  std::vector<std::string> dargv = {(bin / "pmon-dec").string(),
                                    "--listen",
                                    "127.0.0.1:0",
                                    "--scorbot",
                                    scorbot.address(),
                                    "--monitor",
                                    monitor.address(),
                                    "--task",
                                    task_path.string(),
                                    "--pace",
                                    absl::StrCat(a.pace),
                                    "--min-confidence",
                                    absl::StrCat(a.min_confidence)};
  dargv.push_back("--after-trigger");
  dargv.push_back(a.after_trigger);
  dargv.push_back("--chunk");
  dargv.push_back(absl::StrCat(a.chunk));
  dargv.push_back("--ramp");
  dargv.push_back(absl::StrCat(a.ramp_s));
  dargv.push_back("--transfer-speed");
  dargv.push_back(absl::StrCat(a.transfer_speed));
  if (auto st = dec.Start(dargv, out / "pmon-dec.log", 20); !st.ok()) {
    std::cerr << "pmon demo: " << st.message() << "\n";
    return 1;
  }
  progress(absl::StrCat("services: pmon-monitor ", monitor.address(), ", pmon-scorbot ",
                        scorbot.address(), ", pmon-dec ", dec.address()));

  // 3. Train through the monitor's Train RPC.
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(64 << 20);
  auto mon = v1::MonitorService::NewStub(
      grpc::CreateCustomChannel(monitor.address(), grpc::InsecureChannelCredentials(), args));
  double train_s = 0;
  // One Train call.
  auto train = [&](const std::string& plugin) -> bool {
    grpc::ClientContext c;
    c.set_deadline(Deadline(240));
    auto stream = mon->Train(&c);
    v1::TrainRequest r;
    r.mutable_start()->set_plugin(plugin);
    r.mutable_start()->set_dataset_path(train_path.string());
    stream->Write(r);
    stream->WritesDone();
    v1::TrainProgress p;
    bool done = false;
    while (stream->Read(&p)) {
      progress(absl::StrCat("  train ", plugin, ": ", p.stage(), " ",
                            p.message(), p.fusion().empty() ? "" : " — fusion: " + p.fusion()));
      done = done || p.done();
    }
    grpc::Status s = stream->Finish();
    if (!s.ok() || !done) {
      std::cerr << "pmon demo: Train " << plugin << " failed: " << s.error_message() << "\n";
      return false;
    }
    return true;
  };
  {
    const auto t0 = Clock::now();
    for (const auto& m : monitors) {
      if (!train(m)) return 1;
    }
    train_s = std::chrono::duration<double>(Clock::now() - t0).count();
  }
  progress(absl::StrCat("trained ", a.monitors, " in ", train_s, " s"));
  std::string fusion_note = monitors.size() == 1 ? "none (one monitor)" : "";
  if (monitors.size() > 1) {
    // The calibration set: another seed, the same size as the training set.
    progress(absl::StrCat("simulating the calibration set (seed ", a.seed + 500, ")"));
    sim::GeneratorOptions co = go;
    co.seed = a.seed + 500;
    co.progress = nullptr;
    auto cal = sim::GenerateDataset(*task, co);
    if (!cal.ok()) {
      std::cerr << "pmon demo: simulating the calibration set: " << cal.status().message() << "\n";
      return 1;
    }
    const fs::path cal_path = out / "calibration.pmds";
    if (auto st = WriteDataset(cal_path, *cal); !st.ok()) {
      std::cerr << "pmon demo: " << st.message() << "\n";
      return 1;
    }
    {
      grpc::ClientContext c;
      c.set_deadline(Deadline(240));
      v1::CalibrateRequest r;
      r.set_dataset_path(cal_path.string());
      r.set_policy(a.fusion);
      v1::CalibrateResponse done;
      if (grpc::Status s = mon->Calibrate(&c, r, &done); !s.ok()) {
        std::cerr << "pmon demo: Calibrate failed: " << s.error_message() << "\n";
        return 1;
      }
      progress(absl::StrCat("  calibrate: ", done.windows(), " windows — fusion: ", done.fusion()));
    }
    fusion_note = absl::StrCat(a.fusion, ", calibrated on ", cal->examples.size(),
                               " simulated examples (seed ", a.seed + 500, ")");
  }

  // 4. Trials.
  auto ctl = v1::ControllerService::NewStub(
      grpc::CreateCustomChannel(dec.address(), grpc::InsecureChannelCredentials(), args));
  std::vector<TrialResult> results;
  std::mt19937_64 rng(a.seed * 7919 + 17);
  std::uniform_real_distribution<double> fr(0.25, 0.35), stf(0.8, 1.25);
  std::vector<TrialResult> plan;
  for (int i = 0; i < a.trials; ++i) {
    TrialResult t;
    t.name = absl::StrCat("trial ", i + 1);
    t.request.set_seed(a.seed * 1000 + static_cast<std::uint64_t>(i) + 1);
    auto* sc = t.request.mutable_scenario();
    sc->set_friction(fr(rng));
    sc->set_stiffness_scale(stf(rng));
    sc->set_noise_scale(1.0);
    sc->set_seed(t.request.seed());
    t.request.set_record_samples(true);
    plan.push_back(std::move(t));
  }
  if (a.disturbances) {
    // A fixture 22 mm further left than planned: the first landing misses the corner P2 lands on
    // and meets a different contact.
    TrialResult f;
    f.name = "disturbance: mis-positioned fixture";
    f.request.set_seed(a.seed * 1000 + 900);
    auto* d = f.request.add_disturbances();
    d->set_kind("fixture");
    d->set_dx(0.022);
    f.request.set_record_samples(true);
    plan.push_back(std::move(f));
    // A slip in the gripper before the slide across K1.
    TrialResult s;
    s.name = "disturbance: slip in the gripper";
    s.request.set_seed(a.seed * 1000 + 901);
    auto* d2 = s.request.add_disturbances();
    d2->set_kind("slip");
    d2->set_at_step(3);
    d2->set_dtheta(-0.12);
    d2->set_dy(0.002);
    s.request.set_record_samples(true);
    plan.push_back(std::move(s));
  }
  for (auto& t : plan) {
    progress(absl::StrCat(t.name, " …"));
    grpc::ClientContext c;
    c.set_deadline(Deadline(180));
    auto reader = ctl->RunTask(&c, t.request);
    v1::TaskProgress p;
    while (reader->Read(&p)) {
      if (p.has_step()) {
        const auto& s = p.step();
        t.steps.push_back(s);
        progress(absl::StrCat(
            "  step ", s.step(), ": ", s.from_state(), " want ", s.desired_event(), " → verdict ",
            s.recognised_event().empty() ? "-" : s.recognised_event(), " (",
            absl::StrFormat("%.3f", s.confidence()), ") truth ",
            s.truth_event().empty() ? "-" : s.truth_event(), ", ",
            v1::StepOutcome_Name(s.outcome()), s.note().empty() ? "" : ": " + s.note(),
            s.timings().transfer_s() > 0
                ? absl::StrFormat(" [transfer %.2f s, %d triggers%s]", s.timings().transfer_s(),
                                  s.transfer_triggers(),
                                  s.transfer_truth_changes().empty()
                                      ? ""
                                      : ", truth " + absl::StrJoin(s.transfer_truth_changes(), " "))
                : ""));
      }
      if (p.done()) t.final_msg = p;
    }
    grpc::Status s = reader->Finish();
    t.status = s.ok()
                   ? absl::OkStatus()
                   : absl::Status(static_cast<absl::StatusCode>(s.error_code()), s.error_message());
    progress(absl::StrCat("  ", t.name, ": ", v1::TaskOutcome_Name(t.final_msg.outcome()), " ",
                          t.final_msg.reason(), " (", t.final_msg.steps(), " steps, ",
                          absl::StrFormat("%.1f", t.final_msg.wall_s()), " s)"));
    results.push_back(std::move(t));
  }

  // 5. Figures.
  std::map<std::string, std::pair<int, int>> per_event;  // truth event → correct, total
  int events = 0, correct = 0, reached = 0, recoveries = 0, safe_stops = 0, nominal_reached = 0;
  int dec_reached = 0;
  const std::string goal_name = task->state(task->goal_state()).name();
  std::vector<double> lat, lat_server;
  auto score = [&](const TrialResult& t) {
    for (const auto& s : t.steps) {
      // Every verdict is scored. A verdict before any ground-truth change in its step is a
      // trigger on no event (the commanded motion's start, a transient): wrong, listed as "none".
      if (s.trigger_ns() == 0) continue;
      ++events;
      auto& pe = per_event[s.truth_event().empty() ? std::string("none") : s.truth_event()];
      ++pe.second;
      if (s.recognised_event() == s.truth_event()) ++correct, ++pe.first;
      lat.push_back(s.timings().latency_ms());
      lat_server.push_back(s.timings().server_ms());
    }
    // Reached = the DEC says so (its verdicts) and MuJoCo's final contact state is the goal.
    if (t.final_msg.outcome() == v1::TASK_OUTCOME_REACHED_GOAL) ++dec_reached;
    if (t.final_msg.outcome() == v1::TASK_OUTCOME_REACHED_GOAL &&
        t.final_msg.final_truth_state() == goal_name) {
      ++reached;
    }
    if (t.final_msg.outcome() == v1::TASK_OUTCOME_SAFE_STOP) ++safe_stops;
    recoveries += t.final_msg.recoveries();
  };
  for (const auto& t : results) score(t);
  for (int i = 0; i < a.trials && i < static_cast<int>(results.size()); ++i) {
    if (results[i].final_msg.outcome() == v1::TASK_OUTCOME_REACHED_GOAL &&
        results[i].final_msg.final_truth_state() == goal_name) {
      ++nominal_reached;
    }
  }
  const double rate = events > 0 ? static_cast<double>(correct) / events : 0.0;
  const double p50 = Percentile(lat, 0.5), p99 = Percentile(lat, 0.99);

  // 6. Report.
  std::ostringstream md;
  md << "# pmon demo report\n\n"
     << "Command: `pmon demo --trials " << a.trials << " --examples-per-event " << a.per_event
     << " --seed " << a.seed << (a.disturbances ? "" : " --no-disturbances") << " --pace " << a.pace
     << " --chunk " << a.chunk << " --monitors " << a.monitors
     << (monitors.size() > 1 ? " --fusion " + a.fusion : std::string()) << " --train-windows "
     << a.train_windows
     << (a.train_window_offsets.empty() ? std::string()
                                        : " --train-window-offsets=" + a.train_window_offsets)
     << " --record-hold " << (a.record_hold ? "true" : "false") << " --record-after " << a.post_s
     << " --train-hold " << a.train_hold_s << "`  \nTask: `" << a.task
     << "` (" << task->name() << "), trajectory";
  for (int k : task->trajectory()) md << " " << task->event(k).name();
  md << ", goal " << task->state(task->goal_state()).name() << ".\n\n"
     << "Training set: " << ds->examples.size() << " simulated examples (" << a.per_event
     << " per event, MuJoCo), generated in " << absl::StrFormat("%.1f", sim_wall) << " s; monitors "
     << a.monitors << " trained through the Train RPC in " << absl::StrFormat("%.1f", train_s)
     << " s; fusion: " << fusion_note << ". Detector: `" << a.detector << "`; features: `"
     << (a.features.empty() ? "server default" : a.features) << "`; first plugin's config: `"
     << (a.plugin_config.empty() ? "plugin default" : a.plugin_config) << "`.\n\n"
     << "## Figures\n\n"
     << "| | value |\n|---|---|\n"
     << "| trials (nominal + disturbed) | " << results.size() << " (" << a.trials << " + "
     << results.size() - static_cast<std::size_t>(a.trials) << ") |\n"
     << "| reached the goal (the DEC's belief and MuJoCo's final state) | " << reached
     << " (nominal " << nominal_reached << "/" << a.trials << "; the DEC believed " << dec_reached
     << ") |\n"
     << "| safe stops | " << safe_stops << " |\n"
     << "| events with a verdict (scored against MuJoCo's ground truth) | " << events << " |\n"
     << "| on-line recognition rate | " << absl::StrFormat("%.4f", rate) << " (" << correct << "/"
     << events << ") |\n"
     << "| event-to-verdict latency p50 / p99 (trigger → verdict, real-time equivalent) | "
     << absl::StrFormat("%.1f / %.1f ms", p50, p99) << " |\n"
     << "| server time p50 / p99 (batch → verdict queued) | "
     << absl::StrFormat("%.2f / %.2f ms", Percentile(lat_server, 0.5), Percentile(lat_server, 0.99))
     << " |\n"
     << "| recoveries (replans + re-checks) | " << recoveries << " |\n"
     << "| wall time | " << absl::StrFormat("%.1f s", elapsed()) << " |\n\n"
     << "## Recognition per event (ground truth)\n\n| event | correct | total | rate |\n"
        "|---|---|---|---|\n";
  for (const auto& [e, ct] : per_event) {
    md << "| " << e << " | " << ct.first << " | " << ct.second << " | "
       << absl::StrFormat("%.3f", static_cast<double>(ct.first) / ct.second) << " |\n";
  }
  md << "\n## Trials\n\n";
  int fig_i = 0;
  for (const auto& t : results) {
    md << "### " << t.name << "\n\n"
       << "Outcome: **" << v1::TaskOutcome_Name(t.final_msg.outcome()) << "**"
       << (t.final_msg.reason().empty() ? "" : " — " + t.final_msg.reason()) << "; final state "
       << t.final_msg.final_state() << " (MuJoCo: " << t.final_msg.final_truth_state() << "), "
       << t.final_msg.steps() << " steps, " << t.final_msg.mismatches() << " mismatches, "
       << t.final_msg.recoveries() << " recoveries. Scenario: friction "
       << absl::StrFormat("%.3f", t.request.scenario().friction()) << ", stiffness × "
       << absl::StrFormat("%.2f", t.request.scenario().stiffness_scale()) << ", seed "
       << t.request.seed() << ".\n\n"
       << "| step | from | desired | verdict | conf. | truth | outcome | trigger s | truth onset s "
          "| "
          "latency ms | note |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|\n";
    const double t0 = t.final_msg.samples().stamp_ns_size() > 0
                          ? static_cast<double>(t.final_msg.samples().stamp_ns(0))
                          : 0.0;
    auto rel = [&](std::int64_t ns) {
      return ns > 0 ? absl::StrFormat("%.3f", (static_cast<double>(ns) - t0) * 1e-9)
                    : std::string();
    };
    for (const auto& s : t.steps) {
      md << "| " << s.step() << " | " << s.from_state() << " | " << s.desired_event() << " | "
         << s.recognised_event() << " | " << absl::StrFormat("%.3f", s.confidence()) << " | "
         << s.truth_event() << " | " << v1::StepOutcome_Name(s.outcome()).substr(13) << " | "
         << rel(s.trigger_ns()) << " | " << rel(s.truth_onset_ns()) << " | "
         << absl::StrFormat("%.1f", s.timings().latency_ms()) << " | "
         << (s.disturbance().empty() ? "" : "**" + s.disturbance() + "** ") << s.note() << " |\n";
    }
    if (const auto& rs = t.final_msg.samples(); rs.stamp_ns_size() > 0) {
      // The trial's trace as CSV (F/T, pose, MuJoCo's state) for a closer look.
      std::ofstream csv(out / absl::StrCat("trial_", fig_i + 1, ".csv"));
      csv << "t_s,fx,fy,tz,x,y,theta,truth_state\n";
      for (int i = 0; i < rs.stamp_ns_size(); ++i) {
        csv << absl::StrFormat(
            "%.3f,%.3f,%.3f,%.4f,%.5f,%.5f,%.4f,%s\n", (rs.stamp_ns(i) - rs.stamp_ns(0)) * 1e-9,
            rs.fx(i), rs.fy(i), rs.tz(i), i < rs.x_size() ? rs.x(i) : NAN,
            i < rs.y_size() ? rs.y(i) : NAN, i < rs.theta_size() ? rs.theta(i) : NAN,
            i < t.final_msg.truth_state_size() ? t.final_msg.truth_state(i) : std::string());
      }
    }
    if (t.final_msg.samples().stamp_ns_size() > 0) {
      const std::string svg = absl::StrCat("trial_", ++fig_i, ".svg");
      if (auto st = report::WriteSvg(out / svg, TrialFigure(t)); !st.ok()) {
        std::cerr << "pmon demo: " << st.message() << "\n";
      } else {
        md << "\n![" << t.name << "](" << svg << ")\n";
      }
    }
    md << "\n";
  }
  {
    std::ofstream f(out / "report.md");
    f << md.str();
  }
  progress(absl::StrCat("report: ", (out / "report.md").string()));

  if (a.json) {
    nlohmann::ordered_json j;
    j["trials"] = results.size();
    j["nominal_trials"] = a.trials;
    j["reached_goal"] = reached;
    j["nominal_reached_goal"] = nominal_reached;
    j["dec_reached_goal"] = dec_reached;
    j["safe_stops"] = safe_stops;
    j["events"] = events;
    j["online_recognition_rate"] = rate;
    j["latency_ms_p50"] = p50;
    j["latency_ms_p99"] = p99;
    j["recoveries"] = recoveries;
    j["monitors"] = a.monitors;
    j["fusion"] = monitors.size() > 1 ? a.fusion : std::string("none");
    nlohmann::ordered_json pe = nlohmann::ordered_json::object();
    for (const auto& [e, ct] : per_event) {
      pe[e] = {{"correct", ct.first}, {"total", ct.second}};
    }
    j["per_event"] = pe;
    j["report"] = (out / "report.md").string();
    j["wall_s"] = elapsed();
    std::cout << j.dump() << std::endl;
  } else {
    std::printf("%-48s %s\n", "figure", "value");
    std::printf("%-48s %zu (%d nominal + %zu disturbed)\n", "trials", results.size(), a.trials,
                results.size() - static_cast<std::size_t>(a.trials));
    std::printf("%-48s %d (nominal %d/%d; the DEC believed %d)\n",
                "reached the goal (DEC and MuJoCo)", reached, nominal_reached, a.trials,
                dec_reached);
    std::printf("%-48s %d\n", "safe stops", safe_stops);
    std::printf("%-48s %d/%d = %.4f\n", "on-line recognition (vs MuJoCo)", correct, events, rate);
    std::printf("%-48s %.1f / %.1f ms\n", "event-to-verdict latency p50 / p99", p50, p99);
    std::printf("%-48s %d\n", "recoveries (replans + re-checks)", recoveries);
    std::printf("%-48s %.1f s\n", "wall time", elapsed());
    std::printf("\n%-8s %8s %6s %7s\n", "event", "correct", "total", "rate");
    for (const auto& [e, ct] : per_event) {
      std::printf("%-8s %8d %6d %7.3f\n", e.c_str(), ct.first, ct.second,
                  static_cast<double>(ct.first) / ct.second);
    }
    std::printf("\nreport %s\n", (out / "report.md").string().c_str());
  }
  bool all_ok = true;
  for (const auto& t : results) {
    if (!t.status.ok() || t.final_msg.outcome() == v1::TASK_OUTCOME_RUNNING) all_ok = false;
  }
  return all_ok ? 0 : 1;
}

}  // namespace

void AddDemoCommands(CLI::App& app) {
  auto* a = new DemoArgs;
  auto* sub = app.add_subcommand(
      "demo",
      "The main job: closed-loop assembly on the simulated Scorbot with on-line recognition "
      "(starts pmon-scorbot, pmon-monitor and pmon-dec, trains, runs the trials, writes a report)");
  sub->add_option("--trials", a->trials, "nominal assembly trials")->capture_default_str();
  sub->add_option("--examples-per-event", a->per_event, "simulated training examples per event")
      ->capture_default_str();
  sub->add_option("--seed", a->seed, "seed of the training set and the trials")
      ->capture_default_str();
  sub->add_option("--task", a->task, "task file")->capture_default_str();
  sub->add_option("--out", a->out, "report folder (report.md, SVGs, logs, train.pmds)")
      ->capture_default_str();
  sub->add_flag("!--no-disturbances", a->disturbances,
                "skip the two disturbed trials (fixture offset, slip)");
  sub->add_option("--pace", a->pace, "trial speed relative to real time (0: as fast as possible)")
      ->capture_default_str();
  sub->add_option("--min-confidence", a->min_confidence, "the DEC's confidence threshold")
      ->capture_default_str();
  sub->add_option("--detector", a->detector, "the monitor's detector JSON")->capture_default_str();
  sub->add_option("--plugin-config", a->plugin_config, "the first monitor's plugin config JSON")
      ->capture_default_str();
  sub->add_option("--features", a->features, "the monitor server's feature stage JSON")
      ->capture_default_str();
  sub->add_option("--approach-angle", a->approach_angle,
                  "the training set's nominal approach angles ±RAD (pmon simulate "
                  "--approach-angle; the DEC commands the primitives at 0)")
      ->capture_default_str();
  sub->add_option("--record-hold", a->record_hold,
                  "training records from the reset (hold + primitive, so --train-windows trigger "
                  "places windows as the on-line detector would); false: 0.6 s before the onset")
      ->capture_default_str();
  sub->add_option("--train-window-offsets", a->train_window_offsets,
                  "pmon-monitor --train-window-offsets: shifted copies of each training window "
                  "(samples, comma-separated)")
      ->capture_default_str();
  sub->add_option("--train-hold", a->train_hold_s,
                  "seconds each training example presses in its source state before the primitive "
                  "(the generator's hold_s)")
      ->check(CLI::Range(0.2, 5.0))
      ->capture_default_str();
  sub->add_option("--record-after", a->post_s,
                  "seconds recorded after each training example's onset (≥ 0.512; late triggers "
                  "need the window behind them)")
      ->check(CLI::Range(0.512, 5.0))
      ->capture_default_str();
  sub->add_option("--angle-jitter", a->angle_jitter,
                  "uniform ±RAD on top of the nominal approach angle; "
                  "--approach-angle A --angle-jitter A draws uniformly in ±2A")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_option("--train-windows", a->train_windows,
                  "where the monitor cuts training/calibration windows: onset or trigger (where "
                  "its detector triggers, as on line)")
      ->check(CLI::IsMember({"onset", "trigger"}))
      ->capture_default_str();
  sub->add_option("--monitors", a->monitors,
                  "monitor plugins the server hosts, comma-separated (e.g. hmm,qualitative,energy)")
      ->capture_default_str();
  sub->add_option("--fusion", a->fusion,
                  "with several monitors: the fusion policy, calibrated on a second simulated set "
                  "(controller, calibrated_product, fixed_order, majority, highest_confidence, "
                  "product)")
      ->capture_default_str();
  sub->add_option("--after-trigger", a->after_trigger,
                  "the DEC's motion from trigger to verdict: continue, translate or stop")
      ->capture_default_str();
  sub->add_option("--chunk", a->chunk,
                  "the DEC's control period in samples (one sensor batch; 4 = 8 ms)")
      ->capture_default_str();
  sub->add_option("--ramp", a->ramp_s, "the DEC's ramp-up time of each primitive's twist, s")
      ->capture_default_str();
  sub->add_option("--transfer-speed", a->transfer_speed,
                  "the DEC's transfer speed to each primitive's start pose, m/s (0: no transfers)")
      ->capture_default_str();
  sub->add_flag("--json", a->json, "print the figures as JSON");
  sub->add_flag("--quiet", a->quiet, "no progress on stderr");
  OnRun(sub, [a] { return RunDemo(*a); });
}
PMON_REGISTER_COMMANDS(AddDemoCommands, 90)

}  // namespace pmon::cli
#endif
