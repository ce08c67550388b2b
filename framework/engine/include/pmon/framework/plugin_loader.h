#pragma once
// Loading monitor plugins with Boost.DLL, and the registry the host keeps them in.
//
// A plugin named N lives in lib pmon_N (file libpmon_N.so) in one of the configured plugin
// directories; nothing outside them is loaded. Before dlopen (which runs the library's
// constructors) the file itself is checked (elf_check.h: ELF header, machine, truncation, the two
// pmon symbols, and the value of pmon_monitor_api_version), so a bad file never runs. Every object the loader hands out
// holds a reference to its library, so the code stays mapped while any object lives; the library
// is unloaded when the last one goes (Unload in the registry only drops the registry's own).
//
// Errors, each its own message and code:
//   missing file                      NOT_FOUND
//   outside the plugin directories    PERMISSION_DENIED
//   not a shared library, or one of   INVALID_ARGUMENT ("not a loadable shared library")
//   another machine or ELF class
//   truncated file                    DATA_LOSS ("... is truncated: ...")
//   no pmon symbols                   INVALID_ARGUMENT ("not a pmon monitor plugin")
//   wrong API version                 FAILED_PRECONDITION
//   factory throws or returns null    INTERNAL
//   name already registered           ALREADY_EXISTS
//
// Threading: PluginRegistry is internally synchronised.

#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/framework/guarded_monitor.h"

namespace pmon {

struct LoadedPlugin {
  std::shared_ptr<MonitorPlugin> plugin;  // holds the library
  PluginInfo info;
  std::filesystem::path path;
  std::uint32_t api_version = 0;
};

class PluginLoader {
 public:
  explicit PluginLoader(std::vector<std::filesystem::path> directories);

  // Loads a library file (which must sit in one of the directories) and creates one monitor.
  absl::StatusOr<LoadedPlugin> LoadFile(const std::filesystem::path& file) const;
  // Finds libpmon_<name>.so in the directories, first match wins.
  absl::StatusOr<LoadedPlugin> LoadByName(std::string_view name) const;
  // The file LoadByName would load (name checked, NOT_FOUND listing the directories).
  absl::StatusOr<std::filesystem::path> Locate(std::string_view name) const;
  // Every check LoadFile makes before dlopen, without loading: inside the directories, and the
  // file checks of elf_check.h with the API version. What an out-of-process host calls first.
  absl::Status Validate(const std::filesystem::path& file) const;
  // Plugin names available in the directories (files libpmon_*.so), sorted.
  std::vector<std::string> Available() const;

  const std::vector<std::filesystem::path>& directories() const { return dirs_; }

  // The file name a plugin called `name` has: libpmon_<name>.so.
  static std::string FileName(std::string_view name);

 private:
  std::vector<std::filesystem::path> dirs_;
};

class PluginRegistry {
 public:
  absl::Status Add(LoadedPlugin plugin);  // ALREADY_EXISTS for a second plugin of the same name
  absl::StatusOr<std::shared_ptr<MonitorPlugin>> Get(std::string_view name) const;
  absl::Status Remove(std::string_view name);
  std::vector<LoadedPlugin> List() const;

 private:
  mutable std::mutex mu_;
  std::map<std::string, LoadedPlugin, std::less<>> plugins_;
};

// Plugin directories from a ':'-separated list (PMON_PLUGIN_DIR style).
std::vector<std::filesystem::path> SplitPathList(std::string_view list);

}  // namespace pmon
