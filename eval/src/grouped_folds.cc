#include "pmon/eval/grouped_folds.h"

#include <random>
#include <unordered_map>

#include "pmon/eval/metrics.h"
#include "pmon/framework/status.h"

namespace pmon::eval {

absl::StatusOr<std::vector<int>> GroupedFolds(std::span<const std::string> groups, int folds,
                                              std::uint64_t seed) {
  if (folds < 2) return InvalidField("folds", folds, "at least 2");
  std::unordered_map<std::string, int> index;
  std::vector<int> group_of(groups.size());
  for (std::size_t i = 0; i < groups.size(); ++i) {
    auto it = index.emplace(groups[i], static_cast<int>(index.size())).first;
    group_of[i] = it->second;
  }
  const int n = static_cast<int>(index.size());
  if (folds > n) {
    return InvalidField("folds", folds, "at most the number of trials (" + std::to_string(n) + ")");
  }
  std::vector<int> order(n);
  for (int g = 0; g < n; ++g) order[g] = g;
  std::mt19937_64 rng(seed);
  Shuffle(order, rng);
  std::vector<int> fold_of_group(n);
  for (int k = 0; k < n; ++k) fold_of_group[order[k]] = k % folds;
  std::vector<int> fold(groups.size());
  for (std::size_t i = 0; i < groups.size(); ++i) fold[i] = fold_of_group[group_of[i]];
  return fold;
}

}  // namespace pmon::eval
