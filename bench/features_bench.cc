// The monitor's hot path per window for each shipped feature stage: Compute (features of one
// window, pre-trigger samples included) + the hmm plugin's Recognize over all 25 events of the
// L-shape task. The plugin is trained (its validated configuration, floor 0.1) on 20 windows
// per event of seeded synthetic wrench signals — a contact force level per event plus white
// noise and a decaying 40 Hz ring — so the models have the stage's real dimension; scoring cost
// does not depend on the values. Budget (#16): features + 25 models <= 50 us.
#include <benchmark/benchmark.h>

#include <cmath>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "pmon/framework/features.h"
#include "pmon/framework/plugin_loader.h"
#include "pmon/framework/task_model.h"

namespace {

using namespace pmon;

struct Stage {
  const char* name;
  const char* json;
};
// The features of eval/configs/paper.json, the previous sim_default.json, and the #16 default.
constexpr Stage kStages[] = {
    {"paper", R"({"type":"spectral","window":64,"windows":4,"channels":["fx","fy","tz"]})"},
    {"spectral5",
     R"({"type":"spectral","window":64,"windows":4,"channels":["fx","fy","tx","ty","tz"]})"},
    {"spectral5_minus_noise_level",
     R"({"type":"spectral","window_s":0.128,"windows":4,"channels":["fx","fy","tx","ty","tz"],
         "scale":"log_minus_noise","with_level":true})"},
    {"level5", R"({"type":"level","window_s":0.128,"windows":4,
                   "channels":["fx","fy","tx","ty","tz"]})"},
    {"level5_w32x8", R"({"type":"level","window_s":0.064,"windows":8,
                         "channels":["fx","fy","tx","ty","tz"]})"},
};

std::vector<Sample> Signal(int n, int before, int event, std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<Sample> s(n);
  for (int i = 0; i < n; ++i) {
    const double t = (i - before) / 500.0;
    const double ring = i >= before ? std::exp(-t / 0.05) * std::sin(2 * M_PI * 40 * t) : 0.0;
    for (int a = 0; a < kWrenchAxes; ++a) {
      const double level = (i >= before ? 1.0 + 0.3 * ((event + a) % 7) : 1.0) * (a < 3 ? 5 : 0.2);
      s[i].wrench[a] = level + (a < 3 ? 0.08 : 0.004) * g(rng) + ring * (a < 3 ? 2 : 0.1);
    }
    s[i].stamp_ns = static_cast<std::int64_t>(i) * 2'000'000;
  }
  return s;
}

void BM_FeaturesAndScore25(benchmark::State& state) {
  const Stage& st = kStages[state.range(0)];
  state.SetLabel(st.name);
  auto task =
      TaskModel::FromTextFile(std::string(PMON_SOURCE_DIR) + "/tasks/l_shape_planar.textproto");
  auto stage = MakeFeatureStage(st.json, 500.0);
  if (!task.ok() || !stage.ok()) {
    state.SkipWithError("task or stage");
    return;
  }
  const int before = (*stage)->samples_before(), n = before + (*stage)->samples_needed();
  const int frames = (*stage)->frames(), dim = (*stage)->dim();
  PluginLoader loader({PMON_HMM_PLUGIN_DIR});
  auto plugin = loader.LoadByName("hmm");
  if (!plugin.ok() ||
      !plugin->plugin->Configure(R"({"covariance":"floor","covariance_floor":0.1})", *task).ok()) {
    state.SkipWithError("cannot load/configure the hmm plugin");
    return;
  }
  std::mt19937_64 rng(5);
  const int events = task->num_events();
  std::vector<std::vector<Sample>> samples;
  std::vector<FeatureMatrix> feats;
  samples.reserve(events * 20);
  feats.reserve(events * 20);
  std::vector<LabelledWindow> windows;
  for (int e = 0; e < events; ++e) {
    for (int k = 0; k < 20; ++k) {
      samples.push_back(Signal(n, before, e, rng));
      feats.push_back((*stage)->Compute(samples.back()));
      LabelledWindow w;
      w.event = e;
      w.window.samples = samples.back();
      w.window.onset_index = before;
      w.window.sample_rate_hz = 500.0;
      w.window.features = feats.back().view();
      windows.push_back(w);
    }
  }
  auto trained = plugin->plugin->Train({windows});
  if (!trained.ok()) {
    state.SkipWithError(std::string(trained.status().message()).c_str());
    return;
  }
  const std::vector<Sample> probe = Signal(n, before, 3, rng);
  std::vector<double> features(static_cast<std::size_t>(frames) * dim), scores(events);
  std::vector<int> admissible(events);
  std::iota(admissible.begin(), admissible.end(), 0);
  EventWindow window;
  window.samples = probe;
  window.onset_index = before;
  window.sample_rate_hz = 500.0;
  window.features = {features.data(), frames, dim};
  for (auto _ : state) {
    (*stage)->Compute(probe, features);
    Recognition r{scores};
    if (plugin->plugin->Recognize(window, admissible, r) != RecognizeCode::kOk) {
      state.SkipWithError("Recognize failed");
      return;
    }
    benchmark::DoNotOptimize(r.best);
  }
  state.counters["dim"] = dim;
}
BENCHMARK(BM_FeaturesAndScore25)
    ->DenseRange(0, std::size(kStages) - 1)
    ->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
