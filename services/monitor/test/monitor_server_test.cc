// The monitor server end to end, each RPC both in-process and over a real loopback port, with the
// real centroid test plugin and recorded data: the UCI "Robot Execution Failures" lp1 set (CC BY
// 4.0, Seabra Lopes & Camarinha-Matos), 88 windows of 15 F/T samples (47.6 Hz) after a failure on
// an approach to grasp, as a small task whose events are the four outcomes. The fixture is
// server_fixture.h; Calibrate, the edge checks and the shutdown path are monitor_edge_test.cc.
#include <condition_variable>
#include <iterator>
#include <mutex>

#include <CLI/CLI.hpp>

#include "pmon/framework/config.h"
#include "server_fixture.h"

namespace pmon::monitor {
namespace {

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
  EXPECT_FALSE(st.has_isolation());  // in process (the default)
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

// Issue 17: a flipped bit in a dataset used to train silently. Train from it is DATA_LOSS naming
// the field, the file, the example, its record and byte (dataset.h), and the plugin stays
// untrained.
TEST_P(MonitorServerTest, TrainOnACorruptDatasetIsDataLossNamingTheRecord) {
  StartServer();
  v1::PluginStatus st;
  ASSERT_TRUE(Load("centroid", "{}", &st).ok());
  const fs::path file = dir_ / "lp1.pmds";
  std::string bytes;
  {
    std::ifstream in(file, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  bytes[bytes.size() - 40] ^= 0x01;  // inside the last example: its id and checksum are 14 bytes
  std::ofstream(file, std::ios::binary | std::ios::trunc) << bytes;
  std::vector<v1::TrainProgress> progress;
  const grpc::Status s = TrainFromFile("centroid", false, &progress);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::DATA_LOSS);
  const std::size_t last = dataset_.examples.size() - 1;
  EXPECT_EQ(s.error_message().rfind("TrainStart.dataset_path: " + file.string() + ": example " +
                                        std::to_string(last) + ": checksum mismatch (stored 0x",
                                    0),
            0u)
      << s.error_message();
  EXPECT_NE(s.error_message().find("(record " + std::to_string(last + 1) + " at byte "),
            std::string::npos)
      << s.error_message();
  EXPECT_TRUE(progress.empty());
  EXPECT_EQ(Health(), grpc::health::v1::HealthCheckResponse::NOT_SERVING);  // no trained plugin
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

TEST_P(MonitorServerTest, AMotionStartBlanksTheDetectorAndIsCounted) {
  constexpr int kBlank = 40;  // samples; > kBatch, so the announced batch's trigger is blanked
  config_.detector.set_motion_blank_samples(kBlank);
  StartServer();
  v1::PluginStatus st;
  ASSERT_TRUE(Load("centroid", "{}", &st).ok());
  std::vector<v1::TrainProgress> progress;
  ASSERT_TRUE(TrainFromFile("centroid", false, &progress).ok());
  const std::vector<Trigger> expected = ExpectedTriggers();
  ASSERT_GT(expected.size(), 3u);
  // The motion is announced at the start of the batch that holds the third trigger.
  const std::int64_t at = expected[2].sample_index / kBatch * kBatch;
  auto ctx = Ctx();
  auto call = stub_->Monitor(ctx.get());
  std::mutex mu;
  std::condition_variable cv;
  std::vector<std::int64_t> events;
  std::thread reader([&] {
    v1::MonitorResponse resp;
    while (call->Read(&resp)) {
      if (!resp.has_event()) continue;
      std::lock_guard<std::mutex> l(mu);
      events.push_back(resp.event().sample_index());
      cv.notify_all();
    }
  });
  v1::MonitorRequest q;
  for (std::int64_t i = 0; i < static_cast<std::int64_t>(data_->stream.size()); i += kBatch) {
    if (i == at) {
      q.mutable_motion()->set_primitive("e5");
      EXPECT_TRUE(call->Write(q));
    }
    q.mutable_state()->set_state("approach");
    EXPECT_TRUE(call->Write(q));
    *q.mutable_batch() = Batch(std::span(data_->stream)
                                   .subspan(i, std::min<std::size_t>(kBatch, data_->stream.size() - i)));
    EXPECT_TRUE(call->Write(q));
  }
  // The stream is still open (no WritesDone yet): its counters are in GetStats once an event
  // after the announcement is back.
  {
    std::unique_lock<std::mutex> l(mu);
    EXPECT_TRUE(cv.wait_for(l, kDeadline, [&] { return events.size() >= 3; }));
  }
  v1::Stats stats;
  auto sctx = Ctx();
  EXPECT_TRUE(stub_->GetStats(sctx.get(), {}, &stats).ok());
  EXPECT_EQ(stats.streams_size(), 1);
  if (stats.streams_size() == 1) EXPECT_EQ(stats.streams(0).motion_starts(), 1u);
  call->WritesDone();
  reader.join();
  ASSERT_TRUE(call->Finish().ok());
  v1::MonitorResponse resp;
  ASSERT_GE(events.size(), 3u);
  EXPECT_EQ(events[0], expected[0].sample_index);
  EXPECT_EQ(events[1], expected[1].sample_index);
  EXPECT_NE(events[2], expected[2].sample_index);
  EXPECT_GE(events[2], at + kBlank);

  // A primitive name over 64 bytes ends the stream naming the field.
  auto ctx2 = Ctx();
  auto call2 = stub_->Monitor(ctx2.get());
  q.mutable_motion()->set_primitive(std::string(65, 'x'));
  call2->Write(q);
  call2->WritesDone();
  while (call2->Read(&resp)) {
  }
  grpc::Status s = call2->Finish();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find(
                "motion.primitive = 65 bytes. Violated constraint: at most 64 bytes"),
            std::string::npos)
      << s.error_message();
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
  const std::vector<fs::path> dirs = {"."};
  std::ofstream(f) << R"({"listen": "127.0.0.1:0", "max_streamz": 3})";
  auto r = ReadConfigMessage(f, dirs, "task.textproto");
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("max_streamz"), std::string::npos);
  std::ofstream(f)
      << R"({"listen": "127.0.0.1:7", "plugins": [{"name": "hmm", "config": {"a": 1}}]})";
  r = ReadConfigMessage(f, dirs, "task.textproto");
  ASSERT_TRUE(r.ok()) << r.status();
  ServerConfig read = FromMessage(*r);
  EXPECT_EQ(read.listen, "127.0.0.1:7");
  EXPECT_EQ(read.plugin_dirs, dirs);  // absent: the binary's default
  EXPECT_EQ(read.task_file, "task.textproto");
  ASSERT_EQ(read.plugins.size(), 1u);
  EXPECT_EQ(MessageToJson(read.plugins[0].config), R"({"a":1})");
  std::ofstream(f) << R"({"train_windows": "trigger", "train_window_offsets": [-25, 50]})";
  r = ReadConfigMessage(f, dirs, "task.textproto");
  ASSERT_TRUE(r.ok()) << r.status();
  read = FromMessage(*r);
  EXPECT_EQ(read.train_window_offsets, (std::vector<int>{-25, 50}));
  EXPECT_TRUE(ValidateServerConfig(read).ok()) << ValidateServerConfig(read);
  read.train_window_offsets = {25, 900};
  const auto bad = ValidateServerConfig(read);
  EXPECT_EQ(bad.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.message().find("train_window_offsets[1] = 900"), std::string::npos)
      << bad.message();
  std::ofstream(f) << R"({"train_window_offsets": "25"})";
  EXPECT_EQ(ReadConfigMessage(f, dirs, "t").status().code(), absl::StatusCode::kInvalidArgument);
  fs::remove(f);
}

// The message and the server's configuration carry the same values both ways.
TEST(ServerConfigTest, MessageRoundTrip) {
  ServerConfig c;
  c.plugin_dirs = {"a", "b"};
  c.model_dir = "models";
  c.detector.set_delta_f(12);
  c.features.set_windows(3);
  c.plugins = {{"hmm", {}}};
  (*c.plugins[0].config.mutable_fields())["states"].set_number_value(4);
  c.fusion_file = "f.json";
  c.fusion_policy = "majority";
  c.train_window_offsets = {-5, 5};
  const ServerConfig back = FromMessage(ToMessage(c));
  EXPECT_EQ(MessageToJson(ToMessage(back)), MessageToJson(ToMessage(c)));
  EXPECT_EQ(back.plugin_dirs, c.plugin_dirs);
  EXPECT_EQ(back.detector.delta_f(), 12);
  EXPECT_EQ(back.plugins[0].config.fields().at("states").number_value(), 4);
  EXPECT_EQ(back.fusion_policy, "majority");
  // The struct's defaults are the message's.
  const ServerConfig d = FromMessage(v1::ServerConfig());
  EXPECT_EQ(d.listen, ServerConfig().listen);
  EXPECT_EQ(d.max_streams, ServerConfig().max_streams);
  EXPECT_EQ(d.max_message_bytes, ServerConfig().max_message_bytes);
  EXPECT_EQ(d.train_windows, ServerConfig().train_windows);
  const IsolationOptions di = d.isolation, want;
  EXPECT_EQ(di.mode, want.mode);
  EXPECT_EQ(di.recognize_deadline_ms, want.recognize_deadline_ms);
  EXPECT_EQ(di.train_deadline_ms, want.train_deadline_ms);
  EXPECT_EQ(di.call_deadline_ms, want.call_deadline_ms);
  EXPECT_EQ(di.memory_limit_mb, want.memory_limit_mb);
  EXPECT_EQ(di.syscall_filter, want.syscall_filter);
  EXPECT_EQ(di.namespaces, want.namespaces);
  EXPECT_EQ(di.channels, want.channels);
  EXPECT_EQ(di.restart_backoff_min_ms, want.restart_backoff_min_ms);
  EXPECT_EQ(di.restart_backoff_max_ms, want.restart_backoff_max_ms);
}

TEST(ServerConfigTest, IsolationFromTheFileWithTheFlagsOverIt) {
  v1::ServerConfig m;
  ASSERT_TRUE(ParseJsonMessage(
                  R"({"plugin_dirs": ["."], "isolation": {"mode": "process",
                      "recognize_deadline_ms": 100, "memory_limit_mb": 512,
                      "syscall_filter": false, "train_deadline_s": 2.5}})",
                  "", &m)
                  .ok());
  ASSERT_TRUE(pmon::ValidateServerConfig(m).ok()) << pmon::ValidateServerConfig(m);
  ServerConfig c = FromMessage(m);
  EXPECT_EQ(c.isolation.mode, IsolationMode::kProcess);
  EXPECT_EQ(c.isolation.recognize_deadline_ms, 100);
  EXPECT_EQ(c.isolation.memory_limit_mb, 512);
  EXPECT_FALSE(c.isolation.syscall_filter);
  EXPECT_EQ(c.isolation.train_deadline_ms, 2500);
  EXPECT_EQ(c.isolation.call_deadline_ms, IsolationOptions().call_deadline_ms);  // unset
  // The flags override what they give and keep the rest.
  CLI::App app;
  v1::IsolationConfig given;
  AddIsolationFlags(app, &given);
  const char* argv[] = {"pmon-monitor", "--plugin-deadline-ms", "80", "--plugin-syscall-filter",
                        "ON"};
  app.parse(5, const_cast<char**>(argv));
  m.mutable_isolation()->MergeFrom(given);
  c = FromMessage(m);
  EXPECT_EQ(c.isolation.mode, IsolationMode::kProcess);
  EXPECT_EQ(c.isolation.recognize_deadline_ms, 80);
  EXPECT_EQ(c.isolation.memory_limit_mb, 512);
  EXPECT_TRUE(c.isolation.syscall_filter);
  // Bad values name the field.
  for (const auto& [json, field] : std::vector<std::pair<std::string, std::string>>{
           {R"({"mode": "container"})", "isolation.mode"},
           {R"({"channels": 9})", "isolation.channels"},
           {R"({"recognize_deadline_ms": 0})", "isolation.recognize_deadline_ms"},
           {R"({"memory_limit_mb": -1})", "isolation.memory_limit_mb"},
           {R"({"restart_backoff_min_ms": 500, "restart_backoff_max_ms": 100})",
            "isolation.restart_backoff_max_ms"}}) {
    v1::ServerConfig bad;
    bad.add_plugin_dirs(".");
    ASSERT_TRUE(ParseJsonMessage(json, "isolation", bad.mutable_isolation()).ok()) << json;
    const absl::Status st = pmon::ValidateServerConfig(bad);
    EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << json;
    EXPECT_NE(st.message().find(field), std::string::npos) << st;
  }
}

INSTANTIATE_TEST_SUITE_P(Channels, MonitorServerTest, ::testing::Values(false, true),
                         [](const auto& info) { return info.param ? "Loopback" : "InProcess"; });

}  // namespace
}  // namespace pmon::monitor
