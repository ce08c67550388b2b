#include "pmon/monitor/server_config.h"

#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>

#include "pmon/framework/pipeline.h"
#include "pmon/framework/status.h"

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

absl::Status ValidateServerConfig(const ServerConfig& c) {
  if (c.listen.rfind(':') == std::string::npos) {
    return InvalidField("listen", "'" + c.listen + "'", "HOST:PORT");
  }
  if (c.plugin_dirs.empty()) return InvalidField("plugin_dirs", "[]", "at least one directory");
  if (!(c.sample_rate_hz > 0)) return InvalidField("sample_rate_hz", c.sample_rate_hz, "> 0");
  if (c.max_streams < 1) return InvalidField("max_streams", c.max_streams, ">= 1");
  if (c.max_message_bytes < 1024) {
    return InvalidField("max_message_bytes", c.max_message_bytes, ">= 1024");
  }
  if (c.max_queued_responses < 2) {
    return InvalidField("max_queued_responses", c.max_queued_responses,
                        ">= 2 (an event and its verdict)");
  }
  for (const auto& p : c.plugins) PMON_RETURN_IF_ERROR(ValidPluginName(p.name));
  if (c.train_windows != "onset" && c.train_windows != "trigger") {
    return InvalidField("train_windows", "'" + c.train_windows + "'", "onset or trigger");
  }
  for (int off : c.train_window_offsets) {
    if (off < -500 || off > 500) {
      return InvalidField("train_window_offsets", off, "-500 <= offset <= 500 samples");
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<ServerConfig> ReadServerConfig(const fs::path& path, ServerConfig c) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError("cannot open " + path.string());
  const std::string text(std::istreambuf_iterator<char>(in), {});
  auto j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    return absl::InvalidArgumentError(path.string() + ": not a JSON object");
  }
  auto json_text = [](const nlohmann::json& v) {
    return v.is_string() ? v.get<std::string>() : v.dump();
  };
  for (auto& [k, v] : j.items()) {
    const std::string field = path.filename().string() + ": " + k;
    try {
      if (k == "listen") {
        c.listen = v.get<std::string>();
      } else if (k == "plugin_dirs") {
        c.plugin_dirs.clear();
        for (const auto& d : v) c.plugin_dirs.emplace_back(d.get<std::string>());
      } else if (k == "model_dir") {
        c.model_dir = v.get<std::string>();
      } else if (k == "task") {
        c.task_file = v.get<std::string>();
      } else if (k == "features") {
        c.features_json = json_text(v);
      } else if (k == "detector") {
        c.detector_json = json_text(v);
      } else if (k == "sample_rate_hz") {
        c.sample_rate_hz = v.get<double>();
      } else if (k == "plugins") {
        c.plugins.clear();
        for (const auto& p : v) {
          PluginSpec s;
          s.name = p.at("name").get<std::string>();
          if (p.contains("config")) s.config_json = json_text(p["config"]);
          c.plugins.push_back(s);
        }
      } else if (k == "max_streams") {
        c.max_streams = v.get<int>();
      } else if (k == "max_message_bytes") {
        c.max_message_bytes = v.get<int>();
      } else if (k == "max_queued_responses") {
        c.max_queued_responses = v.get<int>();
      } else if (k == "fusion") {
        c.fusion_file = v.get<std::string>();
      } else if (k == "policy") {
        c.fusion_policy = v.get<std::string>();
      } else if (k == "train_windows") {
        c.train_windows = v.get<std::string>();
      } else if (k == "train_window_offsets") {
        c.train_window_offsets = v.get<std::vector<int>>();
      } else {
        return InvalidField(field, v.dump(), "a known key (see pmon-monitor --help)");
      }
    } catch (const nlohmann::json::exception& e) {
      return InvalidField(field, v.dump(), std::string("the right type: ") + e.what());
    }
  }
  return c;
}

absl::StatusOr<std::unique_ptr<FeatureStage>> MakeStage(const ServerConfig& config) {
  return MakeFeatureStage(config.features_json, config.sample_rate_hz);
}

absl::StatusOr<DetectorConfig> MakeDetector(const ServerConfig& config) {
  DetectorConfig defaults;
  defaults.sample_rate_hz = config.sample_rate_hz;
  PMON_ASSIGN_OR_RETURN(DetectorConfig detector,
                        ParseDetectorConfig(config.detector_json, defaults));
  if (detector.sample_rate_hz != config.sample_rate_hz) {
    return InvalidField("detector.sample_rate_hz", detector.sample_rate_hz,
                        "equal to sample_rate_hz (" + std::to_string(config.sample_rate_hz) + ")");
  }
  return detector;
}

absl::StatusOr<FusionOptions> MakeFusionOptions(std::string_view json,
                                                std::span<const std::string> monitors) {
  return ParseFusionOptions(json, monitors);
}

absl::Status ConfigurePlugin(GuardedMonitor& plugin, std::string_view config_json,
                             const TaskModel& task) {
  return plugin.Configure(config_json, task);
}

}  // namespace pmon::monitor
