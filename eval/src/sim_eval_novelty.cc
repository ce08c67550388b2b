// pmon eval: novelty on the test set, leave-one-event-out and the physical faults
// (sim_eval_standalone.h).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "pmon/novelty/novelty.h"
#include "sim_eval_standalone.h"

namespace pmon::eval::internal {
namespace {


// The answers of window i, named for MonitorNovelty::Score, optionally without the admissible
// index `drop` (−1: none).
void WindowAnswers(const AnswerSet& s, const std::vector<std::string>& names, std::size_t i,
                   int drop, std::vector<MonitorAnswer>* out) {
  out->clear();
  for (std::size_t m = 0; m < names.size(); ++m) {
    MonitorAnswer a = s.answers[m][i];
    a.name = names[m];
    if (drop >= 0 && drop < static_cast<int>(a.log_scores.size())) {
      a.log_scores.erase(a.log_scores.begin() + drop);
      a.best = a.log_scores.empty() ? -1 : 0;
      for (std::size_t k = 1; k < a.log_scores.size(); ++k)
        if (a.log_scores[k] > a.log_scores[a.best]) a.best = static_cast<int>(k);
      if (a.log_scores.empty()) a.code = RecognizeCode::kOk;  // no event left: novelty 1
    }
    out->push_back(std::move(a));
  }
}

// Novelty of every window of `s` (NaN: no monitor with a model answered → counted as 1).
std::vector<double> Scores(const novelty::MonitorNovelty& nov, const TaskModel& task,
                           const AnswerSet& s, const std::vector<std::string>& names) {
  std::vector<double> out;
  std::vector<MonitorAnswer> one;
  for (std::size_t i = 0; i < s.event.size(); ++i) {
    WindowAnswers(s, names, i, -1, &one);
    const double v = nov.Score(one, task.Admissible(s.state[i]));
    out.push_back(std::isnan(v) ? 1.0 : v);
  }
  return out;
}

double Flagged(const novelty::MonitorNovelty& nov, const std::vector<double>& v) {
  if (v.empty()) return 0.0;
  int n = 0;
  for (double x : v) n += nov.IsUnknown(x);
  return static_cast<double>(n) / static_cast<double>(v.size());
}

// The task without event k (its trajectory cleared: it may pass through k).
absl::StatusOr<TaskModel> Without(const TaskModel& task, int k) {
  v1::Task t = task.proto();
  t.clear_trajectory();
  t.mutable_events()->DeleteSubrange(k, 1);
  return TaskModel::FromProto(t);
}

}  // namespace

NoveltyEval EvaluateNovelty(const TaskModel& task, const std::vector<std::string>& monitors,
                            const AnswerSet& calibration, const AnswerSet& test,
                            const std::map<std::string, AnswerSet>& faults,
                            std::shared_ptr<const novelty::MonitorNovelty>* model) {
  NoveltyEval r;
  auto fit = novelty::MonitorNovelty::Fit(task, monitors, calibration.answers, calibration.state,
                                          calibration.event,
                                          {.false_alarm_rate = novelty::kDefaultFalseAlarmRate});
  if (!fit.ok()) {
    r.note = std::string(fit.status().message());
    return r;
  }
  auto nov = std::make_shared<const novelty::MonitorNovelty>(*std::move(fit));
  *model = nov;
  r.ran = true;
  r.note = nov->Describe();
  r.threshold = nov->threshold();
  r.false_alarm_rate = nov->false_alarm_rate();
  const std::vector<double> good = Scores(*nov, task, test, monitors);
  r.good_flagged = Flagged(*nov, good);
  for (const auto& [kind, set] : faults) {
    const std::vector<double> bad = Scores(*nov, task, set, monitors);
    r.auc_faults[kind] = novelty::RocAuc(good, bad);
    r.detected_faults[kind] = Flagged(*nov, bad);
    r.fault_windows[kind] = static_cast<int>(bad.size());
  }

  // Leave one event out.
  double sum = 0, det = 0;
  int n = 0;
  r.auc_left_out_min = 1.0;
  std::vector<MonitorAnswer> one;
  for (int k = 0; k < task.num_events(); ++k) {
    auto reduced = Without(task, k);
    if (!reduced.ok()) continue;
    // Admissible index of k in its source state (the position the reduced task drops).
    auto drop_in = [&](int state) {
      const auto adm = task.Admissible(state);
      const auto it = std::find(adm.begin(), adm.end(), k);
      return it == adm.end() ? -1 : static_cast<int>(it - adm.begin());
    };
    auto map_event = [&](int e) { return e < k ? e : e - 1; };
    AnswerSet cal;
    cal.answers.assign(monitors.size(), {});
    for (std::size_t i = 0; i < calibration.event.size(); ++i) {
      if (calibration.event[i] == k) continue;
      WindowAnswers(calibration, monitors, i, drop_in(calibration.state[i]), &one);
      for (std::size_t m = 0; m < monitors.size(); ++m) cal.answers[m].push_back(one[m]);
      cal.state.push_back(calibration.state[i]);
      cal.event.push_back(map_event(calibration.event[i]));
    }
    auto lo = novelty::MonitorNovelty::Fit(*reduced, monitors, cal.answers, cal.state, cal.event,
                                           {.false_alarm_rate = novelty::kDefaultFalseAlarmRate});
    if (!lo.ok()) continue;
    std::vector<double> g, bad;
    for (std::size_t i = 0; i < test.event.size(); ++i) {
      WindowAnswers(test, monitors, i, drop_in(test.state[i]), &one);
      const double v = lo->Score(one, reduced->Admissible(test.state[i]));
      (test.event[i] == k ? bad : g).push_back(std::isnan(v) ? 1.0 : v);
    }
    if (bad.empty() || g.empty()) continue;
    const double auc = novelty::RocAuc(g, bad);
    const std::string& name = task.event(k).name();
    r.auc_left_out[name] = auc;
    int hit = 0;
    for (double x : bad) hit += lo->IsUnknown(x);
    r.detected_left_out[name] = static_cast<double>(hit) / static_cast<double>(bad.size());
    sum += auc;
    det += r.detected_left_out[name];
    r.auc_left_out_min = std::min(r.auc_left_out_min, auc);
    ++n;
  }
  if (n > 0) {
    r.auc_left_out_mean = sum / n;
    r.detected_left_out_mean = det / n;
  }
  return r;
}

nlohmann::ordered_json NoveltyJson(const NoveltyEval& n) {
  nlohmann::ordered_json j;
  j["ran"] = n.ran;
  j["note"] = n.note;
  if (!n.ran) return j;
  j["threshold"] = n.threshold;
  j["false_alarm_rate"] = n.false_alarm_rate;
  j["good_flagged"] = n.good_flagged;
  j["auc_left_out_event"] = n.auc_left_out_mean;
  j["auc_left_out_event_min"] = n.auc_left_out_min;
  j["detected_left_out_event"] = n.detected_left_out_mean;
  j["auc_left_out_per_event"] = n.auc_left_out;
  j["auc_faults"] = n.auc_faults;
  j["detected_faults"] = n.detected_faults;
  j["fault_windows"] = n.fault_windows;
  return j;
}

std::string NoveltyTable(const NoveltyEval& n) {
  std::ostringstream os;
  if (n.ran) {
    os << "\nnovelty (" << n.note << "):\n  good test windows flagged unknown "
       << Fmt("%.1f %%", 100 * n.good_flagged) << "; left-out event ROC AUC mean "
       << Fmt("%.3f", n.auc_left_out_mean) << " min " << Fmt("%.3f", n.auc_left_out_min)
       << ", detected " << Fmt("%.1f %%", 100 * n.detected_left_out_mean) << "\n";
    for (const auto& [kind, auc] : n.auc_faults)
      os << "  fault " << kind << ": ROC AUC " << Fmt("%.3f", auc) << ", detected "
         << Fmt("%.1f %%", 100 * n.detected_faults.at(kind)) << "\n";
  } else if (!n.note.empty()) {
    os << "\nnovelty: none (" << n.note << ")\n";
  }
  return os.str();
}

std::string Fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

}  // namespace pmon::eval::internal
