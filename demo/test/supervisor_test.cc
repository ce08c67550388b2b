#include "pmon/demo/supervisor.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace pmon::demo {
namespace {

namespace fs = std::filesystem;

class ChildProcessTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("pmon_supervisor_test_" + std::to_string(getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

// /bin/sh stands in for a service: the supervision is the same for any child.
TEST_F(ChildProcessTest, ReadyAtItsListeningLineAfterOtherOutput) {
  ChildProcess c;
  ASSERT_TRUE(c.Start({"/bin/sh", "-c",
                       "echo starting; echo warming up >&2; echo 'listening on 127.0.0.1:4242'; "
                       "exec sleep 30"},
                      dir_ / "sh.log", 5.0)
                  .ok());
  EXPECT_EQ(c.address(), "127.0.0.1:4242");
  EXPECT_EQ(c.name(), "sh");
  EXPECT_TRUE(c.CheckAlive().ok());
  c.Stop();
  const absl::Status st = c.CheckAlive();
  EXPECT_TRUE(absl::IsUnavailable(st)) << st;
  std::ifstream log(dir_ / "sh.log");
  std::string line;
  std::getline(log, line);
  EXPECT_EQ(line, "warming up");  // stderr goes to the log
}

TEST_F(ChildProcessTest, AChildThatExitsBeforeServingNamesItsCodeAndLog) {
  ChildProcess c;
  const absl::Status st = c.Start({"/bin/sh", "-c", "exit 3"}, dir_ / "exit.log", 5.0);
  EXPECT_TRUE(absl::IsUnavailable(st)) << st;
  EXPECT_NE(st.message().find("sh exited with code 3 before serving"), std::string_view::npos)
      << st;
  EXPECT_NE(st.message().find("exit.log"), std::string_view::npos) << st;
}

TEST_F(ChildProcessTest, AChildThatDiesLaterIsReportedWithItsSignal) {
  ChildProcess c;
  ASSERT_TRUE(c.Start({"/bin/sh", "-c", "echo 'listening on 127.0.0.1:1'; kill -9 $$"},
                      dir_ / "die.log", 5.0)
                  .ok());
  absl::Status st;
  for (int i = 0; i < 100 && st.ok(); ++i) {
    st = c.CheckAlive();
    if (st.ok()) usleep(20'000);
  }
  EXPECT_TRUE(absl::IsUnavailable(st)) << st;
  EXPECT_NE(st.message().find("killed by signal 9"), std::string_view::npos) << st;
}

TEST_F(ChildProcessTest, NoListeningLineInTimeOrAMalformedOne) {
  ChildProcess slow;
  const absl::Status late = slow.Start({"/bin/sh", "-c", "exec sleep 30"}, dir_ / "slow.log", 0.3);
  EXPECT_TRUE(absl::IsDeadlineExceeded(late)) << late;
  ChildProcess bad;
  const absl::Status malformed = bad.Start(
      {"/bin/sh", "-c", "echo 'listening on nowhere'; exec sleep 30"}, dir_ / "bad.log", 5.0);
  EXPECT_TRUE(absl::IsInvalidArgument(malformed)) << malformed;
}

TEST_F(ChildProcessTest, AMissingBinaryExitsBeforeServing) {
  ChildProcess c;
  const absl::Status st = c.Start({"/nonexistent/pmon-monitor"}, dir_ / "none.log", 5.0);
  EXPECT_TRUE(absl::IsUnavailable(st)) << st;
  EXPECT_NE(st.message().find("pmon-monitor exited with code 127"), std::string_view::npos) << st;
}

}  // namespace
}  // namespace pmon::demo
