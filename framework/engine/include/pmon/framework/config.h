#pragma once
// Configuration files and the typed path from proto/pmon/v1/config.proto to the engine's structs
// (docs/config.md). Every reader of a detector, feature stage, window placement, fusion options or
// server configuration goes through here, so a key is rejected or accepted the same way
// everywhere: JSON or YAML text → the message (options.h: unknown keys and wrong types name the
// field's path) → times in seconds converted at the stream's rate (SamplesFromTime) → the message's
// rule table.
//
// YAML is converted to JSON first (yaml-cpp): a plain scalar that reads as a number, true/false or
// null becomes one; a quoted scalar stays a string. So `delta_f: 12` and `"delta_f": 12` are the
// same file.
//
//   PMON_ASSIGN_OR_RETURN(pmon::v1::ServerConfig c, pmon::ReadServerConfigFile("monitor.yaml"));
//   PMON_ASSIGN_OR_RETURN(DetectorConfig d, pmon::ParseDetectorConfig(R"({"holdoff_s": 0.6})",
//   {}));
//
// Threading: re-entrant. Allocation: configuration time only.

#include <filesystem>
#include <string>
#include <string_view>

#include "absl/status/statusor.h"
#include "pmon/framework/dataset.h"
#include "pmon/framework/event_detector.h"
#include "pmon/framework/fusion.h"
#include "pmon/framework/options.h"
#include "pmon/v1/config.pb.h"

namespace pmon {

// YAML text as JSON text. INVALID_ARGUMENT with the line and column of a YAML syntax error.
absl::StatusOr<std::string> YamlToJson(std::string_view yaml);

// A configuration file as JSON text: .yaml / .yml files are converted, anything else is JSON.
// NOT_FOUND when it cannot be read.
absl::StatusOr<std::string> ReadConfigText(const std::filesystem::path& path);

// A file onto a message, checked against `table`; errors are prefixed by the file's name.
template <typename Msg>
absl::StatusOr<Msg> ReadConfigFile(const std::filesystem::path& path, std::string_view where,
                                   const OptionTable& table = {}) {
  auto text = ReadConfigText(path);
  if (!text.ok()) return text.status();
  auto m = ParseOptions<Msg>(*text, where, table);
  if (!m.ok()) {
    return absl::Status(m.status().code(),
                        path.filename().string() + ": " + std::string(m.status().message()));
  }
  return m;
}

// The detector a message describes: absent keys keep `defaults` (whose sample_rate_hz is the
// stream's, used to convert *_s keys unless the message sets sample_rate_hz); validated.
absl::StatusOr<DetectorConfig> DetectorFromMessage(const v1::DetectorConfig& m,
                                                   DetectorConfig defaults);

// A feature stage from its message at the stream's rate (features.h MakeFeatureStage takes JSON).
absl::StatusOr<std::unique_ptr<FeatureStage>> MakeFeatureStage(const v1::FeatureConfig& m,
                                                               double sample_rate_hz);

// Window placement limits from a message (absent: WindowPlacement's defaults) at the stream's rate;
// `detector` is stored, not owned.
absl::StatusOr<WindowPlacement> WindowPlacementFromMessage(const v1::WindowPlacementConfig& m,
                                                           double sample_rate_hz,
                                                           const DetectorConfig* detector);

// Fusion options from a message; `order` names are resolved against `monitors`. Errors name the
// field as `<where>.<field>` (e.g. "options.tau" for the Calibrate RPC's field).
absl::StatusOr<FusionOptions> FusionOptionsFromMessage(const v1::FusionOptions& m,
                                                       std::span<const std::string> monitors,
                                                       std::string_view where = "fusion");

// The monitor server's configuration: parsed, its rule table checked, and its nested detector and
// feature stage validated at its sample rate. The rules: listen is HOST:PORT, at least one plugin
// directory, sample_rate_hz > 0, max_streams >= 1, max_message_bytes >= 1024,
// max_queued_responses >= 2, plugin names [a-z0-9_]+, train_windows onset|trigger,
// train_window_offsets within ±500 samples.
absl::StatusOr<v1::ServerConfig> ParseServerConfig(std::string_view json);
absl::Status ValidateServerConfig(const v1::ServerConfig& c);
absl::StatusOr<v1::ServerConfig> ReadServerConfigFile(const std::filesystem::path& path);

}  // namespace pmon
