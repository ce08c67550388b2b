// pmon demo: the README's main job — closed-loop assembly on the simulated Scorbot with on-line
// recognition (DESIGN §7, docs/demo.md).
//
//   pmon demo [--trials N] [--examples-per-event K] [--no-disturbances] [--out DIR] [--json]
//
// This file only parses the flags; the demo is the library pmon::demo (demo/): the trial plan,
// the supervision of pmon-scorbot, pmon-monitor and pmon-dec, the run, scoring and the report.
#if __has_include("pmon/demo/run.h")
#include <chrono>
#include <iostream>
#include <memory>

#include "commands.h"
#include "pmon/demo/report.h"
#include "pmon/demo/run.h"
#include "pmon/demo/score.h"

namespace pmon::cli {
namespace {

int RunDemoCommand(const demo::DemoOptions& options, bool json) {
  const auto t0 = std::chrono::steady_clock::now();
  auto wall = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  auto setup = demo::PrepareDemo(options);
  if (!setup.ok()) return Fail("pmon demo", setup.status(), kExitUsage);
  LogStart({{"task", options.task},
            {"monitors", options.monitors},
            {"fusion", options.fusion},
            {"trials", options.trials},
            {"examples_per_event", options.per_event},
            {"seed", options.seed},
            {"tls", options.tls},
            {"out", setup->out.string()}});
  Progress progress("pmon demo", Quiet());
  demo::DemoCallbacks callbacks;
  callbacks.note = [&](const std::string& line) { progress.Note(line); };
  callbacks.simulated = [&](int done, int total) {
    progress.Count(done, total, "examples simulated");
  };
  auto run = demo::RunDemo(*setup, callbacks);
  if (!run.ok()) return Fail("pmon demo", run.status(), kExitFailed);
  const demo::DemoScore score = demo::Score(run->trials, options.trials, setup->goal_state);
  if (auto st = demo::WriteReport(*setup, *run, score, wall()); !st.ok()) {
    Fail("pmon demo", st, kExitFailed);  // a missing picture is reported, not fatal
  }
  LogFileWritten("--out", setup->out / "report.md");
  std::cout << (json ? demo::SummaryJson(*setup, *run, score, wall()) + "\n"
                     : demo::SummaryTable(*setup, *run, score, wall()))
            << std::flush;
  return LogDone(score.all_finished ? kExitOk : kExitFailed,
                 {{"trials", static_cast<int>(run->trials.size())},
                  {"reached_goal", score.reached},
                  {"safe_stops", score.safe_stops},
                  {"events", score.events},
                  {"correct", score.correct},
                  {"online_recognition_rate", score.rate},
                  {"latency_ms_p50", score.latency_ms_p50},
                  {"latency_ms_p99", score.latency_ms_p99},
                  {"final_latency_ms_p50", score.final_latency_ms_p50}});
}

}  // namespace

void AddDemoCommands(CLI::App& app) {
  auto a = std::make_shared<demo::DemoOptions>();
  auto json = std::make_shared<bool>(false);
  auto* sub = app.add_subcommand(
      "demo",
      "The main job: closed-loop assembly on the simulated Scorbot with on-line recognition "
      "(starts pmon-scorbot, pmon-monitor and pmon-dec, trains, runs the trials, writes a report)");
  sub->add_option("--trials", a->trials, "nominal assembly trials")->capture_default_str();
  sub->add_option("--examples-per-event", a->per_event, "simulated training examples per event")
      ->capture_default_str();
  sub->add_option("--seed", a->seed,
                  "seed of the training set and the trials (the plan's derived seeds: "
                  "demo/include/pmon/demo/plan.h)")
      ->check(SeedValidator())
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
  sub->add_option("--recheck-min-confidence", a->recheck_min_confidence,
                  "the DEC's threshold for a re-checked event (-1: --min-confidence)")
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
  sub->add_flag("--record-hold,!--no-record-hold", a->record_hold,
                "training records from the reset (hold + primitive, so --train-windows trigger "
                "places windows as the on-line detector would; the default); --no-record-hold: "
                "from 0.6 s before the onset (as pmon simulate without --record-hold)");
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
  sub->add_flag("--early-verdicts,!--no-early-verdicts", a->early_verdicts,
                "pmon-monitor --early-verdicts on (the default) / off: provisional verdicts before "
                "the window ends, from the stopping rule calibrated with the fusion");
  sub->add_flag("--act-on-provisional,!--no-act-on-provisional", a->act_on_provisional,
                "pmon-dec --act-on-provisional on (the default) / off");
  sub->add_option("--provisional-motion", a->provisional_motion_s,
                  "pmon-dec --provisional-motion: the primitive's least run after its trigger "
                  "when the DEC acts on a provisional verdict, s")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_flag("--transfer-events,!--no-transfer-events", a->transfer_events,
                "pmon-dec --transfer-events on / off (the default): events recognised during a "
                "transfer update the belief and the plan");
  sub->add_flag("!--no-tls", a->tls,
                "plaintext without tokens instead of TLS + tokens of a throwaway CA (<out>/tls)");
  sub->add_flag("--json", *json,
                "print the figures as one JSON line: {\"trials\",\"reached_goal\",\"events\","
                "\"online_recognition_rate\",\"latency_ms_p50\",\"latency_ms_p99\","
                "\"final_latency_ms_p50\",\"provisional\",…}");
  OnRun(sub, [a, json] { return RunDemoCommand(*a, *json); });
}
PMON_REGISTER_COMMANDS(AddDemoCommands, 90)

}  // namespace pmon::cli
#endif
