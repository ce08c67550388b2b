#include "pmon/monitor/plugin_isolation.h"

#include <CLI/CLI.hpp>
#include <cctype>
#include <cmath>
#include <map>

#include "plugin_proxy.h"
#include "pmon/framework/status.h"

namespace pmon::monitor {

const char* IsolationModeName(IsolationMode m) {
  return m == IsolationMode::kProcess ? "process" : "in-process";
}

void AddIsolationFlags(CLI::App& app, v1::IsolationConfig* given) {
  const v1::IsolationConfig d;  // the defaults, for the help
  app.add_option_function<std::string>(
         "--plugin-isolation", [given](const std::string& m) { given->set_mode(m); },
         "Where plugins run: process (each in a pmon-plugin-host child; a crash or hang costs "
         "that plugin only, docs/isolation.md) or in-process (trusted plugins). Default " +
             d.mode() + " (config: isolation.mode)")
      ->check(CLI::IsMember({"process", "in-process"}, CLI::ignore_case))
      ->transform([](std::string m) {
        for (char& ch : m) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
        return m;
      });
  app.add_option_function<std::int64_t>(
         "--plugin-deadline-ms", [given](std::int64_t v) { given->set_recognize_deadline_ms(v); },
         "Process isolation: deadline of one Recognize call; past it the plugin's process is "
         "killed and restarted (default " +
             std::to_string(d.recognize_deadline_ms()) + "; isolation.recognize_deadline_ms)")
      ->check(CLI::PositiveNumber);
  app.add_option_function<double>(
         "--plugin-train-deadline-s", [given](double v) { given->set_train_deadline_s(v); },
         "Process isolation: deadline of one Train call, s (default " +
             std::to_string(static_cast<std::int64_t>(d.train_deadline_s())) +
             "; isolation.train_deadline_s)")
      ->check(CLI::PositiveNumber);
  app.add_option_function<std::int64_t>(
         "--plugin-memory-limit-mb", [given](std::int64_t v) { given->set_memory_limit_mb(v); },
         "Process isolation: address-space limit of each plugin host, MiB (0: none); a plugin "
         "allocating past it fails that call, not the server (default " +
             std::to_string(d.memory_limit_mb()) + "; isolation.memory_limit_mb)")
      ->check(CLI::NonNegativeNumber);
  const std::map<std::string, bool> on_off = {{"on", true}, {"off", false}};
  app.add_option_function<bool>(
         "--plugin-syscall-filter", [given](bool v) { given->set_syscall_filter(v); },
         std::string("Process isolation: a seccomp filter on each plugin host once its plugin is "
                     "loaded, so that opening files, starting processes or programs and opening "
                     "sockets answer EPERM (on|off, default ") +
             (d.syscall_filter() ? "on" : "off") + "; isolation.syscall_filter)")
      ->transform(CLI::CheckedTransformer(on_off, CLI::ignore_case));
  app.add_option_function<bool>(
         "--plugin-namespaces", [given](bool v) { given->set_namespaces(v); },
         std::string("Process isolation: each plugin host in a user namespace with an empty "
                     "network namespace and an IPC namespace of its own, where the kernel allows "
                     "it (on|off, default ") +
             (d.namespaces() ? "on" : "off") + "; isolation.namespaces)")
      ->transform(CLI::CheckedTransformer(on_off, CLI::ignore_case));
  app.add_option_function<int>(
         "--plugin-channels", [given](int v) { given->set_channels(v); },
         "Process isolation: threads (and sockets) per plugin host for concurrent Recognize "
         "calls, 1-8; 0: the number of cores, at least 2 (default 0; isolation.channels)")
      ->check(CLI::Range(0, 8));
}

IsolationOptions IsolationFromMessage(const v1::IsolationConfig& m) {
  IsolationOptions o;
  o.mode = m.mode() == "process" ? IsolationMode::kProcess : IsolationMode::kInProcess;
  o.recognize_deadline_ms = m.recognize_deadline_ms();
  o.train_deadline_ms = std::llround(m.train_deadline_s() * 1000.0);
  o.call_deadline_ms = m.call_deadline_ms();
  o.memory_limit_mb = m.memory_limit_mb();
  o.syscall_filter = m.syscall_filter();
  o.namespaces = m.namespaces();
  o.channels = m.channels();
  o.restart_backoff_min_ms = m.restart_backoff_min_ms();
  o.restart_backoff_max_ms = m.restart_backoff_max_ms();
  return o;
}

v1::IsolationConfig IsolationToMessage(const IsolationOptions& o) {
  v1::IsolationConfig m;
  m.set_mode(IsolationModeName(o.mode));
  m.set_recognize_deadline_ms(o.recognize_deadline_ms);
  m.set_train_deadline_s(static_cast<double>(o.train_deadline_ms) / 1000.0);
  m.set_call_deadline_ms(o.call_deadline_ms);
  m.set_memory_limit_mb(o.memory_limit_mb);
  m.set_syscall_filter(o.syscall_filter);
  m.set_namespaces(o.namespaces);
  m.set_channels(o.channels);
  m.set_restart_backoff_min_ms(o.restart_backoff_min_ms);
  m.set_restart_backoff_max_ms(o.restart_backoff_max_ms);
  return m;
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
