// data_dirs.h: a file a client names opens only when it is a regular file inside a data
// directory, reached without links or "..", and never blocks; every refusal, and a missing file,
// is the same NOT_FOUND.
#include "pmon/service/data_dirs.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <future>
#include <iterator>

namespace pmon::service {
namespace {

namespace fs = std::filesystem;

constexpr std::string_view kField = "TrainStart.dataset_path";

class DataDirsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("pmon_data_dirs_" + std::to_string(getpid()) + "_" +
                                         ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(root_ / "data" / "sub");
    fs::create_directories(root_ / "outside");
    std::ofstream(root_ / "data" / "a.pmds") << "inside";
    std::ofstream(root_ / "data" / "sub" / "b.pmds") << "deeper";
    std::ofstream(root_ / "outside" / "secret") << "secret";
    auto d = DataDirs::Create({root_ / "data"});
    ASSERT_TRUE(d.ok()) << d.status();
    dirs_ = *d;
  }
  void TearDown() override { fs::remove_all(root_); }

  std::string Read(std::string_view name) {
    auto in = dirs_.Open(kField, name);
    EXPECT_TRUE(in.ok()) << name << ": " << in.status();
    if (!in.ok()) return {};
    return std::string(std::istreambuf_iterator<char>(**in), {});
  }
  // The one answer to everything refused.
  void ExpectRefused(std::string_view name) {
    auto in = dirs_.Open(kField, name);
    ASSERT_TRUE(absl::IsNotFound(in.status())) << name << ": " << in.status();
    EXPECT_EQ(in.status().message(),
              std::string(kField) + " = '" + std::string(name) +
                  "': no regular file of that name in the data directories (--data-dir)");
  }

  fs::path root_;
  DataDirs dirs_;
};

TEST_F(DataDirsTest, OpensRegularFilesInsideByRelativeOrAbsoluteName) {
  EXPECT_EQ(Read("a.pmds"), "inside");
  EXPECT_EQ(Read("./sub//b.pmds"), "deeper");
  EXPECT_EQ(Read((root_ / "data" / "sub" / "b.pmds").string()), "deeper");
  EXPECT_EQ(Read((fs::canonical(root_) / "data" / "a.pmds").string()), "inside");
}

TEST_F(DataDirsTest, SystemFilesAndEscapesGetTheSameAnswerAsAMissingFile) {
  ExpectRefused("/etc/shadow");
  ExpectRefused("/etc/passwd");
  ExpectRefused("/proc/self/environ");
  ExpectRefused("../../..");
  ExpectRefused("../../../etc/passwd");
  ExpectRefused("../outside/secret");
  ExpectRefused((root_ / "data" / ".." / "outside" / "secret").string());
  ExpectRefused((root_ / "outside" / "secret").string());
  ExpectRefused("sub");                        // a directory
  ExpectRefused((root_ / "data").string());    // the data directory itself
  ExpectRefused("");
  ExpectRefused("missing.pmds");               // missing: the same words
}

TEST_F(DataDirsTest, SymbolicLinksAreNotFollowed) {
  fs::create_symlink(root_ / "outside" / "secret", root_ / "data" / "link");
  fs::create_directory_symlink(root_ / "outside", root_ / "data" / "dirlink");
  fs::create_symlink("a.pmds", root_ / "data" / "inner_link");  // even one that stays inside
  ExpectRefused("link");
  ExpectRefused("dirlink/secret");
  ExpectRefused("inner_link");
  ExpectRefused("/etc/shadow");
}

TEST_F(DataDirsTest, AFifoIsRefusedWithoutBlocking) {
  const fs::path fifo = root_ / "data" / "pipe.pmds";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  // No writer ever opens it: a blocking open would hang here.
  auto refused = std::async(std::launch::async, [&] { return dirs_.Open(kField, "pipe.pmds"); });
  ASSERT_EQ(refused.wait_for(std::chrono::seconds(5)), std::future_status::ready);
  EXPECT_TRUE(absl::IsNotFound(refused.get().status()));
  ExpectRefused("pipe.pmds");
}

TEST_F(DataDirsTest, AnUnreadableFileGetsTheSameAnswer) {
  if (geteuid() == 0) GTEST_SKIP() << "root reads any file";
  const fs::path f = root_ / "data" / "locked.pmds";
  std::ofstream(f) << "x";
  fs::permissions(f, fs::perms::none);
  ExpectRefused("locked.pmds");
}

TEST(DataDirsConfigTest, NoDirectoryRefusesEverythingAndABadDirectoryIsAnError) {
  const DataDirs none;
  EXPECT_TRUE(absl::IsNotFound(none.Open(kField, "/etc/hostname").status()));
  EXPECT_TRUE(absl::IsNotFound(none.Open(kField, "a.pmds").status()));
  const auto bad = DataDirs::Create({"/nonexistent/pmon-data"});
  EXPECT_TRUE(absl::IsInvalidArgument(bad.status()));
  EXPECT_NE(bad.status().message().find("--data-dir = /nonexistent/pmon-data"),
            std::string_view::npos);
  EXPECT_TRUE(absl::IsInvalidArgument(DataDirs::Create({"/etc/hostname"}).status()));
}

}  // namespace
}  // namespace pmon::service
