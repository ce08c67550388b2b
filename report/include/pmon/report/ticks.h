#pragma once
// Axis ticks for the SVG plots: where the ticks go and what they say. Pure functions.
//
// Linear axes: the step of 1, 2 or 5 × 10^k whose tick count over [lo, hi] is nearest `n`, all
// labelled.
// Log10 axes: the tick values are data values (labels "0.1", "1", "10", "100", never exponents):
//   span ≥ 3 decades:  every decade labelled, 2…9 × 10^k as unlabelled minor ticks;
//   1 … 3 decades:     1, 2, 5 × 10^k labelled, the other digits minor;
//   < 1 decade:        every digit d × 10^k in range labelled; when fewer than two of them fall in
//                      [lo, hi], linear ticks of the values instead.
//
//   for (const Tick& t : LogTicks(2.0, 175.0)) …  // 2 5 10 20 50 100 labelled; 3 4 6 … minor

#include <string>
#include <vector>

namespace pmon::report {

struct Tick {
  double value = 0;   // in data units (not log10 of them)
  std::string label;  // empty for a minor tick
};

std::vector<Tick> LinearTicks(double lo, double hi, int n = 6);
// lo > 0 and hi > lo, else empty.
std::vector<Tick> LogTicks(double lo, double hi);
// "%g"-style: 0.001, 0.5, 20, 1000, 250000; exponents only outside [1e-4, 1e6).
std::string TickLabel(double v);

}  // namespace pmon::report
