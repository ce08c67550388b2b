#include "pmon/paths/paths.h"

#include <system_error>

#ifndef PMON_SOURCE_TREE
#error "PMON_SOURCE_TREE (the source folder, for uninstalled builds) must be defined"
#endif

namespace pmon::paths {
namespace fs = std::filesystem;

fs::path ExecutableDir() {
  std::error_code ec;
  const fs::path exe = fs::canonical("/proc/self/exe", ec);
  return ec ? fs::path() : exe.parent_path();
}

std::vector<fs::path> DataRoots() {
  std::vector<fs::path> roots;
  if (const fs::path exe = ExecutableDir(); !exe.empty()) {
    roots.push_back((exe.parent_path() / "share" / "pmon").lexically_normal());
  }
  roots.emplace_back(PMON_SOURCE_TREE);
  return roots;
}

fs::path DataFile(std::string_view relative) {
  const std::vector<fs::path> roots = DataRoots();
  std::error_code ec;
  for (const fs::path& root : roots) {
    const fs::path candidate = root / relative;
    if (fs::exists(candidate, ec)) return candidate;
  }
  return roots.size() > 1 ? roots.front() / relative : fs::path(relative);
}

fs::path PluginDir() {
  const fs::path exe = ExecutableDir();
  if (exe.empty()) return "plugins";
  const fs::path installed = (exe.parent_path() / "lib" / "pmon" / "plugins").lexically_normal();
  std::error_code ec;
  if (fs::is_directory(installed, ec)) return installed;
  return (exe.parent_path() / "plugins").lexically_normal();
}

}  // namespace pmon::paths
