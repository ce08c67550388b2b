// The host enforces the plugin lifecycle (monitor_plugin.h, guarded_monitor.h): a call out of
// order is FAILED_PRECONDITION (Recognize: kNotTrained) and never reaches the plugin.
#include "pmon/framework/guarded_monitor.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace pmon {
namespace {

TaskModel Task() {
  auto m =
      TaskModel::FromTextFile(std::string(PMON_SOURCE_DIR) + "/tasks/l_shape_planar.textproto");
  EXPECT_TRUE(m.ok()) << m.status();
  return *m;
}

// Records every call that reaches it; trains on anything.
class Recorder final : public MonitorPlugin {
 public:
  explicit Recorder(bool needs_training) : needs_training_(needs_training) {}
  PluginInfo Info() const override {
    return {"recorder", "1", "test", kNeedsFeatures, needs_training_};
  }
  absl::Status Configure(std::string_view json, const TaskModel&) override {
    calls.push_back("Configure");
    trained_ = !needs_training_;
    return json == "bad" ? absl::InvalidArgumentError("bad") : absl::OkStatus();
  }
  absl::StatusOr<TrainReport> Train(const TrainingSet&) override {
    calls.push_back("Train");
    trained_ = true;
    return TrainReport{};
  }
  bool trained() const override { return trained_; }
  RecognizeCode Recognize(const EventWindow&, std::span<const int>, Recognition&) const override {
    calls.push_back("Recognize");
    return RecognizeCode::kOk;
  }
  absl::StatusOr<std::string> SaveModel() const override {
    calls.push_back("SaveModel");
    return std::string("m");
  }
  absl::Status LoadModel(std::string_view) override {
    calls.push_back("LoadModel");
    trained_ = true;
    return absl::OkStatus();
  }
  mutable std::vector<std::string> calls;

 private:
  bool needs_training_;
  bool trained_ = false;
};

TEST(GuardedMonitorTest, CallsOutOfOrderAreHostErrorsAndNeverReachThePlugin) {
  const TaskModel task = Task();
  auto plugin = std::make_shared<Recorder>(true);
  GuardedMonitor g(plugin);
  EXPECT_EQ(g.state(), Lifecycle::kCreated);
  EventWindow w;
  const int adm[1] = {0};
  double s[1];
  Recognition r{s};
  EXPECT_EQ(g.Recognize(w, adm, r), RecognizeCode::kNotTrained);  // before Configure
  auto t = g.Train({});
  EXPECT_EQ(t.status().code(), absl::StatusCode::kFailedPrecondition);  // Train before Configure
  EXPECT_NE(t.status().message().find("Train before Configure"), std::string::npos) << t.status();
  EXPECT_EQ(g.LoadModel("m").code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(g.SaveModel().status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_TRUE(plugin->calls.empty());

  ASSERT_TRUE(g.Configure("{}", task).ok());
  EXPECT_EQ(g.state(), Lifecycle::kConfigured);
  EXPECT_EQ(g.Recognize(w, adm, r), RecognizeCode::kNotTrained);  // before Train
  EXPECT_EQ(g.SaveModel().status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_EQ(plugin->calls, std::vector<std::string>{"Configure"});

  ASSERT_TRUE(g.Train({}).ok());
  EXPECT_EQ(g.state(), Lifecycle::kTrained);
  EXPECT_EQ(g.Recognize(w, adm, r), RecognizeCode::kOk);
  EXPECT_TRUE(g.SaveModel().ok());

  // A failed Configure drops back to created: nothing but Configure reaches the plugin again.
  EXPECT_FALSE(g.Configure("bad", task).ok());
  EXPECT_EQ(g.state(), Lifecycle::kCreated);
  EXPECT_EQ(g.Recognize(w, adm, r), RecognizeCode::kNotTrained);
  EXPECT_EQ(plugin->calls, (std::vector<std::string>{"Configure", "Train", "Recognize", "SaveModel",
                                                     "Configure"}));

  // Configure then LoadModel is the other way to trained.
  ASSERT_TRUE(g.Configure("{}", task).ok());
  ASSERT_TRUE(g.LoadModel("m").ok());
  EXPECT_EQ(g.state(), Lifecycle::kTrained);
}

TEST(GuardedMonitorTest, MonitorsWithoutTrainingAreTrainedOnceConfigured) {
  const TaskModel task = Task();
  auto plugin = std::make_shared<Recorder>(false);
  GuardedMonitor g(plugin);
  ASSERT_TRUE(g.Configure("{}", task).ok());
  EXPECT_EQ(g.state(), Lifecycle::kTrained);
  // A new guard around a trained plugin (a pipeline's) starts trained.
  GuardedMonitor again(plugin);
  EXPECT_EQ(again.state(), Lifecycle::kTrained);
  EventWindow w;
  const int adm[1] = {0};
  double s[1];
  Recognition r{s};
  EXPECT_EQ(again.Recognize(w, adm, r), RecognizeCode::kOk);
}

}  // namespace
}  // namespace pmon
