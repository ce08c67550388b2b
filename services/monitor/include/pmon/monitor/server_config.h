#pragma once
// The monitor server's configuration: what `pmon-monitor` flags and its --config JSON file set,
// how it is read and validated, and the seam through which the server calls the engine's
// configuration readers.
//
// The seam. Feature stage, detector, fusion options and each plugin's options are still JSON
// strings here (typed protobuf configuration is being built separately); every place the server
// turns one of them into an engine object goes through the four functions at the bottom of this
// header, so switching to typed configuration changes src/server_config.cc and these signatures
// only.
//
// Errors: INVALID_ARGUMENT naming the key (file) or field, the value and the violated rule.
//
//   PMON_ASSIGN_OR_RETURN(ServerConfig c, ReadServerConfig("monitor.json", ServerConfig()));
//   PMON_RETURN_IF_ERROR(ValidateServerConfig(c));

#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "pmon/framework/event_detector.h"
#include "pmon/framework/features.h"
#include "pmon/framework/fusion.h"
#include "pmon/framework/monitor_plugin.h"
#include "pmon/framework/task_model.h"
#include "pmon/monitor/limits.h"

namespace pmon::monitor {

// Plugin names are registry keys and file-name parts (libpmon_<name>.so): [a-z0-9_]{1,64}.
inline constexpr std::size_t kMaxPluginNameLength = 64;

struct PluginSpec {
  std::string name;
  std::string config_json = "{}";
};

struct ServerConfig {
  std::string listen = "127.0.0.1:0";  // HOST:PORT; port 0 picks a free one
  std::vector<std::filesystem::path> plugin_dirs;
  std::filesystem::path model_dir;  // empty: models are not kept on disk
  std::filesystem::path task_file = "tasks/l_shape_planar.textproto";
  std::string features_json = R"({"type":"spectral"})";  // pmon::MakeFeatureStage
  std::string detector_json = "{}";                      // pmon::ParseDetectorConfig
  double sample_rate_hz = 500.0;    // every stream's stamps must step at this rate
  std::vector<PluginSpec> plugins;  // loaded at start, in order
  int max_streams = 1024;           // concurrent Monitor streams; more get RESOURCE_EXHAUSTED
  int max_message_bytes = 4 << 20;  // sized to the stream rate (limits.h)
  int max_queued_responses = 64;  // per stream; beyond it the server stops reading that stream
  // Calibrated fusion model (JSON, framework/fusion.h) installed at start; empty: product rule.
  std::filesystem::path fusion_file;
  std::string fusion_policy;  // policy name; "" = "controller" with a fusion_file, else "product"
  // Where Train and Calibrate cut their windows: "onset" (the labelled onset, as `pmon eval`) or
  // "trigger" (where this server's detector first triggers around the onset, as on line;
  // framework/dataset.h WindowPlacement).
  std::string train_windows = "onset";
  // Train only (not Calibrate): one more window per example at each offset (samples) from the
  // placed one — augmentation for an on-line trigger whose position varies (WindowPlacement).
  std::vector<int> train_window_offsets;
  MonitorLimits limits;  // flags only (limit_flags.h), not in the file
};

// Reads a JSON config file: {"listen", "plugin_dirs":[..], "model_dir", "task", "features":{..},
// "detector":{..}, "sample_rate_hz", "plugins":[{"name", "config":{..}}], "max_streams",
// "max_message_bytes", "max_queued_responses", "fusion", "policy", "train_windows",
// "train_window_offsets":[..]}. Fields absent keep `base`.
// Unknown keys and bad values are INVALID_ARGUMENT naming the key.
absl::StatusOr<ServerConfig> ReadServerConfig(const std::filesystem::path& path, ServerConfig base);
absl::Status ValidateServerConfig(const ServerConfig& config);

// INVALID_ARGUMENT unless `name` is [a-z0-9_]{1,kMaxPluginNameLength}.
absl::Status ValidPluginName(std::string_view name);

// ---- The seam to the engine's configuration readers.

// The feature stage of `config.features_json` at the server's rate.
absl::StatusOr<std::unique_ptr<FeatureStage>> MakeStage(const ServerConfig& config);
// The detector of `config.detector_json` (absent keys: the paper's values at the server's rate);
// a detector rate other than the server's is INVALID_ARGUMENT.
absl::StatusOr<DetectorConfig> MakeDetector(const ServerConfig& config);
// Fusion options of a Calibrate request ("" = defaults); `order` names resolve against `monitors`.
absl::StatusOr<FusionOptions> MakeFusionOptions(std::string_view json,
                                                std::span<const std::string> monitors);
// Configures a plugin instance with its options (PluginSpec::config_json).
absl::Status ConfigurePlugin(GuardedMonitor& plugin, std::string_view config_json,
                             const TaskModel& task);

}  // namespace pmon::monitor
