// The cost of the standalone monitor's per-event bookkeeping on the L-shaped task (11 states,
// 25 events): one belief update (forward filter with false-alarm and missed-event branches,
// belief/), top-3 and entropy, and one novelty score (novelty/). Target (issue 15): the belief
// update ≤ 5 µs per event. Run: build/bin/belief_bench
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "pmon/belief/belief_tracker.h"
#include "pmon/novelty/novelty.h"

namespace {

pmon::TaskModel LShape() {
  auto t = pmon::TaskModel::FromTextFile(std::string(PMON_SOURCE_DIR) +
                                         "/tasks/l_shape_planar.textproto");
  if (!t.ok()) std::abort();
  return *t;
}

// Random log-likelihoods, refreshed per iteration from a pregenerated pool (no RNG in the loop).
std::vector<std::vector<double>> Pool(int events, int n) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g(-50.0, 10.0);
  std::vector<std::vector<double>> pool(n, std::vector<double>(events));
  for (auto& v : pool)
    for (auto& x : v) x = g(rng);
  return pool;
}

void BM_BeliefUpdate(benchmark::State& state) {
  const auto task = LShape();
  auto t = pmon::belief::BeliefTracker::Create(task, {.p_false_alarm = 0.02, .p_missed = 0.01});
  if (!t.ok()) std::abort();
  const auto pool = Pool(task.num_events(), 256);
  std::size_t i = 0;
  for (auto _ : state) {
    const bool ok = t->Update(pool[i++ & 255], -55.0);
    benchmark::DoNotOptimize(ok);
    benchmark::DoNotOptimize(t->HardState());
  }
}
BENCHMARK(BM_BeliefUpdate);

void BM_BeliefUpdateTopKEntropy(benchmark::State& state) {
  const auto task = LShape();
  auto t = pmon::belief::BeliefTracker::Create(task, {.p_false_alarm = 0.02, .p_missed = 0.01});
  if (!t.ok()) std::abort();
  const auto pool = Pool(task.num_events(), 256);
  pmon::belief::StateProbability top[3];
  std::size_t i = 0;
  for (auto _ : state) {
    t->Update(pool[i++ & 255], -55.0);
    benchmark::DoNotOptimize(t->TopK(top));
    benchmark::DoNotOptimize(t->EntropyBits());
  }
}
BENCHMARK(BM_BeliefUpdateTopKEntropy);

void BM_NoveltyScore(benchmark::State& state) {
  // 500 calibration windows (20 per event), then a 3-event admissible set per window.
  std::mt19937_64 rng(11);
  std::normal_distribution<double> g(-50.0, 10.0);
  std::vector<int> ev;
  std::vector<double> sc;
  for (int e = 0; e < 25; ++e)
    for (int k = 0; k < 20; ++k) {
      ev.push_back(e);
      sc.push_back(g(rng));
    }
  auto m = pmon::novelty::NoveltyModel::Fit(ev, sc, 25);
  if (!m.ok()) std::abort();
  const std::vector<int> adm = {8, 9, 10};
  const auto pool = Pool(3, 256);
  std::size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(m->Score(adm, pool[i++ & 255]));
}
BENCHMARK(BM_NoveltyScore);

}  // namespace

BENCHMARK_MAIN();
