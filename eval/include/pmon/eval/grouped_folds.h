#pragma once
// k-fold assignment by group: every instance of a group (a trial) lands in the same fold, so no
// trial has windows in both the training and the test folds of any split. The distinct groups,
// in order of first appearance, are shuffled with `seed` (Shuffle of metrics.h: the same on every
// platform) and dealt to the folds in turn; fold sizes in groups differ by at most one.
//
//   auto fold = GroupedFolds(trial_of_window, 5, 20261217);  // fold[i] in [0, 5)
//
// INVALID_ARGUMENT for folds < 2 or more folds than groups.
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace pmon::eval {

absl::StatusOr<std::vector<int>> GroupedFolds(std::span<const std::string> groups, int folds,
                                              std::uint64_t seed);

// The trial of each example: its `trial`, or its id when the dataset does not say (each example
// then is a trial of its own, as in pmon simulate's and the UCI sets).
template <class Examples>
std::vector<std::string> TrialsOf(const Examples& examples) {
  std::vector<std::string> out;
  out.reserve(examples.size());
  for (const auto& e : examples) out.push_back(e.trial().empty() ? e.id() : e.trial());
  return out;
}

}  // namespace pmon::eval
