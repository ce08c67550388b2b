#pragma once
// Structured logging for every pmon server and long `pmon` command, on spdlog, to stderr.
//
// A log line is an *event* (a short snake_case name such as "rpc", "plugin_loaded") with typed
// fields. Two formats, chosen once per process by --log-format:
//   text: 2026-12-18T01:02:03.456Z info pmon-monitor: rpc peer=ipv4:127.0.0.1:5123
//         method=/pmon.v1.MonitorService/GetStats code=OK duration_ms=0.211
//   json: {"ts":"2026-12-18T01:02:03.456789Z","level":"info","logger":"pmon-monitor",
//          "event":"rpc","peer":"ipv4:127.0.0.1:5123","method":"...","code":"OK",...}
// JSON is one object per line (no pretty printing), keys in the order logged, strings escaped
// per RFC 8259, non-finite numbers as null; text values with blanks, quotes or '=' are quoted.
// Times are UTC. stdout is never written (scripts read a server's stdout for its
// "listening on HOST:PORT" line, services/common serve.h).
//
// Levels: trace < debug < info < warn < error; "off" silences everything. A server's --quiet
// (AddQuietFlag) means what it means for every pmon command — no progress on stderr — and is
// --log-level warn unless --log-level is also given.
//
// Threading: InitLogging once, in main, before any thread logs; Log and LogEnabled from any
// thread afterwards (spdlog's mutex-guarded stderr sink keeps lines whole). Before InitLogging
// (in tests, libraries) lines go to stderr in text format at info.
// Allocation: Log builds the line in a std::string; it is for calls, streams, loads, trainings
// and faults — never per sample. Check LogEnabled first where building fields costs.
//
//   service::LoggingOptions log;
//   service::AddLoggingFlags(app, &log);             // --log-level, --log-format
//   CLI11_PARSE(app, argc, argv);
//   if (auto st = service::InitLogging(log, "pmon-dec"); !st.ok()) { ...exit 2... }
//   service::Log(service::LogLevel::kInfo, "plugin_loaded", {{"plugin", name}, {"trained", true}});

#include <concepts>
#include <cstdint>
#include <initializer_list>
#include <span>
#include <string>
#include <string_view>

#include "absl/status/status.h"

namespace CLI {
class App;
}

namespace pmon::service {

enum class LogLevel { kTrace, kDebug, kInfo, kWarn, kError, kOff };

struct LoggingOptions {
  std::string level = "info";   // trace, debug, info, warn, error or off
  std::string format = "text";  // text or json
  bool quiet = false;           // --quiet: warn unless `level` was given (level_given)
  bool level_given = false;     // set by AddLoggingFlags' parse callback
};

// Adds --log-level and --log-format to `app` (values checked by CLI11: a bad one is a parse
// error, exit 2). `options` must outlive the parse.
void AddLoggingFlags(CLI::App& app, LoggingOptions* options);
// Adds --quiet as a switch with the meaning it has everywhere in pmon: no progress on stderr.
void AddQuietFlag(CLI::App& app, LoggingOptions* options);

// Installs the process's logger, named `program`. INVALID_ARGUMENT naming the flag, the value and
// the allowed ones (for callers that did not use AddLoggingFlags' checks).
absl::Status InitLogging(const LoggingOptions& options, std::string_view program);

// "info" → kInfo …; INVALID_ARGUMENT for another name.
absl::Status ParseLogLevel(std::string_view name, LogLevel* level);

// A field value: a string, an integer, a floating-point number or a boolean. Holds a view of a
// string argument: valid for the Log call only.
class LogValue {
 public:
  enum class Kind { kString, kInt, kUint, kDouble, kBool };
  LogValue(std::string_view s) : kind_(Kind::kString), s_(s) {}    // NOLINT: implicit by design
  LogValue(const char* s) : kind_(Kind::kString), s_(s) {}         // NOLINT
  LogValue(const std::string& s) : kind_(Kind::kString), s_(s) {}  // NOLINT
  // Other string views (absl::string_view where it is its own type).
  template <typename T>
  requires requires(const T& t) {
    { t.data() } -> std::convertible_to<const char*>;
    { t.size() } -> std::convertible_to<std::size_t>;
  }
  LogValue(const T& s) : kind_(Kind::kString), s_(s.data(), s.size()) {}  // NOLINT
  LogValue(bool b) : kind_(Kind::kBool), b_(b) {}                         // NOLINT
  LogValue(double d) : kind_(Kind::kDouble), d_(d) {}                     // NOLINT
  template <std::signed_integral T>
  LogValue(T i) : kind_(Kind::kInt), i_(i) {}  // NOLINT
  template <std::unsigned_integral T>
  LogValue(T u) : kind_(Kind::kUint), u_(u) {}  // NOLINT

  Kind kind() const { return kind_; }
  std::string_view str() const { return s_; }
  std::int64_t i() const { return i_; }
  std::uint64_t u() const { return u_; }
  double d() const { return d_; }
  bool b() const { return b_; }

 private:
  Kind kind_;
  std::string_view s_;
  std::int64_t i_ = 0;
  std::uint64_t u_ = 0;
  double d_ = 0;
  bool b_ = false;
};

struct LogField {
  std::string_view key;  // snake_case; units in the name (duration_ms, seconds)
  LogValue value;
};

bool LogEnabled(LogLevel level);
bool LogIsJson();  // --log-format json is in effect
void Log(LogLevel level, std::string_view event, std::initializer_list<LogField> fields = {});
// The same with fields assembled at run time (a caller that adds its own to a caller's list).
void Log(LogLevel level, std::string_view event, std::span<const LogField> fields);

// The line's payload as the format writes it (without time, level and logger): what Log passes to
// spdlog. Exposed for tests.
std::string FormatEvent(bool json, std::string_view event, std::span<const LogField> fields);
std::string FormatEvent(bool json, std::string_view event, std::initializer_list<LogField> fields);

}  // namespace pmon::service
