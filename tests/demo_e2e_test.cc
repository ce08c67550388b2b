// End to end: `pmon demo` (its default training set, 20 per event) and three nominal trials, the
// three services as separate processes on 127.0.0.1. Asserts that every trial reaches the goal
// (g10) and that the on-line recognition rate against MuJoCo's ground truth is at least
// kMinOnlineRate.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "gtest/gtest.h"

namespace {

// 3 trials × ≥ 7 events: one wrong verdict of 21 still passes (0.95 > 0.9), three do not. The
// demo's own target (0.97) is measured over its ≥ 10 trials (docs/demo.md); over 3 trials one
// wrong verdict is 5 points, so the bound here is lower.
constexpr double kMinOnlineRate = 0.9;
// The window: no final verdict can come before its 0.512 s window is complete; the verdicts the
// DEC acts on (provisional ones among them) come no later than the finals. The latency targets
// include the verdict's wall time, so they are figures of the demo run on a quiet machine
// (README, docs/demo.md), not assertions here: on a loaded machine they fail without anything
// being wrong.
constexpr double kWindowMs = 512.0;

TEST(DemoE2E, ThreeTrialsReachTheGoalWithOnlineRecognition) {
  const auto out = std::filesystem::temp_directory_path() / "pmon_demo_e2e";
  std::filesystem::remove_all(out);
  const std::string cmd = std::string(PMON_CLI) +
                          " demo --trials 3 --no-disturbances --pace 0 "
                          "--quiet --json --out " +
                          out.string();
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string text;
  std::array<char, 4096> buf{};
  while (fgets(buf.data(), buf.size(), p) != nullptr) text += buf.data();
  const int status = pclose(p);
  ASSERT_TRUE(WIFEXITED(status)) << text;
  ASSERT_EQ(WEXITSTATUS(status), 0) << text;
  const auto j = nlohmann::json::parse(text);
  EXPECT_EQ(j.at("trials").get<int>(), 3);
  // Reached = the DEC's outcome and MuJoCo's final contact state is g10.
  EXPECT_EQ(j.at("reached_goal").get<int>(), 3) << text;
  EXPECT_GE(j.at("events").get<int>(), 21) << text;
  EXPECT_GE(j.at("online_recognition_rate").get<double>(), kMinOnlineRate) << text;
  EXPECT_GE(j.at("final_latency_ms_p50").get<double>(), kWindowMs) << text;
  EXPECT_LE(j.at("latency_ms_p50").get<double>(), j.at("final_latency_ms_p50").get<double>())
      << text;
  EXPECT_GE(j.at("latency_ms_p99").get<double>(), j.at("latency_ms_p50").get<double>()) << text;
  EXPECT_TRUE(std::filesystem::exists(out / "report.md"));
  EXPECT_TRUE(std::filesystem::exists(out / "trial_1.svg"));
}

}  // namespace
