#pragma once
// Each subcommand group of `pmon` lives in its own file, tools/pmon/<group>_commands.cc, and
// registers itself at static-initialisation time:
//
//   namespace pmon::cli {
//   void AddHmmCommands(CLI::App& app) { ... }
//   PMON_REGISTER_COMMANDS(AddHmmCommands, 30)
//   }
//
// (the number orders the groups in --help). Handlers print results to stdout (a table, or JSON
// with --json) and errors to stderr, and return the process exit code: 0 success, 1 a failed
// check or run, 2 bad usage or input. main.cc maps every command-line parse error (an unknown
// option, a missing or invalid value, an unknown command word, which it names) to 2; --help and
// --version exit 0.
//
// Shared habits (command_support.cc): output paths are checked before any work
// (CheckOutputFile / CheckOutputFolder), seeds are unsigned (SeedValidator: "-1" is a usage error,
// not 2^64 − 1), and long commands report progress through one Progress and log their run
// (LogStart / LogDone below).
//
// Logging (pmon/service/logging.h, docs/observability.md): main.cc gives every command
// --log-level, --log-format text|json and --quiet (the servers' flags, added once for all) and
// names the logger after the command ("pmon-eval", "pmon-hmm-fit"). Log lines go to stderr; stdout keeps the
// table or the --json object. A long command logs `command_start` once its input is checked
// (what it runs, with its effective configuration), milestones (Progress::Note lines and its own
// events such as `file_written`), and `command_done` with its figures through LogDone; a started
// command that returns another way gets a `command_failed` line from main.cc (level error: its
// exit code, duration and the last Fail message).
//
//   LogStart({{"config", config.string()}, {"train", train}});
//   ...
//   return LogDone(kExitOk, {{"examples", n}, {"accuracy", acc}});

#include <CLI/CLI.hpp>
#include <filesystem>
#include <functional>
#include <initializer_list>
#include <mutex>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "pmon/service/logging.h"

namespace pmon::cli {

// The action a subcommand runs after parsing; its return value is the exit code.
using Action = std::function<int()>;
// Registers `action` to run when `sub` was the subcommand given.
void OnRun(CLI::App* sub, Action action);

using AddCommands = void (*)(CLI::App&);
bool RegisterCommands(AddCommands add, int order);

// Exit codes (the contract above).
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailed = 1;
inline constexpr int kExitUsage = 2;

// Prints "`command`: `status`'s message" on stderr, keeps the message for the run's
// `command_failed` line, and returns `exit_code`.
int Fail(std::string_view command, const absl::Status& status, int exit_code);

// The logging options every command shares (main.cc adds their flags to each command).
service::LoggingOptions& LogOptions();
// --quiet was given: no progress bar or periodic lines (Progress(name, Quiet())).
inline bool Quiet() { return LogOptions().quiet; }

// Logs `command_start` with `fields` (info). Call once, when the work begins.
void LogStart(std::initializer_list<service::LogField> fields);
// Logs `command_done` (info for exit 0, else error) with `exit_code`, `duration_s` (since main
// started the command) and `figures`; returns `exit_code`.
int LogDone(int exit_code, std::initializer_list<service::LogField> figures = {});
int LogDone(int exit_code, std::span<const service::LogField> figures);
// Logs `file_written` with the flag that named the file and its path (info).
void LogFileWritten(std::string_view flag, const std::filesystem::path& path);
// Seconds since the command started.
double RunSeconds();
// `seconds` rounded to the millisecond, for a log field (a duration needs no more digits).
double RoundedSeconds(double seconds);

// main.cc: installs the logger named `command` (the command's words, "pmon-hmm-fit") and starts
// the clock; then, after the action, logs `command_failed` for a started run that did not call
// LogDone and returns `exit_code`.
absl::Status BeginRun(const std::string& command);
int EndRun(int exit_code);

// OK when a file can be written at `path`: its folder exists (and is a folder we may write in)
// and `path` is not a folder. Else INVALID_ARGUMENT "--out = x/y.pmds: folder 'x' does not
// exist" (the flag, the value, the rule). An empty path is OK (no output asked for).
absl::Status CheckOutputFile(std::string_view flag, const std::filesystem::path& path);
// Creates the folder `path` (and its parents) now, so a bad path fails before the work;
// INVALID_ARGUMENT naming the flag, the value and the reason. An empty path is OK.
absl::Status CheckOutputFolder(std::string_view flag, const std::filesystem::path& path);

// The plugin folders of a command: its --plugin-dir values, else PMON_PLUGIN_DIR (':'-separated),
// else the resolver's default beside the binary (pmon/paths/paths.h: <prefix>/lib/pmon/plugins
// installed, <build>/plugins in the build tree).
std::vector<std::filesystem::path> PluginDirs(const std::vector<std::string>& flag_values);

// The value of an --config flag: a path as given, or a shipped configuration by name — "paper",
// "sim_default", "uci_hmm" … (no '/' and no ".json") is <data root>/eval/configs/NAME.json
// (pmon/paths/paths.h).
std::filesystem::path ConfigFile(const std::string& flag_value);

// Rejects a seed that is not an unsigned decimal integer below 2^64 ("-1", "1e3", "x").
const CLI::Validator& SeedValidator();

// Progress of a long command on stderr. On a terminal, Count draws a bar redrawn in place; into
// a file or pipe (logs, CI) it prints plain lines, one each time another tenth of the work is done
// and one at the end, so that logs hold no '\r'. Quiet: no bar and no lines. Note is a milestone:
// a `milestone` log line (info) with `note` and `elapsed_s` (seconds since construction), shown
// or not by the log level (--quiet: warn, so not). Thread-safe (the simulator reports from its
// workers).
//
//   Progress progress("pmon simulate", Quiet());
//   options.progress = [&](int done, int total) { progress.Count(done, total, "examples"); };
class Progress {
 public:
  Progress(std::string name, bool quiet);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void Note(std::string_view line);
  void Count(int done, int total, std::string_view unit);
  bool terminal() const { return terminal_; }

 private:
  void EndBarLocked();

  const std::string name_;
  const bool quiet_, terminal_;
  const double t0_;
  std::mutex mu_;
  bool bar_open_ = false;
  int last_tenth_ = -1;
};

}  // namespace pmon::cli

#define PMON_REGISTER_COMMANDS(fn, order) \
  [[maybe_unused]] static const bool fn##_registered = ::pmon::cli::RegisterCommands(fn, order);
