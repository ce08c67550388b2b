#include "pmon/novelty/novelty_gate.h"

#include <cstdio>

namespace pmon::novelty {
absl::StatusOr<NoveltyGate> NoveltyGate::Fit(const TaskModel& task,
                                             std::span<const std::string> monitors,
                                             std::span<const std::vector<MonitorAnswer>> answers,
                                             std::span<const int> state,
                                             std::span<const int> event,
                                             const NoveltyOptions& options) {
  if (answers.size() != monitors.size())
    return absl::InvalidArgumentError("answers.size() = " + std::to_string(answers.size()) +
                                      ". Violated constraint: == monitors.size() = " +
                                      std::to_string(monitors.size()));
  NoveltyGate g;
  for (std::size_t m = 0; m < monitors.size(); ++m) {
    g.names_.push_back(monitors[m]);
    auto one = MonitorNovelty::Fit(task, monitors.subspan(m, 1), answers.subspan(m, 1), state,
                                   event, options);
    if (one.ok()) {
      g.per_.emplace_back(*std::move(one));
      g.why_not_.emplace_back();
      continue;
    }
    if (one.status().message().find("no monitor can be calibrated") == std::string_view::npos)
      return one.status();  // sizes or indices: the caller's error
    g.per_.emplace_back(std::nullopt);
    g.why_not_.emplace_back(one.status().message());
  }
  return g;
}

bool NoveltyGate::OutOfDepth(int m, const MonitorAnswer& answer,
                             std::span<const int> admissible) const {
  if (m < 0 || m >= monitors() || !per_[m]) return false;
  const double v = per_[m]->ScoreWith(0, answer, admissible);
  return per_[m]->IsUnknown(v);  // NaN: false
}

bool NoveltyGate::LeavesOut(int m, std::span<const MonitorAnswer* const> answers,
                            std::span<const int> admissible) const {
  if (answers[m] == nullptr || !OutOfDepth(m, *answers[m], admissible)) return false;
  for (int j = 0; j < static_cast<int>(answers.size()); ++j) {
    if (j != m && answers[j] != nullptr && answers[j]->ok() &&
        !OutOfDepth(j, *answers[j], admissible))
      return true;
  }
  return false;  // every monitor is out of its depth: keep them all
}

std::string NoveltyGate::Describe() const {
  std::string d = "gate:";
  for (std::size_t m = 0; m < names_.size(); ++m) {
    d += (m ? ", " : " ") + names_[m];
    if (per_[m]) {
      char b[48];
      std::snprintf(b, sizeof b, " τ %.3f", per_[m]->threshold());
      d += b;
    } else {
      d += ": none (" + why_not_[m] + ")";
    }
  }
  return d;
}

}  // namespace pmon::novelty
