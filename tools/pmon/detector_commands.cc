// pmon detector calibrate: choose the event detector (channels, ΔT, ΔF, hold-off) from continuous
// labelled records, cross-validated by trial (eval/include/pmon/eval/detector_calibration.h).
//
//   pmon detector calibrate --data D.pmds --folds 5 [--json] [--out DETECTOR.json]
//        [--rule f1|sigma] [--tolerance-s 0.1] [--budget-per-min 0.5] [--exclude-after-last-label]
//        [--delta-t-s 0.01,0.02,0.05,0.1,0.2,0.3333] [--holdoff-s 0.25,0.5,1]
//        [--channels fx+fy,fz,norm] [--motion-blank-s 0,0.05,0.1] [--threshold-per-state]
//        [--channels-per-state]
//   pmon detector score --data D.pmds --detector DETECTOR.json [--json] [--tolerance-s 0.1]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "commands.h"
#include "detector_args.h"
#include "pmon/eval/detector_calibration.h"
#include "pmon/framework/dataset.h"
#include "pmon/framework/features.h"
#include "pmon/framework/pipeline.h"
#include "pmon/framework/status.h"
#include "pmon/logs/log_import.h"

namespace pmon::cli {
namespace {

struct CalibrateArgs {
  std::string data, out, rule = "f1", delta_t, holdoff, channels, blank;
  int folds = 5;
  std::uint64_t seed = 20261217;
  double tolerance = 0.1, budget = 0.5, k_sigma = 3.0, quiet_margin = 0.5;
  bool exclude_after_last = false, json = false, per_state = false,
       channels_per_state = false;
};

// A comma-separated list of seconds, each > 0 (>= 0 with `zero_ok`).
bool ParseList(const std::string& s, std::vector<double>* out, const char* flag,
               bool zero_ok = false) {
  if (s.empty()) return true;
  out->clear();
  std::stringstream ss(s);
  std::string tok;
  while (std::getline(ss, tok, ',')) {
    char* end = nullptr;
    const double v = std::strtod(tok.c_str(), &end);
    if (end == tok.c_str() || *end != '\0' || !(zero_ok ? v >= 0 : v > 0)) {
      std::cerr << "pmon detector calibrate: " << flag << " = '" << s << "': '" << tok
                << "'. Violated constraint: a list of numbers " << (zero_ok ? ">= 0" : "> 0")
                << " (seconds)\n";
      return false;
    }
    out->push_back(v);
  }
  return true;
}

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(std::lround(q * (v.size() - 1)))];
}

nlohmann::json CountsJson(const eval::DetectionCounts& c, int trials) {
  return {{"labelled", c.labelled},
          {"hits", c.hits},
          {"misses", c.labelled - c.hits},
          {"false_alarms", c.false_alarms},
          {"false_alarms_per_trial", trials > 0 ? double(c.false_alarms) / trials : 0.0},
          {"false_alarms_per_minute", c.FalseAlarmsPerMinute()},
          {"minutes", c.minutes},
          {"f1", c.F1()}};
}

// The figures of a DetectionReport as JSON: the counts, lag quantiles, per event and per trial.
nlohmann::json ReportJson(const eval::DetectionReport& rep, int trials, double tolerance) {
  nlohmann::json j = CountsJson(rep.total, trials);
  j["trials"] = trials;
  j["tolerance_s"] = tolerance;
  j["lag_s"] = {{"p05", Quantile(rep.lags_s, 0.05)},
                {"p50", Quantile(rep.lags_s, 0.5)},
                {"p95", Quantile(rep.lags_s, 0.95)},
                {"min", Quantile(rep.lags_s, 0.0)},
                {"max", Quantile(rep.lags_s, 1.0)}};
  for (const auto& [e, c] : rep.per_event) {
    const auto l = rep.lags_per_event.find(e);
    j["per_event"][e] = {
        {"labelled", c.labelled},
        {"hits", c.hits},
        {"false_alarms_before", c.false_alarms_before},
        {"false_alarms_after", c.false_alarms_after},
        {"lag_p50_s", l == rep.lags_per_event.end() ? nlohmann::json()
                                                    : nlohmann::json(Quantile(l->second, 0.5))}};
  }
  j["false_alarms_before"] = rep.total.false_alarms_before;
  j["false_alarms_after"] = rep.total.false_alarms_after;
  for (const auto& t : rep.trials) {
    j["per_trial"].push_back({{"trial", t.trial},
                              {"labelled", t.counts.labelled},
                              {"hits", t.counts.hits},
                              {"false_alarms", t.counts.false_alarms}});
  }
  return j;
}

// The tables per trial and per event, and the summary line (`what`: "cross-validated", …).
void PrintReport(const eval::DetectionReport& rep, int trials, double tolerance, const char* what) {
  std::printf("%-20s %8s %5s %6s %12s\n", "trial", "labelled", "hits", "misses", "false_alarms");
  for (const auto& t : rep.trials) {
    std::printf("%-20s %8d %5d %6d %12d\n", t.trial.c_str(), t.counts.labelled, t.counts.hits,
                t.counts.labelled - t.counts.hits, t.counts.false_alarms);
  }
  // Where the false alarms are: before each change (in its trials, from the labelled span's start
  // or the previous change) or after the record's last change; the lag of the hits.
  std::printf("\n%-20s %8s %5s %7s %9s %8s %10s\n", "event", "labelled", "hits", "hit_%",
              "fa_before", "fa_after", "lag_p50_s");
  for (const auto& [e, c] : rep.per_event) {
    const auto l = rep.lags_per_event.find(e);
    std::printf("%-20s %8d %5d %6.1f%% %9d %8d %10.3f\n", e.c_str(), c.labelled, c.hits,
                c.labelled ? 100.0 * c.hits / c.labelled : 0.0, c.false_alarms_before,
                c.false_alarms_after,
                l == rep.lags_per_event.end() ? std::nan("") : Quantile(l->second, 0.5));
  }
  const auto& t = rep.total;
  std::printf(
      "\n%s: %d / %d changes hit within ±%.3f s (%.1f %%), %d false alarms "
      "(%.2f per trial, %.2f per minute over %.1f min; %d before a change, %d after the last), "
      "F1 %.3f\n",
      what, t.hits, t.labelled, tolerance, t.labelled ? 100.0 * t.hits / t.labelled : 0.0,
      t.false_alarms, double(t.false_alarms) / std::max(1, trials), t.FalseAlarmsPerMinute(),
      t.minutes, t.false_alarms_before, t.false_alarms_after, t.F1());
  std::printf(
      "trigger lag (trigger − label), s: p5 %.3f, p50 %.3f, p95 %.3f (min %.3f, max %.3f)\n",
      Quantile(rep.lags_s, 0.05), Quantile(rep.lags_s, 0.5), Quantile(rep.lags_s, 0.95),
      Quantile(rep.lags_s, 0.0), Quantile(rep.lags_s, 1.0));
}

// The figures a detector run ends with (its `command_done` line).
int LogDetectionDone(const eval::DetectionReport& rep, int trials) {
  return LogDone(kExitOk, {{"trials", trials},
                           {"labelled", rep.total.labelled},
                           {"hits", rep.total.hits},
                           {"false_alarms", rep.total.false_alarms},
                           {"false_alarms_per_minute", rep.total.FalseAlarmsPerMinute()},
                           {"f1", rep.total.F1()}});
}

int RunCalibrate(const CalibrateArgs& a) {
  if (auto st = CheckOutputFile("--out", a.out); !st.ok()) {
    return Fail("pmon detector calibrate", st, kExitUsage);
  }
  LogStart({{"data", a.data},
            {"folds", a.folds},
            {"rule", a.rule},
            {"tolerance_s", a.tolerance},
            {"budget_per_min", a.budget}});
  auto d = ReadDataset(a.data);
  if (!d.ok()) {
    return Fail("pmon detector calibrate", d.status(), 2);
  }
  eval::DetectorSearch s;
  s.sample_rate_hz = d->header.sample_rate_hz();
  s.tolerance_s = a.tolerance;
  s.false_alarm_budget_per_min = a.budget;
  s.k_sigma = a.k_sigma;
  s.quiet_margin_s = a.quiet_margin;
  s.exclude_after_last_label = a.exclude_after_last;
  s.threshold_per_state = a.per_state || a.channels_per_state;
  s.channels_per_state = a.channels_per_state;
  if (a.rule == "sigma") {
    s.rule = eval::ThresholdRule::kSigmaRule;
  } else if (a.rule != "f1") {
    std::cerr << "pmon detector calibrate: --rule = '" << a.rule
              << "'. Violated constraint: f1 or sigma\n";
    return 2;
  }
  if (!ParseList(a.delta_t, &s.delta_t_s, "--delta-t-s") ||
      !ParseList(a.holdoff, &s.holdoff_s, "--holdoff-s") ||
      !ParseList(a.blank, &s.motion_blank_s, "--motion-blank-s", true)) {
    return 2;
  }
  if (!a.channels.empty()) {
    std::stringstream ss(a.channels);
    std::string tok;
    while (std::getline(ss, tok, ',')) {
      auto c = eval::ParseChannelSet(tok);
      if (!c.ok()) {
        std::cerr << "pmon detector calibrate: --" << c.status().message() << "\n";
        return 2;
      }
      s.channels.push_back(*c);
    }
  }
  const std::vector<pmon::v1::TrialRecord> records = logs::RecordsOf(*d);
  auto r = eval::CalibrateDetectorOnRecords(records, s, a.folds, a.seed);
  if (!r.ok()) {
    return Fail("pmon detector calibrate", r.status(), 2);
  }
  const std::string detector = eval::DetectorJson(r->detector);
  if (!a.out.empty()) {
    std::ofstream out(a.out);
    out << detector << "\n";
    out.close();
    if (!out) {
      return Fail("pmon detector calibrate", absl::UnavailableError("cannot write --out " + a.out),
                  kExitFailed);
    }
    LogFileWritten("--out", a.out);
  }
  const auto& cv = r->cross_validated;
  const int trials = static_cast<int>(records.size());
  const std::string criterion =
      "max F1 of hits within ±" + std::to_string(a.tolerance) +
      " s with false alarms <= " + std::to_string(a.budget) + " per minute; threshold " +
      (s.rule == eval::ThresholdRule::kSigmaRule ? "mean + k·σ of H² over quiet samples"
                                                 : "searched") +
      (a.per_state ? ", one or one per source state" : "");
  if (a.json) {
    nlohmann::json j = ReportJson(cv, trials, a.tolerance);
    j["folds"] = a.folds;
    j["criterion"] = criterion;
    j["candidates"] = r->candidates;
    j["detector"] = nlohmann::json::parse(detector);
    j["in_sample"] = CountsJson(r->all_train, trials);
    for (const auto& f : r->folds) {
      j["fold_detectors"].push_back(nlohmann::json::parse(eval::DetectorJson(f.detector)));
    }
    std::cout << j.dump() << "\n";
    return LogDetectionDone(cv, trials);
  }
  std::printf(
      "%d trials, %d labelled changes; %d-fold CV by trial; %d detectors compared per "
      "search\ncriterion: %s\n\n",
      trials, cv.total.labelled, a.folds, r->candidates, criterion.c_str());
  PrintReport(cv, trials, a.tolerance, "cross-validated");
  std::printf("detector (chosen on every trial): %s%s%s\n", detector.c_str(),
              a.out.empty() ? "" : " → ", a.out.c_str());
  return LogDetectionDone(cv, trials);
}

struct ScoreArgs {
  std::string data, detector;
  double tolerance = 0.1;
  bool json = false;
};

int RunScore(const ScoreArgs& a) {
  LogStart({{"data", a.data}, {"detector", a.detector}, {"tolerance_s", a.tolerance}});
  auto d = ReadDataset(a.data);
  if (!d.ok()) return Fail("pmon detector score", d.status(), kExitUsage);
  auto det = DetectorArg("--detector", a.detector, d->header.sample_rate_hz());
  if (!det.ok()) return Fail("pmon detector score", det.status(), kExitUsage);
  const std::vector<pmon::v1::TrialRecord> records = logs::RecordsOf(*d);
  const eval::DetectionReport rep = eval::ScoreDetector(*det, records, a.tolerance);
  const int trials = static_cast<int>(records.size());
  if (a.json) {
    nlohmann::json j = ReportJson(rep, trials, a.tolerance);
    j["detector"] = nlohmann::json::parse(eval::DetectorJson(*det));
    std::cout << j.dump() << "\n";
    return LogDetectionDone(rep, trials);
  }
  std::printf("%d trials, %d labelled changes; detector %s\n\n", trials, rep.total.labelled,
              eval::DetectorJson(*det).c_str());
  PrintReport(rep, trials, a.tolerance, "scored");
  return LogDetectionDone(rep, trials);
}

}  // namespace

absl::StatusOr<DetectorConfig> DetectorArg(std::string_view flag, const std::string& value,
                                           double rate) {
  std::string text = value;
  if (text.find('{') == std::string::npos) {
    std::ifstream in(value);
    if (!in) return absl::NotFoundError(std::string(flag) + ": cannot open " + value);
    std::stringstream ss;
    ss << in.rdbuf();
    text = ss.str();
  }
  DetectorConfig defaults;
  defaults.sample_rate_hz = rate;
  PMON_ASSIGN_OR_RETURN(DetectorConfig det, ParseDetectorConfig(text, defaults));
  if (std::abs(det.sample_rate_hz - rate) > 1e-6 * rate) {
    std::ostringstream os;
    os << flag << ": sample_rate_hz = " << det.sample_rate_hz << ", the data is at " << rate
       << " Hz. Violated constraint: the detector's rate is the data's";
    return absl::FailedPreconditionError(os.str());
  }
  return det;
}

void AddDetectorCommands(CLI::App& app) {
  CLI::App* det = app.add_subcommand("detector", "The event detector (eqs. 16–17)");
  det->require_subcommand(1);
  CLI::App* cal = det->add_subcommand(
      "calibrate",
      "Choose channels, ΔT, ΔF and hold-off from continuous labelled records (a dataset from "
      "pmon log import, or pmon simulate's examples as records), cross-validated by trial");
  auto a = std::make_shared<CalibrateArgs>();
  cal->add_option("--data", a->data, "Dataset (.pmds)")->required();
  cal->add_option("--folds", a->folds, "Folds by trial (1: no cross-validation)")
      ->capture_default_str();
  cal->add_option("--seed", a->seed, "Seed of the fold assignment")->capture_default_str();
  cal->add_option("--rule", a->rule,
                  "f1: search ΔF for the criterion; sigma: ΔF² = mean + k·σ of H² over quiet "
                  "samples (the paper's rule)")
      ->capture_default_str();
  cal->add_option("--k-sigma", a->k_sigma, "k of the sigma rule")->capture_default_str();
  cal->add_option("--quiet-margin-s", a->quiet_margin,
                  "Sigma rule: samples this close to a labelled change are not quiet")
      ->capture_default_str();
  cal->add_flag("--exclude-after-last-label", a->exclude_after_last,
                "Sigma rule: samples after the last label (+ margin) are not quiet (unlabelled "
                "activity at a log's end)");
  cal->add_option("--tolerance-s", a->tolerance, "A change is hit by a trigger within ±this")
      ->capture_default_str();
  cal->add_option("--budget-per-min", a->budget, "False-alarm budget per minute of record")
      ->capture_default_str();
  cal->add_option("--delta-t-s", a->delta_t,
                  "Candidate ΔT values, s (default 0.01,0.02,0.05,0.1,0.2,1/3)");
  cal->add_option("--holdoff-s", a->holdoff, "Candidate hold-offs, s (default 0.25,0.5,1)");
  cal->add_option("--channels", a->channels,
                  "Candidate channel sets, e.g. fx+fy,fz,norm (default: every pair of present "
                  "axes and the force norm)");
  cal->add_option("--motion-blank-s", a->blank,
                  "Candidate blanks after the commanded motion start (the record's first label), "
                  "s; 0: none (default 0)");
  cal->add_flag("--threshold-per-state", a->per_state,
                "Also search a ΔF per source contact state (delta_f_by_state: the monitor sets "
                "the state it believes the cell is in)");
  cal->add_flag("--channels-per-state", a->channels_per_state,
                "With --threshold-per-state: also a channel set per state (channels_by_state)");
  cal->add_option("--out", a->out,
                  "Write the chosen detector JSON (pmon-monitor --detector, "
                  "pmon eval --detector) here");
  cal->add_flag("--json", a->json,
                "One JSON object: labelled, hits, misses, false_alarms, false_alarms_per_trial, "
                "false_alarms_per_minute, tolerance_s, detector, per_trial, per_event, lag_s");
  OnRun(cal, [a]() { return RunCalibrate(*a); });

  CLI::App* sc = det->add_subcommand(
      "score",
      "Run one detector over continuous labelled records and print its hits, misses, false alarms "
      "and lags (the tables of calibrate; e.g. a detector calibrated on other trials)");
  auto b = std::make_shared<ScoreArgs>();
  sc->add_option("--data", b->data, "Dataset (.pmds)")->required();
  sc->add_option("--detector", b->detector,
                 "Detector JSON, or a file holding it (pmon detector calibrate --out)")
      ->required();
  sc->add_option("--tolerance-s", b->tolerance, "A change is hit by a trigger within ±this")
      ->capture_default_str();
  sc->add_flag("--json", b->json,
               "One JSON object: labelled, hits, misses, false_alarms, false_alarms_per_minute, "
               "tolerance_s, detector, per_trial, per_event, lag_s");
  OnRun(sc, [b]() { return RunScore(*b); });
}

PMON_REGISTER_COMMANDS(AddDetectorCommands, 46)

}  // namespace pmon::cli
