// The engine's typed configuration (config.h): detector, feature stage, window placement, fusion
// options and the server configuration from JSON and YAML, times in seconds or samples.
#include "pmon/framework/config.h"

#include <google/protobuf/util/message_differencer.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "pmon/framework/pipeline.h"

namespace pmon {
namespace {

namespace fs = std::filesystem;

TEST(DetectorConfigTest, TimesInSecondsOrSamplesAtTheStreamRate) {
  DetectorConfig at200;
  at200.sample_rate_hz = 200;
  auto s = ParseDetectorConfig(R"({"holdoff_s": 1.2, "pretrigger_s": 0.25, "delta_t_samples": 50})",
                               at200);
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->holdoff_samples, 240);
  EXPECT_EQ(s->pretrigger_samples, 50);
  EXPECT_DOUBLE_EQ(s->delta_t_s, 0.25);
  // The JSON's own rate wins over the stream default for the conversion.
  auto own = ParseDetectorConfig(R"({"sample_rate_hz": 1000, "holdoff_s": 0.5})", at200);
  ASSERT_TRUE(own.ok()) << own.status();
  EXPECT_EQ(own->holdoff_samples, 500);
  // Absent keys keep the defaults.
  auto keep = ParseDetectorConfig(R"({"delta_f": 12})", at200);
  ASSERT_TRUE(keep.ok());
  EXPECT_EQ(keep->holdoff_samples, DetectorConfig{}.holdoff_samples);
  EXPECT_EQ(keep->sample_rate_hz, 200);

  auto both = ParseDetectorConfig(R"({"holdoff_s": 0.5, "holdoff_samples": 250})", at200);
  EXPECT_EQ(both.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(both.status().message().find("detector.holdoff_s = 0.5. Violated constraint: exactly "
                                         "one of holdoff_s and holdoff_samples"),
            std::string::npos)
      << both.status();
  EXPECT_FALSE(ParseDetectorConfig(R"({"delta_t_s": 0.3, "delta_t_samples": 9})", at200).ok());
  EXPECT_EQ(ParseDetectorConfig(R"({"delta_f": -1})", at200).status().message(),
            "detector.delta_f = -1. Violated constraint: delta_f > 0");
}

TEST(FeatureConfigTest, WindowInSecondsAndKeysOfTheOtherStage) {
  auto s = MakeFeatureStage(R"({"type": "spectral", "window_s": 0.128})", 500);
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ((*s)->samples_needed(), 64 * 4);
  auto raw = MakeFeatureStage(R"({"type": "raw", "mode": "window_means", "window_s": 0.1,
                                  "frames": 3, "channels": ["fz"]})",
                              50);
  ASSERT_TRUE(raw.ok()) << raw.status();
  EXPECT_EQ((*raw)->samples_needed(), 15);
  EXPECT_FALSE(MakeFeatureStage(R"({"window": 64, "window_s": 0.128})", 500).ok());
  auto wrong = MakeFeatureStage(R"({"type": "spectral", "frames": 3})", 500);
  EXPECT_NE(wrong.status().message().find("features.frames"), std::string::npos) << wrong.status();
  auto type = MakeFeatureStage(R"({"type": "wavelet"})", 500);
  EXPECT_EQ(type.status().message(),
            "features.type = \"wavelet\". Violated constraint: one of spectral, raw, level");
}

TEST(WindowPlacementConfigTest, LimitsInSecondsOrSamples) {
  v1::WindowPlacementConfig m;
  m.set_max_early_s(0.25);
  m.set_max_late_samples(40);
  m.add_extra_offsets(-25);
  DetectorConfig d;
  auto p = WindowPlacementFromMessage(m, 200, &d);
  ASSERT_TRUE(p.ok()) << p.status();
  EXPECT_EQ(p->max_early_samples, 50);
  EXPECT_EQ(p->max_late_samples, 40);
  EXPECT_EQ(p->detector, &d);
  EXPECT_EQ(p->extra_offsets, std::vector<int>{-25});
  const WindowPlacement defaults;
  auto def = WindowPlacementFromMessage(v1::WindowPlacementConfig{}, 500, nullptr);
  ASSERT_TRUE(def.ok());
  EXPECT_EQ(def->max_early_samples, defaults.max_early_samples);
  m.set_max_late_s(0.1);
  EXPECT_FALSE(WindowPlacementFromMessage(m, 200, &d).ok());  // both max_late_s and _samples
}

TEST(FusionOptionsConfigTest, RangesAndOrder) {
  const std::vector<std::string> monitors = {"energy", "hmm"};
  auto o =
      ParseFusionOptions(R"({"tau": 0.8, "order": ["hmm", "energy"], "comment": "x"})", monitors);
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_EQ(o->tau, 0.8);
  EXPECT_EQ(o->order, (std::vector<int>{1, 0}));
  EXPECT_EQ(ParseFusionOptions(R"({"tau": 1.5})", monitors).status().message(),
            "fusion.tau = 1.5. Violated constraint: tau <= 1");
  EXPECT_NE(
      ParseFusionOptions(R"({"lamda_us": 3})", monitors).status().message().find("fusion.lamda_us"),
      std::string::npos);
  EXPECT_FALSE(ParseFusionOptions(R"({"order": ["hmm"]})", monitors).ok());
}

TEST(FusionOptionsConfigTest, PinnedCostsNameLoadedMonitors) {
  const std::vector<std::string> monitors = {"energy", "hmm"};
  auto o = ParseFusionOptions(R"({"cost_us": {"hmm": 8, "energy": 230}})", monitors);
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_EQ(o->cost_us, (std::vector<double>{230.0, 8.0}));  // the monitors' order
  EXPECT_TRUE(ParseFusionOptions("{}", monitors)->cost_us.empty());  // measured
  EXPECT_EQ(ParseFusionOptions(R"({"cost_us": {"hmm": 8}})", monitors)->cost_us,
            (std::vector<double>{0.0, 8.0}));  // energy: measured
  EXPECT_EQ(ParseFusionOptions(R"({"cost_us": {"hmm": 8, "energy": -1}})", monitors)
                .status()
                .message(),
            "fusion.cost_us[\"energy\"] = -1. Violated constraint: finite and > 0 µs");
  EXPECT_EQ(ParseFusionOptions(R"({"cost_us": {"hmm": 8, "svm": 1}})", monitors)
                .status()
                .message(),
            "fusion.cost_us[\"svm\"] = \"svm\". Violated constraint: names of the loaded monitors");
}

class ServerConfigTest : public ::testing::Test {
 protected:
  fs::path Write(const std::string& name, const std::string& text) {
    const fs::path p = fs::temp_directory_path() / ("pmon_config_test_" + name);
    std::ofstream(p) << text;
    return p;
  }
};

TEST_F(ServerConfigTest, JsonAndYamlGiveTheSameMessage) {
  const fs::path json = Write("server.json", R"({
    "listen": "127.0.0.1:50051", "plugin_dirs": ["build/plugins"], "sample_rate_hz": 200,
    "detector": {"delta_f": 12, "holdoff_s": 1.5},
    "features": {"type": "spectral", "window": 32, "channels": ["fx", "fy"]},
    "plugins": [{"name": "hmm", "config": {"covariance": "floor", "covariance_floor": 0.1}}],
    "train_window_offsets": [-25, 50]})");
  const fs::path yaml = Write("server.yaml", R"(# the same configuration
listen: "127.0.0.1:50051"
plugin_dirs: [build/plugins]
sample_rate_hz: 200
detector: {delta_f: 12, holdoff_s: 1.5}
features:
  type: spectral
  window: 32
  channels: [fx, fy]
plugins:
  - name: hmm
    config: {covariance: floor, covariance_floor: 0.1}
train_window_offsets: [-25, 50]
)");
  auto a = ReadServerConfigFile(json);
  auto b = ReadServerConfigFile(yaml);
  ASSERT_TRUE(a.ok()) << a.status();
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(*a, *b))
      << a->DebugString() << "\n"
      << b->DebugString();
  EXPECT_EQ(a->max_streams(), 1024);  // the .proto's default
  EXPECT_EQ(a->plugins(0).config().fields().at("covariance_floor").number_value(), 0.1);
  auto d =
      DetectorFromMessage(a->detector(), DetectorConfig{.sample_rate_hz = a->sample_rate_hz()});
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->holdoff_samples, 300);
}

TEST_F(ServerConfigTest, EveryRuleNamesFieldValueAndRule) {
  struct Case {
    const char* json;
    const char* message;
  } cases[] = {
      {R"({"plugin_dirs": ["p"], "max_streams": 0})",
       "max_streams = 0. Violated constraint: max_streams >= 1"},
      {R"({"plugin_dirs": ["p"], "listen": "localhost"})",
       "listen = 'localhost'. Violated constraint: HOST:PORT"},
      {R"({})", "plugin_dirs = []. Violated constraint: at least one directory"},
      {R"({"plugin_dirs": ["p"], "plugins": [{"name": "Hmm"}]})",
       "plugins[0].name = 'Hmm'. Violated constraint: matches [a-z0-9_]+"},
      {R"({"plugin_dirs": ["p"], "train_windows": "late"})",
       "train_windows = 'late'. Violated constraint: onset or trigger"},
      {R"({"plugin_dirs": ["p"], "train_window_offsets": [25, 900]})",
       "train_window_offsets[1] = 900. Violated constraint: -500 <= train_window_offsets <= 500"},
      {R"({"plugin_dirs": ["p"], "detector": {"holdoff_samples": -3}})",
       "detector.holdoff_samples = -3. Violated constraint: holdoff_samples >= 0"},
      {R"({"plugin_dirs": ["p"], "max_queued": 3})",
       "max_queued = 3. Violated constraint: a field of pmon.v1.ServerConfig"},
  };
  for (const Case& c : cases) {
    auto s = ParseServerConfig(c.json);
    EXPECT_EQ(s.status().code(), absl::StatusCode::kInvalidArgument) << c.json;
    EXPECT_EQ(s.status().message().substr(0, std::string(c.message).size()), c.message) << c.json;
  }
  const fs::path bad_yaml = Write("bad.yaml", "listen: [unclosed\n");
  auto y = ReadServerConfigFile(bad_yaml);
  EXPECT_EQ(y.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(y.status().message().find("bad.yaml: YAML: line"), std::string::npos) << y.status();
  EXPECT_EQ(ReadServerConfigFile("/nonexistent/x.json").status().code(),
            absl::StatusCode::kNotFound);
}

TEST(YamlToJsonTest, QuotedScalarsStayStrings) {
  auto j = YamlToJson("a: 3\nb: '3'\nc: true\nd: ~\ne: [1.5, -2e3, x]\n");
  ASSERT_TRUE(j.ok()) << j.status();
  EXPECT_EQ(*j, R"({"a":3,"b":"3","c":true,"d":null,"e":[1.5,-2e3,"x"]})");
}

}  // namespace
}  // namespace pmon
