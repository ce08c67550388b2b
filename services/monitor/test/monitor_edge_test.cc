// The monitor server's newer edges, with the fixture of server_fixture.h (UCI lp1 windows, the
// centroid test plugin, in process and over loopback): the Calibrate RPC (install, switch, save,
// and every refusal changing nothing), stamps at another rate refused with both rates named, a
// too-long plugin name, and the pmon-monitor process's start-up line, --version and its shutdown
// on SIGTERM with a stream open.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>

#include "server_fixture.h"

namespace pmon::monitor {
namespace {

grpc::Status Calibrate(v1::MonitorService::Stub* stub, const v1::CalibrateRequest& req,
                       v1::CalibrateResponse* out) {
  auto ctx = Ctx();
  return stub->Calibrate(ctx.get(), req, out);
}

v1::CalibrateRequest CalibrateOn(const fs::path& dataset, const std::string& policy) {
  v1::CalibrateRequest r;
  r.set_dataset_path(dataset.string());
  r.set_policy(policy);
  return r;
}

std::string FusedRule(v1::MonitorService::Stub* stub, std::span<const Sample> window) {
  v1::RecognizeRequest req;
  req.set_state("approach");
  *req.mutable_window() = Batch(window);
  v1::Verdict v;
  auto ctx = Ctx();
  EXPECT_TRUE(stub->Recognize(ctx.get(), req, &v).ok());
  return v.fused().rule();
}

v1::Stats GetStats(v1::MonitorService::Stub* stub) {
  v1::Stats s;
  auto ctx = Ctx();
  EXPECT_TRUE(stub->GetStats(ctx.get(), {}, &s).ok());
  return s;
}

TEST_P(MonitorServerTest, CalibrateInstallsAPolicySwitchesItAndSavesTheModel) {
  StartServer();
  v1::PluginStatus st;
  ASSERT_TRUE(Load("centroid", "{}", &st).ok());
  std::vector<v1::TrainProgress> progress;
  ASSERT_TRUE(TrainFromFile("centroid", false, &progress).ok());
  // Training alone leaves the product rule and says so.
  EXPECT_EQ(progress.back().fusion().rfind("product", 0), 0u) << progress.back().fusion();
  EXPECT_NE(progress.back().fusion().find("no calibration set"), std::string::npos);
  const auto window = std::span(data_->stream).first(kWindow);
  EXPECT_EQ(FusedRule(stub_.get(), window), "product");

  // The plumbing only: one recorded set here, so it calibrates on the training windows
  // (monitor_fusion_test.cc calibrates the real plugins on another seed).
  v1::CalibrateRequest req = CalibrateOn(dir_ / "lp1.pmds", "calibrated_product");
  req.set_save_model(true);
  v1::CalibrateResponse resp;
  grpc::Status s = Calibrate(stub_.get(), req, &resp);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_EQ(resp.windows(), 88);
  EXPECT_EQ(resp.fusion().rfind("calibrated_product: calibrated on", 0), 0u) << resp.fusion();
  EXPECT_NE(resp.summary().find("centroid"), std::string::npos) << resp.summary();
  EXPECT_EQ(resp.model_path(), (dir_ / "models" / "fusion.json").string());
  EXPECT_TRUE(fs::exists(dir_ / "models" / "fusion.json"));
  EXPECT_EQ(resp.status().policy(), "calibrated_product");
  EXPECT_TRUE(resp.status().calibrated());
  ASSERT_EQ(resp.status().monitors_size(), 1);
  EXPECT_EQ(resp.status().monitors(0), "centroid");
  EXPECT_EQ(GetStats(stub_.get()).fusion().policy(), "calibrated_product");
  EXPECT_EQ(FusedRule(stub_.get(), window), "calibrated_product");

  // Switching policy keeps the calibration; retraining says the calibration predates the model.
  s = Calibrate(stub_.get(), CalibrateOn("", "centroid"), &resp);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_EQ(resp.windows(), 0);
  EXPECT_EQ(resp.fusion().rfind("centroid: calibrated on", 0), 0u) << resp.fusion();
  EXPECT_NE(resp.fusion().find("calibration kept"), std::string::npos) << resp.fusion();
  EXPECT_EQ(FusedRule(stub_.get(), window), "centroid");
  progress.clear();
  ASSERT_TRUE(TrainFromFile("centroid", false, &progress).ok());
  EXPECT_NE(progress.back().fusion().find("predates the model of 'centroid'"), std::string::npos)
      << progress.back().fusion();
  EXPECT_EQ(GetStats(stub_.get()).fusion().policy(), "centroid");

  // Back to the product rule.
  s = Calibrate(stub_.get(), CalibrateOn("", "product"), &resp);
  ASSERT_TRUE(s.ok()) << s.error_message();
  EXPECT_EQ(resp.fusion().rfind("product", 0), 0u) << resp.fusion();
  EXPECT_FALSE(resp.status().calibrated());
  EXPECT_EQ(FusedRule(stub_.get(), window), "product");
}

TEST_P(MonitorServerTest, CalibrateRefusesABadRequestAndChangesNothing) {
  StartServer();
  v1::PluginStatus st;
  ASSERT_TRUE(Load("centroid", "{}", &st).ok());
  v1::CalibrateResponse resp;
  // Untrained plugins cannot be calibrated.
  grpc::Status s = Calibrate(stub_.get(), CalibrateOn(dir_ / "lp1.pmds", ""), &resp);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_NE(s.error_message().find("'centroid' has no trained model"), std::string::npos)
      << s.error_message();
  std::vector<v1::TrainProgress> progress;
  ASSERT_TRUE(TrainFromFile("centroid", false, &progress).ok());

  s = Calibrate(stub_.get(), CalibrateOn(dir_ / "lp1.pmds", "controler"), &resp);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("'controler'"), std::string::npos) << s.error_message();
  s = Calibrate(stub_.get(), CalibrateOn("", ""), &resp);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("dataset_path"), std::string::npos) << s.error_message();
  s = Calibrate(stub_.get(), CalibrateOn("", "controller"), &resp);  // nothing calibrated yet
  EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_NE(s.error_message().find("dataset_path"), std::string::npos) << s.error_message();
  v1::CalibrateRequest options = CalibrateOn("", "product");
  options.mutable_options()->set_laplace(2);
  s = Calibrate(stub_.get(), options, &resp);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("options is given without dataset_path"), std::string::npos)
      << s.error_message();
  // Typed options: a misspelt key cannot reach the server (the typed reader names it), and a
  // value out of range is the server's INVALID_ARGUMENT naming field, value and rule.
  options = CalibrateOn(dir_ / "lp1.pmds", "");
  const absl::Status typo =
      ParseJsonMessage(R"({"lapalce": 2})", "options", options.mutable_options());
  EXPECT_EQ(typo.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(typo.message().find("options.lapalce"), std::string::npos) << typo.message();
  options.mutable_options()->set_laplace(-2);
  s = Calibrate(stub_.get(), options, &resp);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(s.error_message(), "options.laplace = -2. Violated constraint: laplace > 0")
      << s.error_message();
  s = Calibrate(stub_.get(), CalibrateOn(dir_ / "no_such.pmds", ""), &resp);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_NE(s.error_message().find("dataset_path"), std::string::npos) << s.error_message();
  // A calibration set recorded at another rate than the server's.
  Dataset other = dataset_;
  other.header.set_sample_rate_hz(2 * kRateHz);
  ASSERT_TRUE(WriteDataset(dir_ / "fast.pmds", other).ok());
  s = Calibrate(stub_.get(), CalibrateOn(dir_ / "fast.pmds", ""), &resp);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_NE(s.error_message().find("sample_rate_hz"), std::string::npos) << s.error_message();

  const v1::Stats stats = GetStats(stub_.get());
  EXPECT_EQ(stats.fusion().policy(), "product");
  EXPECT_FALSE(stats.fusion().calibrated());
  EXPECT_FALSE(fs::exists(dir_ / "models" / "fusion.json"));
  // Train no longer calibrates: a TrainStart without a plugin is refused, pointing at Calibrate.
  progress.clear();
  s = TrainFromFile("", false, &progress);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("Calibrate"), std::string::npos) << s.error_message();
}

// Issue 14: a stream whose stamps step at another rate than the server's is refused with
// FAILED_PRECONDITION naming both rates, instead of showing up as gaps.
TEST_P(MonitorServerTest, AStreamAtAnotherRateIsRefusedNamingBothRates) {
  StartServer();
  v1::PluginStatus st;
  ASSERT_TRUE(Load("centroid", "{}", &st).ok());
  std::vector<v1::TrainProgress> progress;
  ASSERT_TRUE(TrainFromFile("centroid", false, &progress).ok());
  auto restamped = [&](double period_factor) {
    std::vector<Sample> s(data_->stream.begin(), data_->stream.begin() + 100);
    for (std::size_t i = 0; i < s.size(); ++i) {
      s[i].stamp_ns = static_cast<std::int64_t>(i + 1) *
                      static_cast<std::int64_t>(period_factor * kPeriodNs);
    }
    return s;
  };
  // Half the server's rate (every step two periods): 23.8095 Hz into a 47.619 Hz server.
  StreamResult slow = StreamAll(stub_.get(), restamped(2.0));
  EXPECT_EQ(slow.status.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_NE(slow.status.error_message().find("23.8095 Hz"), std::string::npos)
      << slow.status.error_message();
  EXPECT_NE(slow.status.error_message().find("47.619 Hz"), std::string::npos)
      << slow.status.error_message();
  EXPECT_NE(slow.status.error_message().find("batch 0"), std::string::npos);
  EXPECT_TRUE(slow.verdicts.empty());
  // Twice the rate.
  StreamResult fast = StreamAll(stub_.get(), restamped(0.5));
  EXPECT_EQ(fast.status.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_NE(fast.status.error_message().find("95.2381 Hz"), std::string::npos)
      << fast.status.error_message();
  // Dropped samples are not another rate: a stream with a gap in every batch is accepted and
  // its gaps are counted.
  std::vector<Sample> gappy(data_->stream.begin(), data_->stream.begin() + 100);
  for (std::size_t i = 5; i < gappy.size(); i += kBatch) {
    for (std::size_t j = i; j < gappy.size(); ++j) gappy[j].stamp_ns += kPeriodNs;
  }
  StreamResult ok = StreamAll(stub_.get(), gappy);
  EXPECT_TRUE(ok.status.ok()) << ok.status.error_message();
  // Recognize checks its window the same way.
  v1::RecognizeRequest req;
  req.set_state("approach");
  const std::vector<Sample> slow_window = restamped(2.0);
  *req.mutable_window() = Batch(std::span(slow_window).first(kWindow));
  v1::Verdict v;
  auto ctx = Ctx();
  const grpc::Status r = stub_->Recognize(ctx.get(), req, &v);
  EXPECT_EQ(r.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_NE(r.error_message().find("47.619 Hz"), std::string::npos) << r.error_message();
}

// Issue 17: stamps at the int64 extremes are refused at the edge (their step is no rate), not
// turned into a wrapped missing-sample count.
TEST_P(MonitorServerTest, StampsAtTheInt64ExtremesAreRefused) {
  StartServer();
  v1::PluginStatus st;
  ASSERT_TRUE(Load("centroid", "{}", &st).ok());
  std::vector<Sample> s(data_->stream.begin(), data_->stream.begin() + 3);
  s[0].stamp_ns = std::numeric_limits<std::int64_t>::min();
  s[1].stamp_ns = 0;
  s[2].stamp_ns = std::numeric_limits<std::int64_t>::max();
  StreamResult r = StreamAll(stub_.get(), s);
  EXPECT_EQ(r.status.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_NE(r.status.error_message().find("9223372036854775807 ns"), std::string::npos)
      << r.status.error_message();
}

// Issue 17: a 300-character plugin name is bad input, named, not UNKNOWN.
TEST_P(MonitorServerTest, ALongPluginNameIsInvalidArgument) {
  StartServer();
  v1::PluginStatus st;
  const grpc::Status s = Load(std::string(300, 'a'), "{}", &st);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("300 characters"), std::string::npos) << s.error_message();
  EXPECT_NE(s.error_message().find("[a-z0-9_]{1,64}"), std::string::npos) << s.error_message();
  std::string name64(64, 'a');
  EXPECT_EQ(Load(name64, "{}", &st).error_code(), grpc::StatusCode::NOT_FOUND);  // valid, absent
}

// The pmon-monitor process: "listening on HOST:PORT" once it serves, --version, and SIGTERM with a
// Monitor stream open ends the stream and the process (exit 0) within the grace time.
struct Child {
  pid_t pid = -1;
  FILE* out = nullptr;
};

Child Spawn(const std::vector<std::string>& args, const fs::path& err) {
  int fd[2];
  if (pipe(fd) != 0) return {};
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(fd[1], 1);
    const int e = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (e >= 0) dup2(e, 2);
    close(fd[0]);
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  close(fd[1]);
  return {pid, fdopen(fd[0], "r")};
}

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST(MonitorProcessTest, PrintsItsAddressAndShutsDownOnSigtermWithAStreamOpen) {
  const fs::path err =
      fs::temp_directory_path() / ("pmon_monitor_proc_" + std::to_string(::getpid()) + ".err");
  {
    Child v = Spawn({PMON_MONITOR_BINARY, "--version"}, err);
    ASSERT_GT(v.pid, 0);
    char line[256] = {};
    ASSERT_NE(fgets(line, sizeof line, v.out), nullptr);
    EXPECT_EQ(std::string(line).rfind("pmon-monitor ", 0), 0u) << line;
    int status = 0;
    ASSERT_EQ(waitpid(v.pid, &status, 0), v.pid);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
    fclose(v.out);
  }
  Child c = Spawn({PMON_MONITOR_BINARY, "--config", "paper", "--listen", "127.0.0.1:0",
                   "--plugin-dir", PMON_TEST_PLUGIN_DIR, "--task",
                   std::string(PMON_SOURCE_DIR) + "/tasks/l_shape_planar.textproto"},
                  err);
  ASSERT_GT(c.pid, 0);
  char line[256] = {};
  ASSERT_NE(fgets(line, sizeof line, c.out), nullptr) << ReadAll(err);
  const std::string l(line);
  ASSERT_EQ(l.rfind("listening on 127.0.0.1:", 0), 0u) << l;
  const std::string address = l.substr(13, l.find('\n') - 13);
  auto channel = grpc::CreateChannel(address, grpc::InsecureChannelCredentials());
  auto stub = v1::MonitorService::NewStub(channel);
  {
    v1::Stats stats;
    auto ctx = Ctx();
    ASSERT_TRUE(stub->GetStats(ctx.get(), {}, &stats).ok());
  }
  auto ctx = Ctx();
  auto call = stub->Monitor(ctx.get());
  v1::MonitorRequest state;
  state.mutable_state()->set_state("g1");
  ASSERT_TRUE(call->Write(state));
  // The stream is open on the server once GetStats counts it.
  for (int i = 0; i < 100; ++i) {
    v1::Stats stats;
    auto c2 = Ctx();
    ASSERT_TRUE(stub->GetStats(c2.get(), {}, &stats).ok());
    if (stats.streams_active() == 1) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(kill(c.pid, SIGTERM), 0);
  v1::MonitorResponse resp;
  EXPECT_FALSE(call->Read(&resp));  // the server ends the stream
  const grpc::Status end = call->Finish();
  EXPECT_FALSE(end.ok());
  int status = 0;
  ASSERT_EQ(waitpid(c.pid, &status, 0), c.pid);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(10));
  EXPECT_TRUE(WIFEXITED(status)) << status;
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_NE(ReadAll(err).find("pmon-monitor: signal 15, shutting down"), std::string::npos)
      << ReadAll(err);
  fclose(c.out);
  fs::remove(err);
}

// ---- pmon-monitor's configuration (--config, the typed flags): exit code 2 naming the field.

struct Exit {
  int code = -1;
  std::string out, err;
};

// Runs the binary to its end (it must not start serving).
Exit RunToExit(const std::vector<std::string>& args, const fs::path& err) {
  Child c = Spawn(args, err);
  Exit e;
  if (c.pid <= 0) return e;
  char buf[512];
  while (fgets(buf, sizeof buf, c.out)) e.out += buf;
  fclose(c.out);
  int status = 0;
  waitpid(c.pid, &status, 0);
  e.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  e.err = ReadAll(err);
  return e;
}

class MonitorConfigProcessTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("pmon_monitor_cfg_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path Write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return dir_ / name;
  }
  // Starts the server on `config`, reads its loaded plugins from GetStats, stops it (exit 0).
  std::vector<std::string> ServeAndListPlugins(const std::vector<std::string>& args) {
    std::vector<std::string> argv = {PMON_MONITOR_BINARY};
    argv.insert(argv.end(), args.begin(), args.end());
    Child c = Spawn(argv, dir_ / "serve.err");
    char line[256] = {};
    EXPECT_NE(fgets(line, sizeof line, c.out), nullptr) << ReadAll(dir_ / "serve.err");
    const std::string l(line);
    std::vector<std::string> names;
    if (l.rfind("listening on ", 0) == 0) {
      auto stub = v1::MonitorService::NewStub(
          grpc::CreateChannel(l.substr(13, l.find('\n') - 13), grpc::InsecureChannelCredentials()));
      v1::Stats stats;
      auto ctx = Ctx();
      EXPECT_TRUE(stub->GetStats(ctx.get(), {}, &stats).ok());
      for (const auto& p : stats.plugins()) names.push_back(p.name());
      feature_stage_ = stats.feature_stage();
    }
    kill(c.pid, SIGTERM);
    int status = 0;
    waitpid(c.pid, &status, 0);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
    fclose(c.out);
    return names;
  }
  fs::path dir_;
  std::string feature_stage_;
};

TEST_F(MonitorConfigProcessTest, JsonAndYamlFilesConfigureTheServer) {
  const std::string task = std::string(PMON_SOURCE_DIR) + "/tasks/l_shape_planar.textproto";
  const fs::path json =
      Write("server.json", R"({"listen": "127.0.0.1:0", "plugin_dirs": [")" +
                               std::string(PMON_TEST_PLUGIN_DIR) + R"("], "task": ")" + task + R"(",
      "detector": {"delta_f": 12, "holdoff_s": 0.6},
      "features": {"type": "raw", "mode": "samples", "frames": 15},
      "plugins": [{"name": "centroid", "config": {}}]})");
  const fs::path yaml =
      Write("server.yaml", "listen: \"127.0.0.1:0\"\nplugin_dirs: [" +
                               std::string(PMON_TEST_PLUGIN_DIR) + "]\ntask: " + task +
                               "\ndetector: {delta_f: 12, holdoff_s: 0.6}\n"
                               "features: {type: raw, mode: samples, frames: "
                               "15}\nplugins:\n  - name: centroid\n");
  EXPECT_EQ(ServeAndListPlugins({"--config", json.string()}), std::vector<std::string>{"centroid"});
  EXPECT_EQ(feature_stage_, R"({"frames":15,"mode":"samples","type":"raw"})");
  EXPECT_EQ(ServeAndListPlugins({"--config", yaml.string()}), std::vector<std::string>{"centroid"});
  EXPECT_EQ(feature_stage_, R"({"frames":15,"mode":"samples","type":"raw"})");
  // A flag replaces the file's value.
  EXPECT_EQ(
      ServeAndListPlugins({"--config", yaml.string(), "--features", R"({"type":"spectral"})"}),
      std::vector<std::string>{"centroid"});
  EXPECT_EQ(feature_stage_, R"({"type":"spectral"})");
}

TEST_F(MonitorConfigProcessTest, BadConfigurationsExitTwoNamingFieldValueAndRule) {
  struct Case {
    std::vector<std::string> args;
    std::string message;
  } cases[] = {
      {{"--config", Write("unknown.json", R"({"detector": {"delta_ff": 1}})").string()},
       "unknown.json: detector.delta_ff = 1. Violated constraint: a field of "
       "pmon.v1.DetectorConfig"},
      {{"--config", Write("type.yaml", "max_streams: many\n").string()},
       "type.yaml: max_streams = \"many\". Violated constraint:"},
      {{"--config", Write("range.json", R"({"max_streams": 0})").string()},
       "range.json: max_streams = 0. Violated constraint: max_streams >= 1"},
      {{"--config", Write("detector.yaml", "detector: {holdoff_samples: -3}\n").string()},
       "detector.yaml: detector.holdoff_samples = -3. Violated constraint: holdoff_samples >= 0"},
      {{"--detector", R"({"delta_f": -1})"},
       "with the flags: detector.delta_f = -1. Violated constraint: delta_f > 0"},
      {{"--features", R"({"windwos": 4})"},
       "--features: features.windwos = 4. Violated constraint: a field of pmon.v1.FeatureConfig"},
      {{"--plugin", "hmm", "--plugin-config", "[1]"}, "--plugin-config: plugins[0].config"},
      {{"--max-streams", "0"}, "max_streams = 0. Violated constraint: max_streams >= 1"},
      {{"--config", "no_such_name"}, "monitor_no_such_name.json"},
      {{"--no-such-flag"}, "--no-such-flag"},
  };
  for (const Case& c : cases) {
    std::vector<std::string> argv = {PMON_MONITOR_BINARY};
    argv.insert(argv.end(), c.args.begin(), c.args.end());
    const Exit e = RunToExit(argv, dir_ / "bad.err");
    EXPECT_EQ(e.code, 2) << c.args[0] << " " << c.args.back() << "\n" << e.err;
    EXPECT_NE(e.err.find(c.message), std::string::npos) << e.err;
    EXPECT_EQ(e.out, "");
  }
}

// #18: a plain `pmon-monitor` is the demo's validated setup; `--config paper` the paper's.
TEST_F(MonitorConfigProcessTest, TheShippedConfigurationsAreValid) {
  auto d = ReadConfigMessage(ConfigFile(kDefaultConfigName), {"plugins"}, "task.textproto");
  ASSERT_TRUE(d.ok()) << d.status();
  const ServerConfig def = FromMessage(*d);
  ASSERT_EQ(def.plugins.size(), 3u);
  EXPECT_EQ(def.plugins[0].name, "hmm");
  EXPECT_EQ(def.detector.delta_f(), 20);
  EXPECT_EQ(def.detector.pretrigger_samples(), 150);
  EXPECT_EQ(def.train_windows, "trigger");
  EXPECT_EQ(def.train_window_offsets, (std::vector<int>{-75, -50, -25, 25, 50, 75}));
  auto p = ReadConfigMessage(ConfigFile("paper"), {"plugins"}, "task.textproto");
  ASSERT_TRUE(p.ok()) << p.status();
  const ServerConfig paper = FromMessage(*p);
  EXPECT_TRUE(paper.plugins.empty());
  EXPECT_EQ(paper.train_windows, "onset");
  // The paper's values are the engine's defaults.
  auto det = MakeDetector(paper);
  ASSERT_TRUE(det.ok()) << det.status();
  EXPECT_EQ(det->delta_f, DetectorConfig{}.delta_f);
  EXPECT_EQ(det->holdoff_samples, DetectorConfig{}.holdoff_samples);
  EXPECT_EQ(det->delta_t_s, DetectorConfig{}.delta_t_s);
  EXPECT_EQ(ConfigFile("./x.yaml"), fs::path("./x.yaml"));  // not a name: a path
#ifdef PMON_REAL_PLUGINS
  // No flag at all: the default configuration with the build's plugin folder.
  const auto names = ServeAndListPlugins({});
  EXPECT_EQ(names, (std::vector<std::string>{"energy", "hmm", "qualitative"}));
#endif
}

// Issue 17 (bounded resources): streamed training is capped in examples per call and in bytes held
// by all calls at once; both refusals are RESOURCE_EXHAUSTED naming the flag, and the server keeps
// serving (a smaller Train then succeeds).
TEST_P(MonitorServerTest, StreamedTrainingIsCappedInExamplesAndBytes) {
  config_.limits.max_train_examples = 5;
  const std::int64_t example_bytes = dataset_.examples[0].ByteSizeLong();
  config_.limits.max_train_bytes = 7 * example_bytes + example_bytes / 2;
  StartServer();
  v1::PluginStatus st;
  ASSERT_TRUE(Load("centroid", "{}", &st).ok());
  auto train = [&](int n) {
    auto ctx = Ctx();
    auto stream = stub_->Train(ctx.get());
    v1::TrainRequest req;
    req.mutable_start()->set_plugin("centroid");
    stream->Write(req);
    for (int i = 0; i < n; ++i) {
      *req.mutable_example() = dataset_.examples[i % dataset_.examples.size()];
      if (!stream->Write(req)) break;
    }
    stream->WritesDone();
    v1::TrainProgress p;
    while (stream->Read(&p)) {
    }
    return stream->Finish();
  };
  grpc::Status s = train(6);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_EQ(s.error_message(), "Train: more than 5 examples in one call (--max-train-examples = 5)");

  config_.limits.max_train_examples = 100;
  server_.reset();
  StartServer();
  ASSERT_TRUE(Load("centroid", "{}", &st).ok());
  s = train(8);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  const std::string bytes = std::to_string(config_.limits.max_train_bytes);
  EXPECT_EQ(s.error_message(), "Train: example 7 would take the examples held by all Train calls "
                               "past " + bytes + " bytes (--max-train-bytes = " + bytes + ")");
  // The budget was given back: the same server trains on 7 examples (the budget is per calls
  // at once, not per server life), twice.
  EXPECT_TRUE(train(7).ok());
  EXPECT_TRUE(train(7).ok());
}

// Issue 17: one client connection holds at most max_calls_per_client calls; the next is
// RESOURCE_EXHAUSTED naming the flag, and the slot is free again once the call ends.
TEST_P(MonitorServerTest, ConcurrentCallsPerClientAreCapped) {
  config_.limits.max_calls_per_client = 1;
  StartServer();
  v1::PluginStatus st;
  ASSERT_TRUE(Load("centroid", "{}", &st).ok());
  v1::RecognizeRequest rr;
  rr.set_state("approach");
  *rr.mutable_window() = Batch(std::span(data_->stream).first(kWindow));
  auto recognize = [&] {
    v1::Verdict v;
    auto ctx = Ctx();
    return stub_->Recognize(ctx.get(), rr, &v);
  };
  auto tctx = Ctx();
  auto train = stub_->Train(tctx.get());  // holds its slot while the client sends examples
  v1::TrainRequest start;
  start.mutable_start()->set_plugin("centroid");
  ASSERT_TRUE(train->Write(start));
  grpc::Status s;
  for (int i = 0; i < 200; ++i) {  // until the server has taken the Train call's slot
    s = recognize();
    if (s.error_code() == grpc::StatusCode::RESOURCE_EXHAUSTED) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_EQ(s.error_message(), "1 calls already open for this client (--max-calls-per-client = 1)");
  train->WritesDone();
  v1::TrainProgress p;
  while (train->Read(&p)) {
  }
  EXPECT_EQ(train->Finish().error_code(), grpc::StatusCode::INVALID_ARGUMENT);  // no examples
  EXPECT_NE(recognize().error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
}

// Issue 17: the default message limit is a few MiB (sized to the stream rate); a batch beyond it
// is refused by gRPC with RESOURCE_EXHAUSTED, and one under it after a large one works (the
// stream's buffers are released after the large batch, limits.h).
TEST_P(MonitorServerTest, TheDefaultMessageLimitRefusesAHugeBatch) {
  EXPECT_EQ(ServerConfig{}.max_message_bytes, 4 << 20);
  StartServer();
  v1::PluginStatus st;
  ASSERT_TRUE(Load("centroid", "{}", &st).ok());
  std::vector<Sample> big(100000);  // ~100 000 x 54 bytes: > 4 MiB
  for (std::size_t i = 0; i < big.size(); ++i) {
    big[i] = data_->stream[i % data_->stream.size()];
    big[i].stamp_ns = static_cast<std::int64_t>(i) * 20'000'000;
  }
  auto ctx = Ctx();
  auto call = stub_->Monitor(ctx.get());
  v1::MonitorRequest req;
  *req.mutable_batch() = Batch(big);
  ASSERT_GT(req.ByteSizeLong(), std::size_t{4} << 20);
  call->Write(req);
  call->WritesDone();
  v1::MonitorResponse resp;
  while (call->Read(&resp)) {
  }
  const grpc::Status s = call->Finish();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << s.error_message();

  // Under the limit but beyond stream_keep_samples: each batch is processed and its buffers are
  // released after it; the answers are those of a server that keeps them.
  auto events_and_verdicts = [&] {
    server_.reset();
    StartServer();
    v1::PluginStatus loaded;
    EXPECT_TRUE(Load("centroid", "{}", &loaded).ok());
    std::vector<v1::TrainProgress> progress;
    EXPECT_TRUE(TrainFromFile("centroid", false, &progress).ok());
    auto c = Ctx();
    auto m = stub_->Monitor(c.get());
    const std::size_t half = data_->stream.size() / 2;
    for (std::span<const Sample> part : {std::span(data_->stream).first(half),
                                         std::span(data_->stream).subspan(half)}) {
      v1::MonitorRequest r;
      *r.mutable_batch() = Batch(part);
      EXPECT_TRUE(m->Write(r));
    }
    m->WritesDone();
    std::vector<std::string> out;
    v1::MonitorResponse a;
    while (m->Read(&a)) {
      out.push_back(a.has_event() ? "event " + std::to_string(a.event().sample_index())
                                  : "verdict " + a.verdict().event());
    }
    EXPECT_TRUE(m->Finish().ok());
    return out;
  };
  const std::vector<std::string> kept = events_and_verdicts();
  config_.limits.stream_keep_samples = 16;
  const std::vector<std::string> released = events_and_verdicts();
  EXPECT_FALSE(kept.empty());
  EXPECT_EQ(released, kept);
}

INSTANTIATE_TEST_SUITE_P(Channels, MonitorServerTest, ::testing::Values(false, true),
                         [](const auto& info) { return info.param ? "Loopback" : "InProcess"; });

}  // namespace
}  // namespace pmon::monitor
