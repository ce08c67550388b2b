// Early verdicts in the monitor server with the real plugins (hmm, qualitative, energy) over
// loopback, on the `sim_eval_data` fixture's small simulated sets (events e4/e5 of g2, 4 examples
// each: seed 101 train, 202 calibration, 303 test): after a Calibrate with a dataset a stream gets,
// for an event, at most one provisional verdict (same event_id, samples_used at a checkpoint,
// window_fraction below 1) and then its final verdict; the finals are those of a server with
// --early-verdicts off, which sends no provisional verdict at all.
#include <gtest/gtest.h>
#include <unistd.h>

#include <map>
#include <thread>

#include "pmon/framework/dataset.h"
#include "pmon/framework/sensor_batch.h"
#include "pmon/monitor/monitor_server.h"
#include "pmon/v1/monitor.grpc.pb.h"

namespace pmon::monitor {
namespace {
namespace fs = std::filesystem;
namespace v1 = pmon::v1;

constexpr int kBatch = 25;
constexpr int kWindowSamples = 256;  // the spectral stage's 4 × 64 samples after the trigger

auto Deadline() { return std::chrono::system_clock::now() + std::chrono::seconds(60); }

fs::path Data(const std::string& name) { return fs::path(PMON_SIM_EVAL_DATA) / name; }

ServerConfig Config(bool early) {
  ServerConfig c;
  c.plugin_dirs = {fs::path(PMON_PLUGIN_OUTPUT_DIR)};
  c.task_file = fs::path(PMON_SOURCE_DIR) / "tasks/l_shape_planar.textproto";
  c.detector.set_pretrigger_samples(150);
  c.detector.set_holdoff_samples(340);
  c.plugins = {{"hmm", {}}, {"qualitative", {}}, {"energy", {}}};
  c.early.enabled = early;
  // Eight calibration windows: a checkpoint may fire on two of them, right at least half the time
  // (the defaults, 20 and 0.99, need a real calibration set).
  c.early.rule.min_fired = 2;
  c.early.rule.target_precision = 0.5;
  return c;
}

struct Server {
  std::unique_ptr<MonitorServer> server;
  std::unique_ptr<v1::MonitorService::Stub> stub;
  std::string fusion;  // the Calibrate response's description
};

Server StartTrained(bool early) {
  Server s;
  service::SecurityOptions security;
  security.data_dirs = {PMON_SIM_EVAL_DATA};
  auto server = MonitorServer::Start(Config(early), security);
  EXPECT_TRUE(server.ok()) << server.status();
  if (!server.ok()) return s;
  s.server = std::move(*server);
  s.stub = v1::MonitorService::NewStub(
      grpc::CreateChannel(s.server->address(), grpc::InsecureChannelCredentials()));
  for (const char* plugin : {"hmm", "qualitative", "energy"}) {
    grpc::ClientContext ctx;
    ctx.set_deadline(Deadline());
    auto t = s.stub->Train(&ctx);
    v1::TrainRequest req;
    req.mutable_start()->set_plugin(plugin);
    req.mutable_start()->set_dataset_path(Data("s101.pmds").string());
    t->Write(req);
    t->WritesDone();
    v1::TrainProgress p;
    while (t->Read(&p)) {
    }
    EXPECT_TRUE(t->Finish().ok()) << plugin;
  }
  v1::CalibrateRequest req;
  req.set_dataset_path(Data("s202.pmds").string());
  grpc::ClientContext ctx;
  ctx.set_deadline(Deadline());
  v1::CalibrateResponse resp;
  const grpc::Status st = s.stub->Calibrate(&ctx, req, &resp);
  EXPECT_TRUE(st.ok()) << st.error_message();
  s.fusion = resp.fusion();
  return s;
}

// Every example of the test set streamed on its own Monitor stream (its source state first);
// the verdicts in the order they came, keyed by example.
std::vector<std::vector<v1::Verdict>> StreamAll(v1::MonitorService::Stub& stub,
                                                const Dataset& test) {
  std::vector<std::vector<v1::Verdict>> out;
  for (const v1::EventExample& ex : test.examples) {
    grpc::ClientContext ctx;
    ctx.set_deadline(Deadline());
    auto call = stub.Monitor(&ctx);
    v1::MonitorRequest state;
    state.mutable_state()->set_state(ex.from_state());
    EXPECT_TRUE(call->Write(state));
    const std::vector<Sample> samples = ToSamples(ex.samples());
    for (std::size_t i = 0; i < samples.size(); i += kBatch) {
      v1::MonitorRequest b;
      AppendSamples(
          std::span(samples).subspan(i, std::min<std::size_t>(kBatch, samples.size() - i)),
          b.mutable_batch());
      EXPECT_TRUE(call->Write(b));
    }
    call->WritesDone();
    std::vector<v1::Verdict>& verdicts = out.emplace_back();
    v1::MonitorResponse r;
    while (call->Read(&r)) {
      if (r.has_verdict()) verdicts.push_back(r.verdict());
    }
    EXPECT_TRUE(call->Finish().ok());
  }
  return out;
}

TEST(MonitorEarlyTest, ProvisionalThenFinalVerdictsAndTheSameFinalsAsWithout) {
  auto test = ReadDataset(Data("s303.pmds"));
  ASSERT_TRUE(test.ok()) << test.status() << " (run the eval_sim_data_* fixture)";
  Server on = StartTrained(true);
  ASSERT_TRUE(on.stub);
  EXPECT_NE(on.fusion.find("early verdicts:"), std::string::npos) << on.fusion;
  Server off = StartTrained(false);
  ASSERT_TRUE(off.stub);
  EXPECT_NE(off.fusion.find("early verdicts off"), std::string::npos) << off.fusion;

  const auto with = StreamAll(*on.stub, *test);
  const auto without = StreamAll(*off.stub, *test);
  ASSERT_EQ(with.size(), test->examples.size());
  int provisional = 0, finals = 0, agree = 0;
  const std::vector<int> checkpoints = EarlyOptions().checkpoints;
  for (std::size_t e = 0; e < with.size(); ++e) {
    std::vector<v1::Verdict> finals_with;
    std::map<std::uint64_t, v1::Verdict> pending;  // provisional verdicts awaiting their final
    for (const v1::Verdict& v : with[e]) {
      if (v.provisional()) {
        ASSERT_EQ(pending.count(v.event_id()), 0u) << "two provisional verdicts for one event";
        EXPECT_NE(std::find(checkpoints.begin(), checkpoints.end(), v.samples_used()),
                  checkpoints.end())
            << v.samples_used();
        EXPECT_DOUBLE_EQ(v.window_fraction(),
                         static_cast<double>(v.samples_used()) / kWindowSamples);
        EXPECT_FALSE(v.event().empty());
        EXPECT_EQ(v.belief_size(), 0);  // a provisional verdict moves no belief
        pending[v.event_id()] = v;
        ++provisional;
        continue;
      }
      EXPECT_EQ(v.samples_used(), kWindowSamples);
      EXPECT_DOUBLE_EQ(v.window_fraction(), 1.0);
      if (auto it = pending.find(v.event_id()); it != pending.end()) {
        EXPECT_EQ(it->second.trigger_stamp_ns(), v.trigger_stamp_ns());
        EXPECT_LT(it->second.window_end_stamp_ns(), v.window_end_stamp_ns());
        agree += it->second.event() == v.event();
        pending.erase(it);
      }
      finals_with.push_back(v);
    }
    EXPECT_TRUE(pending.empty()) << "a provisional verdict without its final";
    // A client that ignores the provisional verdicts sees the finals of a server without them.
    ASSERT_EQ(finals_with.size(), without[e].size()) << "example " << e;
    for (std::size_t i = 0; i < finals_with.size(); ++i) {
      EXPECT_FALSE(without[e][i].provisional());
      EXPECT_EQ(finals_with[i].event_id(), without[e][i].event_id());
      EXPECT_EQ(finals_with[i].event(), without[e][i].event());
      EXPECT_EQ(finals_with[i].confidence(), without[e][i].confidence());
      EXPECT_EQ(finals_with[i].belief_state(), without[e][i].belief_state());
    }
    finals += static_cast<int>(finals_with.size());
  }
  EXPECT_GT(provisional, 0) << on.fusion;
  EXPECT_LE(provisional, finals);
  std::printf("early verdicts: %d provisional of %d finals, %d agreeing; %s\n", provisional, finals,
              agree, on.fusion.c_str());
}

}  // namespace
}  // namespace pmon::monitor
