#include "pmon/framework/plugin_loader.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "pmon/framework/task_model.h"

namespace pmon {
namespace {
namespace fs = std::filesystem;

const fs::path kDir = PMON_TEST_PLUGIN_DIR;

TaskModel Task() {
  auto m = TaskModel::FromTextFile(std::string(PMON_SOURCE_DIR) + "/tasks/l_shape_planar.textproto");
  EXPECT_TRUE(m.ok()) << m.status();
  return *m;
}

TEST(PluginLoaderTest, LoadsConfiguresTrainsAndRecognises) {
  PluginLoader loader({kDir});
  auto p = loader.LoadByName("centroid");
  ASSERT_TRUE(p.ok()) << p.status();
  EXPECT_EQ(p->info.name, "centroid");
  EXPECT_EQ(p->api_version, kMonitorApiVersion);
  const TaskModel task = Task();
  ASSERT_TRUE(p->plugin->Configure("{}", task).ok());
  EXPECT_FALSE(p->plugin->trained());

  // Two events with distinct one-frame features.
  double fa[2] = {0, 0}, fb[2] = {4, 4}, probe[2] = {3.5, 3.9};
  std::vector<LabelledWindow> ex(2);
  ex[0].event = 0;
  ex[0].window.features = {fa, 1, 2};
  ex[1].event = 1;
  ex[1].window.features = {fb, 1, 2};
  ASSERT_TRUE(p->plugin->Train({ex}).ok());
  ASSERT_TRUE(p->plugin->trained());

  EventWindow w;
  w.features = {probe, 1, 2};
  const int admissible[3] = {0, 1, 2};
  double scores[3];
  Recognition r{scores};
  ASSERT_EQ(p->plugin->Recognize(w, admissible, r), RecognizeCode::kOk);
  EXPECT_EQ(r.best, 1);
  // Scores −d²/2: a = −(3.5² + 3.9²)/2 = −13.73, b = −(0.25 + 0.01)/2 = −0.13; event 2 has no
  // model (−inf). C = 1 / (1 + e^(−13.6)).
  EXPECT_NEAR(r.confidence, 1.0 / (1.0 + std::exp(-13.6)), 1e-12);
  EXPECT_TRUE(std::isinf(scores[2]));

  // A saved model loads into a fresh instance and scores the same.
  auto blob = p->plugin->SaveModel();
  ASSERT_TRUE(blob.ok());
  auto q = loader.LoadByName("centroid");
  ASSERT_TRUE(q.ok());
  ASSERT_TRUE(q->plugin->Configure("{}", task).ok());
  ASSERT_TRUE(q->plugin->LoadModel(*blob).ok());
  double scores2[3];
  Recognition r2{scores2};
  ASSERT_EQ(q->plugin->Recognize(w, admissible, r2), RecognizeCode::kOk);
  EXPECT_EQ(scores2[1], scores[1]);
  std::string corrupt = *blob;
  corrupt[corrupt.size() - 2] ^= 0x20;  // inside the payload
  EXPECT_EQ(q->plugin->LoadModel(corrupt).code(), absl::StatusCode::kDataLoss);
}

TEST(PluginLoaderTest, ObjectKeepsItsLibraryAlive) {
  std::shared_ptr<MonitorPlugin> survivor;
  {
    PluginLoader loader({kDir});
    PluginRegistry registry;
    auto p = loader.LoadByName("centroid");
    ASSERT_TRUE(p.ok());
    survivor = p->plugin;
    ASSERT_TRUE(registry.Add(*p).ok());
    ASSERT_TRUE(registry.Remove("centroid").ok());
  }
  // The loader and the registry are gone; the plugin's code must still be mapped.
  EXPECT_EQ(survivor->Info().name, "centroid");
}

TEST(PluginLoaderTest, EachBadLibraryHasItsOwnError) {
  const fs::path scratch = fs::temp_directory_path() / "pmon_loader_test";
  fs::create_directories(scratch);
  std::ofstream(scratch / "libpmon_text.so") << "this is not a shared library\n";
  PluginLoader loader({kDir, scratch});

  auto missing = loader.LoadByName("nonexistent");
  EXPECT_EQ(missing.status().code(), absl::StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("libpmon_nonexistent.so"), std::string::npos);

  auto missing_file = loader.LoadFile(kDir / "libpmon_gone.so");
  EXPECT_EQ(missing_file.status().code(), absl::StatusCode::kNotFound);

  auto text = loader.LoadByName("text");
  EXPECT_EQ(text.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(text.status().message().find("not a loadable shared library"), std::string::npos);

  auto foreign = loader.LoadByName("not_a");
  EXPECT_EQ(foreign.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(foreign.status().message().find("not a pmon monitor plugin"), std::string::npos);

  auto version = loader.LoadByName("wrong_version");
  EXPECT_EQ(version.status().code(), absl::StatusCode::kFailedPrecondition);
  // wrong_version_plugin.cc exports kMonitorApiVersion + 1000.
  EXPECT_NE(
      version.status().message().find("API version " + std::to_string(kMonitorApiVersion + 1000)),
      std::string::npos);

  auto null = loader.LoadByName("null_factory");
  EXPECT_EQ(null.status().code(), absl::StatusCode::kInternal);

  // Outside the configured directories: refused even though the file is a fine plugin.
  PluginLoader narrow({scratch});
  auto outside = narrow.LoadFile(kDir / "libpmon_centroid.so");
  EXPECT_EQ(outside.status().code(), absl::StatusCode::kPermissionDenied);

  EXPECT_EQ(loader.LoadByName("../etc").status().code(), absl::StatusCode::kInvalidArgument);

  PluginRegistry registry;
  ASSERT_TRUE(registry.Add(*loader.LoadByName("centroid")).ok());
  auto dup = registry.Add(*loader.LoadByName("centroid"));
  EXPECT_EQ(dup.code(), absl::StatusCode::kAlreadyExists);
  EXPECT_EQ(registry.Get("hmm").status().code(), absl::StatusCode::kNotFound);

  const auto names = loader.Available();
  EXPECT_NE(std::find(names.begin(), names.end(), "centroid"), names.end());
}

TEST(GuardedMonitorTest, ThrowingPluginIsMarkedFaultedAndCallsAreContained) {
  PluginLoader loader({kDir});
  auto p = loader.LoadByName("centroid");
  ASSERT_TRUE(p.ok());
  GuardedMonitor m(p->plugin);
  const TaskModel task = Task();
  auto s = m.Configure(R"({"throw_in_configure":true})", task);
  EXPECT_EQ(s.code(), absl::StatusCode::kInternal);
  EXPECT_TRUE(m.faulted());
  EXPECT_NE(m.fault().find("configure exploded"), std::string::npos);

  ASSERT_TRUE(m.Configure(R"({"throw_in_recognize":true})", task).ok());
  EXPECT_FALSE(m.faulted());
  double f[1] = {0};
  std::vector<LabelledWindow> ex(1);
  ex[0].event = 0;
  ex[0].window.features = {f, 1, 1};
  ASSERT_TRUE(m.Train({ex}).ok());
  EventWindow w;
  w.features = {f, 1, 1};
  const int adm[1] = {0};
  double scores[1];
  Recognition r{scores};
  EXPECT_EQ(m.Recognize(w, adm, r), RecognizeCode::kInternal);
  EXPECT_TRUE(m.faulted());
  EXPECT_EQ(m.Train({ex}).status().code(), absl::StatusCode::kInternal);
}

TEST(PluginLoaderTest, SplitPathList) {
  const auto dirs = SplitPathList("/a::/b/c:");
  ASSERT_EQ(dirs.size(), 2u);
  EXPECT_EQ(dirs[1], fs::path("/b/c"));
}

}  // namespace
}  // namespace pmon
