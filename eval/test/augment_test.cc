#include "pmon/eval/augment.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace pmon::eval {
namespace {

// Windows of white noise of σ = 0.5 on Fx around a constant 3 N (other axes exact zeros), 300
// pre-trigger and 256 post-trigger samples.
struct Noisy {
  std::vector<std::vector<Sample>> samples;
  std::vector<LabelledWindow> windows;
};

Noisy MakeWindows(int n, double sd, std::uint64_t seed) {
  Noisy out;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, sd);
  out.samples.resize(n);
  for (int k = 0; k < n; ++k) {
    auto& s = out.samples[k];
    s.resize(556);
    for (auto& x : s) x.wrench[kFx] = 3.0 + g(rng);
  }
  for (int k = 0; k < n; ++k) {
    LabelledWindow lw;
    lw.event = k % 2;
    lw.window.samples = out.samples[k];
    lw.window.onset_index = 300;
    out.windows.push_back(lw);
  }
  return out;
}

double SdOf(std::span<const Sample> s, int axis) {
  double m = 0, m2 = 0;
  for (const auto& x : s) m += x.wrench[axis] / s.size();
  for (const auto& x : s) m2 += (x.wrench[axis] - m) * (x.wrench[axis] - m) / s.size();
  return std::sqrt(m2);
}

TEST(Augment, EstimatesTheSensorNoise) {
  const Noisy w = MakeWindows(21, 0.5, 7);
  const auto sd = EstimateSensorNoise(w.windows);
  // 21 windows × 299 differences: the median of the per-window estimates is within a few % of σ.
  EXPECT_NEAR(sd[kFx], 0.5, 0.03);
  EXPECT_DOUBLE_EQ(sd[kFy], 0.0);
}

TEST(Augment, CopiesCarryScaleTimesTheNoise) {
  const Noisy w = MakeWindows(11, 0.5, 8);
  auto stage = MakeFeatureStage(R"({"type":"level","channels":["fx"]})", 500.0);
  ASSERT_TRUE(stage.ok()) << stage.status();
  const std::vector<double> scales = {3.0};
  auto aug = AugmentWithNoise(w.windows, **stage, scales, 1);
  ASSERT_TRUE(aug.ok()) << aug.status();
  ASSERT_EQ(aug->windows.size(), w.windows.size());
  for (std::size_t i = 0; i < aug->windows.size(); ++i) {
    const auto& lw = aug->windows[i];
    EXPECT_EQ(lw.event, w.windows[i].event);
    EXPECT_EQ(lw.window.onset_index, 300);
    // Total noise 3σ = 1.5 (original 0.5 plus sqrt(8)·0.5 independent); 556 samples: ±10 %.
    EXPECT_NEAR(SdOf(lw.window.samples, kFx), 1.5, 0.15);
    EXPECT_EQ(lw.window.features.frames, 4);
    EXPECT_EQ(lw.window.features.dim, 2);
    EXPECT_NEAR(lw.window.features.data[0], std::asinh(3.0), 0.2);  // level of ~3 N
  }
  // Deterministic for a seed.
  auto again = AugmentWithNoise(w.windows, **stage, scales, 1);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->samples.front()[10].wrench[kFx], aug->samples.front()[10].wrench[kFx]);
}

TEST(Augment, RejectsAScaleNotAboveOne) {
  const Noisy w = MakeWindows(2, 0.5, 9);
  auto stage = MakeFeatureStage(R"({"type":"level","channels":["fx"]})", 500.0);
  ASSERT_TRUE(stage.ok());
  const std::vector<double> scales = {1.0};
  auto aug = AugmentWithNoise(w.windows, **stage, scales, 1);
  ASSERT_FALSE(aug.ok());
  EXPECT_EQ(aug.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(aug.status().message().find("augment_noise"), std::string::npos);
}

}  // namespace
}  // namespace pmon::eval
