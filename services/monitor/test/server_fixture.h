#pragma once
// The fixture of the monitor server's tests: the UCI lp1 windows (uci_lp1.h) streamed back to
// back, the `centroid` test plugin, a server on loopback or in process (the test parameter),
// and helpers for its RPCs. Shared by monitor_server_test.cc and monitor_edge_test.cc.
#include <google/protobuf/dynamic_message.h>
#include <grpcpp/impl/codegen/sync_stream.h>
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>
#include <thread>

#include "grpc/health/v1/health.grpc.pb.h"
#include "pmon/framework/dataset.h"
#include "pmon/framework/event_detector.h"
#include "pmon/framework/options.h"
#include "pmon/monitor/monitor_server.h"
#include "pmon/v1/monitor.grpc.pb.h"
#include "uci_lp1.h"

namespace pmon::monitor {
namespace {
namespace fs = std::filesystem;
namespace v1 = pmon::v1;

constexpr std::int64_t kPeriodNs = testing::kUciPeriodNs;
constexpr double kRateHz = testing::kUciRateHz;
constexpr int kWindow = testing::kUciWindow;
constexpr int kHoldoff = 30;  // > window + batch, so each batch holds at most one verdict
constexpr int kBatch = 10;
// Every client call carries a deadline; generous for a loaded CI machine.
constexpr auto kDeadline = std::chrono::seconds(20);

const std::string kTask = testing::UciTaskText(PMON_SOURCE_DIR);
const std::vector<std::string> kEvents = {"normal", "collision", "fr_collision", "obstruction"};

struct Recorded {
  std::vector<std::string> labels;
  std::vector<Sample> stream;  // every window back to back
};

Recorded ReadUci() {
  const Dataset d = testing::ReadUciLp1(PMON_SOURCE_DIR);
  Recorded r;
  for (const auto& ex : d.examples) {
    r.labels.push_back(ex.event());
    const std::vector<Sample> s = ToSamples(ex.samples());
    r.stream.insert(r.stream.end(), s.begin(), s.end());
  }
  return r;
}

v1::SensorBatch Batch(std::span<const Sample> s) {
  v1::SensorBatch b;
  AppendSamples(s, &b);
  return b;
}

std::unique_ptr<grpc::ClientContext> Ctx() {
  auto c = std::make_unique<grpc::ClientContext>();
  c->set_deadline(std::chrono::system_clock::now() + kDeadline);
  return c;
}

class MonitorServerTest : public ::testing::TestWithParam<bool> {  // true: loopback TCP
 protected:
  static void SetUpTestSuite() {
    data_ = new Recorded(ReadUci());
    ASSERT_EQ(data_->labels.size(), 88u);
    ASSERT_EQ(data_->stream.size(), 88u * kWindow);
    // Independent nearest centroids of the raw windows.
    centroids_ = new std::vector<std::vector<double>>(4, std::vector<double>(kWindow * 6, 0.0));
    std::vector<int> n(4, 0);
    for (std::size_t i = 0; i < data_->labels.size(); ++i) {
      const int k = static_cast<int>(std::find(kEvents.begin(), kEvents.end(), data_->labels[i]) -
                                     kEvents.begin());
      for (int t = 0; t < kWindow; ++t) {
        for (int a = 0; a < 6; ++a)
          (*centroids_)[k][t * 6 + a] += data_->stream[i * 15 + t].wrench[a];
      }
      ++n[k];
    }
    for (int k = 0; k < 4; ++k) {
      for (double& v : (*centroids_)[k]) v /= n[k];
    }
  }

  void SetUp() override {
    std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::replace(name.begin(), name.end(), '/', '_');
    dir_ = fs::temp_directory_path() /
           ("pmon_monitor_test_" + std::to_string(::getpid()) + "_" + name);
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    std::ofstream(dir_ / "task.textproto") << kTask;
    // The dataset file the server trains from.
    Dataset d;
    d.header.set_format(kDatasetFormat);
    d.header.set_version(1);
    d.header.set_sample_rate_hz(kRateHz);
    d.header.set_task("uci_lp1");
    d.header.set_source("uci:lp1");
    for (const auto& e : kEvents) d.header.add_event_names(e);
    for (std::size_t i = 0; i < data_->labels.size(); ++i) {
      auto& ex = d.examples.emplace_back();
      ex.set_event(data_->labels[i]);
      ex.set_id("lp1-" + std::to_string(i));
      *ex.mutable_samples() = Batch(std::span(data_->stream).subspan(i * kWindow, kWindow));
    }
    dataset_ = d;
    ASSERT_TRUE(WriteDataset(dir_ / "lp1.pmds", d).ok());
    config_.listen = "127.0.0.1:0";
    config_.plugin_dirs = {PMON_TEST_PLUGIN_DIR};
    config_.model_dir = dir_ / "models";
    config_.task_file = dir_ / "task.textproto";
    ASSERT_TRUE(
        ParseJsonMessage(R"({"type":"raw","mode":"samples","frames":15})", "", &config_.features)
            .ok());
    config_.detector.set_delta_t_s(1.0 / kRateHz);
    config_.detector.set_delta_f(20 * kRateHz);
    config_.detector.set_holdoff_samples(kHoldoff);
    config_.sample_rate_hz = kRateHz;
  }

  void TearDown() override {
    server_.reset();
    fs::remove_all(dir_);
  }

  void StartServer() {
    service::SecurityOptions security;
    security.data_dirs = {dir_};  // the datasets Train and Calibrate name
    auto s = MonitorServer::Start(config_, security);
    ASSERT_TRUE(s.ok()) << s.status();
    server_ = std::move(*s);
    channel_ = GetParam()
                   ? grpc::CreateChannel(server_->address(), grpc::InsecureChannelCredentials())
                   : server_->InProcessChannel();
    stub_ = v1::MonitorService::NewStub(channel_);
  }

  // `config`: the plugin's options as JSON text (a client's typed helper makes the Struct).
  grpc::Status Load(const std::string& name, const std::string& config, v1::PluginStatus* out) {
    v1::LoadPluginRequest req;
    req.set_name(name);
    EXPECT_TRUE(ParseJsonMessage(config, "config", req.mutable_config()).ok()) << config;
    auto ctx = Ctx();
    return stub_->LoadPlugin(ctx.get(), req, out);
  }

  // Trains `plugin` from the dataset file on the server; returns the progress messages.
  grpc::Status TrainFromFile(const std::string& plugin, bool save,
                             std::vector<v1::TrainProgress>* progress) {
    auto ctx = Ctx();
    auto stream = stub_->Train(ctx.get());
    v1::TrainRequest req;
    req.mutable_start()->set_plugin(plugin);
    req.mutable_start()->set_dataset_path((dir_ / "lp1.pmds").string());
    req.mutable_start()->set_save_model(save);
    stream->Write(req);
    stream->WritesDone();
    v1::TrainProgress p;
    while (stream->Read(&p)) progress->push_back(p);
    return stream->Finish();
  }

  int Health() {
    auto h = grpc::health::v1::Health::NewStub(channel_);
    grpc::health::v1::HealthCheckRequest req;
    grpc::health::v1::HealthCheckResponse resp;
    auto ctx = Ctx();
    EXPECT_TRUE(h->Check(ctx.get(), req, &resp).ok());
    return resp.status();
  }

  std::string Nearest(std::span<const Sample> from_onset) const {
    int best = -1;
    double top = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 4; ++k) {
      double d2 = 0;
      for (int t = 0; t < kWindow; ++t) {
        for (int a = 0; a < 6; ++a) {
          const double e = from_onset[t].wrench[a] - (*centroids_)[k][t * 6 + a];
          d2 += e * e;
        }
      }
      if (d2 < top) top = d2, best = k;
    }
    return kEvents[best];
  }

  // The triggers an event detector of the server's settings finds in the stream.
  std::vector<Trigger> ExpectedTriggers() const { return TriggersIn(data_->stream); }
  static std::vector<Trigger> TriggersIn(std::span<const Sample> stream) {
    DetectorConfig c;
    c.sample_rate_hz = kRateHz;
    c.delta_t_s = 1.0 / kRateHz;
    c.delta_f = 20 * kRateHz;
    c.holdoff_samples = kHoldoff;
    EventDetector d(c);
    std::vector<Trigger> out;
    for (const Sample& s : stream) {
      if (auto t = d.Push(s)) out.push_back(*t);
    }
    return out;
  }

  static inline Recorded* data_ = nullptr;
  static inline std::vector<std::vector<double>>* centroids_ = nullptr;
  fs::path dir_;
  Dataset dataset_;
  ServerConfig config_;
  std::unique_ptr<MonitorServer> server_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::MonitorService::Stub> stub_;
};


// Sends `requests` in order on one Monitor stream, hands every response to `on_response` (on a
// reader thread, in order), and returns the call's status.
grpc::Status SendAll(v1::MonitorService::Stub* stub, std::span<const v1::MonitorRequest> requests,
                     const std::function<void(v1::MonitorResponse&)>& on_response) {
  auto ctx = Ctx();
  auto call = stub->Monitor(ctx.get());
  std::thread reader([&] {
    v1::MonitorResponse resp;
    while (call->Read(&resp)) on_response(resp);
  });
  for (const auto& q : requests) {
    if (!call->Write(q)) break;
  }
  call->WritesDone();
  reader.join();
  return call->Finish();
}

// Streams the whole record through Monitor, resetting the contact state to "approach" before each
// batch, and reads every response.
struct StreamResult {
  std::vector<v1::EventDetected> events;
  std::vector<v1::Verdict> verdicts;
  grpc::Status status;
};

StreamResult StreamAll(v1::MonitorService::Stub* stub, std::span<const Sample> stream) {
  std::vector<v1::MonitorRequest> requests;
  for (std::size_t i = 0; i < stream.size(); i += kBatch) {
    requests.emplace_back().mutable_state()->set_state("approach");
    *requests.emplace_back().mutable_batch() =
        Batch(stream.subspan(i, std::min<std::size_t>(kBatch, stream.size() - i)));
  }
  StreamResult r;
  r.status = SendAll(stub, requests, [&r](v1::MonitorResponse& resp) {
    if (resp.has_event()) r.events.push_back(resp.event());
    if (resp.has_verdict()) r.verdicts.push_back(resp.verdict());
  });
  return r;
}

}  // namespace
}  // namespace pmon::monitor
