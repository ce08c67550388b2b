#pragma once
// The demo's report: report.md (the command line that reproduces it, the figures, recognition per
// event, one section per trial with its steps), per trial trial_N.svg (F/T with triggers and
// verdicts, MuJoCo's ground truth) and trial_N.csv (the trace), and the summary on stdout as a
// table or one JSON line. Deterministic given its inputs; not thread-safe on one folder.
//
//   auto st = pmon::demo::WriteReport(setup, run, score, wall_s);   // setup.out / "report.md"
//   std::cout << pmon::demo::SummaryJson(setup, run, score, wall_s) << "\n";
//
// Units in the files: seconds from each trial's first sample, N, N·m, m, rad, ms.

#include <string>

#include "absl/status/status.h"
#include "pmon/demo/run.h"
#include "pmon/demo/score.h"
#include "pmon/report/plot.h"

namespace pmon::demo {

// F/T trace of one recorded trial with triggers, verdicts and ground-truth changes marked; a
// figure without panels when the trial recorded no samples.
report::Figure TrialFigure(const TrialResult& trial);

// The `pmon demo …` command line that reproduces `options` (the report's first line).
std::string CommandLine(const DemoOptions& options, std::size_t monitors);

// The Markdown of report.md; `svgs[i]` is trial i's picture file name ("" = none).
std::string ReportMarkdown(const DemoSetup& setup, const DemoRun& run, const DemoScore& score,
                           double wall_s, const std::vector<std::string>& svgs);

// Writes report.md, trial_N.svg and trial_N.csv (N counts the trials with samples, from 1) into
// setup.out. A picture that cannot be written is left out of the report and named in the error
// returned after everything else was written.
absl::Status WriteReport(const DemoSetup& setup, const DemoRun& run, const DemoScore& score,
                         double wall_s);

// One JSON object: trials, nominal_trials, reached_goal, nominal_reached_goal, dec_reached_goal,
// safe_stops, events, online_recognition_rate, latency_ms_p50, latency_ms_p99, recoveries,
// monitors, fusion, per_event {e: {correct, total}}, report, wall_s.
std::string SummaryJson(const DemoSetup& setup, const DemoRun& run, const DemoScore& score,
                        double wall_s);
// The same figures as an aligned table (several lines, each ending in '\n').
std::string SummaryTable(const DemoSetup& setup, const DemoRun& run, const DemoScore& score,
                         double wall_s);

}  // namespace pmon::demo
