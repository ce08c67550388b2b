// Boost.DLL on std::filesystem rather than boost::filesystem: the loader's paths are std ones.
#define BOOST_DLL_USE_STD_FS
#include "pmon/framework/plugin_loader.h"

#include <algorithm>
#include <boost/dll/shared_library.hpp>
#include <fstream>

#include "pmon/framework/elf_check.h"

namespace pmon {
namespace fs = std::filesystem;
namespace {

constexpr const char* kVersionSymbol = "pmon_monitor_api_version";
constexpr const char* kFactorySymbol = "pmon_create_monitor";

absl::Status VersionMismatch(const fs::path& file, std::uint32_t version) {
  return absl::FailedPreconditionError(
      file.string() + " was built for monitor API version " + std::to_string(version) +
      "; this host speaks version " + std::to_string(kMonitorApiVersion) + ": rebuild it");
}

bool Inside(const fs::path& file, const fs::path& dir) {
  std::error_code ec;
  const fs::path f = fs::weakly_canonical(file, ec);
  const fs::path d = fs::weakly_canonical(dir, ec);
  auto fi = f.begin();
  for (auto di = d.begin(); di != d.end(); ++di, ++fi) {
    if (di->empty()) continue;  // trailing separator
    if (fi == f.end() || *fi != *di) return false;
  }
  return true;
}

}  // namespace

std::vector<fs::path> SplitPathList(std::string_view list) {
  std::vector<fs::path> out;
  std::size_t start = 0;
  while (start <= list.size()) {
    const std::size_t end = std::min(list.find(':', start), list.size());
    if (end > start) out.emplace_back(std::string(list.substr(start, end - start)));
    start = end + 1;
  }
  return out;
}

PluginLoader::PluginLoader(std::vector<fs::path> directories) : dirs_(std::move(directories)) {}

std::string PluginLoader::FileName(std::string_view name) {
  return "libpmon_" + std::string(name) + ".so";
}

std::vector<std::string> PluginLoader::Available() const {
  std::vector<std::string> names;
  for (const auto& d : dirs_) {
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(d, ec)) {
      const std::string f = entry.path().filename().string();
      if (f.starts_with("libpmon_") && f.ends_with(".so")) {
        names.push_back(f.substr(8, f.size() - 11));
      }
    }
  }
  std::sort(names.begin(), names.end());
  names.erase(std::unique(names.begin(), names.end()), names.end());
  return names;
}

absl::StatusOr<fs::path> PluginLoader::Locate(std::string_view name) const {
  if (name.empty() || !std::all_of(name.begin(), name.end(), [](char c) {
        return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_';
      })) {
    return absl::InvalidArgumentError("plugin name '" + std::string(name) +
                                      "': Violated constraint: [a-z0-9_]+");
  }
  for (const auto& d : dirs_) {
    const fs::path p = d / FileName(name);
    if (fs::exists(p)) return p;
  }
  std::string where;
  for (const auto& d : dirs_) where += (where.empty() ? "" : ", ") + d.string();
  return absl::NotFoundError("no plugin '" + std::string(name) + "' (" + FileName(name) +
                             ") in the plugin directories [" + where + "]");
}

absl::StatusOr<LoadedPlugin> PluginLoader::LoadByName(std::string_view name) const {
  absl::StatusOr<fs::path> p = Locate(name);
  if (!p.ok()) return p.status();
  return LoadFile(*p);
}

absl::Status PluginLoader::Validate(const fs::path& file) const {
  if (!fs::exists(file)) return absl::NotFoundError("plugin file not found: " + file.string());
  if (std::none_of(dirs_.begin(), dirs_.end(), [&](const fs::path& d) { return Inside(file, d); })) {
    return absl::PermissionDeniedError("plugin file " + file.string() +
                                       " is outside the configured plugin directories");
  }
  if (absl::Status s = CheckPluginElf(file, {kVersionSymbol, kFactorySymbol}); !s.ok()) return s;
  absl::StatusOr<std::uint32_t> version = ReadElfUint32Symbol(file, kVersionSymbol);
  if (!version.ok()) return version.status();
  if (*version != kMonitorApiVersion) return VersionMismatch(file, *version);
  return absl::OkStatus();
}

absl::StatusOr<LoadedPlugin> PluginLoader::LoadFile(const fs::path& file) const {
  if (absl::Status s = Validate(file); !s.ok()) return s;
  auto lib = std::make_shared<boost::dll::shared_library>();
  boost::dll::fs::error_code ec;
  // RTLD_LOCAL: two plugins may define the same internal symbols without clashing.
  lib->load(file, boost::dll::load_mode::rtld_local | boost::dll::load_mode::rtld_now, ec);
  if (ec) {
    return absl::InvalidArgumentError(file.string() + " is not a loadable shared library: " +
                                      ec.message());
  }
  // As for the version below: the file was checked, the loaded library is checked again.
  if (!lib->has(kVersionSymbol) || !lib->has(kFactorySymbol)) {
    return absl::InvalidArgumentError(file.string() + " is not a pmon monitor plugin (no " +
                                      (lib->has(kVersionSymbol) ? kFactorySymbol : kVersionSymbol) +
                                      " symbol)");
  }
  // Checked in the file already; checked again as loaded, in case the file changed in between.
  const std::uint32_t version = lib->get<const std::uint32_t>(kVersionSymbol);
  if (version != kMonitorApiVersion) return VersionMismatch(file, version);
  using Factory = std::unique_ptr<MonitorPlugin>();
  Factory& factory = lib->get_alias<Factory>(kFactorySymbol);
  std::unique_ptr<MonitorPlugin> raw;
  try {
    raw = factory();
  } catch (const std::exception& e) {
    return absl::InternalError(file.string() + ": factory threw: " + e.what());
  } catch (...) {
    return absl::InternalError(file.string() + ": factory threw a non-standard exception");
  }
  if (!raw) return absl::InternalError(file.string() + ": factory returned no monitor");
  LoadedPlugin out;
  out.path = file;
  out.api_version = version;
  // The deleter owns the library: the plugin's code (its destructor included) stays mapped until
  // the object is gone.
  out.plugin = std::shared_ptr<MonitorPlugin>(raw.release(), [lib](MonitorPlugin* p) { delete p; });
  try {
    out.info = out.plugin->Info();
  } catch (...) {
    return absl::InternalError(file.string() + ": Info() threw");
  }
  return out;
}

absl::Status PluginRegistry::Add(LoadedPlugin plugin) {
  std::lock_guard lock(mu_);
  const std::string name = plugin.info.name;
  auto [it, inserted] = plugins_.try_emplace(name, std::move(plugin));
  if (!inserted) {
    return absl::AlreadyExistsError("a plugin named '" + name + "' is already loaded (from " +
                                    it->second.path.string() + ")");
  }
  return absl::OkStatus();
}

absl::StatusOr<std::shared_ptr<MonitorPlugin>> PluginRegistry::Get(std::string_view name) const {
  std::lock_guard lock(mu_);
  auto it = plugins_.find(name);
  if (it == plugins_.end()) return absl::NotFoundError("no plugin '" + std::string(name) + "' loaded");
  return it->second.plugin;
}

absl::Status PluginRegistry::Remove(std::string_view name) {
  std::lock_guard lock(mu_);
  auto it = plugins_.find(name);
  if (it == plugins_.end()) return absl::NotFoundError("no plugin '" + std::string(name) + "' loaded");
  plugins_.erase(it);
  return absl::OkStatus();
}

std::vector<LoadedPlugin> PluginRegistry::List() const {
  std::lock_guard lock(mu_);
  std::vector<LoadedPlugin> out;
  for (const auto& [_, p] : plugins_) out.push_back(p);
  return out;
}

}  // namespace pmon
