// The monitor on its own, through the server (in process and over loopback TCP): after a
// Calibrate with a dataset every verdict carries the belief (top states, entropy, hard state),
// the window's novelty and its threshold; a window unlike every calibration window comes out
// `unknown`, and GetStats gives the stream's anomaly summary while it runs.
#include "server_fixture.h"

namespace pmon::monitor {
namespace {

TEST_P(MonitorServerTest, VerdictsCarryBeliefNoveltyAndUnknown) {
  StartServer();
  v1::PluginStatus st;
  ASSERT_TRUE(Load("centroid", "{}", &st).ok());
  std::vector<v1::TrainProgress> progress;
  ASSERT_TRUE(TrainFromFile("centroid", false, &progress).ok());
  // Calibrated on the windows the centroids recognise (each event keeps at least 3): a window
  // the recogniser gets wrong looks novel to it, and with 1 % of fewer than 100 windows the
  // threshold would be their maximum.
  Dataset cal = dataset_;
  cal.examples.clear();
  for (std::size_t i = 0; i < data_->labels.size(); ++i) {
    if (Nearest(std::span(data_->stream).subspan(i * kWindow, kWindow)) == data_->labels[i])
      cal.examples.push_back(dataset_.examples[i]);
  }
  ASSERT_GE(cal.examples.size(), 40u);
  ASSERT_TRUE(WriteDataset(dir_ / "cal.pmds", cal).ok());
  v1::CalibrateRequest req;
  req.set_dataset_path((dir_ / "cal.pmds").string());
  req.set_policy("calibrated_product");
  v1::CalibrateResponse resp;
  {
    auto ctx = Ctx();
    grpc::Status s = stub_->Calibrate(ctx.get(), req, &resp);
    ASSERT_TRUE(s.ok()) << s.error_message();
  }
  EXPECT_NE(resp.fusion().find("novelty: centroid"), std::string::npos) << resp.fusion();
  ASSERT_EQ(resp.fusion().find("unknown above 1 "), std::string::npos) << resp.fusion();

  // The record, then one more window: window 0 with every force and torque ×20 (a collision no
  // training window resembles), stamped on.
  std::vector<Sample> stream = data_->stream;
  const std::int64_t t_end = stream.back().stamp_ns;
  for (int i = 0; i < kHoldoff; ++i) {  // quiet, so that the strange window triggers on its own
    Sample s = stream.back();
    s.stamp_ns = t_end + (i + 1) * kPeriodNs;
    stream.push_back(s);
  }
  const std::int64_t strange_from = stream.back().stamp_ns + kPeriodNs;
  for (int t = 0; t < kWindow * 2; ++t) {
    Sample s = data_->stream[t % kWindow];
    for (double& w : s.wrench) w *= 20.0;
    s.stamp_ns = strange_from + t * kPeriodNs;
    stream.push_back(s);
  }
  const std::size_t expected = ExpectedTriggers().size() + 1;

  auto ctx = Ctx();
  auto call = stub_->Monitor(ctx.get());
  std::mutex mu;
  std::vector<v1::Verdict> verdicts;
  std::thread reader([&] {
    v1::MonitorResponse r;
    while (call->Read(&r)) {
      if (!r.has_verdict()) continue;
      std::lock_guard<std::mutex> l(mu);
      verdicts.push_back(r.verdict());
    }
  });
  for (std::size_t i = 0; i < stream.size(); i += kBatch) {
    v1::MonitorRequest reset;
    reset.mutable_state()->set_state("approach");
    ASSERT_TRUE(call->Write(reset));
    v1::MonitorRequest b;
    *b.mutable_batch() =
        Batch(std::span(stream).subspan(i, std::min<std::size_t>(kBatch, stream.size() - i)));
    ASSERT_TRUE(call->Write(b));
  }
  for (int i = 0; i < 200; ++i) {
    {
      std::lock_guard<std::mutex> l(mu);
      if (verdicts.size() >= expected) break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const v1::Stats stats = [&] {
    v1::Stats s;
    auto c = Ctx();
    EXPECT_TRUE(stub_->GetStats(c.get(), {}, &s).ok());
    return s;
  }();
  call->WritesDone();
  reader.join();
  ASSERT_TRUE(call->Finish().ok());

  ASSERT_GE(verdicts.size(), expected);
  int unknown = 0;
  double worst = 0;
  for (const v1::Verdict& v : verdicts) {
    ASSERT_GE(v.belief_size(), 1) << v.DebugString();
    EXPECT_EQ(v.belief(0).state(), v.belief_state());
    for (int i = 1; i < v.belief_size(); ++i)
      EXPECT_GE(v.belief(i - 1).probability(), v.belief(i).probability());
    double sum = 0;
    for (const auto& b : v.belief()) sum += b.probability();
    EXPECT_LE(sum, 1.0 + 1e-9);
    EXPECT_GE(v.entropy_bits(), 0.0);
    EXPECT_TRUE(v.novelty_calibrated());
    EXPECT_GE(v.novelty(), 0.0);
    EXPECT_LE(v.novelty(), 1.0);
    EXPECT_GT(v.novelty_threshold(), 0.0);
    EXPECT_LE(v.novelty_threshold(), 1.0);
    EXPECT_EQ(v.unknown(), v.novelty() > v.novelty_threshold());
    // From a certain "approach", a confident known window's belief follows the fused event.
    if (!v.unknown() && v.confidence() > 0.9) EXPECT_EQ(v.belief_state(), v.new_state());
    unknown += v.unknown();
    worst = std::max(worst, v.novelty());
  }
  const v1::Verdict& strange = verdicts.back();
  EXPECT_GE(strange.trigger_stamp_ns(), strange_from);
  EXPECT_TRUE(strange.unknown()) << strange.DebugString();
  EXPECT_DOUBLE_EQ(strange.novelty(), 1.0);
  ASSERT_EQ(stats.streams_size(), 1);
  EXPECT_EQ(stats.streams(0).unknown_verdicts(), static_cast<std::uint64_t>(unknown));
  EXPECT_DOUBLE_EQ(stats.streams(0).worst_novelty(), worst);
  EXPECT_DOUBLE_EQ(worst, 1.0);
}

TEST_P(MonitorServerTest, WithoutCalibrationVerdictsCarryTheBeliefButNoNovelty) {
  StartServer();
  v1::PluginStatus st;
  ASSERT_TRUE(Load("centroid", "{}", &st).ok());
  std::vector<v1::TrainProgress> progress;
  ASSERT_TRUE(TrainFromFile("centroid", false, &progress).ok());
  const StreamResult r = StreamAll(stub_.get(), data_->stream);
  ASSERT_TRUE(r.status.ok()) << r.status.error_message();
  ASSERT_FALSE(r.verdicts.empty());
  for (const v1::Verdict& v : r.verdicts) {
    ASSERT_GE(v.belief_size(), 1);
    EXPECT_FALSE(v.novelty_calibrated());
    EXPECT_FALSE(v.unknown());
    if (v.confidence() > 0.9) EXPECT_EQ(v.belief_state(), v.new_state());
  }
}

INSTANTIATE_TEST_SUITE_P(Channels, MonitorServerTest, ::testing::Values(false, true),
                         [](const auto& i) { return i.param ? "Loopback" : "InProcess"; });

}  // namespace
}  // namespace pmon::monitor
