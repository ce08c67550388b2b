// pmon-dec: the discrete event controller as a gRPC service. See docs/demo.md.
#include <iostream>

#include "CLI/CLI.hpp"
#include "pmon/dec/service.h"
#include "pmon/paths/paths.h"
#include "pmon/service/logging.h"
#include "pmon/service/metrics.h"
#include "pmon/service/serve.h"

int main(int argc, char** argv) {
  pmon::dec::ControllerOptions o;
  o.task = pmon::paths::DataFile(pmon::paths::kDefaultTask);
  std::string listen = "127.0.0.1:0";
  CLI::App app{
      "pmon-dec: the discrete event controller (pmon.v1.ControllerService).\n"
      "RunTask runs an assembly task closed loop: for each desired event it commands the\n"
      "event's motion primitive to pmon-scorbot (started with --clock on-demand), streams the\n"
      "sensor batches into pmon-monitor's Monitor stream, waits for the verdict, and on a\n"
      "mismatch replans the shortest path to the goal; a low-confidence verdict brings a safe\n"
      "hold and a re-check, a timeout or driver fault a safe stop. Before every primitive but the\n"
      "first it transfers the part, compliantly, to the primitive's start pose and holds there.\n"
      "Abort stops a running task.\n"
      "Prints 'listening on HOST:PORT' once it serves; stops on SIGINT/SIGTERM."};
  app.set_version_flag("--version", pmon::service::VersionLine("pmon-dec"));
  app.add_option("--listen", listen, "HOST:PORT to serve on; port 0 picks a free one")
      ->capture_default_str();
  app.add_option("--scorbot", o.scorbot_address, "HOST:PORT of pmon-scorbot")->required();
  app.add_option("--monitor", o.monitor_address, "HOST:PORT of pmon-monitor")->required();
  app.add_option("--task", o.task, "task file (pmon.v1.Task text format)")->capture_default_str();
  app.add_option("--pace", o.pace,
                 "speed of the trial relative to real time (1 = 500 Hz wall clock; 0 = as fast "
                 "as the cell computes)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--chunk", o.chunk_samples, "samples per sensor batch / control period")
      ->check(CLI::Range(1, 500))
      ->capture_default_str();
  app.add_option("--sample-rate", o.sample_rate_hz,
                 "the driver's sensor rate, Hz (pmon-scorbot's; converts the settle and hold times "
                 "to samples)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--window", o.window_s,
                 "the monitor's observation window (trigger → verdict), s: pmon-monitor's detector "
                 "window; a verdict later than this + 1 s is a timeout")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--min-confidence", o.min_confidence,
                 "verdicts below this confidence bring a safe hold and a re-check")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  app.add_option("--recheck-min-confidence", o.recheck_min_confidence,
                 "a re-checked event (the verdict with the plan prior) is accepted at this "
                 "posterior, else a safe stop; -1: --min-confidence")
      ->capture_default_str();
  app.add_option("--max-replans", o.max_replans, "mismatches before a safe stop")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--timeout-factor", o.event_timeout_factor,
                 "safe stop when no event comes within this × the primitive's timeout_s")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--after-trigger", o.after_trigger,
                 "motion from the trigger to the verdict: continue (the primitive), translate "
                 "(the primitive without rotation) or stop (zero velocity)")
      ->check(CLI::IsMember({"continue", "translate", "stop"}))
      ->capture_default_str();
  app.add_option("--keep-rotation", o.keep_rotation_s,
                 "with --after-trigger translate: keep the rotation this long after the trigger, s")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option_function<std::string>(
         "--act-on-provisional", [&o](const std::string& v) { o.act_on_provisional = v == "on"; },
         "on: decide on the monitor's provisional verdicts (early verdicts) and await the final "
         "during the transfer, re-checking one that contradicts; off: final verdicts only "
         "(default on)")
      ->check(CLI::IsMember({"on", "off"}));
  app.add_option("--provisional-motion", o.provisional_motion_s,
                 "after acting on a provisional verdict, keep the primitive until it has run "
                 "this long after the trigger, s")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option_function<std::string>(
         "--transfer-events", [&o](const std::string& v) { o.transfer_events = v == "on"; },
         "on: a confident known event recognised during a transfer updates the belief and "
         "replans; off: ignored (default off: on measured worse, docs/dec.md)")
      ->check(CLI::IsMember({"on", "off"}));
  app.add_option("--transfer-speed", o.transfer.max_speed,
                 "speed limit of the transfer to each primitive's start pose, m/s (0: no "
                 "transfers, primitives chained where the previous one ended)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--transfer-rate", o.transfer.max_rate, "rate limit of the transfer, rad/s")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--press", o.transfer.press,
                 "press into the believed state's contacts during transfers and holds, m/s")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--hold", o.transfer.hold_s,
                 "hold at the start pose before each primitive (the training examples' hold), s")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--detector-quiet", o.quiet_s,
                 "a primitive starts only once the detector has been quiet this long after the "
                 "last (ignored) trigger of its transfer, s (formerly --quiet S; --quiet is now "
                 "the switch every pmon command has)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--ramp", o.ramp_s, "ramp-up time of each primitive's twist, s")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--rpc-deadline", o.rpc_deadline_s, "deadline of every driver call, s")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  pmon::dec::DecSecurity security;
  pmon::dec::AddDecSecurityFlags(app, &security);
  pmon::service::LoggingOptions log;
  pmon::service::MetricsOptions metrics;
  pmon::service::AddLoggingFlags(app, &log);
  pmon::service::AddQuietFlag(app, &log);
  pmon::service::AddMetricsFlags(app, &metrics);
  CLI11_PARSE(app, argc, argv);
  if (auto st = pmon::service::InitLogging(log, "pmon-dec"); !st.ok()) {
    std::cerr << "pmon-dec: " << st << "\n";
    return 2;
  }
  if (absl::Status st = pmon::dec::RunServer(o, listen, security, metrics); !st.ok()) {
    std::cerr << "pmon-dec: " << st << "\n";
    return 1;
  }
  return 0;
}
