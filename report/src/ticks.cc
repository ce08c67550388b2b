#include "pmon/report/ticks.h"

#include <cmath>
#include <cstdio>

namespace pmon::report {
namespace {

// A value within this fraction of a step of a tick is on it (floating-point steps drift).
constexpr double kOnTick = 1e-9;

}  // namespace

std::string TickLabel(double v) {
  char b[32];
  if (v != 0 && (std::abs(v) >= 1e6 || std::abs(v) < 1e-4)) {
    std::snprintf(b, sizeof b, "%.0e", v);
  } else {
    std::snprintf(b, sizeof b, "%.6g", v);
  }
  return b;
}

std::vector<Tick> LinearTicks(double lo, double hi, int n) {
  if (!(hi > lo) || !std::isfinite(lo) || !std::isfinite(hi)) return {{lo, TickLabel(lo)}};
  // The 1, 2, 5 × 10^k step whose tick count is nearest `n` (the coarser one on a tie).
  const double p = std::pow(10.0, std::floor(std::log10((hi - lo) / std::max(1, n))));
  double step = p;
  long best = -1;
  for (double scale : {0.1, 1.0, 10.0}) {
    for (double m : {1.0, 2.0, 5.0}) {
      const double s = m * p * scale;
      const long count = static_cast<long>(std::floor(hi / s + kOnTick) -
                                           std::ceil(lo / s - kOnTick)) + 1;
      const long miss = std::abs(count - n);
      if (best < 0 || miss < best || (miss == best && s > step)) best = miss, step = s;
    }
  }
  std::vector<Tick> t;
  // Integer multiples of the step, so that 0.1 + 0.2 never prints as 0.30000000000000004.
  for (long i = std::lround(std::ceil(lo / step - kOnTick)); i * step <= hi + step * kOnTick; ++i) {
    const double v = i == 0 ? 0.0 : static_cast<double>(i) * step;
    t.push_back({v, TickLabel(v)});
  }
  return t;
}

std::vector<Tick> LogTicks(double lo, double hi) {
  if (!(lo > 0) || !(hi > lo) || !std::isfinite(hi)) return {};
  const double span = std::log10(hi / lo);
  const int k0 = static_cast<int>(std::floor(std::log10(lo) + kOnTick));
  const int k1 = static_cast<int>(std::floor(std::log10(hi) + kOnTick));
  auto labelled = [&](int digit) {
    if (span >= 3) return digit == 1;
    if (span >= 1) return digit == 1 || digit == 2 || digit == 5;
    return true;
  };
  std::vector<Tick> t;
  int n_labelled = 0;
  for (int k = k0; k <= k1; ++k) {
    const double decade = std::pow(10.0, k);
    for (int d = 1; d <= 9; ++d) {
      // d × 10^k by a division when k < 0, so that 0.1 is the double nearest 1/10.
      const double v = k >= 0 ? d * decade : d / std::pow(10.0, -k);
      if (v < lo * (1 - kOnTick) || v > hi * (1 + kOnTick)) continue;
      const bool major = labelled(d);
      n_labelled += major;
      t.push_back({v, major ? TickLabel(v) : std::string()});
    }
  }
  if (n_labelled < 2) return LinearTicks(lo, hi, 4);
  return t;
}

}  // namespace pmon::report
