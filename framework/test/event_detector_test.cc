#include "pmon/framework/event_detector.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "pmon/framework/pipeline.h"

namespace pmon {
namespace {

constexpr double kFs = 500.0;

Sample At(int i, double fx, double fy) {
  Sample s;
  s.stamp_ns = static_cast<std::int64_t>(i * 2'000'000LL);
  s.wrench = {fx, fy, 0, 0, 0, 0};
  return s;
}

DetectorConfig Config(double delta_f) {
  DetectorConfig c;
  c.sample_rate_hz = kFs;
  c.delta_t_s = 0.1;  // 50 samples
  c.delta_f = delta_f;
  c.holdoff_samples = 100;
  return c;
}

TEST(EventDetectorTest, StepTriggersAtTheStep) {
  // A step of S N at sample 200: H = S/ΔT = 10·S N/s from that sample for ΔT. With ΔF = 5·S the
  // first sample at or past the step triggers, exactly once (hold-off covers the plateau).
  EventDetector d(Config(50.0));
  ASSERT_EQ(d.lag_samples(), 50);
  std::vector<std::int64_t> triggers;
  for (int i = 0; i < 600; ++i) {
    if (auto t = d.Push(At(i, i >= 200 ? 10.0 : 0.0, 0.0))) triggers.push_back(t->sample_index);
  }
  ASSERT_EQ(triggers.size(), 1u);
  EXPECT_EQ(triggers[0], 200);
}

TEST(EventDetectorTest, RampTriggersOnlyAboveThreshold) {
  // A ramp of slope r N/s gives H = r everywhere once ΔT of history exists.
  for (double r : {45.0, 55.0}) {
    EventDetector d(Config(50.0));
    int n = 0;
    std::int64_t first = -1;
    for (int i = 0; i < 1000; ++i) {
      if (auto t = d.Push(At(i, 0.0, r * i / kFs))) {
        if (first < 0) first = t->sample_index;
        ++n;
      }
    }
    if (r < 50.0) {
      EXPECT_EQ(n, 0) << "slope " << r;
    } else {
      EXPECT_EQ(first, 50) << "slope " << r;  // the first sample with ΔT of history
      EXPECT_EQ(n, 10);                       // re-armed every hold-off + 1 samples
    }
  }
}

TEST(EventDetectorTest, CalibrationOnPureNoiseMatchesChiSquare) {
  // White noise σ on Fx and Fy: H_x = (F(t) − F(t−ΔT))/ΔT ~ N(0, 2σ²/ΔT²), so with
  // s = 2σ²/ΔT², H_x² + H_y² = s·χ²₂: mean 2s, standard deviation 2s, and ΔF² = mean + 3σ = 8s.
  // Fresh noise then triggers with probability P(χ²₂ ≥ 8) = e^−4 ≈ 1.8 % per sample.
  const double sigma = 0.5, dt = 0.1, s = 2 * sigma * sigma / (dt * dt);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, sigma);
  std::vector<Sample> sliding;
  for (int i = 0; i < 200000; ++i) sliding.push_back(At(i, noise(rng), noise(rng)));
  auto cal = CalibrateDetector(sliding, Config(1.0));
  ASSERT_TRUE(cal.ok()) << cal.status();
  EXPECT_NEAR(cal->mean_h2 / (2 * s), 1.0, 0.02);
  EXPECT_NEAR(cal->sigma_h2 / (2 * s), 1.0, 0.03);
  EXPECT_NEAR(cal->delta_f2 / (8 * s), 1.0, 0.03);
  EXPECT_GT(cal->max_h2, cal->delta_f2);  // noise alone exceeds it now and then

  DetectorConfig c = Config(cal->delta_f);
  c.holdoff_samples = 0;
  EventDetector d(c);
  int n = 0;
  const int kN = 100000;
  for (int i = 0; i < kN; ++i) n += d.Push(At(i, noise(rng), noise(rng))).has_value();
  EXPECT_NEAR(static_cast<double>(n) / kN, std::exp(-4.0), 0.004);
}

TEST(EventDetectorTest, NaNSamplesAreSkipped) {
  EventDetector d(Config(50.0));
  for (int i = 0; i < 300; ++i) {
    EXPECT_FALSE(d.Push(At(i, kNaN, 0.0)).has_value());
  }
}

TEST(EventDetectorTest, ForceNormSeesMagnitudeNotDirection) {
  // A 3-4-5 triangle: the force turns from (5, 0) N to (3, 4) N (same norm: H = 0, while the
  // channel pair sees |ΔF| = √(2² + 4²) / ΔT = 44.7 N/s), then grows to (6, 8) N (norm 5 → 10:
  // H = 5 N / 0.1 s = 50 N/s). With ΔF = 40 the pair triggers at the turn, the norm only at the
  // growth; fz NaN throughout is left out of the norm.
  DetectorConfig c = Config(40.0);
  std::vector<std::int64_t> pair, norm;
  EventDetector dp(c);
  c.force_norm = true;
  EventDetector dn(c);
  for (int i = 0; i < 800; ++i) {
    Sample s = i < 200 ? At(i, 5, 0) : i < 500 ? At(i, 3, 4) : At(i, 6, 8);
    s.wrench[kFz] = kNaN;
    if (auto t = dp.Push(s)) pair.push_back(t->sample_index);
    if (auto t = dn.Push(s)) norm.push_back(t->sample_index);
  }
  EXPECT_EQ(pair, (std::vector<std::int64_t>{200, 500}));
  EXPECT_EQ(norm, (std::vector<std::int64_t>{500}));
  EXPECT_NEAR(dn.last_h2(), 0.0, 1e-9);  // steady again
  // Every force axis NaN: the sample is skipped.
  Sample none = At(900, kNaN, kNaN);
  none.wrench[kFz] = kNaN;
  EXPECT_FALSE(dn.Push(none).has_value());
  // The typed config reads it; the rule table still checks the rest.
  auto parsed = ParseDetectorConfig(R"({"force_norm": true, "delta_f": 30})", DetectorConfig{});
  ASSERT_TRUE(parsed.ok()) << parsed.status();
  EXPECT_TRUE(parsed->force_norm);
  EXPECT_FALSE(ParseDetectorConfig(R"({"force_norm": true, "delta_f": 0})", DetectorConfig{}).ok());
}

TEST(EventDetectorTest, MotionStartBlanksItsTransient) {
  // The controller commands a motion at sample 200 and the force steps there by 10 N (its own
  // transient: H = 100 N/s); a contact change at 400 steps it by 10 N again. Without the blank
  // both trigger; with a blank of 0.2 s (100 samples) after NotifyMotionStart only the change
  // does, and a step inside the blank never triggers late (H is back under ΔF at its end).
  DetectorConfig c = Config(50.0);
  c.holdoff_samples = 60;  // more than ΔT: one trigger per step
  EventDetector plain(c);
  c.motion_blank_samples = 100;
  EventDetector blanked(c);
  std::vector<std::int64_t> a, b;
  for (int i = 0; i < 600; ++i) {
    if (i == 200) {
      plain.NotifyMotionStart();  // blank 0: no effect
      blanked.NotifyMotionStart();
    }
    const Sample s = At(i, i >= 400 ? 20.0 : i >= 200 ? 10.0 : 0.0, 0.0);
    if (auto t = plain.Push(s)) a.push_back(t->sample_index);
    if (auto t = blanked.Push(s)) b.push_back(t->sample_index);
  }
  EXPECT_EQ(a, (std::vector<std::int64_t>{200, 400}));
  EXPECT_EQ(b, (std::vector<std::int64_t>{400}));
  // Reset ends a blank.
  blanked.Reset();
  blanked.NotifyMotionStart();
  blanked.Reset();
  std::vector<std::int64_t> after;
  for (int i = 0; i < 200; ++i) {
    if (auto t = blanked.Push(At(i, i >= 100 ? 10.0 : 0.0, 0.0))) after.push_back(t->sample_index);
  }
  EXPECT_EQ(after, (std::vector<std::int64_t>{100}));
}

TEST(EventDetectorTest, RearmBelowTakesALongRampForOneEvent) {
  // A ramp: fx rises by 0.2 N per sample from 200 to 500 (H = 100 N/s once ΔT is inside it),
  // then holds, and steps by 10 N at 700. ΔF 45, hold-off 100: the paper's rule triggers as H
  // passes ΔF (222), again each time the hold-off ends while H is still at or above ΔF (323, 424, 525), and at
  // the step; with rearm_below only the ramp's start and the step — H is below ΔF between them.
  DetectorConfig c = Config(45.0);
  EventDetector plain(c);
  c.rearm_below = true;
  EventDetector edge(c);
  std::vector<std::int64_t> a, b;
  for (int i = 0; i < 900; ++i) {
    const double ramp = 0.2 * std::clamp(i - 199, 0, 301);
    const Sample s = At(i, ramp + (i >= 700 ? 10.0 : 0.0), 0.0);
    if (auto t = plain.Push(s)) a.push_back(t->sample_index);
    if (auto t = edge.Push(s)) b.push_back(t->sample_index);
  }
  EXPECT_EQ(a, (std::vector<std::int64_t>{222, 323, 424, 525, 700}));
  EXPECT_EQ(b, (std::vector<std::int64_t>{222, 700}));
  auto parsed = ParseDetectorConfig(R"({"rearm_below": true})", DetectorConfig{});
  ASSERT_TRUE(parsed.ok()) << parsed.status();
  EXPECT_TRUE(parsed->rearm_below);
}

TEST(EventDetectorTest, ThresholdPerContactState) {
  // A 3 N step (H = 30 N/s) triggers in state "slide" (ΔF 20) and not in "free" (ΔF 40); a state
  // not listed, or none set, takes delta_f (25: triggers).
  DetectorConfig c = Config(25.0);
  c.delta_f_by_state = {{"free", 40.0}, {"slide", 20.0}};
  ASSERT_TRUE(ValidateDetectorConfig(c).ok());
  auto steps = [&](std::string_view state, bool set) {
    EventDetector d(c);
    if (set) d.SetContactState(state);
    int n = 0;
    for (int i = 0; i < 400; ++i) n += d.Push(At(i, i >= 200 ? 3.0 : 0.0, 0.0)).has_value();
    return n;
  };
  EXPECT_EQ(steps("slide", true), 1);
  EXPECT_EQ(steps("free", true), 0);
  EXPECT_EQ(steps("other", true), 1);
  EXPECT_EQ(steps("", false), 1);
  // The JSON reads it (seconds or samples for the blank); bad values name the field.
  auto parsed = ParseDetectorConfig(
      R"({"delta_f": 25, "delta_f_by_state": {"slide": 20, "free": 40}, "motion_blank_s": 0.1})",
      Config(1.0));
  ASSERT_TRUE(parsed.ok()) << parsed.status();
  ASSERT_EQ(parsed->delta_f_by_state.size(), 2u);
  EXPECT_EQ(parsed->delta_f_by_state[0].state, "free");  // sorted by name
  EXPECT_EQ(parsed->delta_f_by_state[1].delta_f, 20.0);
  EXPECT_EQ(parsed->motion_blank_samples, 50);
  auto bad = ParseDetectorConfig(R"({"delta_f_by_state": {"slide": -2}})", Config(1.0));
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("detector.delta_f_by_state.slide = -2"), std::string::npos)
      << bad.status();
  c.motion_blank_samples = -1;
  EXPECT_NE(ValidateDetectorConfig(c).message().find("motion_blank_samples"), std::string::npos);
}

TEST(EventDetectorTest, ChannelsPerContactState) {
  // A 3 N step in tx only (H = 30 N·m/s): the default channels fx, fy never see it; in state "g4"
  // the detector watches tx (history of all six axes is kept, so the switch at sample 100, after
  // ΔT of history, needs no refill) and triggers at the step.
  DetectorConfig c = Config(20.0);
  c.delta_f_by_state = {{"g4", 20.0, kTx, kTx}};
  ASSERT_TRUE(ValidateDetectorConfig(c).ok());
  auto run = [&](bool in_g4) {
    EventDetector d(c);
    std::vector<std::int64_t> t;
    for (int i = 0; i < 400; ++i) {
      if (i == 100 && in_g4) d.SetContactState("g4");
      Sample s = At(i, 0.0, 0.0);
      s.wrench[kTx] = i >= 200 ? 3.0 : 0.0;
      if (auto x = d.Push(s)) t.push_back(x->sample_index);
    }
    return t;
  };
  EXPECT_EQ(run(true), (std::vector<std::int64_t>{200}));
  EXPECT_TRUE(run(false).empty());
  auto parsed = ParseDetectorConfig(
      R"({"delta_f_by_state": {"g4": 20}, "channels_by_state": {"g4": "tx"}})", Config(1.0));
  ASSERT_TRUE(parsed.ok()) << parsed.status();
  EXPECT_EQ(parsed->delta_f_by_state[0].channel_x, kTx);
  EXPECT_EQ(parsed->delta_f_by_state[0].channel_y, kTx);
  auto orphan = ParseDetectorConfig(R"({"channels_by_state": {"g4": "tx"}})", Config(1.0));
  ASSERT_FALSE(orphan.ok());
  EXPECT_NE(orphan.status().message().find("channels_by_state.g4"), std::string::npos);
  EXPECT_FALSE(ParseDetectorConfig(
                   R"({"delta_f_by_state": {"g4": 20}, "channels_by_state": {"g4": "tq"}})",
                   Config(1.0))
                   .ok());
  c.force_norm = true;
  EXPECT_FALSE(ValidateDetectorConfig(c).ok());  // per-state axes and the norm do not mix
}

TEST(EventDetectorTest, ValidationNamesTheField) {
  DetectorConfig c = Config(-1);
  auto s = ValidateDetectorConfig(c);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("detector.delta_f = -1"), std::string::npos);
  EXPECT_FALSE(CalibrateDetector(std::vector<Sample>(10), Config(1.0)).ok());
}

}  // namespace
}  // namespace pmon
