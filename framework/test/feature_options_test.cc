// The spectral stage's options beyond the paper (features.h SpectralConfig: scale, level,
// pre_window) and their typed configuration (config.proto FeatureConfig).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "pmon/framework/config.h"
#include "pmon/framework/features.h"

namespace pmon {
namespace {

// FFTW's rounding on exact sinusoids is ~1e-15 relative.
constexpr double kTol = 1e-9;
constexpr double kRate = 500.0;
constexpr int kW = 64;
constexpr double kBin3Hz = 3 * kRate / kW;  // 23.4375 Hz, the paper's ω_2

// `pre` samples of (offset_pre + amp_pre·sin) on Fx, then `post` of (offset_post + amp_post·sin),
// the sinusoid at bin 3 with its phase continuous; every other axis is 1.
std::vector<Sample> Step(int pre, int post, double offset_pre, double amp_pre, double offset_post,
                         double amp_post) {
  std::vector<Sample> s(pre + post);
  for (int i = 0; i < pre + post; ++i) {
    for (int a = 0; a < kWrenchAxes; ++a) s[i].wrench[a] = 1.0;
    const double sine = std::sin(2 * std::numbers::pi * kBin3Hz * i / kRate);
    s[i].wrench[kFx] = i < pre ? offset_pre + amp_pre * sine : offset_post + amp_post * sine;
  }
  return s;
}

TEST(FeatureOptionsTest, LevelAndChangeAcrossTheEvent) {
  // Fx 2 N before the trigger, 5 N after: level asinh(5 / 1 N), change asinh(3 / 1 N); Tz (a
  // moment, unit 0.05 N·m) flat at 1: level asinh(20), change 0.
  SpectralConfig c;
  c.channels = {kFx, kTz};
  c.level = true;
  auto stage = SpectralFeatureStage::Create(c);
  ASSERT_TRUE(stage.ok()) << stage.status();
  EXPECT_EQ((*stage)->samples_before(), kW);  // pre_window 0 → W
  EXPECT_EQ((*stage)->dim(), 2 * 10 + 2 * 2);
  EXPECT_EQ((*stage)->name(), "spectral+level");
  const auto s = Step(kW, 4 * kW, 2.0, 0.0, 5.0, 0.0);
  const FeatureMatrix m = (*stage)->Compute(s);
  for (int t = 0; t < 4; ++t) {
    EXPECT_NEAR(m.row(t)[20], std::asinh(5.0), kTol);
    EXPECT_NEAR(m.row(t)[21], std::asinh(1.0 / 0.05), kTol);
    EXPECT_NEAR(m.row(t)[22], std::asinh(3.0), kTol);
    EXPECT_NEAR(m.row(t)[23], 0.0, kTol);
  }
}

TEST(FeatureOptionsTest, LevelStageAlone) {
  auto stage = MakeFeatureStage(R"({"type":"level","channels":["fx"],"pre_window":32})", kRate);
  ASSERT_TRUE(stage.ok()) << stage.status();
  EXPECT_EQ((*stage)->name(), "level");
  EXPECT_EQ((*stage)->dim(), 2);
  EXPECT_EQ((*stage)->samples_before(), 32);
  const FeatureMatrix m = (*stage)->Compute(Step(32, 4 * kW, -1.0, 0.0, 1.0, 0.0));
  EXPECT_NEAR(m.row(3)[0], std::asinh(1.0), kTol);
  EXPECT_NEAR(m.row(3)[1], std::asinh(2.0), kTol);
}

TEST(FeatureOptionsTest, ChangeOnlyIgnoresASensorBias) {
  // level_absolute false: only m_t − m_pre per channel. A bias of +7 N on every sample (drift
  // since the tare) moves the absolute level but not the change.
  auto stage = MakeFeatureStage(
      R"({"type":"level","channels":["fx","fy"],"pre_window":32,"level_absolute":false})", kRate);
  ASSERT_TRUE(stage.ok()) << stage.status();
  EXPECT_EQ((*stage)->name(), "change");
  EXPECT_EQ((*stage)->dim(), 2);
  EXPECT_EQ((*stage)->samples_before(), 32);
  auto biased = Step(32, 4 * kW, -1.0, 0.0, 1.0, 0.0);
  const FeatureMatrix plain = (*stage)->Compute(biased);
  for (auto& x : biased) x.wrench[kFx] += 7.0;
  const FeatureMatrix shifted = (*stage)->Compute(biased);
  for (int t = 0; t < 4; ++t) {
    EXPECT_NEAR(plain.row(t)[0], std::asinh(2.0), kTol);
    EXPECT_NEAR(plain.row(t)[1], 0.0, kTol);  // Fy flat at 1
    EXPECT_NEAR(shifted.row(t)[0], plain.row(t)[0], kTol);
  }
  auto with_spectrum = MakeFeatureStage(
      R"({"type":"spectral","channels":["fx"],"with_level":true,"level_absolute":false})", kRate);
  ASSERT_TRUE(with_spectrum.ok()) << with_spectrum.status();
  EXPECT_EQ((*with_spectrum)->name(), "spectral+change");
  EXPECT_EQ((*with_spectrum)->dim(), 10 + 1);
  // Without the level block there is nothing to drop: named, not ignored.
  auto bad = MakeFeatureStage(R"({"type":"spectral","level_absolute":false})", kRate);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("level_absolute"), std::string::npos) << bad.status();
  auto raw = MakeFeatureStage(R"({"type":"raw","level_absolute":true})", kRate);
  ASSERT_FALSE(raw.ok());
  EXPECT_NE(raw.status().message().find("level_absolute"), std::string::npos) << raw.status();
}

TEST(FeatureOptionsTest, NoiseScalesUseThePreTriggerSpectrum) {
  // Bin 3 of Fx: |F| = W·A/2 for amplitude A. Before: A = 1 (the "noise"), after: A = 2.
  const auto s = Step(2 * kW, 4 * kW, 0.0, 1.0, 0.0, 2.0);
  SpectralConfig over;
  over.channels = {kFx};
  over.scale = SpectralConfig::Scale::kLogOverNoise;
  over.pre_window = 2 * kW;
  auto a = SpectralFeatureStage::Create(over);
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_EQ((*a)->name(), "spectral/log_over_noise");
  const FeatureMatrix fa = (*a)->Compute(s);
  SpectralConfig minus = over;
  minus.scale = SpectralConfig::Scale::kLogMinusNoise;
  auto b = SpectralFeatureStage::Create(minus);
  ASSERT_TRUE(b.ok());
  const FeatureMatrix fb = (*b)->Compute(s);
  SpectralConfig plain = over;
  plain.scale = SpectralConfig::Scale::kLog;
  auto c = SpectralFeatureStage::Create(plain);
  ASSERT_TRUE(c.ok());
  EXPECT_EQ((*c)->samples_before(), 0);  // a log-spectrum reads nothing before the trigger
  const FeatureMatrix fc = (*c)->Compute(std::span<const Sample>(s).subspan(2 * kW));
  for (int t = 0; t < 4; ++t) {
    EXPECT_NEAR(fa.row(t)[1], std::log(2.0), kTol);                       // log(W·2/2 / (W·1/2))
    EXPECT_NEAR(fb.row(t)[1], std::log(std::sqrt(4.0 - 1.0) / 2), kTol);  // log(sqrt(B²−A²)/2)
    EXPECT_NEAR(fc.row(t)[1], std::log(2.0 / 2), kTol);                   // log(W·B/2 / W)
  }
}

TEST(FeatureOptionsTest, BadOptionsNameTheField) {
  SpectralConfig c;
  c.scale = SpectralConfig::Scale::kLogOverNoise;
  c.pre_window = 40;
  auto s = SpectralFeatureStage::Create(c);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("spectral.pre_window"), std::string::npos) << s.status();
  c = {};
  c.level = true;
  c.level_torque_unit = 0;
  s = SpectralFeatureStage::Create(c);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.status().message().find("level_torque_unit"), std::string::npos);
  auto raw = MakeFeatureStage(R"({"type":"raw","scale":"log_magnitude"})", kRate);
  ASSERT_FALSE(raw.ok());
  EXPECT_NE(raw.status().message().find("scale"), std::string::npos) << raw.status();
  auto lvl = MakeFeatureStage(R"({"type":"level","dc_floor":0.1})", kRate);
  ASSERT_FALSE(lvl.ok());
  EXPECT_NE(lvl.status().message().find("dc_floor"), std::string::npos) << lvl.status();
  auto sec = MakeFeatureStage(
      R"({"type":"spectral","window_s":0.128,"scale":"log_over_noise","pre_window_s":0.256})",
      1000.0);
  ASSERT_TRUE(sec.ok()) << sec.status();
  EXPECT_EQ((*sec)->samples_before(), 256);
  EXPECT_EQ((*sec)->dim(), 30);  // the paper's ten frequencies at 1 kHz with W = 128
}

}  // namespace
}  // namespace pmon
