#include "pmon/dec/decide.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace pmon::dec {

namespace v1 = pmon::v1;

std::string EventName(const TaskModel& task, int k) {
  return k >= 0 ? task.event(k).name() : std::string();
}
std::string StateName(const TaskModel& task, int s) {
  return s >= 0 ? task.state(s).name() : std::string();
}

Decision Decide(const TaskModel& task, int from, int desired, int goal, int recognised,
                double confidence, const std::vector<int>& admissible,
                const std::vector<double>& log_posterior, int mismatches, int max_replans,
                double min_confidence, const Unknown& unknown,
                double recheck_min_confidence) {
  Decision d;
  const double accept = recheck_min_confidence < 0 ? min_confidence : recheck_min_confidence;
  d.confidence = confidence;
  const int desired_to = task.event_to(desired);
  if (recognised < 0 || confidence < min_confidence || unknown.unknown) {
    // Re-check: combine the verdict's posterior with the plan's prior.
    d.outcome = v1::STEP_OUTCOME_LOW_CONFIDENCE;
    int best = -1;
    double best_p = 0.0;
    if (!admissible.empty() && admissible.size() == log_posterior.size()) {
      const double others = admissible.size() > 1
                                ? (1.0 - kPlanPrior) / static_cast<double>(admissible.size() - 1)
                                : 0.0;
      std::vector<double> lp(admissible.size());
      double mx = -INFINITY;
      for (std::size_t i = 0; i < admissible.size(); ++i) {
        const double prior = admissible[i] == desired ? kPlanPrior : others;
        lp[i] = log_posterior[i] + (prior > 0 ? std::log(prior) : -INFINITY);
        mx = std::max(mx, lp[i]);
      }
      double z = 0.0;
      for (double v : lp) z += std::exp(v - mx);
      for (std::size_t i = 0; i < admissible.size(); ++i) {
        const double p = std::exp(lp[i] - mx) / z;
        if (p > best_p) best_p = p, best = admissible[i];
      }
    }
    // An unknown window is accepted only as the planned event (the plan is the DEC's own
    // evidence); it never makes the DEC replan.
    if (unknown.unknown && best >= 0 && best != desired) {
      d.new_state = from;
      d.stop = true;
      d.code = StopCode::kLowConfidence;
      d.reason = absl::StrCat(
          "unknown: none of the admissible events explains the window (novelty ", unknown.novelty,
          " > threshold ", unknown.threshold, "), and the re-check names ", EventName(task, best),
          ", not the planned ", EventName(task, desired));
      return d;
    }
    if (best < 0 || best_p < accept) {
      d.new_state = from;
      d.stop = true;
      d.code = StopCode::kLowConfidence;
      d.reason = absl::StrCat("low confidence ", confidence, " (re-check with the plan prior: ",
                              best < 0 ? std::string("no posterior") : absl::StrCat(best_p), " < ",
                              accept, ")");
      return d;
    }
    d.note = absl::StrCat("re-check: ", EventName(task, best), " at ", best_p,
                          " with the plan prior (verdict ", confidence,
                          unknown.unknown ? absl::StrCat(", unknown: novelty ", unknown.novelty,
                                                         " > ", unknown.threshold)
                                          : std::string(),
                          ")");
    recognised = best;
    d.confidence = best_p;
  }
  const int to = task.event_to(recognised);
  d.new_state = to;
  if (to == desired_to) {
    if (d.outcome == v1::STEP_OUTCOME_UNSPECIFIED) d.outcome = v1::STEP_OUTCOME_MATCH;
    return d;
  }
  d.outcome = v1::STEP_OUTCOME_MISMATCH;
  if (mismatches + 1 > max_replans) {
    d.stop = true;
    d.code = StopCode::kMismatchLimit;
    d.reason = absl::StrCat("mismatch limit: ", mismatches + 1, " mismatches > max_replans ",
                            max_replans, " (recognised ", EventName(task, recognised), " → ",
                            StateName(task, to), ", desired ", StateName(task, desired_to), ")");
    return d;
  }
  auto path = task.ShortestPath(to, goal);
  if (!path.ok()) {
    d.stop = true;
    d.code = StopCode::kNoPath;
    d.reason =
        absl::StrCat("no path from ", StateName(task, to), " to the goal ", StateName(task, goal));
    return d;
  }
  d.plan = *path;
  std::vector<std::string> names;
  for (int k : d.plan) names.push_back(EventName(task, k));
  d.note = absl::StrCat(d.note.empty() ? "" : d.note + "; ", "replanned from ", StateName(task, to),
                        ": ", absl::StrJoin(names, " "));
  return d;
}

}  // namespace pmon::dec
