#pragma once
// The monitor server's configuration: what `pmon-monitor` runs with, where it comes from, and the
// few places the server turns a configuration message into an engine object.
//
// One reader. A configuration file is config.proto's pmon.v1.ServerConfig, JSON or YAML, read by
// the engine's typed reader (framework/config.h: protobuf's JSON mapping, an unknown key or a
// wrong type rejected with the field's path; its rule table for the ranges). `ServerConfig` below
// is that message resolved for a running server — paths as paths, the binary's default plugin
// folder and task filled in — and is built from it by FromMessage only; ValidateServerConfig
// checks a ServerConfig by the message's rules (ToMessage), so there is one rule table.
//
// Named configurations. `pmon-monitor` with no --config runs kDefaultConfigName: the closed-loop
// demo's validated setup, the one the README's figures use; `--config paper` the paper's
// settings. A name ([a-z0-9_]+) is the file <data>/eval/configs/monitor_<name>.json (installed
// in share/pmon, pmon/paths/paths.h); anything else is a path.
//
// Typed all the way: the feature stage and the detector are their config.proto messages; each
// plugin's options are a google.protobuf.Struct, handed to the plugin as JSON text (the plugin
// boundary is a string; the plugin validates against its own options message, options.h).
//
// Errors: INVALID_ARGUMENT naming the field's path, the value and the violated rule.
//
//   PMON_ASSIGN_OR_RETURN(v1::ServerConfig m, ReadConfigMessage(ConfigFile("paper"), {"plugins"},
//                                                               "tasks/l_shape_planar.textproto"));
//   ServerConfig c = FromMessage(m);
//   PMON_RETURN_IF_ERROR(ValidateServerConfig(c));

#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "google/protobuf/struct.pb.h"
#include "pmon/framework/event_detector.h"
#include "pmon/framework/features.h"
#include "pmon/framework/guarded_monitor.h"
#include "pmon/monitor/early_options.h"
#include "pmon/framework/task_model.h"
#include "pmon/monitor/limits.h"
#include "pmon/monitor/plugin_isolation.h"
#include "pmon/v1/config.pb.h"

namespace pmon::monitor {

// Plugin names are registry keys and file-name parts (libpmon_<name>.so): [a-z0-9_]{1,64}.
inline constexpr std::size_t kMaxPluginNameLength = 64;

// The configuration a plain `pmon-monitor` runs (eval/configs/monitor_default.json).
inline constexpr std::string_view kDefaultConfigName = "default";

struct PluginSpec {
  std::string name;
  google::protobuf::Struct config;  // the plugin's own options; empty: its defaults
};

// Defaults are the message's ([default] in config.proto), so the two cannot drift.
struct ServerConfig {
  std::string listen = v1::ServerConfig::default_instance().listen();  // HOST:PORT; 0: any port
  std::vector<std::filesystem::path> plugin_dirs;
  std::filesystem::path model_dir;  // empty: models are not kept on disk
  std::filesystem::path task_file = "tasks/l_shape_planar.textproto";
  v1::FeatureConfig features;   // absent fields: the engine's defaults (spectral, Fx Fy Tz)
  v1::DetectorConfig detector;  // absent fields: the paper's values at sample_rate_hz
  double sample_rate_hz = v1::ServerConfig::default_instance().sample_rate_hz();  // every stream's
  std::vector<PluginSpec> plugins;  // loaded at start, in order
  // Concurrent Monitor streams; more get RESOURCE_EXHAUSTED.
  int max_streams = v1::ServerConfig::default_instance().max_streams();
  // Sized to the stream rate (limits.h).
  int max_message_bytes = v1::ServerConfig::default_instance().max_message_bytes();
  // Per stream; beyond it the server stops reading that stream.
  int max_queued_responses = v1::ServerConfig::default_instance().max_queued_responses();
  // Calibrated fusion model (JSON, framework/fusion.h) installed at start; empty: product rule.
  std::filesystem::path fusion_file;
  std::string fusion_policy;  // policy name; "" = "controller" with a fusion_file, else "product"
  // Where Train and Calibrate cut their windows: "onset" (the labelled onset, as `pmon eval`) or
  // "trigger" (where this server's detector first triggers around the onset, as on line;
  // framework/dataset.h WindowPlacement).
  std::string train_windows = v1::ServerConfig::default_instance().train_windows();
  // Train only (not Calibrate): one more window per example at each offset (samples) from the
  // placed one — augmentation for an on-line trigger whose position varies (WindowPlacement).
  std::vector<int> train_window_offsets;
  // In or out of process, the per-call deadlines, the host's limits (plugin_isolation.h; the
  // message's `isolation` and the --plugin-* flags).
  IsolationOptions isolation;
  MonitorLimits limits;  // flags only (limit_flags.h), not in the file
  EarlyOptions early;    // flags only (early_flags.h): early verdicts
};

// The file of a named configuration (see the top), or `name_or_path` itself when it is not a name.
std::filesystem::path ConfigFile(std::string_view name_or_path);

// A configuration file as the message: read strictly (framework/config.h ReadConfigFile), absent
// plugin_dirs / task replaced by the given defaults, then validated (pmon::ValidateServerConfig).
// NOT_FOUND when the file cannot be read; every other error is INVALID_ARGUMENT prefixed with the
// file's name, e.g. "monitor.yaml: detector.delta_ff = 1. Violated constraint: a field of …".
absl::StatusOr<v1::ServerConfig> ReadConfigMessage(
    const std::filesystem::path& file,
    const std::vector<std::filesystem::path>& default_plugin_dirs,
    const std::filesystem::path& default_task);

// The message as the server's configuration, and back (every field; absent ones: the defaults).
ServerConfig FromMessage(const v1::ServerConfig& m);
v1::ServerConfig ToMessage(const ServerConfig& c);

// The message's rules (pmon::ValidateServerConfig) on ToMessage(c).
absl::Status ValidateServerConfig(const ServerConfig& config);

// INVALID_ARGUMENT unless `name` is [a-z0-9_]{1,kMaxPluginNameLength}.
absl::Status ValidPluginName(std::string_view name);

// ---- From the messages to the engine.

// The feature stage of `config.features` at the server's rate.
absl::StatusOr<std::unique_ptr<FeatureStage>> MakeStage(const ServerConfig& config);
// The detector of `config.detector` (absent keys: the paper's values at the server's rate); a
// detector rate other than the server's is INVALID_ARGUMENT.
absl::StatusOr<DetectorConfig> MakeDetector(const ServerConfig& config);
// Configures a plugin instance with its options: the Struct as JSON text, which the plugin
// validates against its own options message (its errors name the field's path).
absl::Status ConfigurePlugin(GuardedMonitor& plugin, const google::protobuf::Struct& config,
                             const TaskModel& task);

}  // namespace pmon::monitor
