// The plugin SDK end to end: installs the SDK (cmake --install, component "sdk") into a temporary
// prefix, configures and builds examples/monitor_plugin against it with find_package(pmon), then
// a running server loads the out-of-tree plugin, trains it and recognises with it.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>

#include "pmon/framework/options.h"
#include "pmon/monitor/monitor_server.h"
#include "pmon/v1/monitor.grpc.pb.h"
#include "uci_lp1.h"

namespace pmon::monitor {
namespace {
namespace fs = std::filesystem;
namespace v1 = pmon::v1;
using testing::kUciRateHz;
using testing::kUciWindow;

int RunCommand(const std::string& cmd) {
  std::cerr << "+ " << cmd << "\n";
  return std::system(cmd.c_str());
}

TEST(SdkExampleTest, OutOfTreePluginBuildsAgainstTheInstalledSdkAndServes) {
  const fs::path tmp = fs::temp_directory_path() / ("pmon_sdk_test_" + std::to_string(::getpid()));
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  const std::string cmake = PMON_CMAKE_COMMAND;
  ASSERT_EQ(RunCommand(cmake + " --install " PMON_BINARY_DIR " --component sdk --prefix " +
                       (tmp / "prefix").string() + " > " + (tmp / "install.log").string()),
            0);
  ASSERT_TRUE(fs::exists(tmp / "prefix/lib/cmake/pmon/pmonConfig.cmake"));
  ASSERT_TRUE(fs::exists(tmp / "prefix/include/pmon/framework/plugin_export.h"));
  ASSERT_TRUE(fs::exists(tmp / "prefix/include/pmon/v1/task.pb.h"));
  ASSERT_EQ(RunCommand(cmake + " -S " PMON_SOURCE_DIR "/examples/monitor_plugin -B " +
                       (tmp / "build").string() +
                       " -G \"" PMON_CMAKE_GENERATOR
                       "\" -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH=" +
                       (tmp / "prefix").string() + " > " + (tmp / "configure.log").string()),
            0);
  ASSERT_EQ(RunCommand(cmake + " --build " + (tmp / "build").string() + " > " +
                       (tmp / "build.log").string()),
            0);
  ASSERT_TRUE(fs::exists(tmp / "build/plugins/libpmon_knn.so"));

  // The server, on a loopback port, with only the example's plugin directory.
  const Dataset data = testing::ReadUciLp1(PMON_SOURCE_DIR);
  ASSERT_EQ(data.examples.size(), 88u);
  ASSERT_TRUE(WriteDataset(tmp / "lp1.pmds", data).ok());
  std::ofstream(tmp / "task.textproto") << testing::UciTaskText(PMON_SOURCE_DIR);
  ServerConfig config;
  config.listen = "127.0.0.1:0";
  config.plugin_dirs = {tmp / "build/plugins"};
  config.task_file = tmp / "task.textproto";
  ASSERT_TRUE(
      ParseJsonMessage(R"({"type":"raw","mode":"samples","frames":15})", "", &config.features)
          .ok());
  config.detector.set_holdoff_samples(30);
  config.sample_rate_hz = kUciRateHz;
  PluginSpec knn{"knn", {}};
  (*knn.config.mutable_fields())["k"].set_number_value(1);
  config.plugins = {knn};
  service::SecurityOptions security;
  security.data_dirs = {tmp};
  auto server = MonitorServer::Start(config, security);
  ASSERT_TRUE(server.ok()) << server.status();
  auto stub = v1::MonitorService::NewStub(
      grpc::CreateChannel((*server)->address(), grpc::InsecureChannelCredentials()));
  auto deadline = [] { return std::chrono::system_clock::now() + std::chrono::seconds(20); };
  {
    grpc::ClientContext ctx;
    ctx.set_deadline(deadline());
    auto t = stub->Train(&ctx);
    v1::TrainRequest req;
    req.mutable_start()->set_plugin("knn");
    req.mutable_start()->set_dataset_path((tmp / "lp1.pmds").string());
    t->Write(req);
    t->WritesDone();
    v1::TrainProgress p;
    while (t->Read(&p)) {
    }
    grpc::Status s = t->Finish();
    ASSERT_TRUE(s.ok()) << s.error_message();
    EXPECT_TRUE(p.done());
  }
  // 1-NN on its own training windows: each window's nearest neighbour is itself (lp1 has no
  // duplicate windows with different labels), so every label comes back.
  int correct = 0;
  for (const auto& ex : data.examples) {
    v1::RecognizeRequest req;
    req.set_state("approach");
    *req.mutable_window() = ex.samples();
    v1::Verdict v;
    grpc::ClientContext ctx;
    ctx.set_deadline(deadline());
    ASSERT_TRUE(stub->Recognize(&ctx, req, &v).ok());
    ASSERT_EQ(v.monitors_size(), 1);
    EXPECT_EQ(v.monitors(0).plugin(), "knn");
    correct += v.event() == ex.event();
  }
  EXPECT_EQ(correct, 88);
  (*server)->Shutdown();
  fs::remove_all(tmp);
}

}  // namespace
}  // namespace pmon::monitor
