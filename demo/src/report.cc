#include "pmon/demo/report.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace pmon::demo {
namespace {

namespace fs = std::filesystem;

// The stamp of the trial's first sample (ns), 0 without samples.
double T0(const TrialResult& t) {
  return t.final_msg.samples().stamp_ns_size() > 0
             ? static_cast<double>(t.final_msg.samples().stamp_ns(0))
             : 0.0;
}

bool HasSamples(const TrialResult& t) { return t.final_msg.samples().stamp_ns_size() > 0; }

// The trial's trace as CSV (F/T, pose, MuJoCo's state) for a closer look.
absl::Status WriteTrialCsv(const fs::path& path, const TrialResult& t) {
  const auto& rs = t.final_msg.samples();
  std::ofstream csv(path);
  csv << "t_s,fx,fy,tz,x,y,theta,truth_state\n";
  for (int i = 0; i < rs.stamp_ns_size(); ++i) {
    csv << absl::StrFormat(
        "%.3f,%.3f,%.3f,%.4f,%.5f,%.5f,%.4f,%s\n", (rs.stamp_ns(i) - rs.stamp_ns(0)) * 1e-9,
        rs.fx(i), rs.fy(i), rs.tz(i), i < rs.x_size() ? rs.x(i) : NAN,
        i < rs.y_size() ? rs.y(i) : NAN, i < rs.theta_size() ? rs.theta(i) : NAN,
        i < t.final_msg.truth_state_size() ? t.final_msg.truth_state(i) : std::string());
  }
  csv.close();
  if (!csv) return absl::InternalError(absl::StrCat("cannot write ", path.string()));
  return absl::OkStatus();
}

}  // namespace

report::Figure TrialFigure(const TrialResult& t) {
  report::Figure fig;
  fig.title = absl::StrCat(t.name, ": ",
                           t.final_msg.outcome() == v1::TASK_OUTCOME_REACHED_GOAL
                               ? "reached " + t.final_msg.final_state()
                               : "safe stop: " + t.final_msg.reason());
  fig.width = 1100;
  const auto& s = t.final_msg.samples();
  if (s.stamp_ns_size() == 0) return fig;
  const double t0 = T0(t);
  report::Series fx, fy, tz;
  fx.label = "Fx", fy.label = "Fy", tz.label = "tz";
  for (int i = 0; i < s.stamp_ns_size(); ++i) {
    const double x = (static_cast<double>(s.stamp_ns(i)) - t0) * 1e-9;
    fx.x.push_back(x), fx.y.push_back(s.fx(i));
    fy.x.push_back(x), fy.y.push_back(s.fy(i));
    tz.x.push_back(x), tz.y.push_back(s.tz(i));
  }
  report::LinePanel ft;
  ft.title = "wrist forces with triggers (dashed: monitor trigger, label = verdict) ";
  ft.xlabel = "time (s)", ft.ylabel = "force (N)";
  ft.series = {fx, fy};
  report::LinePanel torque;
  torque.title = "wrist torque about the sensor's z axis";
  torque.xlabel = "time (s)", torque.ylabel = "torque (N·m)";
  torque.series = {tz};
  report::LinePanel gt;
  gt.title =
      "ground truth (MuJoCo contact state index, evaluation only) and the DEC's desired steps";
  gt.xlabel = "time (s)", gt.ylabel = "state";
  report::Series truth;
  truth.label = "ground-truth state (g1 = 1)";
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
  torque.vlines = ft.vlines;
  fig.panels = {ft, torque, gt};
  return fig;
}

std::string CommandLine(const DemoOptions& a, std::size_t monitors) {
  return absl::StrCat(
      "pmon demo --trials ", a.trials, " --examples-per-event ", a.per_event, " --seed ", a.seed,
      a.disturbances ? "" : " --no-disturbances", " --pace ", a.pace, " --chunk ", a.chunk,
      " --monitors ", a.monitors, monitors > 1 ? " --fusion " + a.fusion : std::string(),
      " --train-windows ", a.train_windows,
      a.train_window_offsets.empty() ? std::string()
                                     : " --train-window-offsets=" + a.train_window_offsets,
      a.record_hold ? " --record-hold" : " --no-record-hold", " --record-after ", a.post_s,
      " --train-hold ", a.train_hold_s, " --min-confidence ", a.min_confidence,
      a.recheck_min_confidence >= 0 ? absl::StrCat(" --recheck-min-confidence ",
                                                   a.recheck_min_confidence)
                                    : std::string());
}

std::string ReportMarkdown(const DemoSetup& setup, const DemoRun& run, const DemoScore& sc,
                           double wall_s, const std::vector<std::string>& svgs) {
  const DemoOptions& a = setup.options;
  const TaskModel& task = setup.task;
  std::ostringstream md;
  // Stream formatting of doubles as in the first version of the report (default precision).
  md << "# pmon demo report\n\n"
     << "Command: `" << CommandLine(a, setup.monitors.size()) << "`  \nTask: `" << a.task << "` ("
     << task.name() << "), trajectory";
  for (int k : task.trajectory()) md << " " << task.event(k).name();
  md << ", goal " << setup.goal_state << ".\n\n"
     << "Training set: " << run.training_examples << " simulated examples (" << a.per_event
     << " per event, MuJoCo), generated in " << absl::StrFormat("%.1f", run.simulation_wall_s)
     << " s; monitors " << a.monitors << " trained through the Train RPC in "
     << absl::StrFormat("%.1f", run.train_s) << " s; fusion: " << run.fusion_note << ". Detector: `"
     << a.detector << "`; features: `" << (a.features.empty() ? "server default" : a.features)
     << "`; first plugin's config: `"
     << (a.plugin_config.empty() ? "plugin default" : a.plugin_config) << "`.\n\n"
     << "## Figures\n\n"
     << "| | value |\n|---|---|\n"
     << "| trials (nominal + disturbed) | " << run.trials.size() << " (" << a.trials << " + "
     << run.trials.size() - static_cast<std::size_t>(a.trials) << ") |\n"
     << "| reached the goal (the DEC's belief and MuJoCo's final state) | " << sc.reached
     << " (nominal " << sc.nominal_reached << "/" << a.trials << "; the DEC believed "
     << sc.dec_reached << ") |\n"
     << "| safe stops | " << sc.safe_stops << " |\n"
     << "| events with a verdict (scored against MuJoCo's ground truth) | " << sc.events << " |\n"
     << "| on-line recognition rate | " << absl::StrFormat("%.4f", sc.rate) << " (" << sc.correct
     << "/" << sc.events << ") |\n"
     << "| event-to-verdict latency p50 / p99 (trigger → verdict, real-time equivalent) | "
     << absl::StrFormat("%.1f / %.1f ms", sc.latency_ms_p50, sc.latency_ms_p99) << " |\n"
     << "| final verdicts' latency p50 / p99 | "
     << absl::StrFormat("%.1f / %.1f ms", sc.final_latency_ms_p50, sc.final_latency_ms_p99)
     << " |\n"
     << "| acted on provisional verdicts (final agreed; right against MuJoCo; re-checks) | "
     << sc.provisional << " (" << sc.provisional_agree << "; " << sc.provisional_correct << "; "
     << sc.rechecks << ") |\n"
     << "| events acted on during transfers | " << sc.transfer_events << " |\n"
     << "| server time p50 / p99 (batch → verdict queued) | "
     << absl::StrFormat("%.2f / %.2f ms", sc.server_ms_p50, sc.server_ms_p99) << " |\n"
     << "| recoveries (replans + re-checks) | " << sc.recoveries << " |\n"
     << "| wall time | " << absl::StrFormat("%.1f s", wall_s) << " |\n\n"
     << "## Recognition per event (ground truth)\n\n| event | correct | total | rate |\n"
        "|---|---|---|---|\n";
  for (const auto& [e, ct] : sc.per_event) {
    md << "| " << e << " | " << ct.correct << " | " << ct.total << " | "
       << absl::StrFormat("%.3f", static_cast<double>(ct.correct) / ct.total) << " |\n";
  }
  md << "\n## Trials\n\n";
  for (std::size_t i = 0; i < run.trials.size(); ++i) {
    const TrialResult& t = run.trials[i];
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
    const double t0 = T0(t);
    auto rel = [&](std::int64_t ns) {
      return ns > 0 ? absl::StrFormat("%.3f", (static_cast<double>(ns) - t0) * 1e-9)
                    : std::string();
    };
    for (const auto& s : t.steps) {
      md << "| " << s.step() << " | " << s.from_state() << " | " << s.desired_event() << " | "
         << s.recognised_event() << " | " << absl::StrFormat("%.3f", s.confidence()) << " | "
         << s.truth_event() << " | "
         << v1::StepOutcome_Name(s.outcome()).substr(std::string_view("STEP_OUTCOME_").size())
         << " | " << rel(s.trigger_ns()) << " | " << rel(s.truth_onset_ns()) << " | "
         << absl::StrFormat("%.1f", s.timings().latency_ms()) << " | "
         << (s.disturbance().empty() ? "" : "**" + s.disturbance() + "** ") << s.note() << " |\n";
    }
    if (i < svgs.size() && !svgs[i].empty()) md << "\n![" << t.name << "](" << svgs[i] << ")\n";
    md << "\n";
  }
  return md.str();
}

absl::Status WriteReport(const DemoSetup& setup, const DemoRun& run, const DemoScore& score,
                         double wall_s) {
  std::vector<std::string> svgs(run.trials.size());
  absl::Status first_error;
  int n = 0;
  for (std::size_t i = 0; i < run.trials.size(); ++i) {
    const TrialResult& t = run.trials[i];
    if (!HasSamples(t)) continue;
    ++n;
    if (auto st = WriteTrialCsv(setup.out / absl::StrCat("trial_", n, ".csv"), t); !st.ok()) {
      first_error.Update(st);
    }
    const std::string svg = absl::StrCat("trial_", n, ".svg");
    if (auto st = report::WriteSvg(setup.out / svg, TrialFigure(t)); !st.ok()) {
      first_error.Update(st);
    } else {
      svgs[i] = svg;
    }
  }
  const fs::path md_path = setup.out / "report.md";
  std::ofstream f(md_path);
  f << ReportMarkdown(setup, run, score, wall_s, svgs);
  f.close();
  if (!f) return absl::InternalError(absl::StrCat("cannot write ", md_path.string()));
  return first_error;
}

std::string SummaryJson(const DemoSetup& setup, const DemoRun& run, const DemoScore& sc,
                        double wall_s) {
  nlohmann::ordered_json j;
  j["trials"] = run.trials.size();
  j["nominal_trials"] = setup.options.trials;
  j["reached_goal"] = sc.reached;
  j["nominal_reached_goal"] = sc.nominal_reached;
  j["dec_reached_goal"] = sc.dec_reached;
  j["safe_stops"] = sc.safe_stops;
  j["events"] = sc.events;
  j["online_recognition_rate"] = sc.rate;
  j["latency_ms_p50"] = sc.latency_ms_p50;
  j["latency_ms_p99"] = sc.latency_ms_p99;
  j["final_latency_ms_p50"] = sc.final_latency_ms_p50;
  j["final_latency_ms_p99"] = sc.final_latency_ms_p99;
  j["latency_ms_quantiles"] = {{"p10", sc.latency_ms_quantiles[0]},
                               {"p25", sc.latency_ms_quantiles[1]},
                               {"p50", sc.latency_ms_quantiles[2]},
                               {"p75", sc.latency_ms_quantiles[3]},
                               {"p90", sc.latency_ms_quantiles[4]}};
  j["provisional"] = {
      {"acted_on", sc.provisional},
      {"agree_with_final", sc.provisional_agree},
      {"agreement",
       sc.provisional > 0 ? static_cast<double>(sc.provisional_agree) / sc.provisional : 0.0},
      {"correct", sc.provisional_correct},
      {"rechecks", sc.rechecks}};
  j["transfer_events"] = sc.transfer_events;
  j["recoveries"] = sc.recoveries;
  j["monitors"] = setup.options.monitors;
  j["fusion"] = setup.monitors.size() > 1 ? setup.options.fusion : std::string("none");
  nlohmann::ordered_json pe = nlohmann::ordered_json::object();
  for (const auto& [e, ct] : sc.per_event) pe[e] = {{"correct", ct.correct}, {"total", ct.total}};
  j["per_event"] = pe;
  j["report"] = (setup.out / "report.md").string();
  j["wall_s"] = wall_s;
  return j.dump();
}

std::string SummaryTable(const DemoSetup& setup, const DemoRun& run, const DemoScore& sc,
                         double wall_s) {
  const int nominal = setup.options.trials;
  const std::size_t disturbed = run.trials.size() - static_cast<std::size_t>(nominal);
  std::string s = absl::StrFormat("%-48s %s\n", "figure", "value");
  absl::StrAppendFormat(&s, "%-48s %zu (%d nominal + %zu disturbed)\n", "trials", run.trials.size(),
                        nominal, disturbed);
  absl::StrAppendFormat(&s, "%-48s %d (nominal %d/%d; the DEC believed %d)\n",
                        "reached the goal (DEC and MuJoCo)", sc.reached, sc.nominal_reached,
                        nominal, sc.dec_reached);
  absl::StrAppendFormat(&s, "%-48s %d\n", "safe stops", sc.safe_stops);
  absl::StrAppendFormat(&s, "%-48s %d/%d = %.4f\n", "on-line recognition (vs MuJoCo)", sc.correct,
                        sc.events, sc.rate);
  absl::StrAppendFormat(&s, "%-48s %.1f / %.1f ms\n", "event-to-verdict latency p50 / p99",
                        sc.latency_ms_p50, sc.latency_ms_p99);
  absl::StrAppendFormat(&s, "%-48s %.1f / %.1f ms\n", "final verdicts' latency p50 / p99",
                        sc.final_latency_ms_p50, sc.final_latency_ms_p99);
  absl::StrAppendFormat(&s, "%-48s %d (final agreed %d, right %d; re-checks %d)\n",
                        "acted on provisional verdicts", sc.provisional, sc.provisional_agree,
                        sc.provisional_correct, sc.rechecks);
  absl::StrAppendFormat(&s, "%-48s %d\n", "events acted on during transfers", sc.transfer_events);
  absl::StrAppendFormat(&s, "%-48s %d\n", "recoveries (replans + re-checks)", sc.recoveries);
  absl::StrAppendFormat(&s, "%-48s %.1f s\n", "wall time", wall_s);
  absl::StrAppendFormat(&s, "\n%-8s %8s %6s %7s\n", "event", "correct", "total", "rate");
  for (const auto& [e, ct] : sc.per_event) {
    absl::StrAppendFormat(&s, "%-8s %8d %6d %7.3f\n", e, ct.correct, ct.total,
                          static_cast<double>(ct.correct) / ct.total);
  }
  absl::StrAppendFormat(&s, "\nreport %s\n", (setup.out / "report.md").string());
  return s;
}

}  // namespace pmon::demo
