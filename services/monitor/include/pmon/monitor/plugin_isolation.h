#pragma once
// Where the monitor server runs a plugin (docs/isolation.md): in its own process, or in the server
// process (the default, for trusted plugins; see IsolationOptions::mode). The one seam MonitorHost calls to make a plugin
// instance, and the flags of pmon-monitor that set it.
//
//   process     each instance is a PluginProxy (src/plugin_proxy.h) over a pmon-plugin-host child
//               process: a segfault, abort, bus error, constructor crash or hang costs that plugin
//               only. Its Recognize answers kUnavailable / kDeadlineExceeded (left out of fusion)
//               while its process is down; the proxy restarts it with back-off and reloads its
//               configuration and model.
//   in-process  PluginLoader::LoadByName: dlopen into the server (a crash takes the server down).
// Either way the library file is checked (directories, ELF, symbols, API version) in the server
// before anything of it runs.
//
// Configuration: the server config's `isolation` (config.proto pmon.v1.IsolationConfig, checked
// by its rule table in ValidateServerConfig), with pmon-monitor's --plugin-* flags overriding the
// fields they give; IsolationFromMessage turns it into the IsolationOptions below.
//
// Threading: LoadPluginInstance may be called from any thread. Errors: those of PluginLoader, and
// for process mode UNAVAILABLE when the plugin host cannot be started or dies while loading (the
// reason names the signal), DEADLINE_EXCEEDED when it does not answer in time.
//
//   v1::IsolationConfig given;                       // the fields the flags give
//   AddIsolationFlags(app, &given);
//   … m.mutable_isolation()->MergeFrom(given);       // over the config file's
//   IsolationOptions iso = IsolationFromMessage(m.isolation());
//   PMON_ASSIGN_OR_RETURN(LoadedPlugin lp, LoadPluginInstance(loader, "hmm", iso));

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "absl/status/statusor.h"
#include "pmon/framework/plugin_loader.h"
#include "pmon/v1/config.pb.h"

namespace CLI {
class App;
}

namespace pmon::monitor {

enum class IsolationMode { kProcess, kInProcess };
const char* IsolationModeName(IsolationMode m);

// Its defaults are IsolationConfig's (config.proto); ServerConfigTest asserts they agree.
struct IsolationOptions {
  // The default by measurement (docs/isolation.md, bench/plugin_ipc_bench): a proxied Recognize
  // costs ~22 µs more (p50), 5–7× the hmm and qualitative monitors' own 3–4 µs, which moves the
  // calibrated controller's cost/benefit choices (its λ) — so in process until the fusion's cost
  // model tells transport from compute; process is one flag away.
  IsolationMode mode = IsolationMode::kInProcess;
  // pmon-plugin-host; empty: the one beside the running executable (build/bin, or P/bin installed).
  std::filesystem::path host_binary;
  // Per-call deadlines. A Recognize past its deadline kills the plugin's process (it is hung).
  std::int64_t recognize_deadline_ms = 250;
  std::int64_t call_deadline_ms = 30'000;  // start, Configure, LoadModel, SaveModel
  std::int64_t train_deadline_ms = 600'000;
  // The host's address space (RLIMIT_AS), MiB; 0: none. A plugin that allocates past it gets
  // std::bad_alloc in that call (the call fails, the plugin is faulted, the server and the other
  // plugins are untouched) instead of taking the machine's memory. Every host also runs with
  // core dumps off and no_new_privs set (docs/isolation.md).
  std::int64_t memory_limit_mb = 4096;
  // A seccomp filter on the host once its plugin is loaded: opening files by name, new processes,
  // programs and sockets answer EPERM (services/plugin_host/src/syscall_filter.h).
  bool syscall_filter = true;
  // A user namespace and in it an empty network namespace and an IPC namespace for the host
  // (services/plugin_host/src/main.cc EnterNamespaces); where they cannot be made the host serves
  // without them and IsolationReport::namespaces says why.
  bool namespaces = true;
  // Channels (threads of the host) for concurrent Recognize; 0: the number of cores, 2…8.
  int channels = 0;
  // Restart back-off: first wait, doubling per failed or quick restart, up to the maximum.
  std::int64_t restart_backoff_min_ms = 20;
  std::int64_t restart_backoff_max_ms = 2'000;
};

// --plugin-isolation process|in-process, --plugin-deadline-ms, --plugin-train-deadline-s,
// --plugin-memory-limit-mb, --plugin-syscall-filter, --plugin-namespaces, --plugin-channels: each
// sets its field of
// `given` when given (the rest stay unset, so that a MergeFrom keeps the config file's).
void AddIsolationFlags(CLI::App& app, v1::IsolationConfig* given);

// The message's values (its defaults where unset). `m` must be valid (ValidateServerConfig);
// host_binary stays empty (the one beside the executable).
IsolationOptions IsolationFromMessage(const v1::IsolationConfig& m);
v1::IsolationConfig IsolationToMessage(const IsolationOptions& o);

// One fresh instance of plugin `name` from the loader's directories, in or out of process.
absl::StatusOr<LoadedPlugin> LoadPluginInstance(const PluginLoader& loader, std::string_view name,
                                                const IsolationOptions& options);

// How an out-of-process plugin is doing; nullopt for an in-process one.
struct IsolationReport {
  bool up = false;  // its process serves calls
  int pid = 0;
  std::uint64_t restarts = 0;
  std::string last_fault;  // e.g. "plugin host (pid 123) died on signal 11 (Segmentation fault)"
  double last_recovery_ms = 0;  // fault detected → serving again, for the last restart
  std::uint64_t round_trips = 0;  // requests sent to its hosts so far, every op
  std::string namespaces;  // its host's Hello: "user, net, ipc", "off" or "none: unshare: …"
};
std::optional<IsolationReport> Isolation(const MonitorPlugin& plugin);

}  // namespace pmon::monitor
