// The monitor's observability (docs/observability.md): its metrics and /status.json follow a
// real stream exactly (the UCI lp1 windows of server_fixture.h), the status page renders in
// headless Chromium (screenshot written to the build folder), and the pmon-monitor process logs
// one JSON object per stderr line with the RPCs, the stream and the shutdown.
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>

#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>

#include "http_get.h"
#include "pmon/monitor/verdict_trail.h"
#include "pmon/v1/scorbot.grpc.pb.h"
#include "server_fixture.h"

extern char** environ;

namespace pmon::monitor {
namespace {

using pmon::testing::HttpGet;

// The value of the sample `series{labels}` in Prometheus text, -1 when absent.
double MetricValue(const std::string& text, const std::string& series) {
  const auto at = text.find("\n" + series + " ");
  if (at == std::string::npos) return -1;
  return std::stod(text.substr(at + series.size() + 2));
}

class MonitorObserveTest : public MonitorServerTest {
 protected:
  // Starts the server with a metrics endpoint, loads and trains centroid, streams the record.
  void StartTrainAndStream() {
    service::MetricsOptions metrics;
    metrics.listen = "127.0.0.1:0";
    service::SecurityOptions security;
    security.data_dirs = {dir_};  // the datasets Train names
    auto s = MonitorServer::Start(config_, security, metrics);
    ASSERT_TRUE(s.ok()) << s.status();
    server_ = std::move(*s);
    ASSERT_EQ(server_->metrics_address().rfind("127.0.0.1:", 0), 0u);
    channel_ = grpc::CreateChannel(server_->address(), grpc::InsecureChannelCredentials());
    stub_ = v1::MonitorService::NewStub(channel_);
    v1::PluginStatus st;
    ASSERT_TRUE(Load("centroid", "{}", &st).ok());
    std::vector<v1::TrainProgress> progress;
    ASSERT_TRUE(TrainFromFile("centroid", false, &progress).ok());
    result_ = StreamAll(stub_.get(), data_->stream);
    ASSERT_TRUE(result_.status.ok()) << result_.status.error_message();
    ASSERT_GT(result_.verdicts.size(), 20u);
  }
  StreamResult result_;
};

TEST_P(MonitorObserveTest, MetricsAndStatusFollowTheStream) {
  StartTrainAndStream();
  const auto& verdicts = result_.verdicts;
  std::size_t with_event = 0, runs = 0;
  for (const auto& v : verdicts) {
    with_event += v.event().empty() ? 0 : 1;
    runs += static_cast<std::size_t>(v.monitors_size());
  }
  const auto m = HttpGet(server_->metrics_address(), "/metrics");
  ASSERT_EQ(m.status, 200);
  const std::string& t = m.body;
  EXPECT_EQ(MetricValue(t, "pmon_monitor_verdicts_total{outcome=\"event\"}"), with_event) << t;
  EXPECT_EQ(MetricValue(t, "pmon_monitor_verdicts_total{outcome=\"no_event\"}"),
            verdicts.size() - with_event);
  EXPECT_EQ(MetricValue(t, "pmon_monitor_events_total"), result_.events.size());
  EXPECT_EQ(MetricValue(t, "pmon_monitor_verdict_latency_seconds_count"), verdicts.size());
  EXPECT_EQ(MetricValue(t, "pmon_monitor_plugin_recognitions_total{plugin=\"centroid\"}"), runs);
  EXPECT_EQ(MetricValue(t, "pmon_monitor_plugin_faults_total{plugin=\"centroid\"}"), 0);
  EXPECT_EQ(MetricValue(t, "pmon_monitor_plugin_trained{plugin=\"centroid\"}"), 1);
  EXPECT_EQ(MetricValue(t, "pmon_monitor_serving"), 1);
  EXPECT_EQ(MetricValue(t, "pmon_monitor_streams_opened_total"), 1);
  EXPECT_EQ(MetricValue(t, "pmon_monitor_streams_active"), 0);
  EXPECT_EQ(MetricValue(t, "pmon_monitor_training_runs_total{plugin=\"centroid\",result=\"ok\"}"),
            1);
  EXPECT_EQ(
      MetricValue(t, "pmon_monitor_training_runs_total{plugin=\"centroid\",result=\"failed\"}"), 0);
  const std::string svc = ",service=\"pmon.v1.MonitorService\"}";
  EXPECT_EQ(MetricValue(t, "pmon_rpc_handled_total{code=\"OK\",method=\"Train\"" + svc), 1);
  EXPECT_EQ(MetricValue(t, "pmon_rpc_handled_total{code=\"OK\",method=\"LoadPlugin\"" + svc), 1);
  EXPECT_EQ(MetricValue(t, "pmon_rpc_handled_total{code=\"OK\",method=\"Monitor\"" + svc), 1);
  // StreamAll writes a state reset and a batch per kBatch samples.
  const std::size_t writes = 2 * ((data_->stream.size() + kBatch - 1) / kBatch);
  EXPECT_EQ(MetricValue(t, "pmon_rpc_messages_received_total{method=\"Monitor\"" + svc), writes);
  EXPECT_EQ(MetricValue(t, "pmon_rpc_messages_sent_total{method=\"Monitor\"" + svc),
            verdicts.size() + result_.events.size());

  const auto s = HttpGet(server_->metrics_address(), "/status.json");
  ASSERT_EQ(s.status, 200);
  const auto j = nlohmann::json::parse(s.body);
  EXPECT_EQ(j["task"], "uci_lp1");
  EXPECT_EQ(j["serving"], true);
  EXPECT_EQ(j["verdicts_total"], verdicts.size());
  EXPECT_TRUE(j["streams"].empty());
  ASSERT_EQ(j["plugins"].size(), 1u);
  EXPECT_EQ(j["plugins"][0]["name"], "centroid");
  EXPECT_EQ(j["plugins"][0]["health"], "ok");
  // Newest first, the last kVerdicts of them, as the client received them.
  ASSERT_EQ(j["verdicts"].size(), static_cast<std::size_t>(VerdictTrail::kVerdicts));
  for (int i = 0; i < VerdictTrail::kVerdicts; ++i) {
    const auto& got = j["verdicts"][i];
    const v1::Verdict& want = verdicts[verdicts.size() - 1 - static_cast<std::size_t>(i)];
    EXPECT_EQ(got["event_id"], want.event_id());
    EXPECT_EQ(got["event"], want.event());
    EXPECT_EQ(got["from_state"], want.from_state());
    EXPECT_EQ(got["new_state"], want.new_state());
    EXPECT_DOUBLE_EQ(got["confidence"].get<double>(), want.confidence());
    ASSERT_EQ(got["monitors"].size(), static_cast<std::size_t>(want.monitors_size()));
    EXPECT_EQ(got["monitors"][0]["name"], "centroid");
    // The belief's view, as in the verdict (this server has no novelty calibration: null).
    EXPECT_EQ(got["belief_state"], want.belief_state());
    EXPECT_DOUBLE_EQ(got["entropy_bits"].get<double>(), want.entropy_bits());
    EXPECT_FALSE(want.novelty_calibrated());
    EXPECT_TRUE(got["novelty"].is_null());
    EXPECT_EQ(got["unknown"], want.unknown());
  }
  // The last window: the record's samples from the last verdict's trigger on.
  const v1::Verdict& last = verdicts.back();
  const auto& w = j["window"];
  EXPECT_EQ(w["event_id"], last.event_id());
  std::size_t at = 0;
  while (data_->stream[at].stamp_ns != last.window_start_stamp_ns()) ++at;
  ASSERT_EQ(w["t_s"].size(), static_cast<std::size_t>(kWindow));
  for (int k = 0; k < kWindow; ++k) {
    const Sample& x = data_->stream[at + static_cast<std::size_t>(k)];
    EXPECT_NEAR(w["t_s"][k].get<double>(),
                static_cast<double>(x.stamp_ns - last.trigger_stamp_ns()) * 1e-9, 1e-12);
    EXPECT_EQ(w["fx"][k].get<double>(), x.wrench[kFx]);
    EXPECT_EQ(w["tz"][k].get<double>(), x.wrench[kTz]);
  }
}

// The first of `names` on PATH, "" when none is.
std::string FindOnPath(std::initializer_list<const char*> names) {
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path ? path : "");
  std::vector<std::string> all;
  for (std::string d; std::getline(dirs, d, ':');) all.push_back(d);
  for (const char* n : names) {
    for (const auto& d : all) {
      if (!d.empty() && ::access((d + "/" + n).c_str(), X_OK) == 0) return d + "/" + n;
    }
  }
  return "";
}

std::string RunCapture(const std::string& cmd) {
  std::string out;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return out;
  char buf[4096];
  for (std::size_t n; (n = fread(buf, 1, sizeof buf, p)) > 0;) out.append(buf, n);
  pclose(p);
  return out;
}

TEST_P(MonitorObserveTest, StatusPageRendersInHeadlessChromium) {
  const std::string chromium = FindOnPath({"chromium-headless-shell", "chromium"});
  if (chromium.empty()) {
    GTEST_SKIP() << "no chromium-headless-shell or chromium on PATH (scripts/install-deps.sh "
                    "installs chromium-headless-shell)";
  }
  StartTrainAndStream();
  const std::string url = "http://" + server_->metrics_address() + "/";
  const std::string flags =
      " --no-sandbox --disable-gpu --hide-scrollbars --window-size=1280,900 "
      "--virtual-time-budget=4000 ";
  const std::string dom = RunCapture(chromium + flags + "--dump-dom " + url + " 2>/dev/null");
  ASSERT_NE(dom.find("data-rendered=\"1\""), std::string::npos) << dom.substr(0, 2000);
  EXPECT_NE(dom.find("centroid"), std::string::npos);
  EXPECT_NE(dom.find(">serving<"), std::string::npos);
  EXPECT_NE(dom.find("<b>" + result_.verdicts.back().event() + "</b>"), std::string::npos);
  // Six wrench curves (three per panel) drawn from the window's samples.
  const std::regex curve("<path d=\"M[0-9.]+ [0-9.]+(L[0-9.]+ [0-9.]+){14}\"");
  EXPECT_EQ(
      std::distance(std::sregex_iterator(dom.begin(), dom.end(), curve), std::sregex_iterator()),
      6);
  const fs::path png = fs::path(PMON_BINARY_DIR) / "status_page.png";
  fs::remove(png);
  RunCapture(chromium + flags + "--screenshot=" + png.string() + " " + url + " 2>/dev/null");
  ASSERT_TRUE(fs::exists(png)) << png;
  EXPECT_GT(fs::file_size(png), 20000u);
  std::ifstream in(png, std::ios::binary);
  char sig[8] = {};
  in.read(sig, 8);
  EXPECT_EQ(std::string(sig, 8), std::string("\x89PNG\r\n\x1a\n", 8));
}

// docs/frames.md: a batch naming another frame than the task's wrench_frame is refused, naming
// both; the task's own frame and an unnamed one are accepted.
TEST_P(MonitorObserveTest, ABatchInAnotherFrameThanTheTasksIsInvalidArgumentNamingBoth) {
  StartServer();
  auto stream = [&](const std::string& frame) {
    auto ctx = Ctx();
    auto call = stub_->Monitor(ctx.get());
    v1::MonitorRequest req;
    *req.mutable_batch() = Batch(std::span(data_->stream).first(kBatch));
    req.mutable_batch()->set_frame_id(frame);
    call->Write(req);
    call->WritesDone();
    v1::MonitorResponse resp;
    while (call->Read(&resp)) {
    }
    return call->Finish();
  };
  EXPECT_TRUE(stream("uci_wrist_sensor").ok());
  EXPECT_TRUE(stream("").ok());
  const grpc::Status bad = stream("task");
  EXPECT_EQ(bad.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(bad.error_message(),
            "batch 0: frame_id = 'task'. Violated constraint: the wrench frame of task 'uci_lp1', "
            "wrench_frame = 'uci_wrist_sensor'");
  v1::RecognizeRequest r;
  r.set_state("approach");
  *r.mutable_window() = Batch(std::span(data_->stream).first(kWindow));
  r.mutable_window()->set_frame_id("scorbot_wrist_ft");
  v1::Verdict v;
  auto ctx = Ctx();
  const grpc::Status rs = stub_->Recognize(ctx.get(), r, &v);
  EXPECT_EQ(rs.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(rs.error_message().find("window: frame_id = 'scorbot_wrist_ft'"), std::string::npos)
      << rs.error_message();
  EXPECT_NE(rs.error_message().find("wrench_frame = 'uci_wrist_sensor'"), std::string::npos);
}

INSTANTIATE_TEST_SUITE_P(Loopback, MonitorObserveTest, ::testing::Values(true));

std::string ReadFile(const fs::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// A server process started with `args` and --listen/--metrics-listen 127.0.0.1:0 --log-format
// json, stdout and stderr in files; ready once both its addresses are known.
struct ServerProcess {
  pid_t pid = -1;
  fs::path out, err;
  std::string address, metrics;

  ServerProcess(const fs::path& dir, std::vector<std::string> args) {
    out = dir / (fs::path(args[0]).filename().string() + ".out");
    err = dir / (fs::path(args[0]).filename().string() + ".err");
    for (const char* a :
         {"--listen", "127.0.0.1:0", "--log-format", "json", "--metrics-listen", "127.0.0.1:0"}) {
      args.emplace_back(a);
    }
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&fa, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ) != 0) pid = -1;
    posix_spawn_file_actions_destroy(&fa);
    // Both endpoints are known once the server serves: the stdout line, the metrics log line.
    const std::regex listening("^listening on (127\\.0\\.0\\.1:[0-9]+)\n");
    const std::regex metrics_line("\"metrics_listening\",\"address\":\"([^\"]+)\"");
    for (int i = 0; pid > 0 && i < 1000 && (address.empty() || metrics.empty()); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      std::smatch m;
      const std::string o = ReadFile(out), e = ReadFile(err);
      if (std::regex_search(o, m, listening)) address = m[1];
      if (std::regex_search(e, m, metrics_line)) metrics = m[1];
      if (waitpid(pid, nullptr, WNOHANG) == pid) pid = -1;  // it exited: its reason is in `err`
    }
  }
  // SIGTERM, then the exit code (-1 unless it exited).
  int Stop() {
    if (pid <= 0) return -1;
    kill(pid, SIGTERM);
    int status = 0;
    waitpid(pid, &status, 0);
    pid = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  ~ServerProcess() {
    if (pid > 0) {
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
    }
  }
};

fs::path TempDir(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() / ("pmon_observe_" + name + "_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir;
}

// pmon-monitor --log-format json: every stderr line is one JSON object; RPCs (peer, method,
// code, duration), the stream's end with its counters, and the shutdown are there.
TEST(MonitorProcessLogTest, JsonLogsOneObjectPerLine) {
  const fs::path dir = TempDir("monitor");
  ServerProcess server(dir, {PMON_MONITOR_BINARY, "--config", "paper", "--log-level", "debug", "--plugin-dir",
                             PMON_TEST_PLUGIN_DIR, "--task",
                             std::string(PMON_SOURCE_DIR) + "/tasks/l_shape_planar.textproto"});
  const std::string address = server.address, metrics = server.metrics;
  ASSERT_FALSE(address.empty()) << ReadFile(server.err);
  ASSERT_FALSE(metrics.empty()) << ReadFile(server.err);
  auto stub =
      v1::MonitorService::NewStub(grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
  {
    v1::Stats stats;
    auto ctx = Ctx();
    ASSERT_TRUE(stub->GetStats(ctx.get(), {}, &stats).ok());
    v1::LoadPluginRequest req;
    req.set_name("nope");
    v1::PluginStatus st;
    auto c2 = Ctx();
    EXPECT_EQ(stub->LoadPlugin(c2.get(), req, &st).error_code(), grpc::StatusCode::NOT_FOUND);
    auto c3 = Ctx();
    auto call = stub->Monitor(c3.get());
    v1::MonitorRequest state;
    state.mutable_state()->set_state("g1");
    ASSERT_TRUE(call->Write(state));
    call->WritesDone();
    v1::MonitorResponse resp;
    while (call->Read(&resp)) {
    }
    EXPECT_TRUE(call->Finish().ok());
  }
  const auto scrape = HttpGet(metrics, "/metrics");
  EXPECT_EQ(scrape.status, 200);
  EXPECT_NE(scrape.body.find("pmon_rpc_handled_total{code=\"NOT_FOUND\",method=\"LoadPlugin\","
                             "service=\"pmon.v1.MonitorService\"} 1"),
            std::string::npos)
      << scrape.body;
  EXPECT_EQ(server.Stop(), 0);
  // stdout: the one line, unchanged.
  EXPECT_EQ(ReadFile(server.out), "listening on " + address + "\n");

  std::stringstream lines(ReadFile(server.err));
  std::map<std::string, std::vector<nlohmann::json>> by_event;
  int n = 0;
  for (std::string line; std::getline(lines, line); ++n) {
    nlohmann::json j;
    ASSERT_NO_THROW(j = nlohmann::json::parse(line)) << line;
    ASSERT_TRUE(j.is_object()) << line;
    EXPECT_EQ(j["logger"], "pmon-monitor") << line;
    EXPECT_TRUE(std::regex_match(j["ts"].get<std::string>(),
                                 std::regex("\\d{4}-\\d\\d-\\d\\dT\\d\\d:\\d\\d:\\d\\d\\.\\d{6}Z")))
        << line;
    by_event[j["event"].get<std::string>()].push_back(j);
  }
  EXPECT_GT(n, 5);
  auto rpc = [&](const std::string& method) {
    for (const auto& j : by_event["rpc"]) {
      if (j["method"] == "/pmon.v1.MonitorService/" + method) return j;
    }
    return nlohmann::json();
  };
  const auto stats = rpc("GetStats");
  ASSERT_FALSE(stats.is_null()) << ReadFile(server.err);
  EXPECT_EQ(stats["level"], "info");
  EXPECT_EQ(stats["code"], "OK");
  EXPECT_EQ(stats["peer"].get<std::string>().rfind("ipv4:127.0.0.1:", 0), 0u) << stats;
  EXPECT_GE(stats["duration_ms"].get<double>(), 0.0);
  const auto load = rpc("LoadPlugin");
  ASSERT_FALSE(load.is_null());
  EXPECT_EQ(load["level"], "warn");
  EXPECT_EQ(load["code"], "NOT_FOUND");
  EXPECT_NE(load["message"].get<std::string>().find("nope"), std::string::npos) << load;
  const auto mon = rpc("Monitor");
  ASSERT_FALSE(mon.is_null());
  EXPECT_EQ(mon["messages_in"], 1);
  ASSERT_EQ(by_event["stream_start"].size(), 1u);
  ASSERT_EQ(by_event["monitor_stream_end"].size(), 1u);
  EXPECT_EQ(by_event["monitor_stream_end"][0]["batches"], 0);
  EXPECT_EQ(by_event["monitor_stream_end"][0]["state"], "g1");
  ASSERT_EQ(by_event["shutdown"].size(), 1u);
  EXPECT_EQ(by_event["shutdown"][0]["message"], "pmon-monitor: signal 15, shutting down");
  fs::remove_all(dir);
}

// --metrics-listen on the two other servers: the driver's state and the DEC's trial families,
// and the RPC families of the shared interceptor.
TEST(ServerProcessMetricsTest, ScorbotAndDecServeTheirMetrics) {
  const fs::path dir = TempDir("scorbot_dec");
  // The replay back end on the lp1 windows (no MuJoCo needed).
  ASSERT_TRUE(WriteDataset(dir / "lp1.pmds", testing::ReadUciLp1(PMON_SOURCE_DIR)).ok());
  ServerProcess scorbot(dir, {PMON_SCORBOT_BINARY, "--backend", "replay", "--replay",
                              (dir / "lp1.pmds").string(), "--task",
                              testing::UciTaskPath(PMON_SOURCE_DIR)});
  ASSERT_FALSE(scorbot.metrics.empty()) << ReadFile(scorbot.err);
  {
    auto stub = v1::ScorbotService::NewStub(
        grpc::CreateChannel(scorbot.address, grpc::InsecureChannelCredentials()));
    v1::RobotState st;
    auto ctx = Ctx();
    ASSERT_TRUE(stub->GetState(ctx.get(), {}, &st).ok());
  }
  const auto sm = HttpGet(scorbot.metrics, "/metrics");
  ASSERT_EQ(sm.status, 200);
  EXPECT_EQ(MetricValue(sm.body, "pmon_scorbot_state{state=\"UNHOMED\"}"), 1) << sm.body;
  EXPECT_EQ(MetricValue(sm.body, "pmon_scorbot_state{state=\"FAULT\"}"), 0);
  EXPECT_EQ(MetricValue(sm.body, "pmon_scorbot_servo_on"), 0);
  EXPECT_EQ(MetricValue(sm.body, "pmon_rpc_handled_total{code=\"OK\",method=\"GetState\","
                                 "service=\"pmon.v1.ScorbotService\"}"),
            1);
  EXPECT_EQ(HttpGet(scorbot.metrics, "/").status, 404);  // the status page is the monitor's

  ServerProcess dec(dir, {PMON_DEC_BINARY, "--scorbot", scorbot.address, "--monitor",
                          "127.0.0.1:1", "--task",
                          std::string(PMON_SOURCE_DIR) + "/tasks/l_shape_planar.textproto"});
  ASSERT_FALSE(dec.metrics.empty()) << ReadFile(dec.err);
  const auto dm = HttpGet(dec.metrics, "/metrics");
  ASSERT_EQ(dm.status, 200);
  EXPECT_EQ(MetricValue(dm.body, "pmon_dec_trial_running"), 0) << dm.body;
  EXPECT_EQ(MetricValue(dm.body, "pmon_dec_event_to_verdict_seconds_count"), 0);
  EXPECT_EQ(dec.Stop(), 0);
  EXPECT_EQ(scorbot.Stop(), 0);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace pmon::monitor
