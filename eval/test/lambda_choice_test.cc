#include "pmon/eval/lambda_choice.h"

#include <gtest/gtest.h>

#include <cmath>

#include "pmon/eval/uci.h"

namespace pmon::eval {
namespace {

// Two events from one state; monitor "cheap" (1 µs) names the truth on 14 of 20 windows per
// event, monitor "dear" (1000 µs) on all of them.
struct Case {
  TaskModel task;
  std::vector<LabelledWindow> windows;
  std::vector<std::vector<MonitorAnswer>> answers;
};

Case MakeCase() {
  pmon::v1::DatasetHeader h;
  h.add_event_names("a");
  h.add_event_names("b");
  auto task = ClassificationTask(h);
  EXPECT_TRUE(task.ok()) << task.status();
  Case c{*task, {}, {{}, {}}};
  for (int i = 0; i < 40; ++i) {
    LabelledWindow w;
    w.event = i % 2;
    c.windows.push_back(w);
    auto answer = [&](bool right, double confidence, std::int64_t ns) {
      MonitorAnswer a;
      a.code = RecognizeCode::kOk;
      a.best = right ? w.event : 1 - w.event;
      a.confidence = confidence;
      a.log_scores = {std::log(a.best == 0 ? confidence : 1 - confidence),
                      std::log(a.best == 1 ? confidence : 1 - confidence)};
      a.compute_ns = ns;
      return a;
    };
    c.answers[0].push_back(answer((i / 2) % 10 < 7, 0.6, 1'000));
    c.answers[1].push_back(answer(true, 0.99, 1'000'000));
  }
  return c;
}

TEST(LambdaChoice, AccurateAtTheLeastCompute) {
  const Case c = MakeCase();
  const std::vector<std::string> names = {"cheap", "dear"};
  const std::vector<double> sweep = {0.01, 1e7};
  // λ = 0.01 µs per error: no monitor is worth running (prior only, ~50 %); λ = 1e7: "dear" runs
  // and is always right. Within 0.005 of the best only 1e7 qualifies.
  auto strict = ChooseLambda(c.task, names, c.answers, c.windows, FusionOptions{}, sweep, 0.005, 1);
  ASSERT_TRUE(strict.ok()) << strict.status();
  EXPECT_EQ(strict->lambda_us, 1e7);
  ASSERT_EQ(strict->points.size(), 2u);
  EXPECT_DOUBLE_EQ(strict->points[1].accuracy, 1.0);
  EXPECT_LT(strict->points[0].accuracy, 0.9);
  EXPECT_LT(strict->points[0].mean_compute_us, strict->points[1].mean_compute_us);
  // With every accuracy tolerated the cheapest λ wins.
  auto loose = ChooseLambda(c.task, names, c.answers, c.windows, FusionOptions{}, sweep, 1.0, 1);
  ASSERT_TRUE(loose.ok());
  EXPECT_EQ(loose->lambda_us, 0.01);
}

TEST(LambdaChoice, BadInputIsNamed) {
  const Case c = MakeCase();
  const std::vector<std::string> names = {"cheap", "dear"};
  auto empty = ChooseLambda(c.task, names, c.answers, c.windows, FusionOptions{}, {}, 0.005, 1);
  ASSERT_FALSE(empty.ok());
  EXPECT_NE(empty.status().message().find("lambda_sweep"), std::string::npos);
  const std::vector<double> sweep = {100};
  auto tol = ChooseLambda(c.task, names, c.answers, c.windows, FusionOptions{}, sweep, 2.0, 1);
  ASSERT_FALSE(tol.ok());
  EXPECT_NE(tol.status().message().find("lambda_tolerance"), std::string::npos);
}

}  // namespace
}  // namespace pmon::eval
