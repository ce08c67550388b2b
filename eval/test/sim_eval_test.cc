// `pmon eval --train/--test` on a tiny simulated set: the two events of state g2 (e4 = g2→g1,
// e5 = g2→g3), 4 training, 4 calibration and 4 test examples each, with independent seeds
// (written by `pmon simulate` in the eval_sim_data_* ctest fixture, PMON_SIM_EVAL_DATA), through
// the real HMM plugin and the real fusion. Missing plugins must be skipped with a note.
#include "pmon/eval/sim_eval.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "pmon/framework/dataset.h"
#include "pmon/framework/task_model.h"

namespace pmon::eval {
namespace {

constexpr int kPerEvent = 4;
// Chance on a two-event state is 0.5; the HMM separates these two events (lifting off into free
// space vs. rotating flat onto the top) at every training size we measured, so anything at or
// below 0.75 on 8 test windows means the evaluation path is broken, not that the HMM is weak.
constexpr double kMinHmmAccuracy = 0.75;

std::filesystem::path Data(const char* name) {
  return std::filesystem::path(PMON_SIM_EVAL_DATA) / name;
}

TEST(SimEval, TrainCalibrateTestThroughRealPlugins) {
  auto task = TaskModel::FromTextFile("tasks/l_shape_planar.textproto");
  ASSERT_TRUE(task.ok()) << task.status();
  SimEvalOptions o;
  o.train = Data("s101.pmds");
  o.calibration = Data("s202.pmds");
  o.test = Data("s303.pmds");
  o.config = "eval/configs/sim_default.json";
  o.monitors = {"hmm", "qualitative", "energy", "no_such_monitor"};
  o.curve = true;
  o.curve_max = 2;
  auto r = SimEvaluate(o);
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_FALSE(r->monitors.empty());
  EXPECT_EQ(r->monitors[0], "hmm");
  bool skipped_fake = false;
  for (const auto& s : r->skipped)
    skipped_fake |= s.rfind("no_such_monitor: not available", 0) == 0;
  EXPECT_TRUE(skipped_fake);
  EXPECT_EQ(r->train_windows, 2 * kPerEvent);
  EXPECT_EQ(r->calibration_windows, 2 * kPerEvent);
  const MethodStats& hmm = r->test.monitors[0];
  EXPECT_EQ(hmm.n, 2 * kPerEvent);
  EXPECT_GE(hmm.accuracy(), kMinHmmAccuracy);
  EXPECT_GT(hmm.mean_compute_us(), 0.0);
  // Every policy answered every window, each also with the novelty gate (the gate has a model
  // for at least the hmm); the controller never runs more than all monitors.
  EXPECT_NE(r->gate.find("hmm τ"), std::string::npos) << r->gate;
  ASSERT_EQ(r->test.fusion.size(), 12u);
  for (const auto& f : r->test.fusion) {
    EXPECT_EQ(f.n, 2 * kPerEvent) << f.name;
    EXPECT_LE(f.mean_runs, static_cast<double>(r->monitors.size()) + 1e-12) << f.name;
  }
  ASSERT_EQ(r->curve.at("hmm").size(), 2u);

  const auto j = nlohmann::json::parse(SimEvalJson(*r));
  EXPECT_DOUBLE_EQ(j["monitors"]["hmm"]["accuracy"].get<double>(), hmm.accuracy());
  EXPECT_TRUE(j["monitors"]["hmm"]["per_event"].contains("e4"));
  EXPECT_TRUE(j["monitors"]["no_such_monitor"].contains("skipped"));
  for (const char* p : {"product", "calibrated_product", "majority", "highest_confidence",
                        "fixed_order", "controller"}) {
    EXPECT_TRUE(j["fusion"].contains(p)) << p;
    EXPECT_TRUE(j["fusion"][p].contains("mean_compute_us")) << p;
    EXPECT_TRUE(j["fusion"].contains(std::string(p) + "+gate")) << p;
  }
  // The fusion model written for the server loads back against the task.
  EXPECT_TRUE(FusionModel::FromJson(r->fusion_json, *task).ok());

  const auto dir = std::filesystem::path(::testing::TempDir()) / "sim_eval_report";
  ASSERT_TRUE(WriteSimEvalPictures(*r, dir).ok());
  EXPECT_TRUE(std::filesystem::exists(dir / "curve_hmm.svg"));
  EXPECT_TRUE(std::filesystem::exists(dir / "confusion_hmm.svg"));
  EXPECT_TRUE(std::filesystem::exists(dir / "tradeoff.svg"));
}

TEST(SimEval, BadConfigNamesTheKey) {
  auto c = ParseSimEvalConfig(R"({"pretrigger": -3})");
  EXPECT_EQ(c.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(c.status().message().find("pretrigger"), std::string::npos);
  c = ParseSimEvalConfig(R"({"fusion": {"lamda_us": 3}})");
  EXPECT_NE(c.status().message().find("fusion.lamda_us"), std::string::npos);
  c = ParseSimEvalConfig(R"({"bogus": 1})");
  EXPECT_NE(c.status().message().find("bogus"), std::string::npos);
}

}  // namespace
}  // namespace pmon::eval
