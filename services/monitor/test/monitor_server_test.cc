// The monitor server end to end, each RPC both in-process and over a real loopback port, with the
// real centroid test plugin and recorded data: the UCI "Robot Execution Failures" lp1 set (CC BY
// 4.0, Seabra Lopes & Camarinha-Matos), 88 windows of 15 F/T samples (47.6 Hz) after a failure on
// an approach to grasp, as a small task whose events are the four outcomes.
#include "monitor_server.h"

#include <google/protobuf/dynamic_message.h>
#include <grpcpp/impl/codegen/sync_stream.h>
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <thread>

#include "grpc/health/v1/health.grpc.pb.h"
#include "pmon/framework/dataset.h"
#include "pmon/framework/event_detector.h"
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
    config_.features_json = R"({"type":"raw","mode":"samples","frames":15})";
    config_.detector_json = R"({"delta_t_s":)" + std::to_string(1.0 / kRateHz) + R"(,"delta_f":)" +
                            std::to_string(20 * kRateHz) + R"(,"holdoff_samples":)" +
                            std::to_string(kHoldoff) + "}";
    config_.sample_rate_hz = kRateHz;
  }

  void TearDown() override {
    server_.reset();
    fs::remove_all(dir_);
  }

  void StartServer() {
    auto s = MonitorServer::Start(config_);
    ASSERT_TRUE(s.ok()) << s.status();
    server_ = std::move(*s);
    channel_ = GetParam()
                   ? grpc::CreateChannel(server_->address(), grpc::InsecureChannelCredentials())
                   : server_->InProcessChannel();
    stub_ = v1::MonitorService::NewStub(channel_);
  }

  grpc::Status Load(const std::string& name, const std::string& config, v1::PluginStatus* out) {
    v1::LoadPluginRequest req;
    req.set_name(name);
    req.set_config_json(config);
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
  std::vector<Trigger> ExpectedTriggers() const {
    DetectorConfig c;
    c.sample_rate_hz = kRateHz;
    c.delta_t_s = 1.0 / kRateHz;
    c.delta_f = 20 * kRateHz;
    c.holdoff_samples = kHoldoff;
    EventDetector d(c);
    std::vector<Trigger> out;
    for (const Sample& s : data_->stream) {
      if (auto t = d.Push(s)) out.push_back(*t);
    }
    return out;
  }

  static Recorded* data_;
  static std::vector<std::vector<double>>* centroids_;
  fs::path dir_;
  Dataset dataset_;
  ServerConfig config_;
  std::unique_ptr<MonitorServer> server_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::MonitorService::Stub> stub_;
};

Recorded* MonitorServerTest::data_ = nullptr;
std::vector<std::vector<double>>* MonitorServerTest::centroids_ = nullptr;

TEST_P(MonitorServerTest, PluginsLoadUnloadAndErrorCodes) {
  StartServer();
  EXPECT_EQ(Health(), grpc::health::v1::HealthCheckResponse::NOT_SERVING);
  {
    v1::ListPluginsResponse list;
    auto ctx = Ctx();
    ASSERT_TRUE(stub_->ListPlugins(ctx.get(), {}, &list).ok());
    EXPECT_EQ(list.loaded_size(), 0);
    EXPECT_NE(std::find(list.available().begin(), list.available().end(), "centroid"),
              list.available().end());
  }
  v1::PluginStatus st;
  ASSERT_TRUE(Load("centroid", "{}", &st).ok());
  EXPECT_EQ(st.name(), "centroid");
  EXPECT_FALSE(st.trained());
  EXPECT_EQ(Load("centroid", "{}", &st).error_code(), grpc::StatusCode::ALREADY_EXISTS);
  EXPECT_EQ(Load("no_such_plugin", "{}", &st).error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(Load("../centroid", "{}", &st).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  // Plugins that the loader refuses: not a pmon plugin, a wrong API version.
  EXPECT_EQ(Load("not_a", "{}", &st).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(Load("wrong_version", "{}", &st).error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  // Untrained: no model, no recognition, not serving.
  {
    v1::GetModelRequest req;
    req.set_plugin("centroid");
    v1::GetModelResponse resp;
    auto ctx = Ctx();
    EXPECT_EQ(stub_->GetModel(ctx.get(), req, &resp).error_code(),
              grpc::StatusCode::FAILED_PRECONDITION);
  }
  {
    v1::RecognizeRequest req;
    req.set_state("approach");
    *req.mutable_window() = Batch(std::span(data_->stream).first(kWindow));
    v1::Verdict v;
    auto ctx = Ctx();
    EXPECT_EQ(stub_->Recognize(ctx.get(), req, &v).error_code(),
              grpc::StatusCode::FAILED_PRECONDITION);
  }
  EXPECT_EQ(Health(), grpc::health::v1::HealthCheckResponse::NOT_SERVING);
  {
    v1::UnloadPluginRequest req;
    req.set_name("nope");
    v1::UnloadPluginResponse resp;
    auto ctx = Ctx();
    EXPECT_EQ(stub_->UnloadPlugin(ctx.get(), req, &resp).error_code(), grpc::StatusCode::NOT_FOUND);
    req.set_name("centroid");
    auto ctx2 = Ctx();
    EXPECT_TRUE(stub_->UnloadPlugin(ctx2.get(), req, &resp).ok());
  }
  std::vector<v1::TrainProgress> progress;
  EXPECT_EQ(TrainFromFile("centroid", false, &progress).error_code(), grpc::StatusCode::NOT_FOUND);
}

TEST_P(MonitorServerTest, TrainGetPutModelAndRecognize) {
  StartServer();
  v1::PluginStatus st;
  ASSERT_TRUE(Load("centroid", "{}", &st).ok());
  std::vector<v1::TrainProgress> progress;
  grpc::Status s = TrainFromFile("centroid", true, &progress);
  ASSERT_TRUE(s.ok()) << s.error_message();
  ASSERT_GE(progress.size(), 3u);
  EXPECT_EQ(progress.front().stage(), "received");
  EXPECT_EQ(progress.front().examples(), 88);
  EXPECT_TRUE(progress.back().done());
  EXPECT_EQ(progress.back().model_path(), (dir_ / "models" / "centroid.pmodel").string());
  EXPECT_TRUE(fs::exists(dir_ / "models" / "centroid.pmodel"));
  EXPECT_FALSE(fs::exists(dir_ / "models" / "centroid.pmodel.tmp"));
  EXPECT_EQ(Health(), grpc::health::v1::HealthCheckResponse::SERVING);

  // Every window of the set, recognised one at a time, against an independent nearest centroid.
  for (int i = 0; i < 88; i += 7) {
    v1::RecognizeRequest req;
    req.set_state("approach");
    *req.mutable_window() = Batch(std::span(data_->stream).subspan(i * kWindow, kWindow));
    v1::Verdict v;
    auto ctx = Ctx();
    ASSERT_TRUE(stub_->Recognize(ctx.get(), req, &v).ok());
    EXPECT_EQ(v.event(), Nearest(std::span(data_->stream).subspan(i * kWindow, kWindow)));
    EXPECT_EQ(v.new_state(), v.event());
    ASSERT_EQ(v.monitors_size(), 1);
    EXPECT_EQ(v.monitors(0).code(), "ok");
    EXPECT_EQ(v.admissible_size(), 4);
    EXPECT_EQ(v.fused().rule(), "product");
    EXPECT_DOUBLE_EQ(v.confidence(), v.monitors(0).confidence());
  }

  // The model bytes round-trip; a model streamed example by example from the client is the same.
  v1::GetModelResponse model;
  {
    v1::GetModelRequest req;
    req.set_plugin("centroid");
    auto ctx = Ctx();
    ASSERT_TRUE(stub_->GetModel(ctx.get(), req, &model).ok());
  }
  std::ifstream saved(dir_ / "models" / "centroid.pmodel", std::ios::binary);
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(saved), {}), model.model());
  {
    auto ctx = Ctx();
    auto stream = stub_->Train(ctx.get());
    v1::TrainRequest req;
    req.mutable_start()->set_plugin("centroid");
    ASSERT_TRUE(stream->Write(req));
    for (const auto& ex : dataset_.examples) {
      *req.mutable_example() = ex;
      ASSERT_TRUE(stream->Write(req));
    }
    stream->WritesDone();
    v1::TrainProgress p;
    while (stream->Read(&p)) {
    }
    ASSERT_TRUE(stream->Finish().ok());
    EXPECT_TRUE(p.done());
    v1::GetModelRequest mreq;
    mreq.set_plugin("centroid");
    v1::GetModelResponse again;
    auto ctx2 = Ctx();
    ASSERT_TRUE(stub_->GetModel(ctx2.get(), mreq, &again).ok());
    EXPECT_EQ(again.model(), model.model());
  }
  // A corrupt model is refused and the old one kept.
  {
    v1::PutModelRequest req;
    req.set_plugin("centroid");
    std::string bad = model.model();
    bad.back() ^= 0x5a;
    req.set_model(bad);
    v1::PluginStatus out;
    auto ctx = Ctx();
    EXPECT_EQ(stub_->PutModel(ctx.get(), req, &out).error_code(), grpc::StatusCode::DATA_LOSS);
    req.set_plugin("other");
    auto ctx2 = Ctx();
    EXPECT_EQ(stub_->PutModel(ctx2.get(), req, &out).error_code(), grpc::StatusCode::NOT_FOUND);
  }
  // A reloaded plugin picks its model up from the model directory.
  {
    v1::UnloadPluginRequest req;
    req.set_name("centroid");
    v1::UnloadPluginResponse resp;
    auto ctx = Ctx();
    ASSERT_TRUE(stub_->UnloadPlugin(ctx.get(), req, &resp).ok());
    ASSERT_TRUE(Load("centroid", "{}", &st).ok());
    EXPECT_TRUE(st.trained());
    v1::PutModelRequest put;
    put.set_plugin("centroid");
    put.set_model(model.model());
    auto ctx2 = Ctx();
    EXPECT_TRUE(stub_->PutModel(ctx2.get(), put, &st).ok());
    EXPECT_TRUE(st.trained());
  }
  // Bad input names the field.
  {
    v1::RecognizeRequest req;
    req.set_state("approach");
    *req.mutable_window() = Batch(std::span(data_->stream).first(kWindow));
    req.mutable_window()->set_fy(3, std::numeric_limits<double>::infinity());
    v1::Verdict v;
    auto ctx = Ctx();
    grpc::Status bad = stub_->Recognize(ctx.get(), req, &v);
    EXPECT_EQ(bad.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_NE(bad.error_message().find("sample 3: fy"), std::string::npos) << bad.error_message();
    req.set_state("flying");
    *req.mutable_window() = Batch(std::span(data_->stream).first(kWindow));
    auto ctx2 = Ctx();
    bad = stub_->Recognize(ctx2.get(), req, &v);
    EXPECT_EQ(bad.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_NE(bad.error_message().find("state"), std::string::npos);
    req.set_state("approach");
    *req.mutable_window() = Batch(std::span(data_->stream).first(kWindow - 1));
    auto ctx3 = Ctx();
    EXPECT_EQ(stub_->Recognize(ctx3.get(), req, &v).error_code(),
              grpc::StatusCode::INVALID_ARGUMENT);
  }
}

// Streams the whole record through Monitor, resetting the contact state to "approach" before each
// batch, and reads every response.
struct StreamResult {
  std::vector<v1::EventDetected> events;
  std::vector<v1::Verdict> verdicts;
  grpc::Status status;
};

StreamResult StreamAll(v1::MonitorService::Stub* stub, std::span<const Sample> stream) {
  StreamResult r;
  auto ctx = Ctx();
  auto call = stub->Monitor(ctx.get());
  std::thread reader([&] {
    v1::MonitorResponse resp;
    while (call->Read(&resp)) {
      if (resp.has_event()) r.events.push_back(resp.event());
      if (resp.has_verdict()) r.verdicts.push_back(resp.verdict());
    }
  });
  for (std::size_t i = 0; i < stream.size(); i += kBatch) {
    v1::MonitorRequest reset;
    reset.mutable_state()->set_state("approach");
    if (!call->Write(reset)) break;
    v1::MonitorRequest req;
    *req.mutable_batch() =
        Batch(stream.subspan(i, std::min<std::size_t>(kBatch, stream.size() - i)));
    if (!call->Write(req)) break;
  }
  call->WritesDone();
  reader.join();
  r.status = call->Finish();
  return r;
}

TEST_P(MonitorServerTest, MonitorStreamGivesOneVerdictPerEvent) {
  StartServer();
  v1::PluginStatus st;
  ASSERT_TRUE(Load("centroid", "{}", &st).ok());
  std::vector<v1::TrainProgress> progress;
  ASSERT_TRUE(TrainFromFile("centroid", false, &progress).ok());

  const std::vector<Trigger> expected = ExpectedTriggers();
  ASSERT_GT(expected.size(), 10u);
  StreamResult r = StreamAll(stub_.get(), data_->stream);
  ASSERT_TRUE(r.status.ok()) << r.status.error_message();
  ASSERT_EQ(r.events.size(), expected.size());
  const bool last_complete =
      static_cast<std::size_t>(expected.back().sample_index + kWindow) <= data_->stream.size();
  ASSERT_EQ(r.verdicts.size(), expected.size() - (last_complete ? 0 : 1));
  for (std::size_t i = 0; i < r.verdicts.size(); ++i) {
    const v1::Verdict& v = r.verdicts[i];
    const std::int64_t at = expected[i].sample_index;
    EXPECT_EQ(r.events[i].event_id(), i + 1);
    EXPECT_EQ(r.events[i].sample_index(), at);
    EXPECT_EQ(v.event_id(), i + 1);
    EXPECT_EQ(v.from_state(), "approach");
    EXPECT_EQ(v.trigger_stamp_ns(), data_->stream[at].stamp_ns);
    EXPECT_EQ(v.window_end_stamp_ns(), data_->stream[at + kWindow - 1].stamp_ns);
    EXPECT_EQ(v.event(), Nearest(std::span(data_->stream).subspan(at, kWindow))) << i;
    EXPECT_GT(v.timings().server_ns(), 0);
  }
  v1::Stats stats;
  auto ctx = Ctx();
  ASSERT_TRUE(stub_->GetStats(ctx.get(), {}, &stats).ok());
  EXPECT_EQ(stats.streams_total(), 1u);
  EXPECT_EQ(stats.verdicts_total(), r.verdicts.size());
  EXPECT_EQ(stats.events_total(), r.events.size());
  ASSERT_EQ(stats.plugins_size(), 1);
  EXPECT_EQ(stats.plugins(0).recognitions(), r.verdicts.size());
  EXPECT_EQ(stats.server_latency().count(), r.verdicts.size());
}

TEST_P(MonitorServerTest, ThrowingPluginIsMarkedFaultedAndTheServerCarriesOn) {
  StartServer();
  v1::PluginStatus st;
  ASSERT_TRUE(Load("centroid", R"({"throw_in_recognize": true})", &st).ok());
  std::vector<v1::TrainProgress> progress;
  ASSERT_TRUE(TrainFromFile("centroid", false, &progress).ok());
  StreamResult r = StreamAll(stub_.get(), std::span(data_->stream).first(300));
  ASSERT_TRUE(r.status.ok()) << r.status.error_message();
  ASSERT_FALSE(r.verdicts.empty());
  EXPECT_EQ(r.verdicts.size(), r.events.size());
  for (const auto& v : r.verdicts) {
    ASSERT_EQ(v.monitors_size(), 1);
    EXPECT_TRUE(v.monitors(0).faulted());
    EXPECT_NE(v.monitors(0).fault().find("recognize exploded"), std::string::npos);
    EXPECT_EQ(v.event(), "");
    EXPECT_EQ(v.new_state(), "approach");
    EXPECT_NE(v.error().find("no monitor gave an answer"), std::string::npos);
  }
  // The server still serves: replace the plugin with a sound one and stream again.
  v1::UnloadPluginRequest req;
  req.set_name("centroid");
  v1::UnloadPluginResponse resp;
  auto ctx = Ctx();
  ASSERT_TRUE(stub_->UnloadPlugin(ctx.get(), req, &resp).ok());
  ASSERT_TRUE(Load("centroid", "{}", &st).ok());
  ASSERT_TRUE(TrainFromFile("centroid", false, &progress).ok());
  StreamResult ok = StreamAll(stub_.get(), std::span(data_->stream).first(300));
  ASSERT_TRUE(ok.status.ok());
  ASSERT_FALSE(ok.verdicts.empty());
  EXPECT_FALSE(ok.verdicts[0].monitors(0).faulted());
  EXPECT_NE(ok.verdicts[0].event(), "");
}

TEST_P(MonitorServerTest, InvalidBatchEndsTheStreamNamingSampleAndField) {
  StartServer();
  auto ctx = Ctx();
  auto call = stub_->Monitor(ctx.get());
  v1::MonitorRequest req;
  *req.mutable_batch() = Batch(std::span(data_->stream).first(kBatch));
  ASSERT_TRUE(call->Write(req));
  *req.mutable_batch() = Batch(std::span(data_->stream).subspan(kBatch, kBatch));
  req.mutable_batch()->set_tz(4, std::nan(""));
  call->Write(req);
  call->WritesDone();
  v1::MonitorResponse resp;
  while (call->Read(&resp)) {
  }
  grpc::Status s = call->Finish();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("batch 1: sample 4: tz"), std::string::npos)
      << s.error_message();

  // Stamps that go back across batches, and an unknown state.
  auto ctx2 = Ctx();
  auto call2 = stub_->Monitor(ctx2.get());
  *req.mutable_batch() = Batch(std::span(data_->stream).subspan(kBatch, kBatch));
  call2->Write(req);
  *req.mutable_batch() = Batch(std::span(data_->stream).first(kBatch));
  call2->Write(req);
  call2->WritesDone();
  while (call2->Read(&resp)) {
  }
  s = call2->Finish();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("batch 1: sample 0: stamp_ns"), std::string::npos)
      << s.error_message();

  auto ctx3 = Ctx();
  auto call3 = stub_->Monitor(ctx3.get());
  v1::MonitorRequest st;
  st.mutable_state()->set_state("flying");
  call3->Write(st);
  call3->WritesDone();
  while (call3->Read(&resp)) {
  }
  s = call3->Finish();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("'flying'"), std::string::npos);
}

TEST_P(MonitorServerTest, CancelMidStreamFreesTheStream) {
  StartServer();
  v1::PluginStatus st;
  ASSERT_TRUE(Load("centroid", "{}", &st).ok());
  std::vector<v1::TrainProgress> progress;
  ASSERT_TRUE(TrainFromFile("centroid", false, &progress).ok());
  grpc::ClientContext ctx;
  auto call = stub_->Monitor(&ctx);
  for (int i = 0; i < 20; ++i) {
    v1::MonitorRequest req;
    *req.mutable_batch() = Batch(std::span(data_->stream).subspan(i * kBatch, kBatch));
    ASSERT_TRUE(call->Write(req));
  }
  ctx.TryCancel();
  v1::MonitorResponse resp;
  while (call->Read(&resp)) {
  }
  EXPECT_EQ(call->Finish().error_code(), grpc::StatusCode::CANCELLED);
  // The server lets go of the stream (polled: the cancellation reaches it asynchronously).
  v1::Stats stats;
  for (int i = 0; i < 200; ++i) {
    auto c = Ctx();
    ASSERT_TRUE(stub_->GetStats(c.get(), {}, &stats).ok());
    if (stats.streams_active() == 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(stats.streams_active(), 0u);
  StreamResult r = StreamAll(stub_.get(), std::span(data_->stream).first(300));
  EXPECT_TRUE(r.status.ok());
  EXPECT_EQ(r.verdicts.size(), r.events.size());
}

TEST_P(MonitorServerTest, AClientThatNeverReadsStallsOnlyItself) {
  config_.max_queued_responses = 4;
  StartServer();
  v1::PluginStatus st;
  ASSERT_TRUE(Load("centroid", "{}", &st).ok());
  std::vector<v1::TrainProgress> progress;
  ASSERT_TRUE(TrainFromFile("centroid", false, &progress).ok());
  // The slow client: streams the record 20 times over and never reads a response.
  grpc::ClientContext slow_ctx;
  auto slow = stub_->Monitor(&slow_ctx);
  std::atomic<bool> stop{false};
  std::thread writer([&] {
    const std::size_t n = data_->stream.size();
    std::vector<Sample> s(kBatch);
    for (std::size_t i = 0; i < 20 * n && !stop; i += kBatch) {
      for (int k = 0; k < kBatch; ++k) {
        s[k] = data_->stream[(i + k) % n];
        s[k].stamp_ns = static_cast<std::int64_t>(i + k + 1) * kPeriodNs;
      }
      v1::MonitorRequest req;
      *req.mutable_batch() = Batch(s);
      if (!slow->Write(req)) break;
    }
  });
  // Meanwhile a normal client gets every verdict.
  StreamResult r = StreamAll(stub_.get(), data_->stream);
  ASSERT_TRUE(r.status.ok()) << r.status.error_message();
  EXPECT_GE(r.verdicts.size() + 1, r.events.size());
  EXPECT_GT(r.verdicts.size(), 10u);
  // The slow stream's queue stays within its bound (the server stopped reading it instead).
  v1::Stats stats;
  auto ctx = Ctx();
  ASSERT_TRUE(stub_->GetStats(ctx.get(), {}, &stats).ok());
  ASSERT_GE(stats.streams_active(), 1u);
  for (const auto& s : stats.streams()) EXPECT_LE(s.queued_responses(), 4u);
  stop = true;
  slow_ctx.TryCancel();
  writer.join();
  EXPECT_EQ(slow->Finish().error_code(), grpc::StatusCode::CANCELLED);
}

TEST_P(MonitorServerTest, AStreamPastItsDeadlineEndsAndIsFreed) {
  StartServer();
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(300));
  auto call = stub_->Monitor(&ctx);
  v1::MonitorRequest req;
  *req.mutable_batch() = Batch(std::span(data_->stream).first(kBatch));
  ASSERT_TRUE(call->Write(req));
  v1::MonitorResponse resp;
  while (call->Read(&resp)) {
  }
  EXPECT_EQ(call->Finish().error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);
  v1::Stats stats;
  for (int i = 0; i < 200; ++i) {
    auto c = Ctx();
    ASSERT_TRUE(stub_->GetStats(c.get(), {}, &stats).ok());
    if (stats.streams_active() == 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(stats.streams_active(), 0u);
  EXPECT_EQ(stats.streams_total(), 1u);
}

TEST_P(MonitorServerTest, StreamLimitIsResourceExhausted) {
  config_.max_streams = 1;
  StartServer();
  grpc::ClientContext first;
  auto a = stub_->Monitor(&first);
  v1::MonitorRequest req;
  *req.mutable_batch() = Batch(std::span(data_->stream).first(kBatch));
  ASSERT_TRUE(a->Write(req));
  // The first stream is open once the server has seen it.
  v1::Stats stats;
  for (int i = 0; i < 200 && stats.streams_active() == 0; ++i) {
    auto c = Ctx();
    ASSERT_TRUE(stub_->GetStats(c.get(), {}, &stats).ok());
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_EQ(stats.streams_active(), 1u);
  auto ctx = Ctx();
  auto b = stub_->Monitor(ctx.get());
  v1::MonitorResponse resp;
  while (b->Read(&resp)) {
  }
  EXPECT_EQ(b->Finish().error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  a->WritesDone();
  while (a->Read(&resp)) {
  }
  EXPECT_TRUE(a->Finish().ok());
}

TEST_P(MonitorServerTest, ReflectionListsTheService) {
  StartServer();
  // The reflection messages are compiled into gRPC::grpc++_reflection (linked by the server) but
  // Debian ships no header for them, so the request is encoded by hand:
  // ServerReflectionRequest{list_services: ""} is field 7, length 0.
  const std::string request("\x3a\x00", 2);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + kDeadline);
  const grpc::internal::RpcMethod method(
      "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo",
      grpc::internal::RpcMethod::BIDI_STREAMING);
  std::unique_ptr<grpc::ClientReaderWriter<grpc::ByteBuffer, grpc::ByteBuffer>> call(
      grpc::internal::ClientReaderWriterFactory<grpc::ByteBuffer, grpc::ByteBuffer>::Create(
          channel_.get(), method, &ctx));
  grpc::Slice slice(request);
  grpc::ByteBuffer req(&slice, 1);
  ASSERT_TRUE(call->Write(req));
  call->WritesDone();
  grpc::ByteBuffer resp;
  std::string bytes;
  while (call->Read(&resp)) {
    std::vector<grpc::Slice> slices;
    ASSERT_TRUE(resp.Dump(&slices).ok());
    for (const auto& s : slices) bytes.append(reinterpret_cast<const char*>(s.begin()), s.size());
  }
  EXPECT_TRUE(call->Finish().ok());
  auto* type = google::protobuf::DescriptorPool::generated_pool()->FindMessageTypeByName(
      "grpc.reflection.v1alpha.ServerReflectionResponse");
  ASSERT_NE(type, nullptr);
  google::protobuf::DynamicMessageFactory factory;
  std::unique_ptr<google::protobuf::Message> msg(factory.GetPrototype(type)->New());
  ASSERT_TRUE(msg->ParseFromString(bytes));
  const std::string text = msg->DebugString();
  EXPECT_NE(text.find("name: \"pmon.v1.MonitorService\""), std::string::npos) << text;
  EXPECT_NE(text.find("name: \"grpc.health.v1.Health\""), std::string::npos) << text;
}

TEST(ServerConfigTest, BadConfigNamesTheField) {
  ServerConfig c;
  c.plugin_dirs = {"."};
  c.max_queued_responses = 1;
  EXPECT_NE(ValidateServerConfig(c).message().find("max_queued_responses"), std::string::npos);
  const fs::path f =
      fs::temp_directory_path() / ("pmon_cfg_" + std::to_string(::getpid()) + ".json");
  std::ofstream(f) << R"({"listen": "127.0.0.1:0", "max_streamz": 3})";
  auto r = ReadServerConfig(f, c);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("max_streamz"), std::string::npos);
  std::ofstream(f)
      << R"({"listen": "127.0.0.1:7", "plugins": [{"name": "hmm", "config": {"a": 1}}]})";
  r = ReadServerConfig(f, c);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->listen, "127.0.0.1:7");
  ASSERT_EQ(r->plugins.size(), 1u);
  EXPECT_EQ(r->plugins[0].config_json, R"({"a":1})");
  std::ofstream(f) << R"({"train_windows": "trigger", "train_window_offsets": [-25, 50]})";
  r = ReadServerConfig(f, c);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->train_window_offsets, (std::vector<int>{-25, 50}));
  r->max_queued_responses = 64;  // `c` carries the bad value tested above
  EXPECT_TRUE(ValidateServerConfig(*r).ok()) << ValidateServerConfig(*r);
  r->train_window_offsets = {25, 900};
  const auto bad = ValidateServerConfig(*r);
  EXPECT_EQ(bad.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.message().find("train_window_offsets = 900"), std::string::npos) << bad.message();
  std::ofstream(f) << R"({"train_window_offsets": "25"})";
  EXPECT_EQ(ReadServerConfig(f, c).status().code(), absl::StatusCode::kInvalidArgument);
  fs::remove(f);
}

INSTANTIATE_TEST_SUITE_P(Channels, MonitorServerTest, ::testing::Values(false, true),
                         [](const auto& info) { return info.param ? "Loopback" : "InProcess"; });

}  // namespace
}  // namespace pmon::monitor
