// The "hmm" plugin through the real Boost.DLL loader, on feature sequences sampled from a distinct
// known HMM per event.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <random>

#include "pmon/framework/plugin_loader.h"
#include "pmon/framework/task_model.h"
#include "pmon/hmm/gaussian_hmm.h"
#include "pmon/hmm/init.h"

namespace pmon {
namespace {

constexpr int kDim = 6, kFrames = 4, kTrain = 30, kTest = 20;
// The generating models overlap, so even the Bayes classifier (scoring with the true models)
// errs on a few windows; the trained recogniser must come within this of it (3 windows of 60).
constexpr double kMaxAccuracyLoss = 0.05;

std::filesystem::path PluginDir() {
  const char* env = std::getenv("PMON_PLUGIN_DIR");
  return env ? SplitPathList(env).front() : std::filesystem::path(PMON_HMM_PLUGIN_DIR);
}

TaskModel Task() {
  auto m =
      TaskModel::FromTextFile(std::string(PMON_SOURCE_DIR) + "/tasks/l_shape_planar.textproto");
  EXPECT_TRUE(m.ok()) << m.status();
  return *m;
}

hmm::GaussianHmm EventModel(int event) {
  hmm::GaussianHmm m = hmm::PaperTopology();
  std::mt19937_64 rng(100 + event);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int j = 0; j < 7; ++j) {
    hmm::Vector mu(kDim);
    for (int i = 0; i < kDim; ++i) mu[i] = 0.5 * j + n(rng);
    m.means.push_back(mu);
    m.covariances.push_back(hmm::Matrix::Identity(kDim, kDim) * 0.6);
  }
  return m;
}

struct Windows {
  std::vector<std::vector<double>> features;  // row-major T × D each
  std::vector<LabelledWindow> windows;
};

Windows Make(const std::vector<int>& events, int per_event, std::uint64_t seed) {
  Windows w;
  for (int e : events) {
    const hmm::SequenceSet s = hmm::Sample(EventModel(e), per_event, kFrames, seed + e);
    for (int k = 0; k < s.size(); ++k) {
      const double* p = s.frames.col(s.offsets[k]).data();
      w.features.emplace_back(p, p + kFrames * kDim);
    }
  }
  int i = 0;
  for (int e : events) {
    for (int k = 0; k < per_event; ++k, ++i) {
      LabelledWindow lw;
      lw.event = e;
      lw.window.features = {w.features[i].data(), kFrames, kDim};
      w.windows.push_back(lw);
    }
  }
  return w;
}

class HmmPluginTest : public ::testing::Test {
 protected:
  void SetUp() override {
    loader_ = std::make_unique<PluginLoader>(std::vector<std::filesystem::path>{PluginDir()});
    auto p = loader_->LoadByName("hmm");
    ASSERT_TRUE(p.ok()) << p.status();
    plugin_ = p->plugin;
    EXPECT_EQ(p->info.name, "hmm");
    EXPECT_EQ(p->api_version, kMonitorApiVersion);
  }
  std::unique_ptr<PluginLoader> loader_;
  std::shared_ptr<MonitorPlugin> plugin_;
  TaskModel task_ = Task();
};

TEST_F(HmmPluginTest, ConfigErrorsNameTheField) {
  auto s = plugin_->Configure(R"({"covariance":"banana"})", task_);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("hmm.covariance = banana"), std::string::npos) << s;
  s = plugin_->Configure(R"({"states":5})", task_);
  EXPECT_NE(s.message().find("hmm.states = 5"), std::string::npos) << s;
  s = plugin_->Configure(R"({"shrinkage":2})", task_);
  EXPECT_NE(s.message().find("hmm.shrinkage = 2"), std::string::npos) << s;
  s = plugin_->Configure(R"({"colour":1})", task_);
  EXPECT_NE(s.message().find("hmm.colour"), std::string::npos) << s;
  EXPECT_TRUE(plugin_
                  ->Configure(R"({"states":4,"topology":"left_to_right","init":"segments",
                                     "terminal":"none"})",
                              task_)
                  .ok());
}

// prior_frames is a documented option (docs/hmm.md); it used to be missing from the plugin's key
// list, so setting it was always rejected. It is accepted, range-checked, and changes the model.
TEST_F(HmmPluginTest, PriorFramesIsAcceptedCheckedAndUsed) {
  auto bad = plugin_->Configure(R"({"prior_frames":-1})", task_);
  EXPECT_EQ(bad.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(bad.message(), "hmm.prior_frames = -1. Violated constraint: prior_frames >= 0");
  const std::span<const int> admissible = task_.Admissible(task_.initial_state());
  const std::vector<int> events(admissible.begin(), admissible.end());
  const Windows train = Make(events, 6, 1000);  // few frames per state: the prior matters
  const Windows test = Make(events, 1, 5000);
  std::vector<double> a(admissible.size()), b(admissible.size());
  for (auto [json, out] :
       {std::pair{R"({"prior_frames":1})", &a}, std::pair{R"({"prior_frames":200})", &b}}) {
    ASSERT_TRUE(plugin_->Configure(json, task_).ok()) << json;
    ASSERT_TRUE(plugin_->Train({train.windows}).ok()) << json;
    Recognition r{*out};
    ASSERT_EQ(plugin_->Recognize(test.windows[0].window, admissible, r), RecognizeCode::kOk);
  }
  EXPECT_NE(a[0], b[0]) << "prior_frames did not reach the training";
  auto saved = plugin_->SaveModel();
  ASSERT_TRUE(saved.ok());
  EXPECT_NE(saved->find("\"prior_frames\":200"), std::string::npos);
}

TEST_F(HmmPluginTest, TrainsRecognisesSavesAndLoads) {
  ASSERT_TRUE(plugin_->Configure("{}", task_).ok());
  const std::span<const int> admissible = task_.Admissible(task_.initial_state());
  ASSERT_GE(admissible.size(), 2u);
  const std::vector<int> events(admissible.begin(), admissible.end());
  const Windows train = Make(events, kTrain, 1000);
  auto report = plugin_->Train({train.windows});
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->models.size(), events.size());
  ASSERT_TRUE(plugin_->trained());

  const Windows test = Make(events, kTest, 5000);
  std::vector<double> scores(admissible.size());
  int correct = 0, oracle = 0;
  std::vector<hmm::CompiledHmm> truth;
  for (int e : events) truth.push_back(*hmm::CompiledHmm::Compile(EventModel(e)));
  std::vector<std::vector<double>> all_scores;
  for (const LabelledWindow& w : test.windows) {
    Recognition r{scores};
    ASSERT_EQ(plugin_->Recognize(w.window, admissible, r), RecognizeCode::kOk);
    ASSERT_GE(r.best, 0);
    EXPECT_GT(r.confidence, 0.0);
    EXPECT_LE(r.confidence, 1.0);
    if (admissible[r.best] == w.event) ++correct;
    all_scores.push_back(scores);
    int best = 0;
    double top = hmm::kNegInf;
    for (std::size_t k = 0; k < truth.size(); ++k) {
      const double v = truth[k].ScoreFrames(w.window.features.data, kFrames, true);
      if (v > top) top = v, best = static_cast<int>(k);
    }
    if (events[best] == w.event) ++oracle;
  }
  const double n = static_cast<double>(test.windows.size());
  EXPECT_GE(correct / n, oracle / n - kMaxAccuracyLoss) << correct << " vs oracle " << oracle;
  EXPECT_GE(correct / n, 0.8) << correct;

  // An event with no examples has no model.
  const int untrained[1] = {task_.num_events() - 1};
  double one[1];
  Recognition r1{one};
  ASSERT_EQ(plugin_->Recognize(test.windows[0].window, untrained, r1), RecognizeCode::kOk);
  EXPECT_EQ(one[0], -std::numeric_limits<double>::infinity());
  EXPECT_EQ(r1.best, -1);

  // Bad input.
  LabelledWindow bad = test.windows[0];
  bad.window.features.dim = kDim - 1;
  Recognition rb{scores};
  EXPECT_EQ(plugin_->Recognize(bad.window, admissible, rb), RecognizeCode::kBadInput);

  // Save, load into a fresh instance: identical scores.
  auto blob = plugin_->SaveModel();
  ASSERT_TRUE(blob.ok()) << blob.status();
  auto other = loader_->LoadByName("hmm");
  ASSERT_TRUE(other.ok());
  ASSERT_TRUE(other->plugin->Configure("{}", task_).ok());
  ASSERT_TRUE(other->plugin->LoadModel(*blob).ok());
  for (std::size_t i = 0; i < test.windows.size(); ++i) {
    Recognition r{scores};
    ASSERT_EQ(other->plugin->Recognize(test.windows[i].window, admissible, r), RecognizeCode::kOk);
    for (std::size_t k = 0; k < admissible.size(); ++k) EXPECT_EQ(scores[k], all_scores[i][k]);
  }

  // Corrupt and truncated blobs are refused; the loaded model stays in place.
  std::string corrupt = *blob;
  corrupt[corrupt.size() / 2] ^= 0x20;
  auto s = other->plugin->LoadModel(corrupt);
  EXPECT_EQ(s.code(), absl::StatusCode::kDataLoss) << s;
  s = other->plugin->LoadModel(std::string_view(*blob).substr(0, blob->size() - 10));
  EXPECT_EQ(s.code(), absl::StatusCode::kDataLoss) << s;
  s = other->plugin->LoadModel("garbage");
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << s;
  Recognition r{scores};
  ASSERT_EQ(other->plugin->Recognize(test.windows[0].window, admissible, r), RecognizeCode::kOk);
  for (std::size_t k = 0; k < admissible.size(); ++k) EXPECT_EQ(scores[k], all_scores[0][k]);
}

TEST_F(HmmPluginTest, AnytimeScoresUseThePrefix) {
  ASSERT_TRUE(plugin_->Configure(R"({"anytime_frames":2})", task_).ok());
  const std::span<const int> admissible = task_.Admissible(task_.initial_state());
  const std::vector<int> events(admissible.begin(), admissible.end());
  const Windows train = Make(events, kTrain, 1000);
  ASSERT_TRUE(plugin_->Train({train.windows}).ok());
  auto blob = plugin_->SaveModel();
  ASSERT_TRUE(blob.ok());
  // The same models scored on the whole window.
  auto full = loader_->LoadByName("hmm");
  ASSERT_TRUE(full->plugin->Configure("{}", task_).ok());
  ASSERT_TRUE(full->plugin->LoadModel(*blob).ok());
  const Windows test = Make(events, 1, 77);
  std::vector<double> prefix(admissible.size()), whole(admissible.size());
  Recognition rp{prefix}, rw{whole};
  ASSERT_EQ(plugin_->Recognize(test.windows[0].window, admissible, rp), RecognizeCode::kOk);
  ASSERT_EQ(full->plugin->Recognize(test.windows[0].window, admissible, rw), RecognizeCode::kOk);
  for (std::size_t k = 0; k < admissible.size(); ++k) {
    EXPECT_TRUE(std::isfinite(prefix[k]));
    EXPECT_NE(prefix[k], whole[k]);
  }
  // Frames after the prefix do not matter to the anytime score.
  std::vector<double> changed(test.features[0]);
  for (int i = 2 * kDim; i < kFrames * kDim; ++i) changed[i] += 3.0;
  EventWindow w = test.windows[0].window;
  w.features.data = changed.data();
  std::vector<double> again(admissible.size());
  Recognition ra{again};
  ASSERT_EQ(plugin_->Recognize(w, admissible, ra), RecognizeCode::kOk);
  for (std::size_t k = 0; k < admissible.size(); ++k) EXPECT_EQ(again[k], prefix[k]);
}

}  // namespace
}  // namespace pmon
