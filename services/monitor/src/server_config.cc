#include "pmon/monitor/server_config.h"

#include <regex>

#include "pmon/framework/config.h"
#include "pmon/framework/options.h"
#include "pmon/framework/status.h"
#include "pmon/paths/paths.h"

namespace pmon::monitor {
namespace fs = std::filesystem;

absl::Status ValidPluginName(std::string_view name) {
  bool valid = !name.empty() && name.size() <= kMaxPluginNameLength;
  for (char ch : name) {
    valid = valid && ((ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9') || ch == '_');
  }
  if (valid) return absl::OkStatus();
  if (name.size() > kMaxPluginNameLength) {
    return InvalidField("name", "'" + std::string(name.substr(0, 16)) + "…' (" +
                                    std::to_string(name.size()) + " characters)",
                        "[a-z0-9_]{1," + std::to_string(kMaxPluginNameLength) + "}");
  }
  return InvalidField("name", "'" + std::string(name) + "'",
                      "[a-z0-9_]{1," + std::to_string(kMaxPluginNameLength) + "}");
}

fs::path ConfigFile(std::string_view name_or_path) {
  static const std::regex name_re("[a-z0-9_]+");
  const std::string s(name_or_path);
  if (!std::regex_match(s, name_re)) return fs::path(s);
  return paths::DataFile("eval/configs/monitor_" + s + ".json");
}

absl::StatusOr<v1::ServerConfig> ReadConfigMessage(const fs::path& file,
                                                   const std::vector<fs::path>& default_plugin_dirs,
                                                   const fs::path& default_task) {
  PMON_ASSIGN_OR_RETURN(v1::ServerConfig m, ReadConfigFile<v1::ServerConfig>(file, ""));
  if (m.plugin_dirs_size() == 0) {
    for (const auto& d : default_plugin_dirs) m.add_plugin_dirs(d.string());
  }
  if (!m.has_task()) m.set_task(default_task.string());
  if (absl::Status s = pmon::ValidateServerConfig(m); !s.ok()) {
    return absl::Status(s.code(), file.filename().string() + ": " + std::string(s.message()));
  }
  return m;
}

ServerConfig FromMessage(const v1::ServerConfig& m) {
  ServerConfig c;
  c.listen = m.listen();
  c.plugin_dirs.assign(m.plugin_dirs().begin(), m.plugin_dirs().end());
  c.model_dir = m.model_dir();
  if (m.has_task()) c.task_file = m.task();
  c.features = m.features();
  c.detector = m.detector();
  c.sample_rate_hz = m.sample_rate_hz();
  for (const auto& p : m.plugins()) c.plugins.push_back({p.name(), p.config()});
  c.max_streams = m.max_streams();
  c.max_message_bytes = m.max_message_bytes();
  c.max_queued_responses = m.max_queued_responses();
  c.fusion_file = m.fusion();
  c.fusion_policy = m.policy();
  c.train_windows = m.train_windows();
  c.train_window_offsets.assign(m.train_window_offsets().begin(), m.train_window_offsets().end());
  c.isolation = IsolationFromMessage(m.isolation());
  return c;
}

v1::ServerConfig ToMessage(const ServerConfig& c) {
  v1::ServerConfig m;
  m.set_listen(c.listen);
  for (const auto& d : c.plugin_dirs) m.add_plugin_dirs(d.string());
  if (!c.model_dir.empty()) m.set_model_dir(c.model_dir.string());
  m.set_task(c.task_file.string());
  *m.mutable_features() = c.features;
  *m.mutable_detector() = c.detector;
  m.set_sample_rate_hz(c.sample_rate_hz);
  for (const auto& p : c.plugins) {
    auto* s = m.add_plugins();
    s->set_name(p.name);
    *s->mutable_config() = p.config;
  }
  m.set_max_streams(c.max_streams);
  m.set_max_message_bytes(c.max_message_bytes);
  m.set_max_queued_responses(c.max_queued_responses);
  if (!c.fusion_file.empty()) m.set_fusion(c.fusion_file.string());
  if (!c.fusion_policy.empty()) m.set_policy(c.fusion_policy);
  m.set_train_windows(c.train_windows);
  for (int o : c.train_window_offsets) m.add_train_window_offsets(o);
  *m.mutable_isolation() = IsolationToMessage(c.isolation);
  return m;
}

absl::Status ValidateServerConfig(const ServerConfig& c) {
  PMON_RETURN_IF_ERROR(pmon::ValidateServerConfig(ToMessage(c)));
  for (const auto& p : c.plugins) PMON_RETURN_IF_ERROR(ValidPluginName(p.name));
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<FeatureStage>> MakeStage(const ServerConfig& config) {
  return MakeFeatureStage(config.features, config.sample_rate_hz);
}

absl::StatusOr<DetectorConfig> MakeDetector(const ServerConfig& config) {
  DetectorConfig defaults;
  defaults.sample_rate_hz = config.sample_rate_hz;
  PMON_ASSIGN_OR_RETURN(DetectorConfig detector, DetectorFromMessage(config.detector, defaults));
  if (detector.sample_rate_hz != config.sample_rate_hz) {
    return InvalidField("detector.sample_rate_hz", detector.sample_rate_hz,
                        "equal to sample_rate_hz (" + std::to_string(config.sample_rate_hz) + ")");
  }
  return detector;
}

absl::Status ConfigurePlugin(GuardedMonitor& plugin, const google::protobuf::Struct& config,
                             const TaskModel& task) {
  return plugin.Configure(MessageToJson(config), task);
}

}  // namespace pmon::monitor
