// The monitor server with the real "hmm" plugin (plugins/hmm), built only when that plugin is:
// trained through Train from a dataset file, then a Monitor stream over the recorded UCI lp1
// windows whose every verdict equals Recognize on the same window.
#include <gtest/gtest.h>

#include <fstream>
#include <thread>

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

constexpr int kBatch = 10;
// Agreement of a streamed and a one-shot verdict's confidence: the same computation on the same
// samples, up to the summation order of the plugin's threads.
constexpr double kConfidenceTol = 1e-9;

auto Deadline() { return std::chrono::system_clock::now() + std::chrono::seconds(60); }

TEST(MonitorHmmTest, TrainsAndStreamsWithTheHmmPlugin) {
  const fs::path tmp = fs::temp_directory_path() / ("pmon_hmm_srv_" + std::to_string(::getpid()));
  fs::create_directories(tmp);
  const Dataset data = testing::ReadUciLp1(PMON_SOURCE_DIR);
  ASSERT_EQ(data.examples.size(), 88u);
  ASSERT_TRUE(WriteDataset(tmp / "lp1.pmds", data).ok());
  std::ofstream(tmp / "task.textproto") << testing::UciTaskText(PMON_SOURCE_DIR);
  ServerConfig config;
  config.plugin_dirs = {PMON_PLUGIN_OUTPUT_DIR};
  config.task_file = tmp / "task.textproto";
  config.model_dir = tmp / "models";
  ASSERT_TRUE(
      ParseJsonMessage(R"({"type":"raw","mode":"samples","frames":15})", "", &config.features)
          .ok());
  config.detector.set_holdoff_samples(30);
  config.sample_rate_hz = kUciRateHz;
  config.plugins = {{"hmm", {}}};
  service::SecurityOptions security;
  security.data_dirs = {tmp};
  auto server = MonitorServer::Start(config, security);
  ASSERT_TRUE(server.ok()) << server.status();
  auto stub = v1::MonitorService::NewStub(
      grpc::CreateChannel((*server)->address(), grpc::InsecureChannelCredentials()));
  {
    grpc::ClientContext ctx;
    ctx.set_deadline(Deadline());
    auto t = stub->Train(&ctx);
    v1::TrainRequest req;
    req.mutable_start()->set_plugin("hmm");
    req.mutable_start()->set_dataset_path((tmp / "lp1.pmds").string());
    req.mutable_start()->set_save_model(true);
    t->Write(req);
    t->WritesDone();
    v1::TrainProgress p;
    while (t->Read(&p)) {
    }
    grpc::Status s = t->Finish();
    ASSERT_TRUE(s.ok()) << s.error_message();
    EXPECT_EQ(p.models_size(), 4);
    EXPECT_TRUE(fs::exists(tmp / "models/hmm.pmodel"));
  }
  // The stream: every window back to back, the state reset before each batch.
  std::vector<Sample> stream;
  for (const auto& ex : data.examples) {
    for (const Sample& s : ToSamples(ex.samples())) stream.push_back(s);
  }
  grpc::ClientContext ctx;
  ctx.set_deadline(Deadline());
  auto call = stub->Monitor(&ctx);
  std::vector<v1::EventDetected> events;
  std::vector<v1::Verdict> verdicts;
  std::thread reader([&] {
    v1::MonitorResponse r;
    while (call->Read(&r)) {
      if (r.has_event()) events.push_back(r.event());
      if (r.has_verdict()) verdicts.push_back(r.verdict());
    }
  });
  for (std::size_t i = 0; i < stream.size(); i += kBatch) {
    v1::MonitorRequest reset;
    reset.mutable_state()->set_state("approach");
    ASSERT_TRUE(call->Write(reset));
    v1::MonitorRequest req;
    AppendSamples(std::span(stream).subspan(i, std::min<std::size_t>(kBatch, stream.size() - i)),
                  req.mutable_batch());
    ASSERT_TRUE(call->Write(req));
  }
  call->WritesDone();
  reader.join();
  ASSERT_TRUE(call->Finish().ok());
  ASSERT_GT(events.size(), 10u);
  ASSERT_GE(verdicts.size() + 1, events.size());
  for (std::size_t i = 0; i < verdicts.size(); ++i) {
    const v1::Verdict& v = verdicts[i];
    ASSERT_EQ(v.monitors_size(), 1);
    EXPECT_EQ(v.monitors(0).plugin(), "hmm");
    EXPECT_EQ(v.monitors(0).code(), "ok") << v.error();
    v1::RecognizeRequest req;
    req.set_state("approach");
    AppendSamples(std::span(stream).subspan(events[i].sample_index(), kUciWindow),
                  req.mutable_window());
    v1::Verdict one;
    grpc::ClientContext c;
    c.set_deadline(Deadline());
    ASSERT_TRUE(stub->Recognize(&c, req, &one).ok());
    EXPECT_EQ(one.event(), v.event()) << i;
    EXPECT_NEAR(one.confidence(), v.confidence(), kConfidenceTol) << i;
  }
  (*server)->Shutdown();
  fs::remove_all(tmp);
}

}  // namespace
}  // namespace pmon::monitor
