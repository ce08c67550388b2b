#include "pmon/framework/config.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <regex>
#include <sstream>

#include "pmon/framework/features.h"
#include "pmon/framework/pipeline.h"
#include "pmon/framework/status.h"

namespace pmon {
namespace {

void EmitJsonString(std::string_view s, std::string& out) {
  out += '"';
  for (char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\r':
        out += "\\r";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out += c;
        }
    }
  }
  out += '"';
}

// A plain YAML scalar that is a JSON number (others, e.g. "+1" or ".5", stay strings and are then
// rejected by a numeric field with the field's name).
bool IsNumber(const std::string& s) {
  static const std::regex re(R"(-?(0|[1-9][0-9]*)(\.[0-9]+)?([eE][-+]?[0-9]+)?)");
  return std::regex_match(s, re);
}

void EmitYaml(const YAML::Node& n, std::string& out) {
  switch (n.Type()) {
    case YAML::NodeType::Null:
    case YAML::NodeType::Undefined:
      out += "null";
      return;
    case YAML::NodeType::Scalar: {
      const std::string& v = n.Scalar();
      if (n.Tag() == "!") {  // quoted: a string whatever it reads as
        EmitJsonString(v, out);
      } else if (v == "true" || v == "false") {
        out += v;
      } else if (v == "null" || v == "~") {
        out += "null";
      } else if (IsNumber(v)) {
        out += v;
      } else {
        EmitJsonString(v, out);
      }
      return;
    }
    case YAML::NodeType::Sequence: {
      out += '[';
      bool first = true;
      for (const auto& e : n) {
        if (!first) out += ',';
        first = false;
        EmitYaml(e, out);
      }
      out += ']';
      return;
    }
    case YAML::NodeType::Map: {
      out += '{';
      bool first = true;
      for (const auto& kv : n) {
        if (!first) out += ',';
        first = false;
        EmitJsonString(kv.first.as<std::string>(), out);
        out += ':';
        EmitYaml(kv.second, out);
      }
      out += '}';
      return;
    }
  }
}

std::optional<double> Opt(bool has, double v) {
  return has ? std::optional<double>(v) : std::nullopt;
}
std::optional<std::int64_t> OptI(bool has, std::int64_t v) {
  return has ? std::optional<std::int64_t>(v) : std::nullopt;
}

// *_s or *_samples of one time field into `out` (samples), when given.
template <typename T>
absl::Status Time(std::string_view where, std::string_view name, bool has_s, double s, bool has_n,
                  std::int64_t n, double rate, T& out) {
  PMON_ASSIGN_OR_RETURN(std::optional<std::int64_t> v,
                        SamplesFromTime(where, name, Opt(has_s, s), OptI(has_n, n), rate));
  if (v) {
    if (*v > std::numeric_limits<int>::max() || *v < std::numeric_limits<int>::min()) {
      return InvalidOption(where, std::string(name) + (has_s ? "_s" : "_samples"),
                           std::to_string(*v) + " samples", "fits a 32-bit sample count");
    }
    out = static_cast<T>(*v);
  }
  return absl::OkStatus();
}

absl::Status NotForStage(const char* field, const char* stage, const char* keys) {
  return InvalidOption("features", field, "(set)",
                       std::string("a key of the ") + stage + " stage (" + keys + ")");
}

const OptionTable& ServerRules() {
  static const OptionTable t = {
      PMON_OPTION_GT(sample_rate_hz, 0),
      PMON_OPTION_GE(max_streams, 1),
      PMON_OPTION_GE(max_message_bytes, 1024),
      PMON_OPTION_GE(max_queued_responses, 2),  // an event and its verdict
      PMON_OPTION_IN(train_window_offsets, -500, 500),
  };
  return t;
}

const OptionTable& IsolationRules() {
  static const OptionTable t = {
      PMON_OPTION_IN(recognize_deadline_ms, 1, 3'600'000),
      PMON_OPTION_IN(train_deadline_s, 0.001, 7 * 86400),
      PMON_OPTION_IN(call_deadline_ms, 1, 3'600'000),
      PMON_OPTION_GE(memory_limit_mb, 0),
      PMON_OPTION_IN(channels, 0, 8),
      PMON_OPTION_IN(restart_backoff_min_ms, 1, 600'000),
      PMON_OPTION_IN(restart_backoff_max_ms, 1, 600'000),
  };
  return t;
}

}  // namespace

absl::StatusOr<std::string> YamlToJson(std::string_view yaml) {
  try {
    const YAML::Node root = YAML::Load(std::string(yaml));
    std::string out;
    EmitYaml(root, out);
    return out;
  } catch (const YAML::Exception& e) {
    return absl::InvalidArgumentError("YAML: line " + std::to_string(e.mark.line + 1) +
                                      ", column " + std::to_string(e.mark.column + 1) + ": " +
                                      e.msg);
  }
}

absl::StatusOr<std::string> ReadConfigText(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError("cannot read config file " + path.string());
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string ext = path.extension().string();
  if (ext == ".yaml" || ext == ".yml") {
    auto j = YamlToJson(ss.str());
    if (!j.ok())
      return absl::InvalidArgumentError(path.filename().string() + ": " +
                                        std::string(j.status().message()));
    return j;
  }
  return ss.str();
}

absl::StatusOr<DetectorConfig> DetectorFromMessage(const v1::DetectorConfig& m, DetectorConfig c) {
  constexpr std::string_view w = "detector";
  if (m.has_sample_rate_hz()) c.sample_rate_hz = m.sample_rate_hz();
  const double rate = c.sample_rate_hz;
  if (m.has_delta_t_s() && m.has_delta_t_samples()) {
    return InvalidOption(w, "delta_t_s", std::to_string(m.delta_t_s()),
                         "exactly one of delta_t_s and delta_t_samples");
  }
  if (m.has_delta_t_s()) c.delta_t_s = m.delta_t_s();
  if (m.has_delta_t_samples()) {
    if (!(rate > 0))
      return InvalidOption(w, "sample_rate_hz", std::to_string(rate), "sample_rate_hz > 0");
    c.delta_t_s = m.delta_t_samples() / rate;
  }
  if (m.has_delta_f()) c.delta_f = m.delta_f();
  PMON_RETURN_IF_ERROR(Time(w, "holdoff", m.has_holdoff_s(), m.holdoff_s(), m.has_holdoff_samples(),
                            m.holdoff_samples(), rate, c.holdoff_samples));
  PMON_RETURN_IF_ERROR(Time(w, "pretrigger", m.has_pretrigger_s(), m.pretrigger_s(),
                            m.has_pretrigger_samples(), m.pretrigger_samples(), rate,
                            c.pretrigger_samples));
  if (m.has_channel_x()) c.channel_x = m.channel_x();
  if (m.has_channel_y()) c.channel_y = m.channel_y();
  if (m.has_force_norm()) c.force_norm = m.force_norm();
  if (m.has_rearm_below()) c.rearm_below = m.rearm_below();
  PMON_RETURN_IF_ERROR(Time(w, "motion_blank", m.has_motion_blank_s(), m.motion_blank_s(),
                            m.has_motion_blank_samples(), m.motion_blank_samples(), rate,
                            c.motion_blank_samples));
  if (!m.delta_f_by_state().empty()) {
    c.delta_f_by_state.clear();
    for (const auto& [state, df] : m.delta_f_by_state()) c.delta_f_by_state.push_back({state, df});
    for (auto& t : c.delta_f_by_state) {
      const auto ch = m.channels_by_state().find(t.state);
      if (ch == m.channels_by_state().end()) continue;
      const std::string_view text = ch->second;
      const auto plus = text.find('+');
      t.channel_x = AxisFromName(text.substr(0, plus));
      t.channel_y =
          plus == std::string_view::npos ? t.channel_x : AxisFromName(text.substr(plus + 1));
      if (t.channel_x < 0 || t.channel_y < 0) {
        return InvalidOption(w, "channels_by_state." + t.state, ch->second,
                             "AXIS or AXIS+AXIS of fx fy fz tx ty tz");
      }
    }
    std::sort(c.delta_f_by_state.begin(), c.delta_f_by_state.end(),
              [](const auto& a, const auto& b) { return a.state < b.state; });
  }
  for (const auto& [state, text] : m.channels_by_state()) {
    if (!m.delta_f_by_state().contains(state)) {
      return InvalidOption(w, "channels_by_state." + state, text,
                           "a state of delta_f_by_state");
    }
  }
  PMON_RETURN_IF_ERROR(ValidateDetectorConfig(c));
  return c;
}

absl::StatusOr<DetectorConfig> ParseDetectorConfig(std::string_view json, DetectorConfig defaults) {
  v1::DetectorConfig m;
  PMON_RETURN_IF_ERROR(ParseJsonMessage(json, "detector", &m));
  return DetectorFromMessage(m, defaults);
}

absl::StatusOr<std::unique_ptr<FeatureStage>> MakeFeatureStage(const v1::FeatureConfig& m,
                                                               double sample_rate_hz) {
  constexpr std::string_view w = "features";
  std::vector<int> channels(m.channels().begin(), m.channels().end());
  if (m.type() == v1::FeatureConfig::spectral || m.type() == v1::FeatureConfig::level) {
    const bool level = m.type() == v1::FeatureConfig::level;
    const char* stage_name = level ? "level" : "spectral";
    const char* keys = level ? "window windows channels level_force_unit level_torque_unit "
                               "level_absolute pre_window"
                             : "window windows channels frequencies_hz dc_floor scale with_level "
                               "level_force_unit level_torque_unit level_absolute pre_window";
    if (m.has_mode()) return NotForStage("mode", stage_name, keys);
    if (m.has_frames()) return NotForStage("frames", stage_name, keys);
    if (level && m.frequencies_hz_size() > 0)
      return NotForStage("frequencies_hz", stage_name, keys);
    if (level && m.has_dc_floor()) return NotForStage("dc_floor", stage_name, keys);
    if (level && m.has_scale()) return NotForStage("scale", stage_name, keys);
    if (level && m.has_with_level()) return NotForStage("with_level", stage_name, keys);
    SpectralConfig c;
    c.spectrum = !level;
    c.level = level || m.with_level();
    switch (m.scale()) {
      case v1::FeatureConfig::paper:
        c.scale = SpectralConfig::Scale::kPaper;
        break;
      case v1::FeatureConfig::log_magnitude:
        c.scale = SpectralConfig::Scale::kLog;
        break;
      case v1::FeatureConfig::log_over_noise:
        c.scale = SpectralConfig::Scale::kLogOverNoise;
        break;
      case v1::FeatureConfig::log_minus_noise:
        c.scale = SpectralConfig::Scale::kLogMinusNoise;
        break;
    }
    if (m.has_level_force_unit()) c.level_force_unit = m.level_force_unit();
    if (m.has_level_torque_unit()) c.level_torque_unit = m.level_torque_unit();
    if (m.has_level_absolute()) c.level_absolute = m.level_absolute();
    PMON_RETURN_IF_ERROR(Time(w, "pre_window", m.has_pre_window_s(), m.pre_window_s(),
                              m.has_pre_window(), m.pre_window(), sample_rate_hz, c.pre_window));
    c.sample_rate_hz = sample_rate_hz;
    PMON_RETURN_IF_ERROR(Time(w, "window", m.has_window_s(), m.window_s(), m.has_window(),
                              m.window(), sample_rate_hz, c.window));
    if (m.has_windows()) c.windows = m.windows();
    if (!channels.empty()) c.channels = channels;
    c.frequencies_hz.assign(m.frequencies_hz().begin(), m.frequencies_hz().end());
    if (m.has_dc_floor()) c.dc_floor = m.dc_floor();
    PMON_ASSIGN_OR_RETURN(auto stage, SpectralFeatureStage::Create(std::move(c)));
    return std::unique_ptr<FeatureStage>(std::move(stage));
  }
  for (const auto& [field, set] : {std::pair{"scale", m.has_scale()},
                                   {"with_level", m.has_with_level()},
                                   {"level_force_unit", m.has_level_force_unit()},
                                   {"level_torque_unit", m.has_level_torque_unit()},
                                   {"level_absolute", m.has_level_absolute()},
                                   {"pre_window", m.has_pre_window() || m.has_pre_window_s()}}) {
    if (set) return NotForStage(field, "raw", "mode frames window channels");
  }
  if (m.has_windows()) return NotForStage("windows", "raw", "mode frames window channels");
  if (m.frequencies_hz_size() > 0)
    return NotForStage("frequencies_hz", "raw", "mode frames window channels");
  if (m.has_dc_floor()) return NotForStage("dc_floor", "raw", "mode frames window channels");
  RawConfig c;
  c.mode = m.mode() == v1::FeatureConfig::window_means ? RawConfig::Mode::kWindowMeans
                                                       : RawConfig::Mode::kSamples;
  if (m.has_frames()) c.frames = m.frames();
  PMON_RETURN_IF_ERROR(Time(w, "window", m.has_window_s(), m.window_s(), m.has_window(), m.window(),
                            sample_rate_hz, c.window));
  if (!channels.empty()) c.channels = channels;
  PMON_ASSIGN_OR_RETURN(auto stage, RawFeatureStage::Create(std::move(c)));
  return std::unique_ptr<FeatureStage>(std::move(stage));
}

absl::StatusOr<std::unique_ptr<FeatureStage>> MakeFeatureStage(std::string_view json,
                                                               double sample_rate_hz) {
  v1::FeatureConfig m;
  PMON_RETURN_IF_ERROR(ParseJsonMessage(json, "features", &m));
  return MakeFeatureStage(m, sample_rate_hz);
}

absl::StatusOr<WindowPlacement> WindowPlacementFromMessage(const v1::WindowPlacementConfig& m,
                                                           double sample_rate_hz,
                                                           const DetectorConfig* detector) {
  constexpr std::string_view w = "window_placement";
  WindowPlacement p;
  p.detector = detector;
  PMON_RETURN_IF_ERROR(Time(w, "max_early", m.has_max_early_s(), m.max_early_s(),
                            m.has_max_early_samples(), m.max_early_samples(), sample_rate_hz,
                            p.max_early_samples));
  PMON_RETURN_IF_ERROR(Time(w, "max_late", m.has_max_late_s(), m.max_late_s(),
                            m.has_max_late_samples(), m.max_late_samples(), sample_rate_hz,
                            p.max_late_samples));
  v1::WindowPlacementConfig resolved = m;
  resolved.set_max_early_samples(p.max_early_samples);
  resolved.set_max_late_samples(p.max_late_samples);
  static const OptionTable rules = {
      PMON_OPTION_GE(max_early_samples, 0),
      PMON_OPTION_GE(max_late_samples, 0),
  };
  PMON_RETURN_IF_ERROR(CheckOptions(resolved, w, rules));
  for (int i = 0; i < m.extra_offsets_size(); ++i) {
    if (m.extra_offsets(i) == 0) {
      return InvalidOption(w, "extra_offsets[" + std::to_string(i) + "]", "0",
                           "extra_offsets != 0");
    }
  }
  p.extra_offsets.assign(m.extra_offsets().begin(), m.extra_offsets().end());
  return p;
}

absl::StatusOr<FusionOptions> FusionOptionsFromMessage(const v1::FusionOptions& m,
                                                       std::span<const std::string> monitors,
                                                       std::string_view where) {
  FusionOptions o;
  if (m.has_confidence_bins()) o.confidence_bins = m.confidence_bins();
  if (m.has_laplace()) o.laplace = m.laplace();
  if (m.has_posterior_grid()) o.posterior_grid = m.posterior_grid();
  if (m.has_lambda_us()) o.lambda_us = m.lambda_us();
  if (m.has_tau()) o.tau = m.tau();
  PMON_RETURN_IF_ERROR(ValidateFusionOptions(o, where));
  for (int i = 0; i < m.order_size(); ++i) {
    const std::string& n = m.order(i);
    const auto it = std::find(monitors.begin(), monitors.end(), n);
    if (it == monitors.end())
      return InvalidOption(where, "order[" + std::to_string(i) + "]", "\"" + n + "\"",
                           "names of the loaded monitors");
    const int idx = static_cast<int>(it - monitors.begin());
    if (std::find(o.order.begin(), o.order.end(), idx) != o.order.end())
      return InvalidOption(where, "order[" + std::to_string(i) + "]", "\"" + n + "\"",
                           "each monitor once");
    o.order.push_back(idx);
  }
  if (!o.order.empty() && o.order.size() != monitors.size())
    return InvalidOption(where, "order", std::to_string(o.order.size()) + " names",
                         "every monitor, once each");
  if (!m.cost_us().empty()) {
    o.cost_us.assign(monitors.size(), 0.0);
    for (const auto& [name, us] : m.cost_us()) {
      const auto it = std::find(monitors.begin(), monitors.end(), name);
      if (it == monitors.end())
        return InvalidOption(where, "cost_us[\"" + name + "\"]", "\"" + name + "\"",
                             "names of the loaded monitors");
      if (!(std::isfinite(us) && us > 0))
        return InvalidOption(where, "cost_us[\"" + name + "\"]", (std::ostringstream() << us).str(),
                             "finite and > 0 µs");
      o.cost_us[static_cast<std::size_t>(it - monitors.begin())] = us;
    }
  }
  return o;
}

absl::StatusOr<FusionOptions> ParseFusionOptions(std::string_view json,
                                                 std::span<const std::string> monitors) {
  v1::FusionOptions m;
  PMON_RETURN_IF_ERROR(ParseJsonMessage(json, "fusion", &m));
  return FusionOptionsFromMessage(m, monitors);
}

absl::Status ValidateServerConfig(const v1::ServerConfig& c) {
  PMON_RETURN_IF_ERROR(CheckOptions(c, "", ServerRules()));
  if (c.listen().rfind(':') == std::string::npos) {
    return InvalidOption("", "listen", "'" + c.listen() + "'", "HOST:PORT");
  }
  if (c.plugin_dirs_size() == 0)
    return InvalidOption("", "plugin_dirs", "[]", "at least one directory");
  static const std::regex name_re("[a-z0-9_]+");
  for (int i = 0; i < c.plugins_size(); ++i) {
    if (!std::regex_match(c.plugins(i).name(), name_re)) {
      return InvalidOption("", "plugins[" + std::to_string(i) + "].name",
                           "'" + c.plugins(i).name() + "'", "matches [a-z0-9_]+");
    }
  }
  if (c.train_windows() != "onset" && c.train_windows() != "trigger") {
    return InvalidOption("", "train_windows", "'" + c.train_windows() + "'", "onset or trigger");
  }
  const v1::IsolationConfig& iso = c.isolation();
  PMON_RETURN_IF_ERROR(CheckOptions(iso, "isolation", IsolationRules()));
  if (iso.mode() != "process" && iso.mode() != "in-process") {
    return InvalidOption("isolation", "mode", "'" + iso.mode() + "'", "process or in-process");
  }
  if (iso.restart_backoff_max_ms() < iso.restart_backoff_min_ms()) {
    return InvalidOption("isolation", "restart_backoff_max_ms",
                         std::to_string(iso.restart_backoff_max_ms()),
                         ">= restart_backoff_min_ms (" +
                             std::to_string(iso.restart_backoff_min_ms()) + ")");
  }
  DetectorConfig d;
  d.sample_rate_hz = c.sample_rate_hz();
  PMON_RETURN_IF_ERROR(DetectorFromMessage(c.detector(), d).status());
  PMON_RETURN_IF_ERROR(MakeFeatureStage(c.features(), c.sample_rate_hz()).status());
  return absl::OkStatus();
}

absl::StatusOr<v1::ServerConfig> ParseServerConfig(std::string_view json) {
  v1::ServerConfig c;
  PMON_RETURN_IF_ERROR(ParseJsonMessage(json, "", &c));
  PMON_RETURN_IF_ERROR(ValidateServerConfig(c));
  return c;
}

absl::StatusOr<v1::ServerConfig> ReadServerConfigFile(const std::filesystem::path& path) {
  PMON_ASSIGN_OR_RETURN(std::string text, ReadConfigText(path));
  auto c = ParseServerConfig(text);
  if (!c.ok()) {
    return absl::Status(c.status().code(),
                        path.filename().string() + ": " + std::string(c.status().message()));
  }
  return c;
}

}  // namespace pmon
