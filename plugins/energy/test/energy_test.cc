// The energy plugin through the real loader: hand-checked energies on constructed windows, bad
// configurations named, model blob round trip, and recognition on simulated data.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "monitor_test_util.h"
#include "pmon/framework/monitor_plugin.h"

namespace pmon {
namespace {

using testing_util::LoadPlugin;
using testing_util::LoadTask;

constexpr double kTight = 1e-9;  // exact arithmetic on constructed data: rounding only

// A constructed window: constant pose, zero twist, the wrench of a 20 N upward force at P2 in g2
// (the sensor point 0.0831 m above the grasp along the body's +y, the plugin's default).
std::vector<Sample> StaticWindow(double fy_at_p2, int n) {
  const double x = -0.029775, y = 0.002989, th = -0.15;
  const double c = std::cos(th), s = std::sin(th);
  const double p2x = x + 0.02 * c;
  const double sx = x + 0.01 * c - 0.1381 * s;
  std::vector<Sample> w(n);
  for (int i = 0; i < n; ++i) {
    w[i].stamp_ns = i * 2'000'000LL;
    w[i].wrench = {0, fy_at_p2, 0, 0, 0, (p2x - sx) * fy_at_p2};
    w[i].motion = {x, y, th, 0, 0, 0};
  }
  return w;
}

TEST(EnergyPlugin, HandCheckedEnergies) {
  const TaskModel task = LoadTask();
  LoadedPlugin p = LoadPlugin("energy");
  EXPECT_EQ(p.info.name, "energy");
  EXPECT_FALSE(p.info.needs_training);
  MonitorPlugin& m = *p.plugin;
  const std::vector<Sample> samples = StaticWindow(20.0, 300);
  EventWindow w;
  w.samples = samples;
  w.onset_index = 100;
  w.sample_rate_hz = 500;
  const std::vector<int> adm(task.Admissible(task.StateIndex("g1")).begin(),
                             task.Admissible(task.StateIndex("g1")).end());  // e1→g2, e2→g3, e3→g6
  ASSERT_EQ(adm.size(), 3u);
  std::vector<double> scores(3);
  Recognition rec{scores};

  // Wrench term only, no ν search: the wrench lies in g2's cone (error 0); g3 (P1 and P2 on the
  // top) explains it too (λ_P1 = 0) — a tie the wrench alone cannot break; g6's single contact at
  // K1, 1 cm right of P2, leaves an unexplained moment.
  ASSERT_TRUE(
      m.Configure(R"({"passes":0,"sigma_gap_m":0,"nu_range_m":0,"nu_range_rad":0})", task).ok());
  ASSERT_TRUE(m.trained());
  ASSERT_EQ(m.Recognize(w, adm, rec), RecognizeCode::kOk);
  EXPECT_NEAR(scores[0], 0.0, kTight);
  EXPECT_NEAR(scores[1], 0.0, kTight);
  EXPECT_LT(scores[2], -1.0);
  // With the closure term the pose breaks the tie: P1 is 6 mm above the top (2·0.02·sin 0.15).
  ASSERT_TRUE(m.Configure(R"({"passes":0,"nu_range_m":0,"nu_range_rad":0})", task).ok());
  ASSERT_EQ(m.Recognize(w, adm, rec), RecognizeCode::kOk);
  // Score = −E/2 with E = Σ gap² / σ_gap² (σ_gap = 0.5 mm, the default): P2 sits 0.23 µm off the
  // top (the start pose is rounded to 1 µm), P1 (the body origin) 2.989 mm above it.
  const double gap_p2 = 0.002989 + 0.02 * std::sin(-0.15), gap_p1 = 0.002989;
  const double s2 = 0.0005 * 0.0005;
  EXPECT_NEAR(scores[0], -(gap_p2 * gap_p2) / s2 / 2, kTight);
  EXPECT_NEAR(scores[1], -(gap_p1 * gap_p1 + gap_p2 * gap_p2) / s2 / 2, kTight);
  EXPECT_EQ(adm[rec.best], task.EventIndex("e1"));
  EXPECT_GT(rec.confidence, 0.99);

  // A window too short for skip + duration is bad input, not a crash.
  w.samples = std::span<const Sample>(samples).first(150);
  EXPECT_EQ(m.Recognize(w, adm, rec), RecognizeCode::kBadInput);
  // A NaN pose (motion not measured) is bad input: the monitor needs the pose and twist.
  std::vector<Sample> nan_pose = samples;
  nan_pose[160].motion[kPx] = kNaN;
  w.samples = nan_pose;
  EXPECT_EQ(m.Recognize(w, adm, rec), RecognizeCode::kBadInput);
}

TEST(EnergyPlugin, BadConfigurationsAreNamed) {
  const TaskModel task = LoadTask();
  LoadedPlugin p = LoadPlugin("energy");
  struct Case {
    const char* json;
    const char* field;
  } cases[] = {{R"({"skip_s":-0.1})", "energy.skip_s"},
               {R"({"duration_s":0})", "energy.duration_s"},
               {R"({"block_s":1.0})", "energy.block_s"},
               {R"({"sigma_force_n":"big"})", "energy.sigma_force_n"},
               {R"({"sensor_offset_m":[1]})", "energy.sensor_offset_m"},
               {R"({"passes":2.5})", "energy.passes"},
               {R"({"friction":3})", "energy.friction"},
               {R"({"colour":1})", "energy.colour"},
               {R"([1,2])", "energy"},
               {R"({"skip_s":)", "energy"}};
  for (const Case& c : cases) {
    const absl::Status s = p.plugin->Configure(c.json, task);
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << c.json;
    EXPECT_NE(s.message().find(c.field), std::string_view::npos) << c.json << ": " << s.message();
  }
  EXPECT_FALSE(p.plugin->trained());
}

TEST(EnergyPlugin, ModelBlobRoundTripAndCorruption) {
  const TaskModel task = LoadTask();
  LoadedPlugin a = LoadPlugin("energy"), b = LoadPlugin("energy");
  ASSERT_TRUE(a.plugin->Configure(R"({"skip_s":0.04})", task).ok());
  auto blob = a.plugin->SaveModel();
  ASSERT_TRUE(blob.ok());
  ASSERT_TRUE(b.plugin->Configure("{}", task).ok());
  ASSERT_TRUE(b.plugin->LoadModel(*blob).ok());
  auto again = b.plugin->SaveModel();
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(*again, *blob);  // the loaded configuration is the saved one
  std::string bad = *blob;
  bad.back() ^= 0x55;
  EXPECT_EQ(b.plugin->LoadModel(bad).code(), absl::StatusCode::kDataLoss);
  EXPECT_EQ(b.plugin->LoadModel(blob->substr(0, 10)).code(), absl::StatusCode::kInvalidArgument);
}

TEST(EnergyPlugin, RecognisesSimulatedEventsWellAboveChance) {
  const TaskModel task = LoadTask();
  LoadedPlugin p = LoadPlugin("energy");
  ASSERT_TRUE(p.plugin->Configure("{}", task).ok());
  // g3's admissible set (e6 lift, e7 tilt, e8 slide over K1) and g7's (e17, e18, e19): chance 1/3.
  const std::vector<int> events = {task.EventIndex("e6"),  task.EventIndex("e7"),
                                   task.EventIndex("e8"),  task.EventIndex("e17"),
                                   task.EventIndex("e18"), task.EventIndex("e19")};
  auto sim = testing_util::Simulate(task, events, 3, 21, 100);
  // The generator may give up on an example after its attempts (GenerationReport): most are made.
  const int n = static_cast<int>(sim.windows.windows.size());
  ASSERT_GE(n, 12);
  const int right = testing_util::CountCorrect(*p.plugin, task, sim.windows);
  std::printf("energy: %d of %d correct\n", right, n);
  // Chance is 1/3. Measured 18 of 18 (seed 21); three quarters is clearly above
  // chance and leaves room for changes of the cell.
  EXPECT_GE(right, 0.75 * n) << right << " of " << n;
}

}  // namespace
}  // namespace pmon
