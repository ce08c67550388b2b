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
#include "pmon/belief/window_belief.h"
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

// What a Monitor stream adds per window (belief/window_belief.h): the extra states, the
// likelihoods from the fused verdicts of the hard state and the extra ones, each with the novelty
// of three monitors (500 calibration windows), the filter update, top-3 and entropy. Arg 1: with
// a no-change model (L_none from the window's shortfall, novelty/no_change.h).
void BM_WindowBeliefUpdate(benchmark::State& state) {
  const auto task = LShape();
  std::mt19937_64 rng(13);
  std::normal_distribution<double> g(-50.0, 10.0);
  const std::vector<std::string> names = {"energy", "hmm", "qualitative"};
  std::vector<std::vector<pmon::MonitorAnswer>> answers(3);
  std::vector<int> cal_state, cal_event;
  auto answer = [&](const std::string& name, int k) {
    pmon::MonitorAnswer a;
    a.name = name;
    a.code = pmon::RecognizeCode::kOk;
    for (int i = 0; i < k; ++i) a.log_scores.push_back(g(rng));
    a.best = 0;
    a.confidence = 1.0;
    return a;
  };
  for (int e = 0; e < task.num_events(); ++e)
    for (int i = 0; i < 20; ++i) {
      const int s = task.event_from(e);
      for (int m = 0; m < 3; ++m)
        answers[m].push_back(answer(names[m], static_cast<int>(task.Admissible(s).size())));
      cal_state.push_back(s);
      cal_event.push_back(e);
    }
  auto nov = pmon::novelty::MonitorNovelty::Fit(task, names, answers, cal_state, cal_event);
  if (!nov.ok()) std::abort();
  auto wb = pmon::belief::WindowBelief::Create(task, {});
  if (!wb.ok()) std::abort();
  wb->SetNovelty(std::make_shared<const pmon::novelty::MonitorNovelty>(*std::move(nov)));
  if (state.range(0) == 1) {
    std::vector<double> none, event;
    std::exponential_distribution<double> z(0.05);
    for (int i = 0; i < 100; ++i) {
      none.push_back(z(rng));
      event.push_back(z(rng) / 10);
    }
    auto nc = pmon::novelty::NoChangeModel::Fit(none, event);
    if (!nc.ok()) std::abort();
    wb->SetNoChange(std::make_shared<const pmon::novelty::NoChangeModel>(*std::move(nc)));
  }
  // One scored verdict per state (K fused log-posteriors, three monitors' answers).
  std::vector<pmon::PipelineVerdict> per_state(task.num_states());
  for (int s = 0; s < task.num_states(); ++s) {
    const int k = static_cast<int>(task.Admissible(s).size());
    auto& v = per_state[s];
    v.from_state = s;
    v.fused.log_posterior.assign(k, -std::log(std::max(k, 1)));
    v.fused.best = k > 0 ? 0 : -1;
    for (int m = 0; m < 3; ++m) v.monitors.push_back(answer(names[m], k));
  }
  std::vector<pmon::PipelineVerdict> extra(task.num_states());
  int at = task.initial_state();
  for (auto _ : state) {
    const auto es = wb->ExtraStates(at);
    state.PauseTiming();  // the copies stand in for the pipeline's scoring (not timed)
    for (std::size_t i = 0; i < es.size(); ++i) extra[i] = per_state[es[i]];
    state.ResumeTiming();
    pmon::PipelineVerdict& v = per_state[at];
    at = wb->Update(v, std::span<const pmon::PipelineVerdict>(extra.data(), es.size()));
    if (task.Admissible(at).empty()) {
      wb->SetCertain(task.initial_state());
      at = task.initial_state();
    }
  }
}
BENCHMARK(BM_WindowBeliefUpdate)->Arg(0)->Arg(1);

}  // namespace

BENCHMARK_MAIN();
