#include "pmon/framework/early_verdict.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "pmon/framework/pipeline.h"
#include "pmon/framework/status.h"

namespace pmon {

double Margin(const FusedVerdict& fused) {
  if (fused.best < 0) return -1.0;
  double p1 = 0.0, p2 = 0.0;
  for (double lp : fused.log_posterior) {
    const double p = std::exp(lp);
    if (p > p1) {
      p2 = p1;
      p1 = p;
    } else if (p > p2) {
      p2 = p;
    }
  }
  return p1 - p2;
}

std::string StoppingRule::Describe(double sample_rate_hz) const {
  std::string d = "early verdicts:";
  int fired = 0;
  for (const Checkpoint& c : checkpoints) {
    char buf[160];
    if (c.min_margin >= kNeverMargin) {
      std::snprintf(buf, sizeof buf, " %.0f ms off;", 1e3 * c.samples / sample_rate_hz);
    } else {
      std::snprintf(buf, sizeof buf, " %.0f ms at margin >= %.3f (%d/%d right);",
                    1e3 * c.samples / sample_rate_hz, c.min_margin, c.right, c.fired);
    }
    d += buf;
    fired += c.fired;
  }
  return d + " " + std::to_string(fired) + " of " + std::to_string(windows) +
         " calibration windows provisional";
}

absl::StatusOr<StoppingRule> FitStoppingRule(std::span<const int> checkpoint_samples,
                                             std::span<const std::vector<PrefixOutcome>> outcomes,
                                             const StoppingRuleOptions& options) {
  if (!(options.target_precision > 0.0 && options.target_precision <= 1.0)) {
    return InvalidField("early.target_precision", options.target_precision, "0 < p <= 1");
  }
  if (options.min_fired < 1) return InvalidField("early.min_fired", options.min_fired, ">= 1");
  if (checkpoint_samples.size() != outcomes.size()) {
    return InvalidField(
        "early.checkpoints", checkpoint_samples.size(),
        "one list of outcomes per checkpoint (" + std::to_string(outcomes.size()) + ")");
  }
  StoppingRule rule;
  rule.windows = outcomes.empty() ? 0 : static_cast<int>(outcomes[0].size());
  for (std::size_t c = 0; c < checkpoint_samples.size(); ++c) {
    if (checkpoint_samples[c] < 1 ||
        (c > 0 && checkpoint_samples[c] <= checkpoint_samples[c - 1])) {
      return InvalidField("early.checkpoints[" + std::to_string(c) + "]", checkpoint_samples[c],
                          "positive and strictly ascending");
    }
    if (static_cast<int>(outcomes[c].size()) != rule.windows) {
      return InvalidField(
          "early.outcomes[" + std::to_string(c) + "]", outcomes[c].size(),
          "the same windows at every checkpoint (" + std::to_string(rule.windows) + ")");
    }
  }
  std::vector<char> done(static_cast<std::size_t>(rule.windows), 0);  // fired earlier
  std::vector<int> order;
  for (std::size_t c = 0; c < outcomes.size(); ++c) {
    StoppingRule::Checkpoint cp;
    cp.samples = checkpoint_samples[c];
    const std::vector<PrefixOutcome>& at = outcomes[c];
    order.clear();
    for (int i = 0; i < rule.windows; ++i) {
      if (!done[i] && at[i].eligible && at[i].margin >= 0.0) order.push_back(i);
    }
    std::sort(order.begin(), order.end(),
              [&](int a, int b) { return at[a].margin > at[b].margin; });
    // The largest top set (cut only between distinct margins) right often enough.
    int best_n = 0, right = 0, best_right = 0;
    for (std::size_t k = 0; k < order.size(); ++k) {
      right += at[order[k]].correct ? 1 : 0;
      const bool cut = k + 1 == order.size() || at[order[k + 1]].margin < at[order[k]].margin;
      const int n = static_cast<int>(k) + 1;
      if (cut && right >= options.target_precision * n) best_n = n, best_right = right;
    }
    if (best_n >= options.min_fired) {
      cp.min_margin = at[order[best_n - 1]].margin;
      cp.fired = best_n;
      cp.right = best_right;
      for (int k = 0; k < best_n; ++k) done[order[k]] = 1;
    }
    rule.checkpoints.push_back(cp);
  }
  return rule;
}

}  // namespace pmon
