// Calibrated fusion in the monitor server with the real plugins (hmm, qualitative, energy) over
// loopback: Train, then Calibrate through the Calibrate RPC on small simulated sets (events e4/e5 of g2,
// 4 examples each, from the `sim_eval_data` ctest fixture: seeds 101 train, 202 calibration, 303
// test), verdicts from the chosen policy (the rule names it, only the monitors it ran are listed),
// the errors of a bad policy name and of monitor sets that do not match the model, and a second
// server started with --fusion on a model whose monitor order is not the server's.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <thread>

#include "pmon/framework/dataset.h"
#include "pmon/framework/fusion.h"
#include "pmon/framework/options.h"
#include "pmon/framework/task_model.h"
#include "pmon/monitor/monitor_server.h"
#include "pmon/v1/monitor.grpc.pb.h"

namespace pmon::monitor {
namespace {
namespace fs = std::filesystem;
namespace v1 = pmon::v1;

// The eval's pre-trigger (eval/configs/sim_default.json): the qualitative monitor compares the
// wrench before and after the onset.
constexpr int kPretrigger = 150;
constexpr int kBatch = 25;
// λ = 30 µs per error: stopping at the prior of a two-event state costs 15 µs, so the controller
// never runs a monitor whose measured cost exceeds that — the energy monitor's ~150 µs CPU per
// window (docs/eval.md) is 10× above it, the hmm and qualitative monitors' ~3–4 µs well below.
constexpr char kCheapController[] = R"({"lambda_us": 30})";

auto Deadline() { return std::chrono::system_clock::now() + std::chrono::seconds(60); }

fs::path Data(const std::string& name) { return fs::path(PMON_SIM_EVAL_DATA) / name; }

struct TrainResult {
  grpc::Status status;
  v1::TrainProgress last;
  std::vector<std::string> stages;
};

TrainResult Train(v1::MonitorService::Stub& stub, const v1::TrainStart& start) {
  grpc::ClientContext ctx;
  ctx.set_deadline(Deadline());
  auto t = stub.Train(&ctx);
  v1::TrainRequest req;
  *req.mutable_start() = start;
  t->Write(req);
  t->WritesDone();
  TrainResult r;
  v1::TrainProgress p;
  while (t->Read(&p)) {
    r.stages.push_back(p.stage());
    r.last = p;
  }
  r.status = t->Finish();
  return r;
}

struct CalibrateResult {
  grpc::Status status;
  v1::CalibrateResponse response;
};

CalibrateResult Calibrate(v1::MonitorService::Stub& stub, const std::string& dataset,
                          const std::string& policy, const std::string& options = "",
                          bool save = false) {
  v1::CalibrateRequest req;
  if (!dataset.empty()) req.set_dataset_path(Data(dataset).string());
  req.set_policy(policy);
  if (!options.empty()) {
    EXPECT_TRUE(ParseJsonMessage(options, "options", req.mutable_options()).ok()) << options;
  }
  req.set_save_model(save);
  grpc::ClientContext ctx;
  ctx.set_deadline(Deadline());
  CalibrateResult r;
  r.status = stub.Calibrate(&ctx, req, &r.response);
  return r;
}

v1::TrainStart Start(const std::string& plugin, const std::string& dataset) {
  v1::TrainStart s;
  s.set_plugin(plugin);
  if (!dataset.empty()) s.set_dataset_path(Data(dataset).string());
  return s;
}

v1::Stats Stats(v1::MonitorService::Stub& stub) {
  grpc::ClientContext ctx;
  ctx.set_deadline(Deadline());
  v1::Stats s;
  EXPECT_TRUE(stub.GetStats(&ctx, v1::GetStatsRequest(), &s).ok());
  return s;
}

bool Trained(const v1::Stats& s, const std::string& plugin) {
  for (const auto& p : s.plugins())
    if (p.name() == plugin) return p.trained();
  return false;
}

// One-shot recognition of a dataset example: the eval's window (pre-trigger + the features').
v1::Verdict RecognizeExample(v1::MonitorService::Stub& stub, const v1::EventExample& ex,
                             grpc::Status* status) {
  const std::vector<Sample> samples = ToSamples(ex.samples());
  const int from = std::max(0, ex.onset_index() - kPretrigger);
  v1::RecognizeRequest req;
  req.set_state(ex.from_state());
  req.set_onset_index(ex.onset_index() - from);
  AppendSamples(std::span(samples).subspan(from), req.mutable_window());
  grpc::ClientContext ctx;
  ctx.set_deadline(Deadline());
  v1::Verdict v;
  *status = stub.Recognize(&ctx, req, &v);
  return v;
}

// The build's plugins; PMON_PLUGIN_DIR overrides (e.g. to check against another build's).
fs::path PluginDir() {
  const char* env = std::getenv("PMON_PLUGIN_DIR");
  return env && *env ? fs::path(env) : fs::path(PMON_PLUGIN_OUTPUT_DIR);
}

ServerConfig Config(const fs::path& models) {
  ServerConfig c;
  c.plugin_dirs = {PluginDir()};
  c.task_file = fs::path(PMON_SOURCE_DIR) / "tasks/l_shape_planar.textproto";
  c.model_dir = models;
  c.detector.set_pretrigger_samples(150);
  c.plugins = {{"hmm", {}}, {"qualitative", {}}, {"energy", {}}};
  return c;
}

TEST(MonitorFusionTest, CalibrateThroughTheRpcAndVerdictsComeFromThePolicy) {
  const fs::path tmp =
      fs::temp_directory_path() / ("pmon_fusion_srv_" + std::to_string(::getpid()));
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  auto test_set = ReadDataset(Data("s303.pmds"));
  ASSERT_TRUE(test_set.ok()) << test_set.status() << " (run the eval_sim_data_* fixture)";
  ASSERT_FALSE(test_set->examples.empty());

  // Start with two of the three plugins; energy is loaded later.
  ServerConfig two = Config(tmp / "models");
  two.plugins = {{"hmm", {}}, {"qualitative", {}}};
  service::SecurityOptions security;
  security.data_dirs = {PMON_SIM_EVAL_DATA};  // the calibration and training sets
  auto server = MonitorServer::Start(two, security);
  ASSERT_TRUE(server.ok()) << server.status();
  auto stub = v1::MonitorService::NewStub(
      grpc::CreateChannel((*server)->address(), grpc::InsecureChannelCredentials()));
  EXPECT_EQ(Stats(*stub).fusion().policy(), "product");
  auto load = [&](const std::string& name) {
    grpc::ClientContext ctx;
    ctx.set_deadline(Deadline());
    v1::LoadPluginRequest req;
    req.set_name(name);
    v1::PluginStatus st;
    return stub->LoadPlugin(&ctx, req, &st);
  };

  // A bad policy name: INVALID_ARGUMENT naming it, and nothing changes.
  {
    const CalibrateResult r = Calibrate(*stub, "s202.pmds", "controler");
    EXPECT_EQ(r.status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_NE(r.status.error_message().find("'controler'"), std::string::npos)
        << r.status.error_message();
    EXPECT_FALSE(Trained(Stats(*stub), "hmm"));
    EXPECT_EQ(Stats(*stub).fusion().policy(), "product");
  }
  // A policy other than "product" with no calibration set and none installed.
  {
    const CalibrateResult r = Calibrate(*stub, "", "controller");
    EXPECT_EQ(r.status.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
    EXPECT_NE(r.status.error_message().find("dataset_path"), std::string::npos)
        << r.status.error_message();
  }
  // Training without a calibration set keeps the product rule and says so.
  {
    v1::TrainStart s = Start("hmm", "s101.pmds");
    s.set_save_model(true);  // the second server below loads it
    const TrainResult r = Train(*stub, s);
    ASSERT_TRUE(r.status.ok()) << r.status.error_message();
    EXPECT_TRUE(r.last.done());
    EXPECT_EQ(r.last.fusion().rfind("product", 0), 0u) << r.last.fusion();
    EXPECT_NE(r.last.fusion().find("no calibration set"), std::string::npos) << r.last.fusion();
  }
  // Train the qualitative plugin, calibrate the two on the calibration seed, controller.
  {
    v1::TrainStart s = Start("qualitative", "s101.pmds");
    s.set_save_model(true);
    const TrainResult r = Train(*stub, s);
    ASSERT_TRUE(r.status.ok()) << r.status.error_message();
    const CalibrateResult c = Calibrate(*stub, "s202.pmds", "");
    ASSERT_TRUE(c.status.ok()) << c.status.error_message();
    EXPECT_GT(c.response.windows(), 0);
    EXPECT_EQ(c.response.fusion().rfind("controller: calibrated on", 0), 0u)  // the default
        << c.response.fusion();
    EXPECT_EQ(Stats(*stub).fusion().monitors_size(), 2);
  }
  // Loading a plugin the installed model does not know is refused, naming it; the server keeps
  // serving with its policy.
  {
    const grpc::Status st = load("energy");
    EXPECT_EQ(st.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
    EXPECT_NE(st.error_message().find("'energy'"), std::string::npos) << st.error_message();
    grpc::Status rs;
    const v1::Verdict v = RecognizeExample(*stub, test_set->examples[0], &rs);
    ASSERT_TRUE(rs.ok()) << rs.error_message();
    EXPECT_EQ(v.fused().rule(), "controller");
  }
  // Back to the product rule, load energy, calibrate all three (no training).
  {
    const CalibrateResult r = Calibrate(*stub, "", "product");
    ASSERT_TRUE(r.status.ok()) << r.status.error_message();
    EXPECT_EQ(r.response.fusion().rfind("product", 0), 0u) << r.response.fusion();
    ASSERT_TRUE(load("energy").ok());
    const CalibrateResult c =
        Calibrate(*stub, "s202.pmds", "controller", kCheapController, /*save=*/true);
    ASSERT_TRUE(c.status.ok()) << c.status.error_message();
    EXPECT_EQ(c.response.fusion().rfind("controller: calibrated on", 0), 0u)
        << c.response.fusion();
    EXPECT_TRUE(fs::exists(tmp / "models/fusion.json"));
  }
  const v1::Stats stats = Stats(*stub);
  EXPECT_EQ(stats.fusion().policy(), "controller");
  EXPECT_TRUE(stats.fusion().calibrated());
  ASSERT_EQ(stats.fusion().monitors_size(), 3);
  EXPECT_EQ(stats.fusion().monitors(0), "energy");  // the server's order: alphabetical
  for (double c : stats.fusion().mean_compute_us()) EXPECT_GT(c, 0.0);

  // The controller's verdicts: it names itself, lists only the monitors it ran, never the
  // expensive energy monitor at λ = 30 µs, and is right on the e4/e5 test windows.
  int right = 0, n = 0;
  for (const auto& ex : test_set->examples) {
    grpc::Status st;
    const v1::Verdict v = RecognizeExample(*stub, ex, &st);
    ASSERT_TRUE(st.ok()) << st.error_message();
    EXPECT_EQ(v.fused().rule(), "controller");
    EXPECT_EQ(v.monitors_size(), v.fused().monitors_used());
    EXPECT_GE(v.monitors_size(), 1);
    for (const auto& m : v.monitors()) EXPECT_NE(m.plugin(), "energy") << ex.id();
    right += v.event() == ex.event();
    ++n;
  }
  EXPECT_GE(right, n - 1) << right << " of " << n;

  // Switching policy without recalibrating: calibrated_product runs all three.
  {
    const CalibrateResult r = Calibrate(*stub, "", "calibrated_product");
    ASSERT_TRUE(r.status.ok()) << r.status.error_message();
    grpc::Status st;
    const v1::Verdict v = RecognizeExample(*stub, test_set->examples[0], &st);
    ASSERT_TRUE(st.ok()) << st.error_message();
    EXPECT_EQ(v.fused().rule(), "calibrated_product");
    EXPECT_EQ(v.monitors_size(), 3);
  }
  // A live stream uses the installed policy too (picked up between batches).
  {
    ASSERT_TRUE(Calibrate(*stub, "", "controller").status.ok());
    grpc::ClientContext ctx;
    ctx.set_deadline(Deadline());
    auto call = stub->Monitor(&ctx);
    std::vector<v1::Verdict> verdicts;
    std::thread reader([&] {
      v1::MonitorResponse r;
      while (call->Read(&r))
        if (r.has_verdict()) verdicts.push_back(r.verdict());
    });
    std::int64_t offset = 0;  // stamps must increase across examples
    for (const auto& ex : test_set->examples) {
      v1::MonitorRequest state;
      state.mutable_state()->set_state(ex.from_state());
      ASSERT_TRUE(call->Write(state));
      std::vector<Sample> samples = ToSamples(ex.samples());
      const std::int64_t shift = offset - samples.front().stamp_ns + 1;
      for (Sample& x : samples) x.stamp_ns += shift;
      offset = samples.back().stamp_ns;
      for (std::size_t i = 0; i < samples.size(); i += kBatch) {
        v1::MonitorRequest req;
        AppendSamples(
            std::span(samples).subspan(i, std::min<std::size_t>(kBatch, samples.size() - i)),
            req.mutable_batch());
        ASSERT_TRUE(call->Write(req));
      }
    }
    call->WritesDone();
    reader.join();
    ASSERT_TRUE(call->Finish().ok());
    // Verdicts in g2 (the calibrated state) run the controller's cheap monitors only; a
    // detection in another state (the stream moves on to e4's/e5's targets) has no calibration
    // there, so the policy falls back to the product of all three (fusion.md).
    int in_g2 = 0;
    for (const auto& v : verdicts) {
      EXPECT_EQ(v.fused().rule(), "controller");
      EXPECT_EQ(v.monitors_size(), v.fused().monitors_used());
      if (v.from_state() != "g2") continue;
      ++in_g2;
      for (const auto& m : v.monitors()) EXPECT_NE(m.plugin(), "energy");
    }
    EXPECT_GT(in_g2, 0);
  }
  // While the model is installed, unloading one of its monitors is refused, naming it; the
  // server keeps serving with the same policy.
  {
    grpc::ClientContext ctx;
    ctx.set_deadline(Deadline());
    v1::UnloadPluginRequest req;
    req.set_name("energy");
    v1::UnloadPluginResponse resp;
    const grpc::Status st = stub->UnloadPlugin(&ctx, req, &resp);
    EXPECT_EQ(st.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
    EXPECT_NE(st.error_message().find("'energy'"), std::string::npos) << st.error_message();
    grpc::Status rs;
    const v1::Verdict v = RecognizeExample(*stub, test_set->examples[0], &rs);
    ASSERT_TRUE(rs.ok()) << rs.error_message();
    EXPECT_EQ(v.fused().rule(), "controller");
  }
  (*server)->Shutdown();

  // --fusion at start: the saved model against a server without the energy plugin is refused,
  // naming the missing monitor.
  {
    ServerConfig c = Config(tmp / "models");
    c.plugins = {{"hmm", {}}, {"qualitative", {}}};
    c.fusion_file = tmp / "models/fusion.json";
    c.fusion_policy = "controller";
    auto s = MonitorServer::Start(c);
    ASSERT_FALSE(s.ok());
    EXPECT_EQ(s.status().code(), absl::StatusCode::kFailedPrecondition);
    EXPECT_NE(s.status().message().find("'energy'"), std::string::npos) << s.status();
    c.plugins = Config(tmp).plugins;
    c.fusion_policy = "no_such_policy";
    s = MonitorServer::Start(c);
    ASSERT_FALSE(s.ok());
    EXPECT_EQ(s.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(s.status().message().find("'no_such_policy'"), std::string::npos) << s.status();
  }
  // A model whose monitor order is not the server's (pmon eval writes hmm, qualitative, energy):
  // the single-monitor policy "qualitative" must run the qualitative plugin, not the server's
  // monitor at the same index.
  {
    auto task = TaskModel::FromTextFile(Config(tmp).task_file);
    ASSERT_TRUE(task.ok()) << task.status();
    auto model = FusionModel::Calibrate(*task, {"qualitative", "hmm", "energy"}, {3.0, 4.0, 150.0},
                                        {}, FusionOptions());
    ASSERT_TRUE(model.ok()) << model.status();
    std::ofstream(tmp / "eval_order.json") << model->ToJson();
    ServerConfig c = Config(tmp / "models");
    c.fusion_file = tmp / "eval_order.json";
    c.fusion_policy = "qualitative";
    auto s = MonitorServer::Start(c);
    ASSERT_TRUE(s.ok()) << s.status();
    auto stub2 = v1::MonitorService::NewStub(
        grpc::CreateChannel((*s)->address(), grpc::InsecureChannelCredentials()));
    grpc::Status st;
    const v1::Verdict v = RecognizeExample(*stub2, test_set->examples[0], &st);
    ASSERT_TRUE(st.ok()) << st.error_message();
    EXPECT_EQ(v.fused().rule(), "qualitative");
    ASSERT_EQ(v.monitors_size(), 1);
    EXPECT_EQ(v.monitors(0).plugin(), "qualitative");
    EXPECT_EQ(v.event(), v.monitors(0).best_event());
    (*s)->Shutdown();
  }
  fs::remove_all(tmp);
}

}  // namespace
}  // namespace pmon::monitor
