// The early verdicts' hot path allocates nothing: once a stream's buffers have grown (its first
// window), a checkpoint that scores an open window's prefix and does not fire makes no heap
// allocation. Counted exactly with the replaced operator new of the driver's hot-path tests
// (services/scorbot/test/alloc_counter.cc, one home), so it is a binary of its own.
#include <gtest/gtest.h>

#include "alloc_counter.h"
#include "pmon/framework/pipeline.h"
#include "pmon/framework/plugin_loader.h"

namespace pmon {
namespace {

constexpr double kRateHz = 100.0;
constexpr int kFrames = 15;  // raw samples, one per frame

// Declines every prefix it is asked about, and counts them.
class Declines final : public EarlyPolicy {
 public:
  std::span<const int> Checkpoints() const override { return at_; }
  bool Fires(int, PipelineVerdict& v) const override {
    ++asked;
    return v.event < 0;  // never: only prefixes with an event are asked
  }
  mutable int asked = 0;

 private:
  int at_[3] = {4, 8, 12};
};

TEST(EarlyAllocationTest, ACheckpointThatDoesNotFireAllocatesNothing) {
  auto task = TaskModel::FromTextFile(std::string(PMON_SOURCE_DIR) + "/tasks/uci_lp1.textproto");
  ASSERT_TRUE(task.ok()) << task.status();
  auto stage = MakeFeatureStage(R"({"type":"raw","mode":"samples","frames":15})", kRateHz);
  ASSERT_TRUE(stage.ok()) << stage.status();
  // A stream of force steps every 40 samples (each one a trigger), of alternating heights.
  std::vector<Sample> stream(40 * 12);
  for (std::size_t i = 0; i < stream.size(); ++i) {
    stream[i].stamp_ns = static_cast<std::int64_t>(i + 1) * 10'000'000;
    for (double& w : stream[i].wrench) w = 0.0;
    stream[i].wrench[kFx] = (i / 40) % 2 == 0 ? 0.0 : 50.0 + 10.0 * static_cast<double>(i % 40);
  }
  // The centroid monitor trained on two windows of the stream (events 0 and 1).
  PluginLoader loader({PMON_TEST_PLUGIN_DIR});
  auto p = loader.LoadByName("centroid");
  ASSERT_TRUE(p.ok()) << p.status();
  ASSERT_TRUE(p->plugin->Configure("{}", *task).ok());
  std::vector<std::vector<double>> features(2, std::vector<double>(kFrames * 6));
  std::vector<LabelledWindow> train(2);
  for (int k = 0; k < 2; ++k) {
    const std::span<const Sample> w(stream.data() + 40 * (k + 1), kFrames);
    (*stage)->Compute(w, features[k]);
    train[k].window.samples = w;
    train[k].window.sample_rate_hz = kRateHz;
    train[k].window.features = FeatureView{features[k].data(), kFrames, 6};
    train[k].event = k;
  }
  ASSERT_TRUE(p->plugin->Train({train}).ok());
  auto set = std::make_shared<MonitorSet>();
  set->monitors.push_back({"centroid", p->plugin});
  set->monitors[0].prefix.assign(kFrames - 1, p->plugin);
  std::shared_ptr<const MonitorSet> current = set;
  DetectorConfig d;
  d.sample_rate_hz = kRateHz;
  d.delta_t_s = 1.0 / kRateHz;
  d.delta_f = 1000.0;
  d.holdoff_samples = 20;
  d.pretrigger_samples = 3;
  ProductFusion fusion;
  auto pipe = Pipeline::Create(
      &*task, d, std::move(*stage), [&] { return current; }, &fusion, task->initial_state());
  ASSERT_TRUE(pipe.ok()) << pipe.status();
  Declines early;
  (*pipe)->SetEarlyPolicy(&early);
  bool handed_out = false;
  Pipeline::Sink sink{[&](const EventNotice&) { handed_out = true; },
                      [&](PipelineVerdict&&) { handed_out = true; }};
  int quiet_checkpoints = 0;
  for (std::size_t i = 0; i < stream.size(); ++i) {
    const int asked = early.asked;
    handed_out = false;
    std::int64_t allocations = 0;
    {
      scorbot::testing::ScopedAllocCount count;
      (*pipe)->Push(std::span(stream).subspan(i, 1), sink);
      allocations = count.count();
    }
    ASSERT_TRUE((*pipe)->SetState(task->initial_state()).ok());
    // After the first windows (buffers grown): a checkpoint asked, nothing handed out.
    if (i >= 120 && early.asked > asked && !handed_out) {
      ++quiet_checkpoints;
      EXPECT_EQ(allocations, 0) << "sample " << i;
    }
  }
  EXPECT_GE(quiet_checkpoints, 10);
}

}  // namespace
}  // namespace pmon
