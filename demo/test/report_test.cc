#include "pmon/demo/report.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "pmon/demo/score.h"

namespace pmon::demo {
namespace {

namespace fs = std::filesystem;

DemoSetup MakeSetup(const fs::path& out) {
  auto task = TaskModel::FromTextFile("tasks/l_shape_planar.textproto");
  EXPECT_TRUE(task.ok()) << task.status();
  DemoOptions o;
  o.trials = 1;
  return DemoSetup{
      o, *std::move(task), fs::absolute(o.task), out, {}, {}, SplitMonitors(o.monitors), "g10"};
}

// One recorded trial: four samples 2 ms apart, one step recognised e1 (truth e1) at 2 ms.
DemoRun OneTrial() {
  TrialResult t;
  t.name = "trial 1";
  t.request.set_seed(1001);
  t.request.mutable_scenario()->set_friction(0.3);
  t.request.mutable_scenario()->set_stiffness_scale(1.0);
  auto* s = t.final_msg.mutable_samples();
  for (int i = 0; i < 4; ++i) {
    s->add_stamp_ns(1'000'000'000 + i * 2'000'000);
    s->add_fx(i), s->add_fy(-i), s->add_tz(0.01 * i);
    s->add_x(0.1), s->add_y(0.2), s->add_theta(0.0);
    t.final_msg.add_truth_state(i < 1 ? "g1" : "g2");
  }
  t.final_msg.set_outcome(v1::TASK_OUTCOME_REACHED_GOAL);
  t.final_msg.set_final_state("g10");
  t.final_msg.set_final_truth_state("g10");
  t.final_msg.set_steps(1);
  v1::StepProgress st;
  st.set_step(1);
  st.set_from_state("g1");
  st.set_desired_event("e1");
  st.set_recognised_event("e1");
  st.set_truth_event("e1");
  st.set_confidence(0.875);
  st.set_outcome(v1::STEP_OUTCOME_MATCH);
  st.set_trigger_ns(1'002'000'000);
  st.set_truth_onset_ns(1'001'000'000);
  st.set_verdict_window_end_ns(1'006'000'000);
  st.mutable_timings()->set_latency_ms(512.5);
  t.steps.push_back(st);
  DemoRun run;
  run.training_examples = 500;
  run.simulation_wall_s = 12.34;
  run.train_s = 5.0;
  run.fusion_note = "controller, calibrated on 500 simulated examples (seed 501)";
  run.trials.push_back(std::move(t));
  return run;
}

TEST(DemoReport, CommandLineReproducesTheOptions) {
  DemoOptions o;
  EXPECT_EQ(CommandLine(o, 3),
            "pmon demo --trials 10 --examples-per-event 20 --seed 1 --pace 0 --chunk 4 "
            "--monitors hmm,qualitative,energy --fusion controller --train-windows trigger "
            "--train-window-offsets=-75,-50,-25,25,50,75 --record-hold --record-after 1 "
            "--train-hold 0.7 --min-confidence 0.6");
  o.disturbances = false;
  o.record_hold = false;
  o.train_window_offsets.clear();
  o.monitors = "hmm";
  EXPECT_EQ(CommandLine(o, 1),
            "pmon demo --trials 10 --examples-per-event 20 --seed 1 --no-disturbances --pace 0 "
            "--chunk 4 --monitors hmm --train-windows trigger --no-record-hold --record-after 1 "
            "--train-hold 0.7 --min-confidence 0.6");
  o.min_confidence = 0.8;
  o.recheck_min_confidence = 0.6;
  EXPECT_NE(CommandLine(o, 1).find("--min-confidence 0.8 --recheck-min-confidence 0.6"),
            std::string::npos)
      << CommandLine(o, 1);
}

TEST(DemoReport, WritesMarkdownPictureAndTrace) {
  const fs::path out = fs::temp_directory_path() / "pmon_demo_report_test";
  fs::remove_all(out);
  fs::create_directories(out);
  const DemoSetup setup = MakeSetup(out);
  const DemoRun run = OneTrial();
  const DemoScore score = Score(run.trials, 1, setup.goal_state);
  ASSERT_TRUE(WriteReport(setup, run, score, 42.0).ok());
  std::ifstream f(out / "report.md");
  std::stringstream md;
  md << f.rdbuf();
  const std::string text = md.str();
  EXPECT_NE(text.find("| on-line recognition rate | 1.0000 (1/1) |"), std::string::npos) << text;
  EXPECT_NE(text.find("| event-to-verdict latency p50 / p99 (trigger → verdict, real-time "
                      "equivalent) | 512.5 / 512.5 ms |"),
            std::string::npos);
  EXPECT_NE(text.find("| wall time | 42.0 s |"), std::string::npos);
  EXPECT_NE(text.find("| e1 | 1 | 1 | 1.000 |"), std::string::npos);
  // The step row: trigger at 2 ms, truth onset at 1 ms from the first sample.
  EXPECT_NE(text.find("| 1 | g1 | e1 | e1 | 0.875 | e1 | MATCH | 0.002 | 0.001 | 512.5 |  |"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("![trial 1](trial_1.svg)"), std::string::npos);
  EXPECT_NE(text.find("fusion: controller, calibrated on 500"), std::string::npos);
  EXPECT_TRUE(fs::exists(out / "trial_1.svg"));
  std::ifstream csv(out / "trial_1.csv");
  std::vector<std::string> lines;
  for (std::string line; std::getline(csv, line);) lines.push_back(line);
  ASSERT_EQ(lines.size(), 5u);  // the header and four samples
  EXPECT_EQ(lines[0], "t_s,fx,fy,tz,x,y,theta,truth_state");
  EXPECT_EQ(lines[1], "0.000,0.000,0.000,0.0000,0.10000,0.20000,0.0000,g1");
  EXPECT_EQ(lines[4], "0.006,3.000,-3.000,0.0300,0.10000,0.20000,0.0000,g2");
  fs::remove_all(out);
}

TEST(DemoReport, SummaryJsonKeysInOrder) {
  const DemoSetup setup = MakeSetup("/tmp/x");
  const DemoRun run = OneTrial();
  const auto j = nlohmann::ordered_json::parse(
      SummaryJson(setup, run, Score(run.trials, 1, setup.goal_state), 3.5));
  std::vector<std::string> keys;
  for (const auto& [k, _] : j.items()) keys.push_back(k);
  EXPECT_EQ(keys, (std::vector<std::string>{
                      "trials", "nominal_trials", "reached_goal", "nominal_reached_goal",
                      "dec_reached_goal", "safe_stops", "events", "online_recognition_rate",
                      "latency_ms_p50", "latency_ms_p99", "final_latency_ms_p50",
                      "final_latency_ms_p99", "latency_ms_quantiles", "provisional",
                      "transfer_events", "recoveries", "monitors", "fusion",
                      "per_event", "report", "wall_s"}));
  EXPECT_EQ(j["reached_goal"], 1);
  EXPECT_EQ(j["fusion"], "controller");
  EXPECT_EQ(j["per_event"]["e1"]["correct"], 1);
  EXPECT_EQ(j["report"], "/tmp/x/report.md");
  EXPECT_EQ(j["wall_s"], 3.5);
  const std::string table = SummaryTable(setup, run, Score(run.trials, 1, setup.goal_state), 3.5);
  EXPECT_NE(table.find("1/1 = 1.0000"), std::string::npos) << table;
}

TEST(DemoReport, TrialFigureMarksTriggerVerdictAndTruth) {
  const report::Figure fig = TrialFigure(OneTrial().trials[0]);
  EXPECT_EQ(fig.title, "trial 1: reached g10");
  ASSERT_EQ(fig.panels.size(), 3u);  // forces, torque (its own axis), ground truth
  const auto& ft = std::get<report::LinePanel>(fig.panels[0]);
  ASSERT_EQ(ft.series.size(), 2u);
  EXPECT_EQ(ft.ylabel, "force (N)");
  ASSERT_EQ(ft.vlines.size(), 2u);
  EXPECT_NEAR(ft.vlines[0].x, 0.002, 1e-12);
  EXPECT_EQ(ft.vlines[0].label, "e1");
  EXPECT_NEAR(ft.vlines[1].x, 0.006, 1e-12);
  const auto& torque = std::get<report::LinePanel>(fig.panels[1]);
  ASSERT_EQ(torque.series.size(), 1u);
  EXPECT_EQ(torque.series[0].label, "tz");
  EXPECT_EQ(torque.ylabel, "torque (N·m)");
  EXPECT_EQ(torque.vlines.size(), ft.vlines.size());
  const auto& gt = std::get<report::LinePanel>(fig.panels[2]);
  ASSERT_EQ(gt.series.size(), 1u);
  EXPECT_EQ(gt.series[0].y, (std::vector<double>{1, 2, 2, 2}));
}

}  // namespace
}  // namespace pmon::demo
