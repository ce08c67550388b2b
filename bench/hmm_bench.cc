// HMM benchmarks (issue 3, item 8). N = 7 states, D = 30, full covariance; one Baum–Welch
// iteration on data sampled from a known HMM:
//   (a) 500 sequences × T = 4, (b) 200 × T = 500, (c) 20 × T = 4,
// and the recognition hot path: spectral features of one 256-sample window plus scoring all 25
// event models (through the real plugin, loaded by PluginLoader).
// Before the timings it prints the (c) check: after training on 20 × T = 4, are the covariances
// finite and positive definite, and is the held-out log-likelihood (fresh data from the
// generating model) better than the initial model's — for each covariance choice.
//
//   build/bin/hmm_bench --benchmark_min_time=2
//
// The timed step excludes BaumWelch::Create (the one-time centring copy and workspace
// allocation for a data set); BM_Setup times it separately.
#include <benchmark/benchmark.h>

#include <Eigen/Cholesky>
#include <cstdio>
#include <numeric>
#include <random>

#include "pmon/framework/features.h"
#include "pmon/framework/plugin_loader.h"
#include "pmon/framework/task_model.h"
#include "pmon/hmm/baum_welch.h"
#include "pmon/hmm/init.h"

namespace pmon::hmm {
namespace {

constexpr int kStates = 7, kDim = 30;

Matrix RandomSpd(std::mt19937_64& rng, int d) {
  std::normal_distribution<double> n(0.0, 1.0);
  Matrix a(d, d);
  for (int i = 0; i < d; ++i)
    for (int k = 0; k < d; ++k) a(i, k) = n(rng);
  return a * a.transpose() / d + 0.5 * Matrix::Identity(d, d);
}

// A known 7-state model: the paper's topology, or ergodic with heavy self-transitions.
GaussianHmm Truth(bool paper, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  GaussianHmm m = paper ? PaperTopology() : Ergodic(kStates);
  if (!paper) {
    for (int i = 0; i < kStates; ++i) {
      for (int j = 0; j < kStates; ++j) m.transitions(i, j) = (i == j ? 5.0 : 0.0) + u(rng);
      m.transitions.row(i) /= m.transitions.row(i).sum();
    }
  }
  for (int j = 0; j < kStates; ++j) {
    Vector mu(kDim);
    for (int i = 0; i < kDim; ++i) mu[i] = 1.5 * n(rng);
    m.means.push_back(mu);
    m.covariances.push_back(RandomSpd(rng, kDim));
  }
  return m;
}

GaussianHmm Initial(const SequenceSet& data, bool paper, const TrainOptions& o) {
  return paper ? *InitPaper(PaperTopology(), data, o) : *InitSegments(Ergodic(kStates), data, o);
}

void BM_EmIteration(benchmark::State& state) {
  const int sequences = static_cast<int>(state.range(0));
  const int length = static_cast<int>(state.range(1));
  const int threads = static_cast<int>(state.range(2));
  const SequenceSet data = Sample(Truth(false, 1), sequences, length, 2);
  TrainOptions o;
  o.threads = threads;
  o.covariance_floor = 0.0;  // plain ML full covariance
  const GaussianHmm init = Initial(data, false, o);
  auto bw = BaumWelch::Create(data, kDim, o);
  if (!bw.ok()) {
    state.SkipWithError(std::string(bw.status().message()).c_str());
    return;
  }
  double ll = 0;
  for (auto _ : state) {
    GaussianHmm m = init;
    auto r = bw->Step(m);
    if (!r.ok()) {
      state.SkipWithError(std::string(r.status().message()).c_str());
      return;
    }
    ll = r->log_likelihood;
    benchmark::DoNotOptimize(m.means[0].data());
  }
  state.counters["frames"] = static_cast<double>(sequences) * length;
  state.counters["loglik"] = ll;
}
// {sequences, T, threads}; threads 0 = both cores.
BENCHMARK(BM_EmIteration)
    ->Args({500, 4, 0})
    ->Args({200, 500, 0})
    ->Args({20, 4, 0})
    ->Args({500, 4, 1})
    ->Args({200, 500, 1})
    ->ArgNames({"seqs", "T", "threads"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_Setup(benchmark::State& state) {
  const SequenceSet data = Sample(Truth(false, 1), 200, 500, 2);
  for (auto _ : state) {
    auto bw = BaumWelch::Create(data, kDim, TrainOptions{});
    benchmark::DoNotOptimize(bw.ok());
  }
}
BENCHMARK(BM_Setup)->Unit(benchmark::kMillisecond)->UseRealTime();

// Features of one window + all 25 event models scored through the loaded plugin.
void BM_FeaturesAndScore25(benchmark::State& state) {
  auto task =
      TaskModel::FromTextFile(std::string(PMON_SOURCE_DIR) + "/tasks/l_shape_planar.textproto");
  if (!task.ok()) {
    state.SkipWithError(std::string(task.status().message()).c_str());
    return;
  }
  auto stage = SpectralFeatureStage::Create(SpectralConfig{});
  if (!stage.ok()) {
    state.SkipWithError(std::string(stage.status().message()).c_str());
    return;
  }
  const int t_frames = (*stage)->frames(), d = (*stage)->dim();
  PluginLoader loader({PMON_HMM_PLUGIN_DIR});
  auto plugin = loader.LoadByName("hmm");
  if (!plugin.ok() || !plugin->plugin->Configure("{}", *task).ok()) {
    state.SkipWithError("cannot load/configure the hmm plugin");
    return;
  }
  // Train all 25 events on 20 feature sequences each, sampled from 25 distinct known HMMs.
  const int events = task->num_events();
  std::vector<std::vector<double>> store;
  std::vector<LabelledWindow> windows;
  for (int e = 0; e < events; ++e) {
    const SequenceSet s = Sample(Truth(true, 100 + e), 20, t_frames, 200 + e);
    for (int k = 0; k < s.size(); ++k) {
      const double* p = s.frames.col(s.offsets[k]).data();
      store.emplace_back(p, p + t_frames * d);
    }
  }
  for (std::size_t i = 0; i < store.size(); ++i) {
    LabelledWindow w;
    w.event = static_cast<int>(i / 20);
    w.window.features = {store[i].data(), t_frames, d};
    windows.push_back(w);
  }
  auto trained = plugin->plugin->Train({windows});
  if (!trained.ok()) {
    state.SkipWithError(std::string(trained.status().message()).c_str());
    return;
  }
  // A 256-sample window; the values only need to be finite (feature and scoring cost do not
  // depend on them): seeded noise around a contact force.
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<pmon::Sample> samples((*stage)->samples_before() + (*stage)->samples_needed());
  for (std::size_t i = 0; i < samples.size(); ++i) {
    samples[i].stamp_ns = static_cast<std::int64_t>(i) * 2'000'000;
    samples[i].wrench = {10 + n(rng),  5 + n(rng),   -20 + n(rng),
                         0.1 * n(rng), 0.1 * n(rng), 1 + 0.1 * n(rng)};
  }
  std::vector<double> features(t_frames * d), scores(events);
  std::vector<int> admissible(events);
  std::iota(admissible.begin(), admissible.end(), 0);
  EventWindow window;
  window.samples = samples;
  window.sample_rate_hz = 500.0;
  window.features = {features.data(), t_frames, d};
  std::int64_t compute_ns = 0;
  for (auto _ : state) {
    (*stage)->Compute(samples, features);
    Recognition r{scores};
    if (plugin->plugin->Recognize(window, admissible, r) != RecognizeCode::kOk) {
      state.SkipWithError("Recognize failed");
      return;
    }
    compute_ns = r.compute_ns;
    benchmark::DoNotOptimize(r.best);
  }
  state.counters["recognize_ns"] = static_cast<double>(compute_ns);
}
BENCHMARK(BM_FeaturesAndScore25)->Unit(benchmark::kMicrosecond);

bool PositiveDefinite(const GaussianHmm& m) {
  for (const Matrix& c : m.covariances) {
    if (!c.allFinite()) return false;
    Eigen::LLT<Matrix> llt(c);
    if (llt.info() != Eigen::Success || !(llt.matrixLLT().diagonal().minCoeff() > 0)) return false;
  }
  return true;
}

// (c): 20 × T = 4 training, held-out 2000 × T = 4, for each covariance choice.
void PaperSizeCheck() {
  struct Choice {
    const char* name;
    TrainOptions o;
  };
  std::vector<Choice> choices;
  auto add = [&](const char* name, CovarianceKind k, double shrink, double floor,
                 double prior = 0.0) {
    TrainOptions o;
    o.prior_frames = prior;
    o.covariance = k;
    o.shrinkage = shrink;
    o.covariance_floor = floor;
    o.max_iterations = 100;
    o.tolerance = 1e-4;
    choices.push_back({name, o});
  };
  add("full (plain ML)", CovarianceKind::kFull, 0.0, 0.0);
  add("diagonal + floor 1e-3", CovarianceKind::kDiagonal, 0.0, 1e-3);
  add("floor 1e-3", CovarianceKind::kFull, 0.0, 1e-3);
  add("floor 1e-1", CovarianceKind::kFull, 0.0, 1e-1);
  add("shrinkage 0.1 + floor 1e-3", CovarianceKind::kFull, 0.1, 1e-3);
  add("shrinkage 0.3 + floor 1e-3", CovarianceKind::kFull, 0.3, 1e-3);
  add("shrinkage 0.5 + floor 1e-3", CovarianceKind::kFull, 0.5, 1e-3);
  add("prior 10 frames", CovarianceKind::kFull, 0.0, 0.0, 10);
  add("prior 30 frames", CovarianceKind::kFull, 0.0, 0.0, 30);
  add("prior 100 frames", CovarianceKind::kFull, 0.0, 0.0, 100);
  add("prior 300 frames", CovarianceKind::kFull, 0.0, 0.0, 300);
  add("diagonal + prior 10", CovarianceKind::kDiagonal, 0.0, 0.0, 10);
  add("diagonal + prior 30", CovarianceKind::kDiagonal, 0.0, 0.0, 30);
  add("prior 30 + shrinkage 0.3", CovarianceKind::kFull, 0.3, 0.0, 30);
  add("prior 100 + shrinkage 0.3", CovarianceKind::kFull, 0.3, 0.0, 100);
  add("plugin default: prior 30 + shrinkage 0.3 + floor 1e-3", CovarianceKind::kFull, 0.3, 1e-3,
      30);
  std::printf("(c) 20 x T=4 training, N=7, D=30; held-out 2000 x T=4 from the generating model\n");
  for (bool paper : {true, false}) {
    const GaussianHmm truth = Truth(paper, paper ? 11 : 1);
    const SequenceSet train = Sample(truth, 20, 4, 12);
    const SequenceSet held = Sample(truth, 2000, 4, 13);
    const double truth_ll = CompiledHmm::Compile(truth)->TotalLogLikelihood(held, 0) / held.size();
    std::printf("  generating model: %s topology; its held-out loglik/seq %.2f\n",
                paper ? "paper" : "ergodic", truth_ll);
    for (const Choice& c : choices) {
      GaussianHmm m = Initial(train, paper, c.o);
      auto init_c = CompiledHmm::Compile(m);
      const double init_ll =
          init_c.ok() ? init_c->TotalLogLikelihood(held, 0) / held.size() : kNegInf;
      auto bw = BaumWelch::Create(train, kDim, c.o);
      auto s = bw->Fit(m);
      if (!s.ok()) {
        std::printf("  %-52s FAILED: %s\n", c.name, std::string(s.status().message()).c_str());
        continue;
      }
      auto fc = CompiledHmm::Compile(m);
      const double ll = fc.ok() ? fc->TotalLogLikelihood(held, 0) / held.size() : kNegInf;
      std::printf(
          "  %-52s iterations %3zu  PD %s  held-out loglik/seq initial %.2f -> trained %.2f  %s\n",
          c.name, s->iterations.size(), PositiveDefinite(m) ? "yes" : "NO", init_ll, ll,
          std::isfinite(ll) && ll > init_ll ? "BETTER" : "not better");
    }
  }
  std::fflush(stdout);
}

}  // namespace
}  // namespace pmon::hmm

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  std::printf("Baum-Welch kernels: %s\n", pmon::hmm::KernelIsa());
  pmon::hmm::PaperSizeCheck();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
