#include "pmon/novelty/no_change.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "pmon/framework/status.h"

namespace pmon::novelty {
namespace {

// Add-half (Jeffreys) smoothing: an empty bin of one histogram gives a finite ratio.
constexpr double kPseudoCount = 0.5;

}  // namespace

int NoChangeModel::Bin(double z) {
  // The first edge z with z < edge, among the inner edges, is the bin's upper edge.
  const auto it = std::upper_bound(kEdges.begin() + 1, kEdges.end() - 1, z);
  return static_cast<int>(it - (kEdges.begin() + 1));
}

absl::StatusOr<NoChangeModel> NoChangeModel::Fit(std::span<const double> none,
                                                 std::span<const double> event) {
  std::array<double, kBins> count_none{}, count_event{};
  auto fill = [](std::span<const double> v, std::array<double, kBins>& count, const char* field,
                 int* n) -> absl::Status {
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (std::isnan(v[i])) continue;
      if (v[i] == -kInf)
        return InvalidField(std::string(field) + "[" + std::to_string(i) + "]", v[i],
                            "> -inf (a shortfall)");
      count[Bin(v[i])] += 1;
      ++*n;
    }
    if (*n < kMinWindows)
      return InvalidField(std::string(field) + " (windows with a shortfall)", *n,
                          ">= " + std::to_string(kMinWindows));
    return absl::OkStatus();
  };
  NoChangeModel m;
  PMON_RETURN_IF_ERROR(fill(none, count_none, "none", &m.none_n_));
  PMON_RETURN_IF_ERROR(fill(event, count_event, "event", &m.event_n_));
  const double z_none = m.none_n_ + kPseudoCount * kBins;
  const double z_event = m.event_n_ + kPseudoCount * kBins;
  for (int b = 0; b < kBins; ++b) {
    m.log_ratio_[b] = std::log((count_none[b] + kPseudoCount) / z_none) -
                      std::log((count_event[b] + kPseudoCount) / z_event);
  }
  return m;
}

double NoChangeModel::LogRatio(double shortfall) const {
  if (std::isnan(shortfall)) return 0.0;
  return log_ratio_[Bin(shortfall)];
}

std::string NoChangeModel::Describe() const {
  std::string d = "no-change model (" + std::to_string(none_n_) + " no-change, " +
                  std::to_string(event_n_) + " event windows): log ratio per shortfall bin";
  for (int b = 0; b < kBins; ++b) {
    char buf[48];
    if (b + 1 < kBins) {
      std::snprintf(buf, sizeof buf, " <%g %.2f", kEdges[b + 1], log_ratio_[b]);
    } else {
      std::snprintf(buf, sizeof buf, " >=%g %.2f", kEdges[b], log_ratio_[b]);
    }
    d += buf;
  }
  return d;
}

}  // namespace pmon::novelty
