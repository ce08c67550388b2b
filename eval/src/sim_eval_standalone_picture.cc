// pmon eval --report: the belief over time under the F/T trace for one standalone trial
// (sim_eval_standalone.h, docs/standalone.md).
#include <algorithm>
#include <limits>
#include <string>
#include <vector>

#include "pmon/report/plot.h"
#include "sim_eval_standalone.h"

namespace pmon::eval::internal {

absl::Status WriteStandalonePicture(const StandaloneEval& s, const std::filesystem::path& dir) {
  const StandaloneEval::Picture& p = s.picture;
  if (!s.ran || p.t.empty()) return absl::OkStatus();
  std::vector<report::VLine> changes;
  for (std::size_t c = 0; c < p.change_t.size(); ++c)
    changes.push_back({.x = p.change_t[c], .label = p.change_name[c]});
  report::LinePanel ft{"F/T (labelled changes dashed)", "time (s)", "N, N·m"};
  ft.series = {{.label = "Fx", .x = p.t, .y = p.fx},
               {.label = "Fy", .x = p.t, .y = p.fy},
               {.label = "Tz", .x = p.t, .y = p.tz}};
  ft.vlines = changes;
  // The belief per state as a heat map in time cells of kHeatStride trace points (0.1 s); a
  // verdict's belief holds until the next verdict (before the first: certain in the initial
  // state, the truth).
  constexpr std::size_t kHeatStride = 10;
  const int states = static_cast<int>(p.state_names.size());
  report::HeatPanel heat{"belief P(state) after each verdict", "time (s)", "state", "P"};
  const std::size_t cells = (p.t.size() + kHeatStride - 1) / kHeatStride;
  heat.z.assign(states, std::vector<double>(cells, 0.0));
  std::size_t v = 0;
  for (std::size_t c = 0; c < cells; ++c) {
    const double at = p.t[c * kHeatStride];
    while (v < p.verdict_t.size() && p.verdict_t[v] <= at) ++v;
    if (v == 0) {
      if (p.truth.front() >= 0) heat.z[p.truth.front()][c] = 1.0;
    } else {
      for (int st = 0; st < states; ++st) heat.z[st][c] = p.belief[v - 1][st];
    }
  }
  heat.x0 = p.t.front();
  heat.x1 = p.t.back();
  heat.y0 = 0;
  heat.y1 = states;
  heat.zmin = 0;
  heat.zmax = 1;
  heat.y_categories = p.state_names;
  heat.vlines = changes;
  // P(the labelled state) at each verdict: answers of a change and false triggers apart.
  report::LinePanel truth{"P(labelled state) after each verdict", "time (s)", "P"};
  truth.y_min = 0;
  truth.y_max = 1.05;
  report::Series ans{.label = "verdict answering a change", .markers = true, .line = false};
  report::Series fa{.label = "false trigger",
                    .markers = true,
                    .line = false,
                    .marker = report::Marker::kTriangle};
  for (std::size_t j = 0; j < p.verdict_t.size(); ++j) {
    const auto it = std::lower_bound(p.t.begin(), p.t.end(), p.verdict_t[j]);
    const std::size_t i = std::min<std::size_t>(it - p.t.begin(), p.t.size() - 1);
    const int st = p.truth[i];
    if (st < 0) continue;
    report::Series& into = p.answered[j] ? ans : fa;
    into.x.push_back(p.verdict_t[j]);
    into.y.push_back(p.belief[j][st]);
  }
  report::Series held{.label = "P(labelled state) held between verdicts", .color = "#888"};
  for (std::size_t c = 0; c < cells; ++c) {
    const int st = p.truth[c * kHeatStride];
    held.x.push_back(p.t[c * kHeatStride]);
    held.y.push_back(st >= 0 ? heat.z[st][c] : std::numeric_limits<double>::quiet_NaN());
  }
  truth.series = {held, ans, fa};
  truth.vlines = changes;
  report::Figure f{.title = "one whole trial streamed with no state updates (seed " +
                            std::to_string(s.seed) + ", trial 0)",
                   .width = 1100,
                   .panels = {ft, heat, truth}};
  return report::WriteSvg(dir / "standalone_belief.svg", f);
}

}  // namespace pmon::eval::internal
