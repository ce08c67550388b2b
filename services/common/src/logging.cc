#include "pmon/service/logging.h"

#include <spdlog/pattern_formatter.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <array>
#include <atomic>
#include <charconv>
#include <chrono>
#include <cmath>
#include <ctime>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"

namespace pmon::service {
namespace {

constexpr std::array<std::string_view, 6> kLevelNames = {"trace", "debug", "info",
                                                         "warn",  "error", "off"};
constexpr std::string_view kEventKey = "\"event\":";

spdlog::level::level_enum ToSpd(LogLevel l) {
  switch (l) {
    case LogLevel::kTrace:
      return spdlog::level::trace;
    case LogLevel::kDebug:
      return spdlog::level::debug;
    case LogLevel::kInfo:
      return spdlog::level::info;
    case LogLevel::kWarn:
      return spdlog::level::warn;
    case LogLevel::kError:
      return spdlog::level::err;
    case LogLevel::kOff:
      return spdlog::level::off;
  }
  return spdlog::level::info;
}

std::string_view LevelName(spdlog::level::level_enum l) {
  switch (l) {
    case spdlog::level::trace:
      return "trace";
    case spdlog::level::debug:
      return "debug";
    case spdlog::level::info:
      return "info";
    case spdlog::level::warn:
      return "warn";
    case spdlog::level::err:
      return "error";
    case spdlog::level::critical:
      return "critical";
    default:
      return "off";
  }
}

// RFC 8259 escaping by nlohmann::json (invalid UTF-8 is replaced, never thrown).
void AppendJsonString(std::string& out, std::string_view s) {
  out +=
      nlohmann::json(std::string(s)).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

template <typename T>
void AppendNumber(std::string& out, T v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

// A text value is quoted (JSON-style escapes) when it is empty or holds blanks, quotes, '=' or
// control characters, so that `key=value` pairs split unambiguously.
void AppendTextString(std::string& out, std::string_view s) {
  bool plain = !s.empty();
  for (const char c : s) {
    if (static_cast<unsigned char>(c) <= 0x20 || c == '"' || c == '=' || c == '\\') plain = false;
  }
  if (plain) {
    out += s;
  } else {
    AppendJsonString(out, s);
  }
}

void AppendValue(std::string& out, const LogValue& v, bool json) {
  switch (v.kind()) {
    case LogValue::Kind::kString:
      json ? AppendJsonString(out, v.str()) : AppendTextString(out, v.str());
      return;
    case LogValue::Kind::kInt:
      AppendNumber(out, v.i());
      return;
    case LogValue::Kind::kUint:
      AppendNumber(out, v.u());
      return;
    case LogValue::Kind::kDouble:
      if (std::isfinite(v.d())) {
        AppendNumber(out, v.d());
      } else {
        out += json ? "null" : (std::isnan(v.d()) ? "nan" : (v.d() > 0 ? "inf" : "-inf"));
      }
      return;
    case LogValue::Kind::kBool:
      out += v.b() ? "true" : "false";
      return;
  }
}

// {"ts":…,"level":…,"logger":…, then the payload's members (FormatEvent with json), or a
// "msg" member for a line not logged through Log.
class JsonFormatter final : public spdlog::formatter {
 public:
  void format(const spdlog::details::log_msg& msg, spdlog::memory_buf_t& dest) override {
    std::string line = "{\"ts\":";
    const auto t = msg.time;
    const std::time_t secs = std::chrono::system_clock::to_time_t(t);
    std::tm tm{};
    gmtime_r(&secs, &tm);
    char ts[64];
    const auto micros = std::chrono::duration_cast<std::chrono::microseconds>(
                            t.time_since_epoch() - std::chrono::seconds(secs))
                            .count();
    std::snprintf(ts, sizeof ts, "%04d-%02d-%02dT%02d:%02d:%02d.%06lldZ", tm.tm_year + 1900,
                  tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec,
                  static_cast<long long>(micros));
    AppendJsonString(line, ts);
    line += ",\"level\":";
    AppendJsonString(line, LevelName(msg.level));
    line += ",\"logger\":";
    AppendJsonString(line, std::string_view(msg.logger_name.data(), msg.logger_name.size()));
    line.push_back(',');
    const std::string_view payload(msg.payload.data(), msg.payload.size());
    if (payload.substr(0, kEventKey.size()) == kEventKey) {
      line += payload;
    } else {
      line += "\"event\":\"log\",\"msg\":";
      AppendJsonString(line, payload);
    }
    line += "}\n";
    dest.append(line.data(), line.data() + line.size());
  }
  std::unique_ptr<spdlog::formatter> clone() const override {
    return std::make_unique<JsonFormatter>();
  }
};

std::atomic<bool> g_json{false};
std::mutex g_logger_mu;
std::shared_ptr<spdlog::logger> g_logger;  // guarded by g_logger_mu until InitLogging's caller
                                           // starts threads; read through Logger()

std::shared_ptr<spdlog::logger> MakeLogger(std::string_view name, bool json,
                                           spdlog::level::level_enum level) {
  auto sink = std::make_shared<spdlog::sinks::stderr_sink_mt>();
  auto logger = std::make_shared<spdlog::logger>(std::string(name), std::move(sink));
  if (json) {
    logger->set_formatter(std::make_unique<JsonFormatter>());
  } else {
    logger->set_formatter(std::make_unique<spdlog::pattern_formatter>(
        "%Y-%m-%dT%H:%M:%S.%eZ %l %n: %v", spdlog::pattern_time_type::utc));
  }
  logger->set_level(level);
  logger->flush_on(spdlog::level::trace);  // stderr: every line at once, as the tests read it
  return logger;
}

spdlog::logger& Logger() {
  std::lock_guard<std::mutex> l(g_logger_mu);
  if (!g_logger) g_logger = MakeLogger("pmon", false, spdlog::level::info);
  return *g_logger;
}

}  // namespace

absl::Status ParseLogLevel(std::string_view name, LogLevel* level) {
  for (std::size_t i = 0; i < kLevelNames.size(); ++i) {
    if (name == kLevelNames[i]) {
      *level = static_cast<LogLevel>(i);
      return absl::OkStatus();
    }
  }
  return absl::InvalidArgumentError(
      absl::StrCat("--log-level = '", std::string(name),
                   "'. Violated constraint: one of trace, debug, info, warn, error, off"));
}

void AddLoggingFlags(CLI::App& app, LoggingOptions* o) {
  app.add_option(
         "--log-level", o->level,
         "Log lines on stderr at this level and above: trace, debug, info, warn, error, off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}))
      ->each([o](const std::string&) { o->level_given = true; })
      ->capture_default_str();
  app.add_option("--log-format", o->format,
                 "Log line format on stderr: text, or json (one object per line)")
      ->check(CLI::IsMember({"text", "json"}))
      ->capture_default_str();
}

void AddQuietFlag(CLI::App& app, LoggingOptions* o) {
  app.add_flag("--quiet", o->quiet,
               "No progress on stderr: only warnings and errors are logged (as --log-level warn, "
               "unless --log-level is given)");
}

absl::Status InitLogging(const LoggingOptions& o, std::string_view program) {
  LogLevel level = LogLevel::kInfo;
  if (absl::Status s = ParseLogLevel(o.level, &level); !s.ok()) return s;
  if (o.format != "text" && o.format != "json") {
    return absl::InvalidArgumentError(
        absl::StrCat("--log-format = '", o.format, "'. Violated constraint: one of text, json"));
  }
  if (o.quiet && !o.level_given && level < LogLevel::kWarn) level = LogLevel::kWarn;
  const bool json = o.format == "json";
  auto logger = MakeLogger(program, json, ToSpd(level));
  std::lock_guard<std::mutex> l(g_logger_mu);
  g_json = json;
  g_logger = std::move(logger);
  return absl::OkStatus();
}

std::string FormatEvent(bool json, std::string_view event, std::span<const LogField> fields) {
  std::string out;
  if (json) {
    out += kEventKey;
    AppendJsonString(out, event);
    for (const LogField& f : fields) {
      out.push_back(',');
      AppendJsonString(out, f.key);
      out.push_back(':');
      AppendValue(out, f.value, true);
    }
  } else {
    out += event;
    for (const LogField& f : fields) {
      out.push_back(' ');
      out += f.key;
      out.push_back('=');
      AppendValue(out, f.value, false);
    }
  }
  return out;
}

std::string FormatEvent(bool json, std::string_view event, std::initializer_list<LogField> fields) {
  return FormatEvent(json, event, std::span<const LogField>(fields.begin(), fields.size()));
}

bool LogIsJson() { return g_json.load(); }

bool LogEnabled(LogLevel level) { return Logger().should_log(ToSpd(level)); }

void Log(LogLevel level, std::string_view event, std::initializer_list<LogField> fields) {
  Log(level, event, std::span<const LogField>(fields.begin(), fields.size()));
}

void Log(LogLevel level, std::string_view event, std::span<const LogField> fields) {
  spdlog::logger& logger = Logger();
  const auto l = ToSpd(level);
  if (!logger.should_log(l)) return;
  const std::string line = FormatEvent(g_json.load(), event, fields);
  logger.log(l, spdlog::string_view_t(line.data(), line.size()));
}

}  // namespace pmon::service
