#include "pmon/eval/augment.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "pmon/framework/status.h"

namespace pmon::eval {

std::array<double, kWrenchAxes> EstimateSensorNoise(std::span<const LabelledWindow> windows) {
  std::array<double, kWrenchAxes> sd;
  for (int a = 0; a < kWrenchAxes; ++a) {
    std::vector<double> per_window;
    for (const auto& lw : windows) {
      const auto& s = lw.window.samples;
      const int n = std::min<int>(lw.window.onset_index, static_cast<int>(s.size()));
      if (n < 3) continue;
      double sum = 0, sum2 = 0;
      for (int i = 1; i < n; ++i) {
        const double d = s[i].wrench[a] - s[i - 1].wrench[a];
        sum += d;
        sum2 += d * d;
      }
      const double m = sum / (n - 1);
      per_window.push_back(std::sqrt(std::max(0.0, sum2 / (n - 1) - m * m)));
    }
    if (per_window.empty()) {
      sd[a] = std::numeric_limits<double>::quiet_NaN();
      continue;
    }
    auto mid = per_window.begin() + static_cast<std::ptrdiff_t>(per_window.size() / 2);
    std::nth_element(per_window.begin(), mid, per_window.end());
    sd[a] = *mid / std::sqrt(2.0);
  }
  return sd;
}

absl::StatusOr<AugmentedWindows> AugmentWithNoise(std::span<const LabelledWindow> windows,
                                                  FeatureStage& stage,
                                                  std::span<const double> scales,
                                                  std::uint64_t seed) {
  for (double s : scales) {
    if (!std::isfinite(s) || s <= 1) return InvalidField("augment_noise", s, "each scale > 1");
  }
  AugmentedWindows out;
  out.noise_sd = EstimateSensorNoise(windows);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const int before = stage.samples_before();
  for (double scale : scales) {
    const double extra = std::sqrt(scale * scale - 1);
    for (std::size_t i = 0; i < windows.size(); ++i) {
      const EventWindow& w = windows[i].window;
      if (w.onset_index < before ||
          static_cast<int>(w.samples.size()) - w.onset_index < stage.samples_needed()) {
        return InvalidField("augment_noise window " + std::to_string(i), w.onset_index,
                            "a window with the stage's samples around its onset");
      }
      std::vector<Sample>& s = out.samples.emplace_back(w.samples.begin(), w.samples.end());
      for (Sample& x : s) {
        for (int a = 0; a < kWrenchAxes; ++a) {
          if (std::isfinite(out.noise_sd[a])) x.wrench[a] += extra * out.noise_sd[a] * gauss(rng);
        }
      }
      FeatureMatrix& f = out.features.emplace_back(stage.frames(), stage.dim());
      stage.Compute(std::span<const Sample>(s).subspan(w.onset_index - before), f.values);
      LabelledWindow lw = windows[i];
      lw.window.samples = s;
      lw.window.features = f.view();
      out.windows.push_back(lw);
    }
  }
  return out;
}

}  // namespace pmon::eval
