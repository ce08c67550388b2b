// The resolver from a folder that holds no pmon data: the build tree's answers (the source folder
// comes from the test's own definition PMON_TEST_SOURCE_DIR, <build>/plugins from ctest's
// PMON_PLUGIN_DIR), and the installed path named when nothing exists.
#include "pmon/paths/paths.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>

namespace pmon::paths {
namespace {

namespace fs = std::filesystem;

fs::path Env(const char* name) {
  const char* v = std::getenv(name);
  return v == nullptr ? fs::path() : fs::canonical(v);
}

class PathsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    cwd_ = fs::current_path();
    ASSERT_EQ(::chdir("/"), 0);  // the data must not be found through the current folder
  }
  void TearDown() override { fs::current_path(cwd_); }
  fs::path cwd_;
};

TEST_F(PathsTest, DefaultTaskFromTheSourceTreeNotTheCurrentFolder) {
  const fs::path source = fs::canonical(PMON_TEST_SOURCE_DIR);
  const fs::path task = DataFile(kDefaultTask);
  EXPECT_TRUE(task.is_absolute()) << task;
  EXPECT_EQ(fs::canonical(task), source / kDefaultTask);
  EXPECT_EQ(fs::canonical(DataFile(kDefaultSimEvalConfig)), source / kDefaultSimEvalConfig);
}

TEST_F(PathsTest, MissingFileNamesTheInstalledLocation) {
  const fs::path p = DataFile("tasks/no_such_task.textproto");
  EXPECT_EQ(p, (ExecutableDir().parent_path() / "share/pmon/tasks/no_such_task.textproto")
                   .lexically_normal());
  EXPECT_FALSE(fs::exists(p));
}

TEST_F(PathsTest, DataRootsInstalledFirstThenSourceTree) {
  const auto roots = DataRoots();
  ASSERT_EQ(roots.size(), 2u);
  EXPECT_EQ(roots[0], (ExecutableDir().parent_path() / "share/pmon").lexically_normal());
  EXPECT_EQ(fs::canonical(roots[1]), fs::canonical(PMON_TEST_SOURCE_DIR));
}

TEST_F(PathsTest, PluginDirIsTheBuildTreesPluginFolder) {
  const fs::path plugins = Env("PMON_PLUGIN_DIR");
  ASSERT_FALSE(plugins.empty()) << "run through ctest (PMON_PLUGIN_DIR)";
  EXPECT_EQ(fs::canonical(PluginDir()), plugins);
}

}  // namespace
}  // namespace pmon::paths
