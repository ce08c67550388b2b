// The qualitative plugin through the real loader, and its model: hand-checked predicted templates
// and quasi-static wrenches, the observation of constructed windows, bad configurations named,
// model blob round trip, and recognition on simulated data.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "monitor_test_util.h"
#include "pmon/framework/model_blob.h"
#include "pmon/framework/monitor_plugin.h"
#include "qualitative_model.h"

namespace pmon {
namespace {

using qualitative::Observation;
using qualitative::QualitativeConfig;
using testing_util::LoadPlugin;
using testing_util::LoadTask;

constexpr double kTight = 1e-9;  // exact arithmetic on constructed data: rounding only

TEST(QualitativeModel, QuasiStaticWrenchByHand) {
  const TaskModel task = LoadTask();
  const QualitativeConfig c;  // A = 5e-4 (m/s)/N, sensor 0.0831 m above the grasp
  // g2 (P2 on the top), e4's start pose, pressing down at 10 mm/s: λ = 0.01 / A = 20 N straight
  // up at P2; the accommodation cancels the motion, so nothing slides and there is no friction.
  const double pose[3] = {-0.029775, 0.002989, -0.15};
  const double down[3] = {0, -0.01, 0};
  auto w = qualitative::QuasiStaticWrench(task, c, task.StateIndex("g2"), pose, down);
  ASSERT_TRUE(w.ok()) << w.status();
  const double cs = std::cos(-0.15), sn = std::sin(-0.15);
  const double p2x = pose[0] + 0.02 * cs, sx = pose[0] + 0.01 * cs - 0.1381 * sn;
  EXPECT_NEAR((*w)[0], 0.0, kTight);
  EXPECT_NEAR((*w)[1], 20.0, 1e-6);  // the split regularisation (1e-9) only
  EXPECT_NEAR((*w)[2], (p2x - sx) * 20.0, 1e-6);
  // Lifting (+y) separates: no force.
  const double up[3] = {0, 0.01, 0};
  w = qualitative::QuasiStaticWrench(task, c, task.StateIndex("g2"), pose, up);
  ASSERT_TRUE(w.ok());
  EXPECT_EQ((*w)[0], 0.0);
  EXPECT_EQ((*w)[1], 0.0);
  EXPECT_EQ((*w)[2], 0.0);
}

TEST(QualitativeModel, PredictedTemplatesByHand) {
  const TaskModel task = LoadTask();
  auto t = qualitative::PredictTemplates(task, QualitativeConfig{});
  ASSERT_TRUE(t.ok()) << t.status();
  ASSERT_EQ(t->size(), 25u);
  // e1: land on P2 from free space at 10 mm/s: Fy rises (+), Fx stays (0), and P2 lies left of
  // the sensor point, so the upward force turns the tool clockwise: Mz falls (−).
  const auto& e1 = (*t)[task.EventIndex("e1")];
  EXPECT_TRUE(e1.predicted);
  EXPECT_EQ(e1.symbol, (std::array<int, 3>{0, 1, -1}));
  // e4: lift off P2: the contact separates under the commanded motion: no change at all.
  EXPECT_EQ((*t)[task.EventIndex("e4")].symbol, (std::array<int, 3>{0, 0, 0}));
  // e6 (lift off the flat tip) likewise; e2 (land flat): Fy +.
  EXPECT_EQ((*t)[task.EventIndex("e6")].symbol, (std::array<int, 3>{0, 0, 0}));
  EXPECT_EQ((*t)[task.EventIndex("e2")].symbol[1], 1);
  for (std::size_t e = 0; e < t->size(); ++e) {
    std::printf(
        "%-4s predicted Fx %+d Fy %+d Mz %+d  (ΔFx %+7.2f N, ΔFy %+7.2f N, ΔMz %+7.3f N·m)\n",
        task.event(e).name().c_str(), (*t)[e].symbol[0], (*t)[e].symbol[1], (*t)[e].symbol[2],
        (*t)[e].change[0], (*t)[e].change[1], (*t)[e].change[2]);
  }
}

std::vector<Sample> StepWindow(double dfx, double dfy, double dmz, int onset, int n,
                               std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise_f(0.0, 0.08), noise_m(0.0, 0.004);  // the cell's noise
  std::vector<Sample> w(n);
  for (int i = 0; i < n; ++i) {
    const bool after = i >= onset;
    w[i].stamp_ns = i * 2'000'000LL;
    w[i].wrench = {
        1.0 + (after ? dfx : 0) + noise_f(rng), -2.0 + (after ? dfy : 0) + noise_f(rng), 0, 0, 0,
        0.1 + (after ? dmz : 0) + noise_m(rng)};
  }
  return w;
}

TEST(QualitativeModel, ObservesConstructedSteps) {
  const QualitativeConfig c;  // 3σ dead-band; σ from the 50 pre-onset samples
  const std::vector<Sample> s = StepWindow(+2.0, -0.05, -0.2, 100, 300, 5);
  EventWindow w;
  w.samples = s;
  w.onset_index = 100;
  w.sample_rate_hz = 500;
  Observation o;
  ASSERT_EQ(qualitative::Observe(w, c, &o), RecognizeCode::kOk);
  // +2 N ≫ 3·0.08 N: "+"; −0.05 N is inside the dead-band: "0"; −0.2 N·m ≫ 3·0.004: "−".
  EXPECT_EQ(o.symbol, (std::array<int, 3>{1, 0, -1}));
  EXPECT_NEAR(o.sigma[0], 0.08, 0.03);  // sample σ of 50 draws
  // Too few pre-onset samples for pre_s (the host must give pretrigger >= 50 at 500 Hz).
  w.onset_index = 40;
  EXPECT_EQ(qualitative::Observe(w, c, &o), RecognizeCode::kBadInput);
  std::vector<Sample> nan = s;
  nan[120].wrench[kFy] = kNaN;
  w.samples = nan;
  w.onset_index = 100;
  EXPECT_EQ(qualitative::Observe(w, c, &o), RecognizeCode::kBadInput);
}

TEST(QualitativePlugin, BadConfigurationsAreNamed) {
  const TaskModel task = LoadTask();
  LoadedPlugin p = LoadPlugin("qualitative");
  EXPECT_EQ(p.info.name, "qualitative");
  struct Case {
    const char* json;
    const char* field;
  } cases[] = {{R"({"k_sigma":-1})", "qualitative.k_sigma"},
               {R"({"k_sigma":"3"})", "qualitative.k_sigma"},
               {R"({"mode":"guess"})", "qualitative.mode"},
               {R"({"pre_s":0})", "qualitative.pre_s"},
               {R"({"laplace":0})", "qualitative.laplace"},
               {R"({"predict_confidence":1})", "qualitative.predict_confidence"},
               {R"({"sensor_offset_m":"up"})", "qualitative.sensor_offset_m"},
               {R"({"windows":2})", "qualitative.windows"},
               {R"("x")", "qualitative"}};
  for (const Case& c : cases) {
    const absl::Status s = p.plugin->Configure(c.json, task);
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << c.json;
    EXPECT_NE(s.message().find(c.field), std::string_view::npos) << c.json << ": " << s.message();
  }
  EXPECT_FALSE(p.plugin->trained());
  ASSERT_TRUE(p.plugin->Configure(R"({"mode":"learn"})", task).ok());
  EXPECT_FALSE(p.plugin->trained());  // learn mode needs training data
  ASSERT_TRUE(p.plugin->Configure(R"({"mode":"predict"})", task).ok());
  EXPECT_TRUE(p.plugin->trained());  // predict mode: the task file is the model
}

// Issue 17: a well-formed blob whose JSON has a value of the wrong type is INVALID_ARGUMENT naming
// the field (it used to escape as INTERNAL "json type_error"), and leaves the plugin as it was.
TEST(QualitativePlugin, AModelWithWrongTypesIsInvalidArgumentNamingTheField) {
  const TaskModel task = LoadTask();
  LoadedPlugin p = LoadPlugin("qualitative");
  ASSERT_TRUE(p.plugin->Configure(R"({"mode":"predict"})", task).ok());
  const auto blob = p.plugin->SaveModel();
  ASSERT_TRUE(blob.ok()) << blob.status();
  const auto payload = UnwrapModelBlob(*blob, "qualitative", 1);
  ASSERT_TRUE(payload.ok()) << payload.status();
  const nlohmann::json good = nlohmann::json::parse(*payload);
  struct Case {
    const char* pointer;
    nlohmann::json value;
    const char* message;
  } cases[] = {
      {"/learned", "yes", "model.learned = \"yes\". Violated constraint: true or false"},
      {"/config", 5, "model.config = 5. Violated constraint: a JSON object"},
      {"/counts/0/event", 7, "model.counts[0] = "},
      {"/counts/0/examples", -3, "model.counts[0] = "},
      {"/counts/0/counts", "x", "model.counts[0].counts = \"x\". Violated constraint: 3 axes"},
  };
  for (const Case& c : cases) {
    nlohmann::json j = good;
    j[nlohmann::json::json_pointer(c.pointer)] = c.value;
    const absl::Status s = p.plugin->LoadModel(WrapModelBlob("qualitative", 1, j.dump()));
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << c.pointer << ": " << s;
    EXPECT_EQ(std::string(s.message()).rfind(c.message, 0), 0u) << c.pointer << ": " << s;
  }
  EXPECT_TRUE(p.plugin->trained());
  EXPECT_TRUE(p.plugin->LoadModel(*blob).ok());
}

TEST(QualitativePlugin, LearnsAndRecognisesSimulatedEvents) {
  const TaskModel task = LoadTask();
  LoadedPlugin p = LoadPlugin("qualitative");
  MonitorPlugin& m = *p.plugin;
  // g5's admissible set (e12, e13, e14: chance 1/3) and g10's (e23, e24: chance 1/2).
  const std::vector<int> events = {task.EventIndex("e12"), task.EventIndex("e13"),
                                   task.EventIndex("e14"), task.EventIndex("e23"),
                                   task.EventIndex("e24")};
  auto train = testing_util::Simulate(task, events, 3, 31, 100);
  auto test = testing_util::Simulate(task, events, 3, 32, 100);
  const int n = static_cast<int>(test.windows.windows.size());
  ASSERT_GE(n, 10);  // the generator may give up on an example after its attempts
  ASSERT_TRUE(m.Configure(R"({"mode":"learn"})", task).ok());
  auto r = m.Train({train.windows.windows});
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_TRUE(m.trained());
  const int right = testing_util::CountCorrect(m, task, test.windows);
  std::printf("qualitative (learn, 3 per event): %d of %d correct\n", right, n);
  // Chance is 0.4 (3 events at 1/3, 2 at 1/2). Measured 13 and 15 of 15 (seeds 31/32, two builds of
  // the cell); 70 % is clearly above chance and leaves room for changes of the cell.
  EXPECT_GE(right, 0.7 * n) << right << " of " << n;

  // The model blob: a second instance loads it and scores identically; corruption is refused.
  auto blob = m.SaveModel();
  ASSERT_TRUE(blob.ok());
  LoadedPlugin q = LoadPlugin("qualitative");
  ASSERT_TRUE(q.plugin->Configure("{}", task).ok());
  ASSERT_TRUE(q.plugin->LoadModel(*blob).ok());
  EXPECT_EQ(testing_util::CountCorrect(*q.plugin, task, test.windows), right);
  std::vector<double> a(3), b(3);
  const auto adm = task.Admissible(task.StateIndex("g5"));
  Recognition ra{a}, rb{b};
  ASSERT_EQ(m.Recognize(test.windows.windows[0].window, adm, ra), RecognizeCode::kOk);
  ASSERT_EQ(q.plugin->Recognize(test.windows.windows[0].window, adm, rb), RecognizeCode::kOk);
  EXPECT_EQ(a, b);
  std::string bad = *blob;
  bad[bad.size() / 2] ^= 0x20;
  EXPECT_EQ(q.plugin->LoadModel(bad).code(), absl::StatusCode::kDataLoss);
  auto energy_blob = LoadPlugin("energy");
  ASSERT_TRUE(energy_blob.plugin->Configure("{}", task).ok());
  EXPECT_EQ(q.plugin->LoadModel(*energy_blob.plugin->SaveModel()).code(),
            absl::StatusCode::kInvalidArgument);  // another plugin's kind
}

}  // namespace
}  // namespace pmon
