// AtomicFileWriter's durability (atomic_file.h): the data is fsynced before the rename and the
// directory after it, and a failing fsync leaves the previous file whole. fsync(2) is interposed
// in this binary (its own test executable, so no other test sees it): each call records the path
// its descriptor names, and can be made to fail with EIO.
#include <dlfcn.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "gtest/gtest.h"
#include "pmon/framework/atomic_file.h"

namespace {

std::vector<std::string> g_synced;   // the path of each fsync'd descriptor, in call order
std::string g_fail_suffix;           // fsync of a path ending so fails with EIO

}  // namespace

extern "C" int fsync(int fd) {
  char link[4096];
  const std::string proc = "/proc/self/fd/" + std::to_string(fd);
  const ssize_t n = readlink(proc.c_str(), link, sizeof link - 1);
  const std::string path = n > 0 ? std::string(link, static_cast<std::size_t>(n)) : "?";
  g_synced.push_back(path);
  if (!g_fail_suffix.empty() && path.size() >= g_fail_suffix.size() &&
      path.compare(path.size() - g_fail_suffix.size(), g_fail_suffix.size(), g_fail_suffix) == 0) {
    errno = EIO;
    return -1;
  }
  using Fn = int (*)(int);
  static const Fn real = reinterpret_cast<Fn>(dlsym(RTLD_NEXT, "fsync"));
  return real(fd);
}

namespace pmon {
namespace {
namespace fs = std::filesystem;

class AtomicFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("pmon_atomic_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    dir_ = fs::canonical(dir_);  // readlink gives the resolved path
    g_synced.clear();
    g_fail_suffix.clear();
  }
  void TearDown() override {
    g_fail_suffix.clear();
    fs::remove_all(dir_);
  }
  static std::string Read(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }
  fs::path dir_;
};

TEST_F(AtomicFileTest, SyncsTheDataBeforeTheRenameAndTheDirectoryAfter) {
  const fs::path p = dir_ / "hmm.pmodel";
  ASSERT_TRUE(WriteFileAtomically(p, "first").ok());
  EXPECT_EQ(g_synced, (std::vector<std::string>{p.string() + ".tmp", dir_.string()}));
  EXPECT_EQ(Read(p), "first");
  EXPECT_FALSE(fs::exists(p.string() + ".tmp"));

  g_synced.clear();
  ASSERT_TRUE(WriteFileAtomically(p, "second, longer").ok());
  EXPECT_EQ(g_synced.size(), 2u);
  EXPECT_EQ(Read(p), "second, longer");
}

TEST_F(AtomicFileTest, AFailingDataSyncLeavesThePreviousFileWhole) {
  const fs::path p = dir_ / "hmm.pmodel";
  ASSERT_TRUE(WriteFileAtomically(p, "old").ok());
  g_fail_suffix = ".tmp";
  const absl::Status s = WriteFileAtomically(p, "new bytes");
  EXPECT_EQ(s.code(), absl::StatusCode::kUnavailable);
  EXPECT_EQ(std::string(s.message()),
            "fsync file " + p.string() + ".tmp: " + std::strerror(EIO));
  EXPECT_EQ(Read(p), "old");
  EXPECT_FALSE(fs::exists(p.string() + ".tmp"));  // removed by the writer's destructor
}

TEST_F(AtomicFileTest, AFailingDirectorySyncSaysTheFileIsInPlace) {
  const fs::path p = dir_ / "hmm.pmodel";
  g_fail_suffix = dir_.filename().string();
  const absl::Status s = WriteFileAtomically(p, "new");
  EXPECT_EQ(s.code(), absl::StatusCode::kUnavailable);
  EXPECT_NE(std::string(s.message()).find("fsync directory " + dir_.string()), std::string::npos)
      << s.message();
  EXPECT_NE(std::string(s.message()).find("is in place but may not survive a power loss"),
            std::string::npos)
      << s.message();
  EXPECT_EQ(Read(p), "new");
}

TEST_F(AtomicFileTest, AnUncommittedWriterLeavesNothing) {
  const fs::path p = dir_ / "x.pmds";
  {
    auto w = AtomicFileWriter::Open(p);
    ASSERT_TRUE(w.ok());
    w->stream() << "partial";
  }
  EXPECT_FALSE(fs::exists(p));
  EXPECT_FALSE(fs::exists(p.string() + ".tmp"));
  EXPECT_TRUE(g_synced.empty());
}

}  // namespace
}  // namespace pmon
