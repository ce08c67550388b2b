#include "pmon/framework/fusion.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <functional>
#include <memory>
#include <new>
#include <string>
#include <vector>

#include "pmon/framework/fusion_calibration.h"
#include "pmon/framework/task_model.h"

// Counts this thread's heap allocations while `g_counting` is set (the allocation-free contract
// of PolicyFusion's decisions is checked exactly). Replaces the global operator new of this binary.
namespace {
thread_local bool g_counting = false;
thread_local long g_allocations = 0;
void* CountedAlloc(std::size_t n) {
  if (g_counting) ++g_allocations;
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
}  // namespace
void* operator new(std::size_t n) { return CountedAlloc(n); }
void* operator new[](std::size_t n) { return CountedAlloc(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
// The nothrow forms too (std::stable_sort's buffer): a partial set would pair the runtime's new
// with this free (ASan: alloc-dealloc-mismatch).
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  if (g_counting) ++g_allocations;
  return std::malloc(n == 0 ? 1 : n);
}
void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept { return operator new(n, t); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }

namespace pmon {
namespace {

// Values derived by hand below are compared to this: the code sums a handful of products of
// small ratios, so only the rounding of ~20 double operations separates them.
constexpr double kExact = 1e-9;

TaskModel LShape() {
  auto t = TaskModel::FromTextFile("tasks/l_shape_planar.textproto");
  EXPECT_TRUE(t.ok()) << t.status();
  return *std::move(t);
}

MonitorAnswer Says(int best, double cost_us, double confidence = 1.0) {
  MonitorAnswer a;
  a.code = RecognizeCode::kOk;
  a.best = best;
  a.confidence = confidence;
  a.compute_ns = std::llround(cost_us * 1e3);
  a.log_scores = {best == 0 ? 0.0 : -1.0, best == 1 ? 0.0 : -1.0};
  for (int e = 2; e <= best; ++e) a.log_scores.push_back(e == best ? 0.0 : -1.0);
  return a;
}
MonitorAnswer NoAnswer(double cost_us) {
  MonitorAnswer a;
  a.compute_ns = std::llround(cost_us * 1e3);
  return a;
}
// A plugin's answer as the pipeline records it (named; best and confidence from its scores).
MonitorAnswer Output(std::string name, std::span<const double> scores) {
  MonitorAnswer a;
  a.name = std::move(name);
  a.code = RecognizeCode::kOk;
  a.log_scores.assign(scores.begin(), scores.end());
  a.best = ArgmaxConfidence(scores, &a.confidence);
  return a;
}

// The toy: state g2 of the L-shape has two admissible events (e4 = g2→g1, e5 = g2→g3), indices
// 0 and 1. Two monitors, one confidence bin, so the symbols are 0 "no answer", 1 "says index 0",
// 2 "says index 1". Laplace α = 1, S = 3 symbols, 10 held-out windows per event:
//   A (c_A = 1 µs):  8 right, 1 wrong, 1 no answer → P(none, right, wrong | e) = 2/13, 9/13, 2/13
//   B (c_B = 10 µs): 10 right                      → P(none, right, wrong | e) = 1/13, 11/13, 1/13
// Prior ½, ½. Grid G = 22, so ½ and 9/11 = 18/22 are grid points.
//
// λ = 80 µs per error:
//  * stop at the prior: 80·½ = 40.
//  * run A first. It answers with probability 11/13, and then the posterior of its answer is
//    9/(9+2) = 9/11. Stopping there costs 80·2/11 = 14.55. Running B would cut the error from 2/11
//    to Σ_o min_e p_e P_B(o|e) = (2 + 9 + 2)/143 = 1/11, a gain of 80/11 = 7.3 < c_B = 10: stop.
//    (On the grid B's outcomes snap to errors 0, 6/22, 4/22 with probabilities 202, 62, 22 /286:
//    10 + 80·460/6292 = 15.85 > 14.55 — the same choice.)
//    A gives no answer with probability 2/13; the posterior stays ½; B then answers with
//    probability 12/13 (posterior 11/12, snapped to 20/22: error 2/22) or not (1/13, error ½):
//    10 + 80·(12/13·2/22 + 1/13·11/22) = 10 + 80·35/286 = 19.79 < 40: run B.
//    V(A first) = 1 + 11/13·80·4/22 + 2/13·(10 + 80·35/286) = 16.35.
//  * run B first: 10 + 12/13·V({B}, 20/22) + 1/13·V({B}, ½) = 10 + 12/13·7.27 + 1/13·19.46
//    = 18.21 > 16.35 (V({B}, 20/22) = stop, 80·2/22; V({B}, ½) = run A, 1 + 80·66/286).
//  So the policy is: A first; stop if A answered; run B if it did not.
// λ = 200: at 9/11 the gain of B is 200/11 = 18.2 > 10 (grid: 10 + 200·460/6292 = 24.6 < 36.4),
// so after A answers B runs too.
class FusionToy : public ::testing::Test {
 protected:
  void SetUp() override {
    g2_ = task().StateIndex("g2");
    ASSERT_GE(g2_, 0);
    ASSERT_EQ(task().Admissible(g2_).size(), 2u);
    for (int e = 0; e < 2; ++e) {
      for (int i = 0; i < 10; ++i) {
        CalibrationExample ex;
        ex.state = g2_;
        ex.truth = e;
        MonitorAnswer a = i < 8 ? Says(e, 1.0) : i < 9 ? Says(1 - e, 1.0) : NoAnswer(1.0);
        ex.answers = {a, Says(e, 10.0)};
        examples_.push_back(ex);
      }
    }
  }

  FusionModel Make(double lambda_us, double tau = 0.9) {
    FusionOptions o;
    o.confidence_bins = 1;
    o.laplace = 1.0;
    o.posterior_grid = 22;
    o.lambda_us = lambda_us;
    o.tau = tau;
    auto f = FusionModel::Calibrate(task(), {"A", "B"}, {1.0, 10.0}, examples_, o);
    EXPECT_TRUE(f.ok()) << f.status();
    return *std::move(f);
  }

  // Runs `policy` in g2 with fixed answers; returns the decision and which monitors were asked.
  Decision Run(const FusionModel& f, const Policy& p, const MonitorAnswer& a,
               const MonitorAnswer& b, std::vector<int>* asked) {
    return f.Decide(p, g2_, [&](int m) -> const MonitorAnswer& {
      asked->push_back(m);
      return m == 0 ? a : b;
    });
  }

  static const TaskModel& task() {
    static const TaskModel t = LShape();
    return t;
  }
  int g2_ = -1;
  std::vector<CalibrationExample> examples_;
};

TEST_F(FusionToy, LaplaceTables) {
  const FusionModel f = Make(80);
  for (int e = 0; e < 2; ++e) {
    const int right = 1 + e, wrong = 2 - e;
    EXPECT_NEAR(f.LogLikelihood(g2_, 0, e, 0), std::log(2.0 / 13), kExact);
    EXPECT_NEAR(f.LogLikelihood(g2_, 0, e, right), std::log(9.0 / 13), kExact);
    EXPECT_NEAR(f.LogLikelihood(g2_, 0, e, wrong), std::log(2.0 / 13), kExact);
    EXPECT_NEAR(f.LogLikelihood(g2_, 1, e, 0), std::log(1.0 / 13), kExact);
    EXPECT_NEAR(f.LogLikelihood(g2_, 1, e, right), std::log(11.0 / 13), kExact);
    EXPECT_NEAR(f.LogLikelihood(g2_, 1, e, wrong), std::log(1.0 / 13), kExact);
  }
  std::vector<MonitorAnswer> ans = {Says(0, 1), Says(1, 10)};
  std::vector<double> lp(2);
  f.LogPosterior(g2_, 0b01, ans, lp);  // A alone says 0: 9/11
  EXPECT_NEAR(std::exp(lp[0]), 9.0 / 11, kExact);
  f.LogPosterior(g2_, 0b11, ans, lp);  // A says 0, B says 1: 9·1 : 2·11
  EXPECT_NEAR(std::exp(lp[1]), 22.0 / 31, kExact);
}

TEST_F(FusionToy, ControllerPolicyByHand) {
  const FusionModel f = Make(80);
  const double v = 1 + 11.0 / 13 * 80 * 4 / 22 + 2.0 / 13 * (10 + 80.0 * 35 / 286);
  EXPECT_NEAR(f.ExpectedCost(g2_), v, kExact);
  const Policy ctl{PolicyKind::kController};
  std::vector<int> asked;
  Decision d = Run(f, ctl, Says(1, 1), Says(0, 10), &asked);
  EXPECT_EQ(asked, std::vector<int>({0}));  // A answered: stop
  EXPECT_EQ(d.best, 1);
  EXPECT_NEAR(d.confidence, 9.0 / 11, kExact);
  EXPECT_EQ(d.ran, 0b01u);
  EXPECT_DOUBLE_EQ(d.compute_us, 1.0);
  asked.clear();
  d = Run(f, ctl, NoAnswer(1), Says(0, 10), &asked);
  EXPECT_EQ(asked, std::vector<int>({0, 1}));  // A silent: B too
  EXPECT_EQ(d.best, 0);
  EXPECT_NEAR(d.confidence, 11.0 / 12, kExact);
  EXPECT_DOUBLE_EQ(d.compute_us, 11.0);
}

TEST_F(FusionToy, HigherMisclassificationCostRunsBoth) {
  const FusionModel f = Make(200);
  std::vector<int> asked;
  const Decision d = Run(f, {PolicyKind::kController}, Says(1, 1), Says(0, 10), &asked);
  EXPECT_EQ(asked, std::vector<int>({0, 1}));
  EXPECT_EQ(d.best, 0);  // 2·11 : 9·1 for index 0
  EXPECT_NEAR(d.confidence, 22.0 / 31, kExact);
}

TEST_F(FusionToy, SimpleRules) {
  const FusionModel f = Make(80, /*tau=*/0.9);
  std::vector<int> asked;
  // Fixed order is cheapest first (A, B); 9/11 < 0.9 so B runs.
  Decision d = Run(f, {PolicyKind::kFixedOrder}, Says(1, 1), Says(1, 10), &asked);
  EXPECT_EQ(asked, std::vector<int>({0, 1}));
  EXPECT_EQ(d.best, 1);
  asked.clear();
  const FusionModel f8 = Make(80, /*tau=*/0.8);
  d = Run(f8, {PolicyKind::kFixedOrder}, Says(1, 1), Says(0, 10), &asked);
  EXPECT_EQ(asked, std::vector<int>({0}));
  EXPECT_EQ(d.best, 1);
  // Majority of two that disagree: the tie goes to the higher confidence.
  asked.clear();
  d = Run(f, {PolicyKind::kMajority}, Says(1, 1, 0.6), Says(0, 10, 0.7), &asked);
  EXPECT_EQ(d.best, 0);
  EXPECT_DOUBLE_EQ(d.confidence, 0.5);
  EXPECT_DOUBLE_EQ(d.compute_us, 11.0);
  d = Run(f, {PolicyKind::kHighestConfidence}, Says(1, 1, 0.9), Says(0, 10, 0.7), &asked);
  EXPECT_EQ(d.best, 1);
  EXPECT_DOUBLE_EQ(d.confidence, 0.9);
  // Single: only that monitor runs.
  asked.clear();
  d = Run(f, {PolicyKind::kSingle, 1}, Says(1, 1), Says(0, 10), &asked);
  EXPECT_EQ(asked, std::vector<int>({1}));
  EXPECT_EQ(d.best, 0);
  // Raw product: scores (0, −1) from A and (−1, 0) from B cancel; A's silence leaves B's.
  d = Run(f, {PolicyKind::kProduct}, NoAnswer(1), Says(0, 10), &asked);
  EXPECT_EQ(d.best, 0);
  EXPECT_NEAR(d.confidence, 1.0 / (1.0 + std::exp(-1.0)), kExact);
  // Calibrated product: A says 1 (9:2), B says 0 (1:11) → index 0 with 22/31.
  d = Run(f, {PolicyKind::kCalibratedProduct}, Says(1, 1), Says(0, 10), &asked);
  EXPECT_EQ(d.best, 0);
  EXPECT_NEAR(d.confidence, 22.0 / 31, kExact);
}

TEST_F(FusionToy, SingleEventStateRunsNothing) {
  const FusionModel f = Make(80);
  const int g8 = task().StateIndex("g8");
  ASSERT_EQ(task().Admissible(g8).size(), 1u);
  int calls = 0;
  const MonitorAnswer a = Says(0, 1);
  const Decision d = f.Decide({PolicyKind::kController}, g8, [&](int) -> const MonitorAnswer& {
    ++calls;
    return a;
  });
  EXPECT_EQ(calls, 0);
  EXPECT_EQ(d.best, 0);
}

TEST_F(FusionToy, UncalibratedStateFallsBackToProduct) {
  const FusionModel f = Make(80);
  const int g1 = task().StateIndex("g1");  // three events, no held-out window
  ASSERT_EQ(task().Admissible(g1).size(), 3u);
  MonitorAnswer a = Says(2, 1), b = Says(2, 10);
  a.log_scores = {-3, -2, 0};
  b.log_scores = {-1, -2, 0};
  const Decision d = f.Decide({PolicyKind::kController}, g1,
                              [&](int m) -> const MonitorAnswer& { return m == 0 ? a : b; });
  EXPECT_EQ(d.best, 2);
  EXPECT_EQ(d.ran, 0b11u);
}

TEST_F(FusionToy, JsonRoundTripAndValidation) {
  const FusionModel f = Make(80);
  const std::string j = f.ToJson();
  auto g = FusionModel::FromJson(j, task());
  ASSERT_TRUE(g.ok()) << g.status();
  EXPECT_EQ(g->ToJson(), j);
  EXPECT_NEAR(g->ExpectedCost(g2_), f.ExpectedCost(g2_), kExact);

  std::string bad = j;
  bad.replace(bad.find("\"version\":1"), 11, "\"version\":7");
  auto e = FusionModel::FromJson(bad, task());
  EXPECT_EQ(e.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(e.status().message().find("version"), std::string::npos);

  bad = j;
  const auto at = bad.find("\"lambda_us\":");
  ASSERT_NE(at, std::string::npos);
  bad.replace(at, bad.find(',', at) - at, "\"lambda_us\":-1");
  e = FusionModel::FromJson(bad, task());
  EXPECT_EQ(e.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(e.status().message().find("lambda_us"), std::string::npos);

  EXPECT_EQ(FusionModel::FromJson("[1]", task()).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST_F(FusionToy, BadCalibrationInputNamesTheField) {
  FusionOptions o;
  auto ex = examples_;
  ex[3].truth = 5;
  auto f = FusionModel::Calibrate(task(), {"A", "B"}, {1.0, 10.0}, ex, o);
  EXPECT_EQ(f.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(f.status().message().find("examples[3].truth"), std::string::npos);
  f = FusionModel::Calibrate(task(), {"A", "B"}, {1.0}, examples_, o);
  EXPECT_NE(f.status().message().find("cost_us.size"), std::string::npos);
  o.confidence_bins = 0;
  f = FusionModel::Calibrate(task(), {"A", "B"}, {1.0, 10.0}, examples_, o);
  EXPECT_NE(f.status().message().find("confidence_bins"), std::string::npos);
}

TEST(FusionSymbol, ConfidenceBinsSplitFromOneOverK) {
  MonitorAnswer a = Says(1, 0, 1.0 / 3);
  EXPECT_EQ(OutputSymbol(a, 3, 2), 1 + 1 * 2 + 0);
  a.confidence = 2.0 / 3 + 1e-6;  // just above the middle of [1/3, 1]
  EXPECT_EQ(OutputSymbol(a, 3, 2), 1 + 1 * 2 + 1);
  a.confidence = 1.0;
  EXPECT_EQ(OutputSymbol(a, 3, 2), 1 + 1 * 2 + 1);
  EXPECT_EQ(OutputSymbol(NoAnswer(0), 3, 2), 0);
}

// The controller behind the pipeline's Fusion interface: only the monitors it asks for run.
TEST_F(FusionToy, PolicyFusionIsSequentialInThePipelineInterface) {
  auto model = std::make_shared<const FusionModel>(Make(80));
  PolicyFusion ctl(model, {PolicyKind::kController});
  EXPECT_TRUE(ctl.sequential());
  EXPECT_EQ(ctl.name(), "controller");
  const std::vector<double> says1 = {-3.0, 0.0}, says0 = {0.0, -3.0};
  std::vector<MonitorAnswer> outs = {Output("A", says1), Output("B", says0)};
  std::vector<int> asked;
  std::vector<double> lp(2);
  FusedVerdict v;
  v.log_posterior = lp;
  ctl.Decide(
      g2_, 2,
      [&](int m) -> const MonitorAnswer& {
        asked.push_back(m);
        return outs[m];
      },
      v);
  EXPECT_EQ(asked, std::vector<int>({0}));
  EXPECT_EQ(v.best, 1);
  EXPECT_EQ(v.monitors_used, 1);
  EXPECT_NEAR(std::exp(v.log_posterior[1]), 9.0 / 11, kExact);
  // A misnamed output is "no answer": then B runs too.
  outs[0].name = "not_A";
  asked.clear();
  ctl.Decide(
      g2_, 2,
      [&](int m) -> const MonitorAnswer& {
        asked.push_back(m);
        return outs[m];
      },
      v);
  EXPECT_EQ(asked, std::vector<int>({0, 1}));
  EXPECT_EQ(v.best, 0);
  // Batch policies fuse in FuseInState.
  PolicyFusion cal(model, {PolicyKind::kCalibratedProduct});
  EXPECT_FALSE(cal.sequential());
  outs[0].name = "A";
  cal.FuseInState(g2_, outs, v);
  EXPECT_EQ(v.best, 0);  // A says 1 (9:2), B says 0 (1:11)
  EXPECT_NEAR(v.confidence, 22.0 / 31, kExact);
}

// The server's monitor set is alphabetical, the model's order is its calibration order: Create
// maps them by name, once.
TEST_F(FusionToy, PolicyFusionMapsTheSetOrderOntoTheModelOrder) {
  auto model = std::make_shared<const FusionModel>(Make(80));  // monitors A, B
  const std::vector<std::string> set = {"B", "A"};             // the pipeline's order
  auto ctl = PolicyFusion::Create(model, {PolicyKind::kController}, set);
  ASSERT_TRUE(ctl.ok()) << ctl.status();
  EXPECT_EQ(ctl->set_index(), std::vector<int>({1, 0}));
  const std::vector<double> says1 = {-3.0, 0.0}, says0 = {0.0, -3.0};
  // Set index 0 is B, 1 is A.
  std::vector<MonitorAnswer> outs = {Output("B", says0), Output("A", says1)};
  std::vector<int> asked;
  FusedVerdict v;
  v.log_posterior.assign(2, 0.0);
  ctl->Decide(
      g2_, 2,
      [&](int i) -> const MonitorAnswer& {
        asked.push_back(i);
        return outs[i];
      },
      v);
  EXPECT_EQ(asked, std::vector<int>({1}));  // the model's A (cheap, first) is the set's 1
  EXPECT_EQ(v.best, 1);
  EXPECT_EQ(v.monitors_used, 1);
  EXPECT_NEAR(std::exp(v.log_posterior[1]), 9.0 / 11, kExact);
  // Batch policy through the same mapping: A says 1 (9:2), B says 0 (1:11) → 0, as in the
  // model-order test above.
  auto cal = PolicyFusion::Create(model, {PolicyKind::kCalibratedProduct}, set);
  ASSERT_TRUE(cal.ok()) << cal.status();
  cal->FuseInState(g2_, outs, v);
  EXPECT_EQ(v.best, 0);
  EXPECT_NEAR(v.confidence, 22.0 / 31, kExact);
  // A pipeline with fewer monitors than the mapping expects: the missing one is "no answer".
  asked.clear();
  ctl->Decide(
      g2_, 1,
      [&](int i) -> const MonitorAnswer& {
        asked.push_back(i);
        return outs[i];
      },
      v);
  EXPECT_EQ(asked, std::vector<int>({0}));  // A (set index 1) is absent, so B runs
  EXPECT_EQ(v.best, 0);
}

TEST_F(FusionToy, PolicyFusionRejectsMonitorSetsThatDoNotMatchTheModel) {
  auto model = std::make_shared<const FusionModel>(Make(80));
  const std::vector<std::string> extra = {"A", "B", "energy"};
  auto a = PolicyFusion::Create(model, {PolicyKind::kController}, extra);
  ASSERT_FALSE(a.ok());
  EXPECT_EQ(a.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(a.status().message().find("'energy'"), std::string::npos) << a.status();
  const std::vector<std::string> missing = {"B"};
  auto b = PolicyFusion::Create(model, {PolicyKind::kController}, missing);
  ASSERT_FALSE(b.ok());
  EXPECT_EQ(b.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(b.status().message().find("'A'"), std::string::npos) << b.status();
  auto c = PolicyFusion::Create(nullptr, {PolicyKind::kController}, missing);
  EXPECT_EQ(c.status().code(), absl::StatusCode::kInvalidArgument);
}

TEST_F(FusionToy, ParsePolicyKnowsEveryNameAndNamesABadOne) {
  const FusionModel model = Make(80);
  for (const Policy& p : model.Policies()) {
    auto q = ParsePolicy(p.Name(model.monitors()), model.monitors());
    ASSERT_TRUE(q.ok()) << q.status();
    EXPECT_EQ(q->kind, p.kind);
    EXPECT_EQ(q->monitor, p.monitor);
  }
  auto bad = ParsePolicy("controler", model.monitors());
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("policy = 'controler'"), std::string::npos) << bad.status();
}

// The answers are read where the pipeline keeps them: no copy and no conversion, even for the
// largest admissible set; a misnamed answer is "no answer" in the batch path too.
TEST_F(FusionToy, AnswersAreReadInPlaceWithoutAllocating) {
  auto model = std::make_shared<const FusionModel>(Make(80));
  PolicyFusion f(model, {PolicyKind::kCalibratedProduct});
  std::vector<double> scores(model->max_admissible_size(), -2.0);
  scores[0] = 0.0;
  const std::vector<double> says1 = {-3.0, 0.0}, says0 = {0.0, -3.0};
  std::vector<MonitorAnswer> outs = {Output("not_A", says1), Output("B", says0)};
  FusedVerdict v;
  v.log_posterior.assign(2, 0.0);
  g_allocations = 0;
  g_counting = true;
  f.FuseInState(g2_, outs, v);
  g_counting = false;
  EXPECT_EQ(g_allocations, 0);
  EXPECT_EQ(v.best, 0);  // B alone: A's answer is misnamed, so "no answer" (2:2, no evidence)
  EXPECT_NEAR(v.confidence, 11.0 / 12, kExact);
  const MonitorAnswer wide = Output("A", scores);
  EXPECT_TRUE(wide.ok());
  EXPECT_EQ(wide.best, 0);
  EXPECT_EQ(wide.log_scores.size(), scores.size());
}

// The hot path of a verdict: deciding, sequential or batch, allocates nothing once the instance
// exists (the std::function and the verdict buffer are the caller's).
TEST_F(FusionToy, PolicyDecisionsDoNotAllocate) {
  auto model = std::make_shared<const FusionModel>(Make(200));  // λ = 200: A then B
  const std::vector<double> says1 = {-3.0, 0.0}, says0 = {0.0, -3.0};
  const std::vector<MonitorAnswer> outs = {Output("A", says1), Output("B", says0)};
  const std::function<const MonitorAnswer&(int)> run = [&](int m) -> const MonitorAnswer& {
    return outs[m];
  };
  FusedVerdict v;
  v.log_posterior.assign(2, 0.0);
  for (const Policy& p : model->Policies()) {
    PolicyFusion f(model, p);
    g_allocations = 0;
    g_counting = true;
    if (f.sequential()) {
      f.Decide(g2_, 2, run, v);
    } else {
      f.FuseInState(g2_, outs, v);
    }
    g_counting = false;
    EXPECT_EQ(g_allocations, 0) << p.Name(model->monitors());
    EXPECT_GE(v.best, 0) << p.Name(model->monitors());
  }
  // A copy decides without allocating too (it shares the immutable model).
  const PolicyFusion original(model, {PolicyKind::kController});
  const PolicyFusion copy(original);
  g_allocations = 0;
  g_counting = true;
  copy.Decide(g2_, 2, run, v);
  g_counting = false;
  EXPECT_EQ(g_allocations, 0);
  // The controller ran both here (λ = 200), so the grid lookups were exercised too.
  PolicyFusion ctl(model, {PolicyKind::kController});
  ctl.Decide(g2_, 2, run, v);
  EXPECT_EQ(v.monitors_used, 2);
}

// The costs the model runs on: the measured mean of each monitor's compute over the windows, or
// the pinned ones of FusionOptions::cost_us whatever the windows measured (a loaded machine must
// not move the controller's decisions).
TEST_F(FusionToy, CalibrationCostsAreMeasuredUnlessPinned) {
  std::vector<LabelledWindow> windows;
  std::vector<std::vector<MonitorAnswer>> answers(2);
  for (const CalibrationExample& ex : examples_) {
    LabelledWindow w;
    w.event = task().Admissible(g2_)[ex.truth];
    windows.push_back(w);
    answers[0].push_back(ex.answers[0]);
    answers[1].push_back(ex.answers[1]);
  }
  answers[1][0].compute_ns = 30'000;  // one slow window: B's mean is (19 · 10 + 30) / 20 µs
  FusionOptions o;
  auto measured = CalibrateFusion(task(), {"A", "B"}, answers, windows, o);
  ASSERT_TRUE(measured.ok()) << measured.status();
  EXPECT_DOUBLE_EQ(measured->cost_us[0], 1.0);
  EXPECT_DOUBLE_EQ(measured->cost_us[1], 11.0);
  o.cost_us = {2.0, 7.0};
  auto pinned = CalibrateFusion(task(), {"A", "B"}, answers, windows, o);
  ASSERT_TRUE(pinned.ok()) << pinned.status();
  EXPECT_EQ(pinned->cost_us, (std::vector<double>{2.0, 7.0}));
  EXPECT_EQ(pinned->model.cost_us(), (std::vector<double>{2.0, 7.0}));
  o.cost_us = {0.0, 7.0};  // A measured
  auto partly = CalibrateFusion(task(), {"A", "B"}, answers, windows, o);
  ASSERT_TRUE(partly.ok()) << partly.status();
  EXPECT_EQ(partly->cost_us, (std::vector<double>{1.0, 7.0}));
  o.cost_us = {2.0};
  EXPECT_EQ(CalibrateFusion(task(), {"A", "B"}, answers, windows, o).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace pmon
