#include "pmon/monitor/plugin_isolation.h"

#include <CLI/CLI.hpp>
#include <map>

#include "plugin_proxy.h"
#include "pmon/framework/status.h"

namespace pmon::monitor {

const char* IsolationModeName(IsolationMode m) {
  return m == IsolationMode::kProcess ? "process" : "in-process";
}

void AddIsolationFlags(CLI::App& app, IsolationOptions* o) {
  const std::map<std::string, IsolationMode> modes = {{"process", IsolationMode::kProcess},
                                                      {"in-process", IsolationMode::kInProcess}};
  app.add_option("--plugin-isolation", o->mode,
                 std::string("Where plugins run: process (each in a pmon-plugin-host child; a "
                             "crash or hang costs that plugin only, docs/isolation.md) or "
                             "in-process (trusted plugins). Default ") +
                     IsolationModeName(o->mode))
      ->transform(CLI::CheckedTransformer(modes, CLI::ignore_case));
  app.add_option("--plugin-deadline-ms", o->recognize_deadline_ms,
                 "Process isolation: deadline of one Recognize call; past it the plugin's process "
                 "is killed and restarted (default " +
                     std::to_string(o->recognize_deadline_ms) + ")")
      ->check(CLI::PositiveNumber);
  app.add_option_function<double>(
         "--plugin-train-deadline-s",
         [o](double s) { o->train_deadline_ms = static_cast<std::int64_t>(s * 1000.0); },
         "Process isolation: deadline of one Train call (default " +
             std::to_string(o->train_deadline_ms / 1000) + ")")
      ->check(CLI::PositiveNumber);
  app.add_option("--plugin-memory-limit-mb", o->memory_limit_mb,
                 "Process isolation: address-space limit of each plugin host, MiB (0: none); a "
                 "plugin allocating past it fails that call, not the server (default " +
                     std::to_string(o->memory_limit_mb) + ")")
      ->check(CLI::NonNegativeNumber);
  const std::map<std::string, bool> on_off = {{"on", true}, {"off", false}};
  app.add_option("--plugin-syscall-filter", o->syscall_filter,
                 std::string("Process isolation: a seccomp filter on each plugin host once its "
                             "plugin is loaded, so that opening files, starting processes or "
                             "programs and opening sockets answer EPERM (on|off, default ") +
                     (o->syscall_filter ? "on" : "off") + ")")
      ->transform(CLI::CheckedTransformer(on_off, CLI::ignore_case));
}

absl::StatusOr<LoadedPlugin> LoadPluginInstance(const PluginLoader& loader, std::string_view name,
                                                const IsolationOptions& options) {
  if (options.mode == IsolationMode::kInProcess) return loader.LoadByName(name);
  PMON_ASSIGN_OR_RETURN(std::filesystem::path file, loader.Locate(name));
  PMON_RETURN_IF_ERROR(loader.Validate(file));
  PMON_ASSIGN_OR_RETURN(std::shared_ptr<PluginProxy> proxy,
                        PluginProxy::Start(file, loader.directories(), options));
  LoadedPlugin out;
  out.info = proxy->Info();
  out.path = file;
  out.api_version = kMonitorApiVersion;
  out.plugin = std::move(proxy);
  return out;
}

std::optional<IsolationReport> Isolation(const MonitorPlugin& plugin) {
  if (const auto* p = dynamic_cast<const PluginProxy*>(&plugin)) return p->Report();
  return std::nullopt;
}

}  // namespace pmon::monitor
