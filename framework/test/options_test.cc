// The SDK's typed options (options.h): strict JSON mapping, the rule table, times in seconds.
#include "pmon/framework/options.h"

#include <gtest/gtest.h>

#include "pmon/v1/config.pb.h"

namespace pmon {
namespace {

TEST(ParseOptionsTest, ReadsKnownKeysByProtoAndJsonName) {
  auto m = ParseOptions<v1::DetectorConfig>(
      R"({"delta_f": 3.5, "holdoffSamples": 40, "channel_y": "mz", "channel_x": 2})", "detector");
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ(m->delta_f(), 3.5);
  EXPECT_EQ(m->holdoff_samples(), 40);
  EXPECT_EQ(m->channel_y(), v1::WrenchAxis::tz);
  EXPECT_EQ(m->channel_x(), v1::WrenchAxis::fz);
  EXPECT_FALSE(m->has_pretrigger_samples());
  EXPECT_TRUE(ParseOptions<v1::DetectorConfig>("", "detector").ok());  // "" is {}
}

TEST(ParseOptionsTest, RejectsUnknownKeysAndWrongTypesWithTheFieldsPath) {
  struct Case {
    const char* json;
    const char* message;
  } cases[] = {
      {R"({"delta_ff": 1})",
       "detector.delta_ff = 1. Violated constraint: a field of pmon.v1.DetectorConfig "
       "(sample_rate_hz delta_t_s delta_t_samples delta_f holdoff_samples holdoff_s "
       "pretrigger_samples pretrigger_s channel_x channel_y force_norm motion_blank_s "
       "motion_blank_samples delta_f_by_state channels_by_state rearm_below)"},
      {R"({"delta_f": "3"})", "detector.delta_f = \"3\". Violated constraint: a number"},
      {R"({"holdoff_samples": 2.5})",
       "detector.holdoff_samples = 2.5. Violated constraint: an integer"},
      {R"({"holdoff_samples": 3e10})",
       "detector.holdoff_samples = 30000000000. Violated constraint: an integer"},
      {R"({"channel_x": "fq"})",
       "detector.channel_x = \"fq\". Violated constraint: one of fx, fy, fz, tx, ty, tz, mx, my, "
       "mz"},
      {R"({"channel_x": 9})",
       "detector.channel_x = 9. Violated constraint: one of fx, fy, fz, tx, ty, tz, mx, my, mz"},
      {R"([1, 2])", "detector = [1,2]. Violated constraint: a JSON object"},
  };
  for (const Case& c : cases) {
    auto m = ParseOptions<v1::DetectorConfig>(c.json, "detector");
    EXPECT_EQ(m.status().code(), absl::StatusCode::kInvalidArgument) << c.json;
    EXPECT_EQ(m.status().message(), c.message) << c.json;
  }
  auto nested = ParseOptions<v1::ServerConfig>(R"({"features": {"windwos": 4}})", "");
  EXPECT_NE(nested.status().message().find("features.windwos = 4. Violated constraint: a field of "
                                           "pmon.v1.FeatureConfig"),
            std::string::npos)
      << nested.status();
  auto list = ParseOptions<v1::FeatureConfig>(R"({"channels": ["fx", "up"]})", "features");
  EXPECT_NE(list.status().message().find("features.channels[1] = \"up\""), std::string::npos)
      << list.status();
  auto not_list = ParseOptions<v1::FeatureConfig>(R"({"channels": "fx"})", "features");
  EXPECT_NE(
      not_list.status().message().find("features.channels = \"fx\". Violated constraint: a list"),
      std::string::npos)
      << not_list.status();
  EXPECT_EQ(ParseOptions<v1::DetectorConfig>("{not json", "detector").status().code(),
            absl::StatusCode::kInvalidArgument);
  // A plugin's options (Struct) take any object.
  EXPECT_TRUE(ParseOptions<v1::ServerConfig>(
                  R"({"plugins": [{"name": "hmm", "config": {"anything": [1, {"x": "y"}]}}]})", "")
                  .ok());
}

TEST(CheckOptionsTest, OneRowPerRuleNamesFieldValueAndRule) {
  const OptionTable table = {
      PMON_OPTION_GT(delta_f, 0),
      PMON_OPTION_IN(holdoff_samples, 0, 1000),
      PMON_OPTION_GE(pretrigger_samples, 0),
  };
  v1::DetectorConfig m;
  m.set_delta_f(1);
  EXPECT_TRUE(CheckOptions(m, "DetectorConfig", table).ok());  // unset: the default 0 is in range
  m.set_delta_f(-1);
  EXPECT_EQ(CheckOptions(m, "DetectorConfig", table).message(),
            "DetectorConfig.delta_f = -1. Violated constraint: delta_f > 0");
  m.set_delta_f(std::numeric_limits<double>::infinity());
  EXPECT_FALSE(CheckOptions(m, "DetectorConfig", table).ok());  // bounds imply finite
  m.set_delta_f(2);
  m.set_holdoff_samples(1001);
  EXPECT_EQ(CheckOptions(m, "detector", table).message(),
            "detector.holdoff_samples = 1001. Violated constraint: 0 <= holdoff_samples <= 1000");
  v1::ServerConfig s;
  s.add_train_window_offsets(10);
  s.add_train_window_offsets(-20);
  EXPECT_EQ(CheckOptions(s, "", {PMON_OPTION_GE(train_window_offsets, 0)}).message(),
            "train_window_offsets[1] = -20. Violated constraint: train_window_offsets >= 0");
  EXPECT_EQ(CheckOptions(m, "detector", {PMON_OPTION_GT(no_such_field, 0)}).code(),
            absl::StatusCode::kInternal);
}

TEST(SamplesFromTimeTest, ConvertsSecondsAtTheStreamRateAndRefusesBoth) {
  auto none = SamplesFromTime("detector", "holdoff", std::nullopt, std::nullopt, 500);
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none->has_value());
  EXPECT_EQ(**SamplesFromTime("detector", "holdoff", std::nullopt, 340, 500), 340);
  EXPECT_EQ(**SamplesFromTime("detector", "holdoff", 0.68, std::nullopt, 500), 340);
  EXPECT_EQ(**SamplesFromTime("detector", "holdoff", 0.68, std::nullopt, 200), 136);
  // Rounded to the nearest sample: 1/3 s at 500 Hz is 166.67 samples.
  EXPECT_EQ(**SamplesFromTime("detector", "x", 1.0 / 3.0, std::nullopt, 500), 167);
  EXPECT_EQ(**SamplesFromTime("detector", "x", 0.0, std::nullopt, 500), 0);
  auto both = SamplesFromTime("detector", "holdoff", 0.5, 250, 500);
  EXPECT_EQ(both.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(both.status().message(),
            "detector.holdoff_s = 0.5. Violated constraint: exactly one of holdoff_s and "
            "holdoff_samples (holdoff_samples = 250 is given too)");
  EXPECT_EQ(SamplesFromTime("detector", "holdoff", -0.1, std::nullopt, 500).status().message(),
            "detector.holdoff_s = -0.1. Violated constraint: holdoff_s >= 0 and finite");
  EXPECT_FALSE(SamplesFromTime("detector", "holdoff", 0.1, std::nullopt, 0).ok());
}

}  // namespace
}  // namespace pmon
