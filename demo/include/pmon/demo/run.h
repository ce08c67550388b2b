#pragma once
// The closed-loop demo (DESIGN §7, docs/demo.md): simulate the training set
// (pmon::sim::GenerateDataset), start pmon-monitor, pmon-scorbot and pmon-dec (supervisor.h;
// with TLS and tokens of a throwaway CA unless DemoOptions::tls is off; the monitor's --data-dir
// is the report folder, where the training and calibration sets are written),
// train the monitor through its Train RPC (and calibrate its fusion on a second simulated set
// when it hosts more than one plugin), run the trial plan (plan.h) through the DEC's RunTask and
// collect every step. Scoring is score.h, the report report.h; `pmon demo` only parses flags.
//
//   pmon::demo::DemoOptions o;             // the defaults are the README's figures' setup
//   o.trials = 3;
//   auto setup = pmon::demo::PrepareDemo(o);          // bad options: INVALID_ARGUMENT etc.
//   auto run = pmon::demo::RunDemo(*setup, {});       // a failed run: the first error
//   pmon::demo::DemoScore s = pmon::demo::Score(run->trials, o.trials, setup->goal_state);
//
// Units: seconds, metres, radians, N/s; timestamps in the trials are the cell's nanoseconds.
// Threading: one call at a time per process (the children table and the signal handler are
// process-wide). RunDemo blocks for the whole demo (~150 s for the defaults on two cores).

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "pmon/framework/task_model.h"
#include "pmon/paths/paths.h"
#include "pmon/v1/controller.pb.h"
#include "pmon/v1/monitor.grpc.pb.h"

namespace pmon::demo {

// Every knob of the demo; `pmon demo --help` documents each (tools/pmon/demo_commands.cc).
struct DemoOptions {
  int trials = 10;     // nominal trials (≥ 1)
  int per_event = 20;  // simulated training examples per event
  std::uint64_t seed = 1;
  std::string task = paths::DataFile(paths::kDefaultTask).string();  // installed or source tree
  std::string out = "demo_report";
  bool disturbances = true;
  double pace = 0.0;
  int chunk = 4;
  double min_confidence = 0.6;
  double recheck_min_confidence = -1.0;  // pmon-dec --recheck-min-confidence; -1: min_confidence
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
  double approach_angle = 0.08;           // the training set's nominal approach angles ±this
  double angle_jitter = 0.02;             // … plus uniform ±this
  bool record_hold = true;                // training records start at the reset (the hold)
  // Recorded after the onset: a late trigger (a soft separation — e10 triggers up to ~0.27 s
  // after its onset on line) still has the feature stage's 256 samples behind it in the record.
  double post_s = 1.0;
  // The training examples' hold before the primitive (the generator's 0.7 s; 1.2 s, closer to
  // the on-line press of a transfer + hold, measured worse over seeds 1-3: docs/demo.md).
  double train_hold_s = 0.7;
  // pmon-monitor --train-window-offsets: shifted copies of each training window (samples) — the
  // on-line trigger of a soft event (e10: 80–270 ms after its onset) wanders by about that much
  // (docs/demo.md: ±100 ms gave 0.966 on seed 1).
  std::string train_window_offsets = "-75,-50,-25,25,50,75";
  std::string fusion = "controller";
  // Early verdicts (docs/demo.md "Early verdicts"): pmon-monitor --early-verdicts (on: provisional
  // verdicts after the calibration), pmon-dec --act-on-provisional, --provisional-motion and
  // --transfer-events (the DEC listening during its transfers).
  bool early_verdicts = true;
  bool act_on_provisional = true;
  double provisional_motion_s = 0.4;
  bool transfer_events = false;  // the DEC's default (services/dec options.h says why)
  // Where pmon-scorbot, pmon-monitor and pmon-dec are, and the plugin folder; "" = beside the
  // running executable, and pmon::paths::PluginDir() (<prefix>/lib/pmon/plugins installed,
  // <build>/plugins in the build tree).
  std::filesystem::path bin_dir, plugin_dir;
  // The three servers serve TLS with a throwaway CA and bearer tokens (written to <out>/tls;
  // services/common throwaway_ca.h); every client (this demo, the DEC) uses them. false: plaintext
  // on 127.0.0.1 without tokens.
  bool tls = true;
};

// The monitors of a DemoOptions::monitors list ("hmm,energy" → {"hmm", "energy"}).
std::vector<std::string> SplitMonitors(const std::string& list);

// What PrepareDemo checked and resolved: everything RunDemo needs before any work.
struct DemoSetup {
  DemoOptions options;
  TaskModel task;
  std::filesystem::path task_path, out, bin_dir, plugin_dir;  // absolute
  std::vector<std::string> monitors;
  std::string goal_state;  // the task's goal state's name
};

// Validates the options (each error names the flag, the value and the rule), reads the task,
// creates the report folder and finds the three binaries. Every error is the caller's input:
// INVALID_ARGUMENT (a value), NOT_FOUND (a binary), or the task reader's code.
absl::StatusOr<DemoSetup> PrepareDemo(const DemoOptions& options);

// One trial as run: its plan entry, every step the DEC reported and its final message.
struct TrialResult {
  std::string name;
  v1::RunTaskRequest request;
  std::vector<v1::StepProgress> steps;
  v1::TaskProgress final_msg;
  absl::Status status;  // the RunTask call's
};

struct DemoRun {
  std::vector<TrialResult> trials;  // the plan's order: nominal trials first
  int training_examples = 0;
  double simulation_wall_s = 0;  // the training set's
  double train_s = 0;            // every Train call
  std::string fusion_note;       // "none (one monitor)" or the policy and its calibration set
  std::filesystem::path train_path, calibration_path;
};

struct DemoCallbacks {
  std::function<void(const std::string&)> note;        // one progress line
  std::function<void(int done, int total)> simulated;  // training-set examples
};

// Runs the demo of a prepared setup. Errors (any code): a simulation, a child that would not
// start or died (UNAVAILABLE naming it and its log), a failed Train. A trial whose RunTask failed
// with every child alive is not an error: its status is in the result.
absl::StatusOr<DemoRun> RunDemo(const DemoSetup& setup, const DemoCallbacks& callbacks);

// One Train call of `plugin` on the server's file `dataset_path`; progress lines to `note`.
absl::Status TrainMonitor(v1::MonitorService::Stub& monitor, const std::string& plugin,
                          const std::filesystem::path& dataset_path,
                          const std::function<void(const std::string&)>& note);
// Calibrates the server's fusion on the server's file `calibration_path` and switches it to
// `fusion_policy` (every plugin trained already).
// `early_note` (optional): the early verdicts' part of the calibration's description.
absl::Status CalibrateFusion(v1::MonitorService::Stub& monitor,
                             const std::filesystem::path& calibration_path,
                             const std::string& fusion_policy,
                             const std::function<void(const std::string&)>& note,
                             std::string* early_note = nullptr);

}  // namespace pmon::demo
