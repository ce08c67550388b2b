// Fair scheduling (src/slice_scheduler.h, monitor_stream.h): a batch beyond --slice-samples runs
// on the slice workers in slices, and the stream's verdicts are exactly those of the same samples
// run whole; the workers serve the queued streams in turn. Deterministic: no timing assertions
// (the latency target lives in bench/abuse_bench).
#include <google/protobuf/util/message_differencer.h>

#include <condition_variable>
#include <string>

#include "server_fixture.h"
#include "slice_scheduler.h"

namespace pmon::monitor {
namespace {

constexpr int kSlice = 64;  // samples: the 1320-sample record is 21 slices

// The record `copies` times over, re-stamped so that the copies follow each other at kRateHz.
std::vector<Sample> Repeated(std::span<const Sample> record, int copies) {
  std::vector<Sample> out;
  for (int c = 0; c < copies; ++c) {
    for (const Sample& s : record) {
      out.push_back(s);
      out.back().stamp_ns = static_cast<std::int64_t>(out.size()) * kPeriodNs;
    }
  }
  return out;
}

// Every response of one stream that sends `requests` in order, with the fields that measure time
// (timings, compute_ns) cleared so that two runs compare equal.
struct Responses {
  std::vector<v1::MonitorResponse> all;
  grpc::Status status;
  std::size_t verdicts() const {
    return std::count_if(all.begin(), all.end(), [](const auto& r) { return r.has_verdict(); });
  }
  std::size_t events() const {
    return std::count_if(all.begin(), all.end(), [](const auto& r) { return r.has_event(); });
  }
};

Responses Send(v1::MonitorService::Stub* stub, const std::vector<v1::MonitorRequest>& requests) {
  Responses out;
  out.status = SendAll(stub, requests, [&out](v1::MonitorResponse& r) {
    if (r.has_verdict()) {
      r.mutable_verdict()->clear_timings();
      for (auto& m : *r.mutable_verdict()->mutable_monitors()) m.clear_compute_ns();
    }
    out.all.push_back(r);
  });
  return out;
}

v1::MonitorRequest BatchRequest(std::span<const Sample> s) {
  v1::MonitorRequest q;
  *q.mutable_batch() = Batch(s);
  return q;
}

v1::MonitorRequest StateRequest(const std::string& state) {
  v1::MonitorRequest q;
  q.mutable_state()->set_state(state);
  return q;
}

void ExpectSameResponses(const Responses& a, const Responses& b) {
  ASSERT_EQ(a.all.size(), b.all.size());
  for (std::size_t i = 0; i < a.all.size(); ++i) {
    EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(a.all[i], b.all[i]))
        << "response " << i << ":\n"
        << a.all[i].DebugString() << "vs\n"
        << b.all[i].DebugString();
  }
}

// Events 1, 2, … each followed later by exactly its verdict, in order.
void ExpectOneVerdictPerEventInOrder(const Responses& r) {
  std::uint64_t events = 0, verdicts = 0;
  for (const auto& m : r.all) {
    if (m.has_event()) EXPECT_EQ(m.event().event_id(), ++events);
    if (m.has_verdict()) {
      EXPECT_EQ(m.verdict().event_id(), ++verdicts);
      EXPECT_LE(verdicts, events);
    }
  }
}

TEST_P(MonitorServerTest, ABatchRunInSlicesGivesTheVerdictsOfTheBatchRunWhole) {
  // Batches of 100 samples (two slices each), each after a contact-state reset: a reset must
  // land between two batches' samples, after every verdict of the batch before it.
  constexpr std::size_t kChunk = 100;
  std::vector<v1::MonitorRequest> requests;
  for (std::size_t i = 0; i < data_->stream.size(); i += kChunk) {
    requests.push_back(StateRequest("approach"));
    requests.push_back(BatchRequest(
        std::span(data_->stream).subspan(i, std::min(kChunk, data_->stream.size() - i))));
  }
  std::vector<v1::TrainProgress> progress;
  v1::PluginStatus st;
  Responses runs[2];
  for (int sliced = 0; sliced < 2; ++sliced) {
    config_.limits.slice_samples = sliced ? kSlice : (1 << 24);  // 1 << 24: every batch whole
    StartServer();
    ASSERT_TRUE(Load("centroid", "{}", &st).ok());
    ASSERT_TRUE(TrainFromFile("centroid", false, &progress).ok());
    runs[sliced] = Send(stub_.get(), requests);
    ASSERT_TRUE(runs[sliced].status.ok()) << runs[sliced].status.error_message();
    server_.reset();
  }
  // The verdicts are the record's, one per trigger the detector finds, in order …
  const std::vector<Trigger> expected = ExpectedTriggers();
  ASSERT_GT(expected.size(), 10u);
  EXPECT_EQ(runs[1].events(), expected.size());
  EXPECT_GE(runs[1].verdicts() + 1, expected.size());
  ExpectOneVerdictPerEventInOrder(runs[1]);
  int from_reset = 0;  // verdicts of windows opened after a reset: the nearest centroid's event
  for (const auto& m : runs[1].all) {
    if (!m.has_verdict()) continue;
    const std::int64_t at = expected[m.verdict().event_id() - 1].sample_index;
    EXPECT_EQ(m.verdict().trigger_stamp_ns(), data_->stream[at].stamp_ns);
    if (m.verdict().from_state() != "approach") continue;
    ++from_reset;
    EXPECT_EQ(m.verdict().event(), Nearest(std::span(data_->stream).subspan(at, kWindow)));
  }
  EXPECT_GE(from_reset, 5);
  // … and exactly those of the unsliced run, field by field.
  ExpectSameResponses(runs[1], runs[0]);
}

TEST_P(MonitorServerTest, AHugeBatchAndSmallBatchesOnTwoStreamsBothGetAllTheirVerdicts) {
  config_.limits.slice_samples = kSlice;
  config_.max_queued_responses = 4;  // the huge batch's slices wait for its client to read
  StartServer();
  v1::PluginStatus st;
  ASSERT_TRUE(Load("centroid", "{}", &st).ok());
  std::vector<v1::TrainProgress> progress;
  ASSERT_TRUE(TrainFromFile("centroid", false, &progress).ok());

  constexpr int kCopies = 10;
  const std::vector<Sample> huge = Repeated(data_->stream, kCopies);
  std::vector<v1::MonitorRequest> small;
  for (std::size_t i = 0; i < data_->stream.size(); i += kBatch) {
    small.push_back(
        BatchRequest(std::span(data_->stream)
                         .subspan(i, std::min<std::size_t>(kBatch, data_->stream.size() - i))));
  }
  Responses big;
  std::thread huge_client([&] { big = Send(stub_.get(), {BatchRequest(huge)}); });
  const Responses normal = Send(stub_.get(), small);
  huge_client.join();

  ASSERT_TRUE(normal.status.ok()) << normal.status.error_message();
  ASSERT_TRUE(big.status.ok()) << big.status.error_message();
  const std::size_t per_record = ExpectedTriggers().size();
  EXPECT_EQ(normal.events(), per_record);
  EXPECT_GE(normal.verdicts() + 1, per_record);
  ExpectOneVerdictPerEventInOrder(normal);
  // The copies' triggers: the detector's over the repeated record (hold-off across the joins).
  const std::vector<Trigger> huge_triggers = TriggersIn(huge);
  ASSERT_GT(huge_triggers.size(), 5 * per_record);
  EXPECT_EQ(big.events(), huge_triggers.size());
  const bool last_complete =
      static_cast<std::size_t>(huge_triggers.back().sample_index + kWindow) <= huge.size();
  EXPECT_EQ(big.verdicts(), huge_triggers.size() - (last_complete ? 0 : 1));
  ExpectOneVerdictPerEventInOrder(big);
}

TEST_P(MonitorServerTest, AnInvalidSampleDeepInAHugeBatchEndsTheStreamWithoutVerdicts) {
  config_.limits.slice_samples = kSlice;
  StartServer();
  v1::PluginStatus st;
  ASSERT_TRUE(Load("centroid", "{}", &st).ok());
  std::vector<v1::TrainProgress> progress;
  ASSERT_TRUE(TrainFromFile("centroid", false, &progress).ok());
  std::vector<Sample> huge = Repeated(data_->stream, 2);
  huge[2000].wrench[1] = std::numeric_limits<double>::quiet_NaN();
  const Responses r = Send(stub_.get(), {BatchRequest(huge)});
  EXPECT_EQ(r.status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(r.status.error_message().find("batch 0: sample 2000: fy"), std::string::npos)
      << r.status.error_message();
  EXPECT_EQ(r.all.size(), 0u);  // checked whole before any sample runs, as a small batch is
}

// A task that records its slices and has `slices` of them; the first slice of the first task
// waits until the test lets it go, so that every task is queued before any second slice runs.
class Recording final : public SliceTask {
 public:
  Recording(char name, int slices, std::string* log, std::mutex* mu, std::condition_variable* cv,
            bool* go, int* done)
      : name_(name), left_(slices), log_(log), mu_(mu), cv_(cv), go_(go), done_(done) {}
  bool RunSlice() override {
    std::unique_lock<std::mutex> l(*mu_);
    cv_->wait(l, [this] { return *go_; });
    log_->push_back(name_);
    if (--left_ > 0) return true;
    ++*done_;
    cv_->notify_all();
    return false;
  }

 private:
  char name_;
  int left_;
  std::string* log_;
  std::mutex* mu_;
  std::condition_variable* cv_;
  bool* go_;
  int* done_;
};

TEST(SliceSchedulerTest, OneWorkerServesTheQueuedTasksInTurn) {
  std::string log;
  std::mutex mu;
  std::condition_variable cv;
  bool go = false;
  int done = 0;
  Recording a('a', 5, &log, &mu, &cv, &go, &done), b('b', 2, &log, &mu, &cv, &go, &done),
      c('c', 1, &log, &mu, &cv, &go, &done);
  SliceScheduler scheduler(1, 3);
  scheduler.Submit(&a);  // the worker takes it and waits for `go`
  scheduler.Submit(&b);
  scheduler.Submit(&c);
  {
    std::lock_guard<std::mutex> l(mu);
    go = true;
  }
  cv.notify_all();
  std::unique_lock<std::mutex> l(mu);
  cv.wait(l, [&] { return done == 3; });
  // a's first slice, then each queued task once per turn, a's rest alone at the end.
  EXPECT_EQ(log, "abcabaaa");
}

INSTANTIATE_TEST_SUITE_P(Channels, MonitorServerTest, ::testing::Values(false, true),
                         [](const auto& info) { return info.param ? "Tcp" : "InProcess"; });

}  // namespace
}  // namespace pmon::monitor
