// pmon eval --train/--test: its writers — the text tables, the JSON object and the CSV rows of a
// SimEvalResult (sim_eval.h); the protocol that makes the result is sim_eval.cc.
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>

#include "pmon/eval/sim_eval.h"
#include "sim_eval_standalone.h"

namespace pmon::eval {
namespace {

using OJson = nlohmann::ordered_json;

using internal::Fmt;

void TableOf(std::ostringstream& os, const SimEvalResult& r, const TestResult& t) {
  os << "test set " << t.file << "\n";
  os << "  method               accuracy  mean compute/verdict (us)  monitors run\n";
  auto row = [&](const MethodStats& s, bool fusion) {
    char b[200];
    std::snprintf(b, sizeof b, "  %-20s %7.1f %%  %12.1f               %s\n", s.name.c_str(),
                  100 * s.accuracy(), s.mean_compute_us(),
                  fusion ? Fmt("%.2f", s.mean_runs).c_str() : "1 (alone)");
    os << b;
  };
  for (const auto& s : t.monitors) row(s, false);
  for (const auto& s : t.fusion) row(s, true);
  for (const auto& s : t.baselines)
    os << "  baseline " << s.name << ": " << Fmt("%.1f %%", 100 * s.accuracy()) << "\n";
  os << "  accuracy per event (%):\n  " << std::string(20, ' ');
  for (const auto& e : r.events)
    os << std::string(e.size() < 4 ? 4 - e.size() : 0, ' ') << e << " ";
  os << "\n";
  auto per = [&](const MethodStats& s) {
    char b[64];
    std::snprintf(b, sizeof b, "  %-20s", s.name.c_str());
    os << b;
    for (std::size_t e = 0; e < r.events.size(); ++e) {
      if (s.per_event_n[e] == 0) {
        os << "   - ";
      } else {
        std::snprintf(b, sizeof b, "%4.0f ", 100.0 * s.per_event_correct[e] / s.per_event_n[e]);
        os << b;
      }
    }
    os << "\n";
  };
  for (const auto& s : t.monitors) per(s);
  for (const auto& s : t.fusion) per(s);
  os << "  controller trade-off (lambda us/error: accuracy %, compute us, monitors run):";
  for (const auto& p : t.sweep) {
    os << "\n    " << Fmt("%9.0f", p.lambda_us) << ": " << Fmt("%5.1f", 100 * p.accuracy) << "  "
       << Fmt("%8.1f", p.mean_compute_us) << "  " << Fmt("%.2f", p.mean_runs);
  }
  os << "\n";
}

OJson StatsJson(const MethodStats& s, const std::vector<std::string>& events, bool full) {
  OJson j;
  j["accuracy"] = s.accuracy();
  j["n"] = s.n;
  OJson per = OJson::object();
  for (std::size_t e = 0; e < events.size(); ++e) {
    if (s.per_event_n[e] > 0)
      per[events[e]] = static_cast<double>(s.per_event_correct[e]) / s.per_event_n[e];
  }
  j["per_event"] = per;
  j["mean_compute_us"] = s.mean_compute_us();
  j["mean_monitors_run"] = s.mean_runs;
  if (full) j["confusion"] = s.confusion;
  return j;
}

OJson TestJson(const SimEvalResult& r, const TestResult& t) {
  OJson j;
  j["test"] = t.file;
  OJson m = OJson::object();
  for (const auto& s : t.monitors) m[s.name] = StatsJson(s, r.events, true);
  for (const auto& sk : r.skipped) {
    const std::string name = sk.substr(0, sk.find(':'));
    m[name] = {{"skipped", sk.substr(sk.find(':') + 2)}};
  }
  j["monitors"] = m;
  OJson f = OJson::object();
  for (const auto& s : t.fusion) f[s.name] = StatsJson(s, r.events, true);
  j["fusion"] = f;
  OJson b = OJson::object();
  for (const auto& s : t.baselines) b[s.name] = StatsJson(s, r.events, false);
  j["baselines"] = b;
  OJson sw = OJson::array();
  for (const auto& p : t.sweep)
    sw.push_back({{"lambda_us", p.lambda_us},
                  {"accuracy", p.accuracy},
                  {"mean_compute_us", p.mean_compute_us},
                  {"mean_monitors_run", p.mean_runs}});
  j["controller_sweep"] = sw;
  return j;
}

}  // namespace

std::string SimEvalTable(const SimEvalResult& r) {
  std::ostringstream os;
  os << "pmon eval: " << r.train_windows << " training windows, " << r.calibration_windows
     << " calibration windows (" << r.calibration_source << "); config " << r.config.source << "\n";
  for (const auto& s : r.skipped) os << "SKIPPED monitor " << s << "\n";
  if (r.has_lambda_choice) {
    os << "  controller lambda chosen on the calibration windows (2-fold cross-fitted): "
       << Fmt("%.0f", r.lambda_choice.lambda_us) << " us per error\n";
  }
  for (const auto& [n, s] : r.train_seconds)
    os << "  " << n << ": trained in " << Fmt("%.2f", s) << " s\n";
  os << "  fusion policies \"+gate\": a monitor whose answer is novel by its own model is left "
        "out (" << r.gate << ")\n";
  TableOf(os, r, r.test);
  if (r.has_robust) {
    os << "\nrobustness (models trained on the training set above):\n";
    TableOf(os, r, r.robust);
  }
  os << internal::NoveltyTable(r.novelty) << internal::StandaloneTable(r.standalone);
  for (const auto& [name, pts] : r.curve) {
    os << "\ncurve (accuracy on " << r.test.file << " against training examples per event), "
       << name << ":\n";
    for (const auto& p : pts) {
      os << "  n=" << Fmt("%2.0f", p.per_event) << "  "
         << (std::isnan(p.accuracy) ? std::string("training failed: ") + p.error
                                    : Fmt("%5.1f %%", 100 * p.accuracy))
         << "\n";
    }
  }
  return os.str();
}

std::string SimEvalJson(const SimEvalResult& r) {
  OJson j = TestJson(r, r.test);
  OJson head;
  head["events"] = r.events;
  head["train_windows"] = r.train_windows;
  head["calibration_windows"] = r.calibration_windows;
  head["calibration"] = r.calibration_source;
  head["config"] = r.config.source;
  head["train_seconds"] = r.train_seconds;
  head["skipped"] = r.skipped;
  head["gate"] = r.gate;
  for (auto it = j.begin(); it != j.end(); ++it) head[it.key()] = it.value();
  if (r.has_robust) head["robustness"] = TestJson(r, r.robust);
  head["novelty"] = internal::NoveltyJson(r.novelty);
  head["standalone"] = internal::StandaloneJson(r.standalone);
  if (r.has_lambda_choice) {
    OJson pts = OJson::array();
    for (const auto& p : r.lambda_choice.points)
      pts.push_back({{"lambda_us", p.lambda_us},
                     {"accuracy", p.accuracy},
                     {"mean_compute_us", p.mean_compute_us}});
    head["lambda_choice"] = {{"lambda_us", r.lambda_choice.lambda_us}, {"cross_fitted", pts}};
  }
  if (!r.curve.empty()) {
    OJson c = OJson::object();
    for (const auto& [name, pts] : r.curve) {
      OJson arr = OJson::array();
      for (const auto& p : pts) {
        OJson pj;
        pj["per_event"] = p.per_event;
        if (std::isnan(p.accuracy)) {
          pj["accuracy"] = nullptr;
          pj["error"] = p.error;
        } else {
          pj["accuracy"] = p.accuracy;
          OJson pe = OJson::object();
          for (std::size_t e = 0; e < r.events.size(); ++e)
            if (!std::isnan(p.per_event_accuracy[e])) pe[r.events[e]] = p.per_event_accuracy[e];
          pj["per_event_accuracy"] = pe;
        }
        arr.push_back(pj);
      }
      c[name] = arr;
    }
    head["curve"] = c;
  }
  return head.dump();
}

std::string SimEvalCsv(const SimEvalResult& r) {
  std::ostringstream os;
  os << "test,kind,method,accuracy,mean_compute_us,mean_monitors_run,n";
  for (const auto& e : r.events) os << ",acc_" << e;
  os << "\n";
  auto rows = [&](const TestResult& t) {
    auto one = [&](const MethodStats& s, const char* kind) {
      os << t.file << "," << kind << "," << s.name << "," << s.accuracy() << ","
         << s.mean_compute_us() << "," << s.mean_runs << "," << s.n;
      for (std::size_t e = 0; e < r.events.size(); ++e) {
        os << ",";
        if (s.per_event_n[e]) os << static_cast<double>(s.per_event_correct[e]) / s.per_event_n[e];
      }
      os << "\n";
    };
    for (const auto& s : t.monitors) one(s, "monitor");
    for (const auto& s : t.fusion) one(s, "fusion");
    for (const auto& s : t.baselines) one(s, "baseline");
    for (const auto& p : t.sweep) {
      os << t.file << ",controller_sweep,lambda_us=" << p.lambda_us << "," << p.accuracy << ","
         << p.mean_compute_us << "," << p.mean_runs << ",";
      for (std::size_t e = 0; e < r.events.size(); ++e) os << ",";
      os << "\n";
    }
  };
  rows(r.test);
  if (r.has_robust) rows(r.robust);
  for (const auto& [name, pts] : r.curve) {
    for (const auto& p : pts) {
      os << r.test.file << ",curve," << name << " n=" << p.per_event << ",";
      if (!std::isnan(p.accuracy)) os << p.accuracy;
      os << ",,,";
      for (std::size_t e = 0; e < r.events.size(); ++e) {
        os << ",";
        if (!std::isnan(p.accuracy) && !std::isnan(p.per_event_accuracy[e]))
          os << p.per_event_accuracy[e];
      }
      os << "\n";
    }
  }
  return os.str();
}

}  // namespace pmon::eval
