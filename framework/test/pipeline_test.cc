#include "pmon/framework/pipeline.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "pmon/framework/dataset.h"
#include "pmon/framework/plugin_loader.h"
#include "pmon/framework/uci.h"

namespace pmon {
namespace {

constexpr double kNegInf = -std::numeric_limits<double>::infinity();
// Log-domain sums of a handful of terms: exact to a few ulps of 1.
constexpr double kLogTol = 1e-12;

// A plugin's answer as the pipeline records it: its scores and, when it has one, its best.
MonitorAnswer Answer(std::string name, RecognizeCode code, std::span<const double> scores) {
  MonitorAnswer a;
  a.name = std::move(name);
  a.code = code;
  a.log_scores.assign(scores.begin(), scores.end());
  if (code == RecognizeCode::kOk) a.best = ArgmaxConfidence(scores, &a.confidence);
  return a;
}

TEST(ProductFusionTest, OneMonitorIsItsOwnVerdict) {
  const double s[3] = {-3.0, -1.0, -2.5};
  const MonitorAnswer o = Answer("a", RecognizeCode::kOk, s);
  FusedVerdict v;
  v.log_posterior.resize(3);
  ProductFusion().Fuse({&o, 1}, v);
  double conf = 0;
  EXPECT_EQ(v.best, ArgmaxConfidence(s, &conf));
  EXPECT_NEAR(v.confidence, conf, kLogTol);
  EXPECT_EQ(v.monitors_used, 1);
}

TEST(ProductFusionTest, MultipliesNormalisedPosteriors) {
  // A = (0.5, 0.25, 0.25) scaled by e^-7, B = (0.2, 0.6, 0.2) scaled by e^3: the scale cancels in
  // the normalisation. Product ∝ (0.1, 0.15, 0.05) → (1/3, 1/2, 1/6).
  const double a[3] = {std::log(0.5) - 7, std::log(0.25) - 7, std::log(0.25) - 7};
  const double b[3] = {std::log(0.2) + 3, std::log(0.6) + 3, std::log(0.2) + 3};
  const double broken[3] = {0, 0, 0};
  const MonitorAnswer o[3] = {Answer("a", RecognizeCode::kOk, a),
                              Answer("b", RecognizeCode::kOk, b),
                              Answer("c", RecognizeCode::kInternal, broken)};
  FusedVerdict v;
  v.log_posterior.resize(3);
  ProductFusion().Fuse(o, v);
  EXPECT_EQ(v.best, 1);
  EXPECT_EQ(v.monitors_used, 2);
  EXPECT_NEAR(v.confidence, 0.5, kLogTol);
  EXPECT_NEAR(v.log_posterior[0], std::log(1.0 / 3), kLogTol);
  EXPECT_NEAR(v.log_posterior[2], std::log(1.0 / 6), kLogTol);
}

TEST(ProductFusionTest, NoUsableMonitorNoVerdict) {
  const double none[2] = {kNegInf, kNegInf};
  const MonitorAnswer o = Answer("a", RecognizeCode::kOk, none);
  FusedVerdict v;
  v.log_posterior.resize(2);
  ProductFusion().Fuse({&o, 1}, v);
  EXPECT_EQ(v.best, -1);
  EXPECT_EQ(v.monitors_used, 0);
}

TEST(ParseDetectorConfigTest, NamesBadKeys) {
  auto c = ParseDetectorConfig(R"({"delta_f": 3.5, "pretrigger_samples": 8, "channel_y": "tz"})",
                               DetectorConfig{});
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->delta_f, 3.5);
  EXPECT_EQ(c->pretrigger_samples, 8);
  EXPECT_EQ(c->channel_y, kTz);
  auto bad = ParseDetectorConfig(R"({"delta_ff": 1})", DetectorConfig{});
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("detector.delta_ff"), std::string::npos);
  auto neg = ParseDetectorConfig(R"({"holdoff_samples": "x"})", DetectorConfig{});
  EXPECT_NE(neg.status().message().find("detector.holdoff_samples"), std::string::npos);
}

// Recorded data: UCI "Robot Execution Failures" lp1 (CC BY 4.0, Seabra Lopes & Camarinha-Matos),
// 88 windows of 15 F/T samples over 315 ms after a failure on an approach to grasp, read with the
// framework's ParseUciFile (pmon/framework/uci.h).

constexpr std::int64_t kUciPeriodNs = 21'000'000;  // 315 ms / 15 samples
constexpr double kUciRateHz = 1e9 / kUciPeriodNs;

class PipelineTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto uci = ParseUciFile(std::string(PMON_SOURCE_DIR) +
                            "/../shared/data/uci-robot-execution-failures/lp1.data");
    ASSERT_TRUE(uci.ok()) << uci.status();
    uci_ = std::move(*uci);
    ASSERT_EQ(uci_.size(), 88u);
    auto t = TaskModel::FromTextFile(std::string(PMON_SOURCE_DIR) + "/tasks/uci_lp1.textproto");
    ASSERT_TRUE(t.ok()) << t.status();
    task_ = std::make_unique<TaskModel>(*t);
    // The stream: every window of lp1 back to back, as one 47.6 Hz record.
    for (const auto& w : uci_) {
      for (const auto& v : w.values) {
        Sample s;
        s.stamp_ns = static_cast<std::int64_t>(stream_.size() + 1) * kUciPeriodNs;
        for (int a = 0; a < kUciChannels; ++a) s.wrench[a] = v[a];
        stream_.push_back(s);
      }
    }
    // Train the centroid monitor on the windows (onset 0, raw features of all 15 samples).
    Dataset d;
    for (int k = 0; k < task_->num_events(); ++k) d.header.add_event_names(task_->event(k).name());
    d.header.set_sample_rate_hz(kUciRateHz);
    for (std::size_t i = 0; i < uci_.size(); ++i) {
      auto& ex = d.examples.emplace_back();
      ex.set_event(uci_[i].label);
      ex.set_id("lp1-" + std::to_string(i));
      std::vector<Sample> s(stream_.begin() + 15 * i, stream_.begin() + 15 * (i + 1));
      AppendSamples(s, ex.mutable_samples());
    }
    stage_ = MakeStage();
    auto ws = BuildWindows(d, *task_, *stage_);
    ASSERT_TRUE(ws.ok()) << ws.status();
    windows_ = std::move(*ws);
    PluginLoader loader({PMON_TEST_PLUGIN_DIR});
    for (const char* config : {"{}", R"({"throw_in_recognize": true})"}) {
      auto p = loader.LoadByName("centroid");
      ASSERT_TRUE(p.ok()) << p.status();
      ASSERT_TRUE(p->plugin->Configure(config, *task_).ok());
      ASSERT_TRUE(p->plugin->Train({windows_.windows}).ok());
      plugins_.push_back(p->plugin);
    }
    // Independent nearest centroid, for the expected verdicts.
    centroids_.assign(task_->num_events(), std::vector<double>(15 * 6, 0.0));
    std::vector<int> counts(task_->num_events(), 0);
    for (const auto& w : windows_.windows) {
      for (int i = 0; i < 15 * 6; ++i) centroids_[w.event][i] += w.window.features.data[i];
      ++counts[w.event];
    }
    for (int k = 0; k < task_->num_events(); ++k) {
      for (double& v : centroids_[k]) v /= counts[k];
    }
  }

  static std::unique_ptr<FeatureStage> MakeStage() {
    auto s = MakeFeatureStage(R"({"type":"raw","mode":"samples","frames":15})", kUciRateHz);
    EXPECT_TRUE(s.ok()) << s.status();
    return std::move(*s);
  }

  DetectorConfig Detector() const {
    DetectorConfig c;
    c.sample_rate_hz = kUciRateHz;
    c.delta_t_s = 1.0 / kUciRateHz;  // one sample
    c.delta_f = 20.0 * kUciRateHz;   // a step of 20 counts between samples
    c.holdoff_samples = 15;
    c.pretrigger_samples = 3;
    return c;
  }

  int Nearest(std::span<const Sample> from_onset) const {
    int best = -1;
    double top = std::numeric_limits<double>::infinity();
    for (int k = 0; k < task_->num_events(); ++k) {
      double d2 = 0;
      for (int i = 0; i < 15; ++i) {
        for (int a = 0; a < 6; ++a) {
          const double e = from_onset[i].wrench[a] - centroids_[k][i * 6 + a];
          d2 += e * e;
        }
      }
      if (d2 < top) top = d2, best = k;
    }
    return best;
  }

  std::vector<UciInstance> uci_;
  std::unique_ptr<TaskModel> task_;
  std::vector<Sample> stream_;
  std::unique_ptr<FeatureStage> stage_;
  WindowSet windows_;
  std::vector<std::shared_ptr<MonitorPlugin>> plugins_;
  std::vector<std::vector<double>> centroids_;
  ProductFusion fusion_;
};

TEST_F(PipelineTest, EachTriggerYieldsOneNoticeAndOneVerdict) {
  auto set = std::make_shared<MonitorSet>();
  set->monitors.push_back({"centroid", plugins_[0]});
  std::shared_ptr<const MonitorSet> current = set;
  auto p = Pipeline::Create(
      task_.get(), Detector(), MakeStage(), [&] { return current; }, &fusion_,
      task_->initial_state());
  ASSERT_TRUE(p.ok()) << p.status();

  // The detector alone over the same stream gives the expected triggers.
  EventDetector reference(Detector());
  std::vector<Trigger> expected;
  for (const Sample& s : stream_) {
    if (auto t = reference.Push(s)) expected.push_back(*t);
  }
  ASSERT_GT(expected.size(), 20u);

  std::vector<EventNotice> notices;
  std::vector<PipelineVerdict> verdicts;
  Pipeline::Sink sink{[&](const EventNotice& n) { notices.push_back(n); },
                      [&](PipelineVerdict&& v) {
                        verdicts.push_back(std::move(v));
                        ASSERT_TRUE((*p)->SetState(task_->initial_state()).ok());
                      }};
  // Batches of 25 samples, as a client would send them.
  for (std::size_t i = 0; i < stream_.size(); i += 25) {
    const std::size_t n = std::min<std::size_t>(25, stream_.size() - i);
    (*p)->Push(std::span(stream_).subspan(i, n), sink);
  }
  ASSERT_EQ(notices.size(), expected.size());
  const std::size_t complete =
      static_cast<std::size_t>(expected.back().sample_index + 15) <= stream_.size()
          ? expected.size()
          : expected.size() - 1;
  ASSERT_EQ(verdicts.size(), complete);
  EXPECT_EQ((*p)->window_open(), complete < expected.size());
  for (std::size_t i = 0; i < verdicts.size(); ++i) {
    const PipelineVerdict& v = verdicts[i];
    const std::int64_t at = expected[i].sample_index;
    EXPECT_EQ(notices[i].event_id, i + 1);
    EXPECT_EQ(v.event_id, i + 1);
    EXPECT_EQ(v.trigger_stamp_ns, stream_[at].stamp_ns);
    EXPECT_EQ(v.window_start_stamp_ns, stream_[std::max<std::int64_t>(0, at - 3)].stamp_ns);
    EXPECT_EQ(v.window_end_stamp_ns, stream_[at + 14].stamp_ns);
    ASSERT_EQ(v.monitors.size(), 1u);
    EXPECT_EQ(v.monitors[0].code, RecognizeCode::kOk);
    EXPECT_EQ(v.event, Nearest(std::span(stream_).subspan(at, 15))) << "verdict " << i;
    EXPECT_EQ(v.new_state, task_->event_to(v.event));
    EXPECT_TRUE(v.error.empty());
  }
}

TEST_F(PipelineTest, ThrowingMonitorIsFaultedAndTheOtherCarriesOn) {
  auto set = std::make_shared<MonitorSet>();
  set->monitors.push_back({"centroid", plugins_[0]});
  set->monitors.push_back({"thrower", plugins_[1]});
  std::shared_ptr<const MonitorSet> current = set;
  auto p = Pipeline::Create(
      task_.get(), Detector(), MakeStage(), [&] { return current; }, &fusion_,
      task_->initial_state());
  ASSERT_TRUE(p.ok()) << p.status();
  std::vector<PipelineVerdict> verdicts;
  Pipeline::Sink sink{nullptr, [&](PipelineVerdict&& v) {
                        verdicts.push_back(std::move(v));
                        ASSERT_TRUE((*p)->SetState(task_->initial_state()).ok());
                      }};
  (*p)->Push(std::span(stream_).first(600), sink);
  ASSERT_GE(verdicts.size(), 2u);
  for (const PipelineVerdict& v : verdicts) {
    ASSERT_EQ(v.monitors.size(), 2u);
    EXPECT_EQ(v.monitors[0].code, RecognizeCode::kOk);
    EXPECT_EQ(v.monitors[1].code, RecognizeCode::kInternal);
    EXPECT_TRUE(v.monitors[1].faulted);
    EXPECT_GE(v.event, 0);
    EXPECT_EQ(v.fused.monitors_used, 1);
    EXPECT_EQ(v.fused.best, v.monitors[0].best);
  }
  EXPECT_NE(verdicts[0].monitors[1].fault.find("recognize exploded"), std::string::npos);
}

TEST_F(PipelineTest, StateSetWhileAWindowIsOpenStands) {
  auto set = std::make_shared<MonitorSet>();
  set->monitors.push_back({"centroid", plugins_[0]});
  std::shared_ptr<const MonitorSet> current = set;
  auto p = Pipeline::Create(
      task_.get(), Detector(), MakeStage(), [&] { return current; }, &fusion_,
      task_->initial_state());
  ASSERT_TRUE(p.ok()) << p.status();
  EventDetector reference(Detector());
  std::int64_t first = -1;
  for (std::size_t i = 0; i < stream_.size() && first < 0; ++i) {
    if (reference.Push(stream_[i])) first = static_cast<std::int64_t>(i);
  }
  ASSERT_GE(first, 0);
  std::vector<PipelineVerdict> verdicts;
  Pipeline::Sink sink{nullptr, [&](PipelineVerdict&& v) { verdicts.push_back(std::move(v)); }};
  (*p)->Push(std::span(stream_).first(first + 5), sink);
  ASSERT_TRUE((*p)->window_open());
  const int obstruction = task_->StateIndex("obstruction");
  ASSERT_TRUE((*p)->SetState(obstruction).ok());
  (*p)->Push(std::span(stream_).subspan(first + 5, 15), sink);
  ASSERT_EQ(verdicts.size(), 1u);
  EXPECT_EQ(verdicts[0].from_state, task_->initial_state());  // scored where it opened
  EXPECT_GE(verdicts[0].event, 0);
  EXPECT_EQ((*p)->state(), obstruction);  // the newer state stands
}

// A sequential policy: run the second monitor only, and adopt its normalised scores.
class SecondOnly final : public Fusion {
 public:
  std::string name() const override { return "second_only"; }
  void Fuse(std::span<const MonitorAnswer>, FusedVerdict&) const override {}
  bool sequential() const override { return true; }
  void Decide(int state, int num_monitors, const std::function<const MonitorAnswer&(int)>& run,
              FusedVerdict& out) const override {
    states.push_back(state);
    const MonitorAnswer& o = run(1);
    EXPECT_EQ(&run(1), &o);  // a second call runs nothing
    const double z = LogSumExp(o.log_scores);
    for (std::size_t i = 0; i < o.log_scores.size(); ++i)
      out.log_posterior[i] = o.log_scores[i] - z;
    out.best = ArgmaxConfidence(o.log_scores, &out.confidence);
    out.monitors_used = 1;
  }
  mutable std::vector<int> states;
};

TEST_F(PipelineTest, SequentialFusionRunsOnlyTheMonitorsItAsksFor) {
  // Two sound monitors (the same model twice); the policy runs the second.
  auto set = std::make_shared<MonitorSet>();
  set->monitors.push_back({"first", plugins_[0]});
  set->monitors.push_back({"second", plugins_[0]});
  std::shared_ptr<const MonitorSet> current = set;
  SecondOnly policy;
  auto p = Pipeline::Create(
      task_.get(), Detector(), MakeStage(), [&] { return current; }, &policy,
      task_->initial_state());
  ASSERT_TRUE(p.ok()) << p.status();
  std::vector<PipelineVerdict> verdicts;
  Pipeline::Sink sink{nullptr, [&](PipelineVerdict&& v) {
                        verdicts.push_back(std::move(v));
                        ASSERT_TRUE((*p)->SetState(task_->initial_state()).ok());
                      }};
  (*p)->Push(std::span(stream_).first(300), sink);
  ASSERT_FALSE(verdicts.empty());
  ASSERT_EQ(policy.states.size(), verdicts.size());
  for (std::size_t i = 0; i < verdicts.size(); ++i) {
    EXPECT_EQ(policy.states[i], task_->initial_state());
    ASSERT_EQ(verdicts[i].monitors.size(), 1u);
    EXPECT_EQ(verdicts[i].monitors[0].code, RecognizeCode::kOk);
    EXPECT_EQ(verdicts[i].fusion, "second_only");
    EXPECT_EQ(verdicts[i].fused.best, verdicts[i].monitors[0].best);
    EXPECT_GE(verdicts[i].event, 0);
  }
}

// Early verdicts: a policy with one checkpoint that always fires, or never.
class FixedEarly final : public EarlyPolicy {
 public:
  FixedEarly(int samples, bool fires) : at_{samples}, fires_(fires) {}
  std::span<const int> Checkpoints() const override { return at_; }
  bool Fires(int index, PipelineVerdict& v) const override {
    EXPECT_EQ(index, 0);
    EXPECT_TRUE(v.provisional);
    ++asked;
    return fires_;
  }
  mutable int asked = 0;

 private:
  int at_[1];
  bool fires_;
};

TEST_F(PipelineTest, ProvisionalVerdictOnThePrefixThenTheFinal) {
  // The centroid reads features: its prefix scorer of t frames is itself (raw samples, one frame
  // each, so the padded frames are copies of the last real sample and it scores all 15).
  auto set = std::make_shared<MonitorSet>();
  set->monitors.push_back({"centroid", plugins_[0]});
  set->monitors[0].prefix.assign(14, plugins_[0]);
  std::shared_ptr<const MonitorSet> current = set;
  auto p = Pipeline::Create(
      task_.get(), Detector(), MakeStage(), [&] { return current; }, &fusion_,
      task_->initial_state());
  ASSERT_TRUE(p.ok()) << p.status();
  constexpr int kPrefix = 8;
  FixedEarly early(kPrefix, true);
  (*p)->SetEarlyPolicy(&early);
  EventDetector reference(Detector());
  std::vector<std::int64_t> at;
  for (std::size_t i = 0; i < stream_.size(); ++i) {
    if (reference.Push(stream_[i])) at.push_back(static_cast<std::int64_t>(i));
  }
  std::vector<PipelineVerdict> verdicts;
  std::vector<int> state_at_verdict;
  Pipeline::Sink sink{nullptr, [&](PipelineVerdict&& v) {
                        state_at_verdict.push_back((*p)->state());
                        const bool final = !v.provisional;
                        verdicts.push_back(std::move(v));
                        if (final) ASSERT_TRUE((*p)->SetState(task_->initial_state()).ok());
                      }};
  for (std::size_t i = 0; i < stream_.size(); i += 25) {
    (*p)->Push(std::span(stream_).subspan(i, std::min<std::size_t>(25, stream_.size() - i)), sink);
  }
  ASSERT_GE(verdicts.size(), 2 * 20u);
  for (std::size_t i = 0; i + 1 < verdicts.size(); i += 2) {
    const PipelineVerdict& pv = verdicts[i];
    const PipelineVerdict& fv = verdicts[i + 1];
    const std::int64_t t = at[i / 2];
    ASSERT_TRUE(pv.provisional) << i << ": " << pv.error;
    EXPECT_FALSE(fv.provisional);
    EXPECT_EQ(pv.event_id, fv.event_id);
    EXPECT_EQ(pv.event_id, i / 2 + 1);
    EXPECT_EQ(pv.samples_used, kPrefix);
    EXPECT_EQ(fv.samples_used, 15);
    EXPECT_EQ(pv.trigger_stamp_ns, stream_[t].stamp_ns);
    EXPECT_EQ(pv.window_end_stamp_ns, stream_[t + kPrefix - 1].stamp_ns);
    EXPECT_EQ(fv.window_end_stamp_ns, stream_[t + 14].stamp_ns);
    // The prefix verdict is the nearest centroid of the first 8 samples, the rest held at the
    // eighth (computed here, independently of the pipeline's padding).
    std::vector<Sample> padded(stream_.begin() + t, stream_.begin() + t + 15);
    for (int k = kPrefix; k < 15; ++k) padded[k] = padded[kPrefix - 1];
    EXPECT_EQ(pv.event, Nearest(padded)) << "event " << pv.event_id;
    EXPECT_EQ(fv.event, Nearest(std::span(stream_).subspan(t, 15)));
    // Handed out before the window closed: the state is still the window's.
    EXPECT_EQ(state_at_verdict[i], pv.from_state);
  }
  EXPECT_EQ(early.asked, static_cast<int>((verdicts.size() + 1) / 2));
}

TEST_F(PipelineTest, NoProvisionalWhenThePolicyDeclinesOrTheMonitorHasNoPrefixMode) {
  for (bool prefix_mode : {true, false}) {
    auto set = std::make_shared<MonitorSet>();
    set->monitors.push_back({"centroid", plugins_[0]});
    if (prefix_mode) set->monitors[0].prefix.assign(14, plugins_[0]);
    std::shared_ptr<const MonitorSet> current = set;
    auto p = Pipeline::Create(
        task_.get(), Detector(), MakeStage(), [&] { return current; }, &fusion_,
        task_->initial_state());
    ASSERT_TRUE(p.ok());
    FixedEarly early(5, !prefix_mode);  // fires only where the monitor cannot answer
    (*p)->SetEarlyPolicy(&early);
    std::vector<PipelineVerdict> verdicts;
    (*p)->Push(std::span(stream_).first(300),
               {nullptr, [&](PipelineVerdict&& v) { verdicts.push_back(std::move(v)); }});
    ASSERT_FALSE(verdicts.empty());
    for (const PipelineVerdict& v : verdicts) EXPECT_FALSE(v.provisional);
    // Without a prefix scorer the monitor sits out and there is no event to ask about.
    EXPECT_EQ(early.asked, prefix_mode ? static_cast<int>(verdicts.size()) : 0);
  }
}

// A monitor with a WindowPrefetch (window_prefetch.h) that logs its calls: "P<sets>", "R", "D".
class PrefetchLog final : public MonitorPlugin, public WindowPrefetch {
 public:
  explicit PrefetchLog(std::shared_ptr<MonitorPlugin> inner) : inner_(std::move(inner)) {}
  PluginInfo Info() const override { return inner_->Info(); }
  absl::Status Configure(std::string_view json, const TaskModel& task) override {
    return inner_->Configure(json, task);
  }
  absl::StatusOr<TrainReport> Train(const TrainingSet& set) override { return inner_->Train(set); }
  bool trained() const override { return inner_->trained(); }
  RecognizeCode Recognize(const EventWindow& window, std::span<const int> admissible,
                          Recognition& out) const override {
    log += "R";
    same_window = same_window && window.samples.data() == samples && window.features.data == features;
    return inner_->Recognize(window, admissible, out);
  }
  absl::StatusOr<std::string> SaveModel() const override { return inner_->SaveModel(); }
  absl::Status LoadModel(std::string_view bytes) override { return inner_->LoadModel(bytes); }
  void Prefetch(const EventWindow& window,
                std::span<const std::span<const int>> sets) const override {
    log += "P" + std::to_string(sets.size());
    samples = window.samples.data();
    features = window.features.data;
    for (auto set : sets) prefetched.emplace_back(set.begin(), set.end());
  }
  void DropPrefetch() const override { log += "D"; }

  mutable std::string log;
  mutable std::vector<std::vector<int>> prefetched;
  mutable bool same_window = true;
  mutable const Sample* samples = nullptr;
  mutable const double* features = nullptr;

 private:
  std::shared_ptr<MonitorPlugin> inner_;
};

// Scores every window in `extra` too and moves to the verdict's target.
class FixedExtra final : public StateTracker {
 public:
  explicit FixedExtra(std::vector<int> extra) : extra_(std::move(extra)) {}
  std::uint32_t AlwaysRun(const MonitorSet&) const override { return 0; }
  std::span<const int> ExtraStates(int) override { return extra_; }
  int Update(PipelineVerdict& v, std::span<const PipelineVerdict> extra) override {
    EXPECT_EQ(extra.size(), extra_.size());
    extra_answers += extra.size();
    return v.new_state;
  }
  void SetCertain(int) override {}
  std::size_t extra_answers = 0;

 private:
  std::vector<int> extra_;
};

TEST_F(PipelineTest, AWindowInSeveralStatesIsOnePrefetchPerMonitor) {
  // The window's state and each extra state's admissible events go to the monitor in one
  // Prefetch, before any of its Recognize calls for that window (the same buffers), and are
  // dropped after them; the verdicts are the ones without a tracker.
  const int approach = task_->initial_state();
  auto run = [&](StateTracker* tracker, std::shared_ptr<MonitorPlugin> plugin) {
    auto set = std::make_shared<MonitorSet>();
    set->monitors.push_back({"centroid", plugin});
    std::shared_ptr<const MonitorSet> current = set;
    auto p = Pipeline::Create(
        task_.get(), Detector(), MakeStage(), [&] { return current; }, &fusion_, approach, tracker);
    EXPECT_TRUE(p.ok()) << p.status();
    std::vector<int> events;
    Pipeline::Sink sink{nullptr, [&](PipelineVerdict&& v) {
                          events.push_back(v.event);
                          ASSERT_TRUE((*p)->SetState(approach).ok());
                        }};
    for (std::size_t i = 0; i < stream_.size(); i += 25) {
      (*p)->Push(std::span(stream_).subspan(i, std::min<std::size_t>(25, stream_.size() - i)),
                 sink);
    }
    return events;
  };
  const std::vector<int> plain = run(nullptr, plugins_[0]);
  ASSERT_GT(plain.size(), 20u);
  auto logged = std::make_shared<PrefetchLog>(plugins_[0]);
  FixedExtra tracker({approach, task_->StateIndex("collision")});
  EXPECT_EQ(run(&tracker, logged), plain);
  EXPECT_EQ(tracker.extra_answers, 2 * plain.size());
  std::string expected;
  for (std::size_t i = 0; i < plain.size(); ++i) expected += "P3RRD";  // collision has no events
  EXPECT_EQ(logged->log, expected);
  EXPECT_TRUE(logged->same_window);
  ASSERT_EQ(logged->prefetched.size(), 3 * plain.size());
  const auto adm = task_->Admissible(approach);
  EXPECT_EQ(logged->prefetched[0], std::vector<int>(adm.begin(), adm.end()));
  EXPECT_EQ(logged->prefetched[1], logged->prefetched[0]);
  EXPECT_TRUE(logged->prefetched[2].empty());
  // Without extra states there is nothing to batch: no Prefetch.
  auto alone = std::make_shared<PrefetchLog>(plugins_[0]);
  FixedExtra none({});
  EXPECT_EQ(run(&none, alone), plain);
  EXPECT_EQ(alone->log.find('P'), std::string::npos);
}

TEST_F(PipelineTest, TheDetectorFollowsThePipelinesState) {
  // A threshold per state: the outcome states never trigger. Left in the state its first verdict
  // moved to, the stream has one event; set back to the approach after each verdict, it has
  // every trigger of the plain detector.
  DetectorConfig c = Detector();
  for (int s = 0; s < task_->num_states(); ++s) {
    if (s != task_->initial_state()) c.delta_f_by_state.push_back({task_->state(s).name(), 1e12});
  }
  auto set = std::make_shared<MonitorSet>();
  set->monitors.push_back({"centroid", plugins_[0]});
  std::shared_ptr<const MonitorSet> current = set;
  EventDetector reference(Detector());
  std::size_t triggers = 0;
  for (const Sample& s : stream_) triggers += reference.Push(s) ? 1 : 0;
  ASSERT_GT(triggers, 20u);
  for (bool reset : {false, true}) {
    auto p = Pipeline::Create(
        task_.get(), c, MakeStage(), [&] { return current; }, &fusion_, task_->initial_state());
    ASSERT_TRUE(p.ok()) << p.status();
    std::size_t events = 0;
    Pipeline::Sink sink{[&](const EventNotice&) { ++events; }, [&](PipelineVerdict&& v) {
                          EXPECT_NE(v.new_state, task_->initial_state());
                          if (reset) ASSERT_TRUE((*p)->SetState(task_->initial_state()).ok());
                        }};
    (*p)->Push(stream_, sink);
    EXPECT_EQ(events, reset ? triggers : 1u) << "reset " << reset;
  }
}

TEST_F(PipelineTest, AMotionStartBlanksTheDetectorForItsBlank) {
  // The controller announces a motion 20 samples before the plain detector's first trigger: with
  // a blank of 200 samples that trigger is not taken, and the first event comes after the blank;
  // with no blank (the default) the announcement changes nothing.
  auto set = std::make_shared<MonitorSet>();
  set->monitors.push_back({"centroid", plugins_[0]});
  std::shared_ptr<const MonitorSet> current = set;
  EventDetector reference(Detector());
  std::int64_t first = -1;
  for (std::size_t k = 0; k < stream_.size() && first < 0; ++k) {
    if (auto t = reference.Push(stream_[k])) first = t->sample_index;
  }
  ASSERT_GT(first, 20);
  const std::size_t at = static_cast<std::size_t>(first - 20);
  for (int blank : {0, 200}) {
    DetectorConfig c = Detector();
    c.motion_blank_samples = blank;
    auto p = Pipeline::Create(
        task_.get(), c, MakeStage(), [&] { return current; }, &fusion_, task_->initial_state());
    ASSERT_TRUE(p.ok()) << p.status();
    std::vector<std::int64_t> triggers;
    Pipeline::Sink sink{[&](const EventNotice& e) { triggers.push_back(e.trigger.sample_index); },
                        [](PipelineVerdict&&) {}};
    (*p)->Push(std::span(stream_).first(at), sink);
    (*p)->NotifyMotionStart();
    (*p)->Push(std::span(stream_).subspan(at), sink);
    ASSERT_FALSE(triggers.empty()) << "blank " << blank;
    if (blank == 0) {
      EXPECT_EQ(triggers.front(), first);
    } else {
      EXPECT_GE(triggers.front(), static_cast<std::int64_t>(at) + blank);
    }
  }
}

TEST_F(PipelineTest, RejectsHoldoffShorterThanTheWindow) {
  DetectorConfig c = Detector();
  c.holdoff_samples = 10;
  auto p = Pipeline::Create(
      task_.get(), c, MakeStage(), [] { return std::shared_ptr<const MonitorSet>(); }, &fusion_, 0);
  EXPECT_EQ(p.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(p.status().message().find("detector.holdoff_samples"), std::string::npos);
}

TEST_F(PipelineTest, StateWithoutAdmissibleEventsSaysSo) {
  auto p = Pipeline::Create(
      task_.get(), Detector(), MakeStage(), [] { return std::shared_ptr<const MonitorSet>(); },
      &fusion_, task_->StateIndex("collision"));
  ASSERT_TRUE(p.ok());
  std::vector<PipelineVerdict> verdicts;
  (*p)->Push(std::span(stream_).first(300),
             {nullptr, [&](PipelineVerdict&& v) { verdicts.push_back(std::move(v)); }});
  ASSERT_FALSE(verdicts.empty());
  EXPECT_EQ(verdicts[0].event, -1);
  EXPECT_NE(verdicts[0].error.find("no admissible events"), std::string::npos);
}

}  // namespace
}  // namespace pmon
