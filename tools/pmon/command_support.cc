// The shared habits of the pmon commands (commands.h): failure messages, the run's log lines,
// output-path checks, the seed validator and the progress reporter.
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "commands.h"
#include "pmon/framework/plugin_loader.h"
#include "pmon/paths/paths.h"

namespace pmon::cli {
namespace {

namespace fs = std::filesystem;

// The bar's width in characters.
constexpr int kBarWidth = 30;

double NowS() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// The one command this process runs (main.cc runs one action).
struct RunState {
  double t0 = NowS();
  bool started = false;
  bool done = false;
  std::string error;  // the last Fail message
};

RunState& Run() {
  static RunState run;
  return run;
}

}  // namespace

int Fail(std::string_view command, const absl::Status& status, int exit_code) {
  std::cerr << command << ": " << status.message() << "\n";
  Run().error = std::string(status.message());
  return exit_code;
}

service::LoggingOptions& LogOptions() {
  static service::LoggingOptions options;
  return options;
}

double RunSeconds() { return NowS() - Run().t0; }

double RoundedSeconds(double seconds) { return std::round(seconds * 1000) / 1000; }

void LogStart(std::initializer_list<service::LogField> fields) {
  Run().started = true;
  service::Log(service::LogLevel::kInfo, "command_start", fields);
}

int LogDone(int exit_code, std::initializer_list<service::LogField> figures) {
  return LogDone(exit_code, std::span<const service::LogField>(figures.begin(), figures.size()));
}

int LogDone(int exit_code, std::span<const service::LogField> figures) {
  std::vector<service::LogField> fields = {{"exit_code", exit_code},
                                           {"duration_s", RoundedSeconds(RunSeconds())}};
  fields.insert(fields.end(), figures.begin(), figures.end());
  if (exit_code != kExitOk && !Run().error.empty()) fields.push_back({"error", Run().error});
  Run().done = true;
  service::Log(exit_code == kExitOk ? service::LogLevel::kInfo : service::LogLevel::kError,
               "command_done", std::span<const service::LogField>(fields));
  return exit_code;
}

void LogFileWritten(std::string_view flag, const std::filesystem::path& path) {
  std::error_code ec;
  const auto bytes = std::filesystem::file_size(path, ec);
  if (ec) {
    service::Log(service::LogLevel::kInfo, "file_written",
                 {{"flag", flag}, {"path", path.string()}});
  } else {
    service::Log(service::LogLevel::kInfo, "file_written",
                 {{"flag", flag}, {"path", path.string()}, {"bytes", bytes}});
  }
}

absl::Status BeginRun(const std::string& command) {
  Run() = RunState();
  return service::InitLogging(LogOptions(), command);
}

int EndRun(int exit_code) {
  const RunState& run = Run();
  if (run.started && !run.done) {
    std::vector<service::LogField> fields = {{"exit_code", exit_code},
                                             {"duration_s", RoundedSeconds(RunSeconds())}};
    if (!run.error.empty()) fields.push_back({"error", run.error});
    service::Log(service::LogLevel::kError, "command_failed",
                 std::span<const service::LogField>(fields));
  }
  return exit_code;
}

absl::Status CheckOutputFile(std::string_view flag, const fs::path& path) {
  if (path.empty()) return absl::OkStatus();
  std::error_code ec;
  if (fs::is_directory(path, ec)) {
    return absl::InvalidArgumentError(absl::StrCat(std::string(flag), " = ", path.string(),
                                                   ": is a folder; expected a file to write"));
  }
  const fs::path parent = path.parent_path();
  const fs::path folder = parent.empty() ? fs::path(".") : parent;
  if (!fs::is_directory(folder, ec)) {
    return absl::InvalidArgumentError(
        absl::StrCat(std::string(flag), " = ", path.string(), ": folder '", folder.string(),
                     fs::exists(folder, ec) ? "' is not a folder" : "' does not exist"));
  }
  if (access(folder.c_str(), W_OK) != 0) {
    return absl::InvalidArgumentError(absl::StrCat(std::string(flag), " = ", path.string(),
                                                   ": folder '", folder.string(),
                                                   "' is not writable"));
  }
  return absl::OkStatus();
}

absl::Status CheckOutputFolder(std::string_view flag, const fs::path& path) {
  if (path.empty()) return absl::OkStatus();
  std::error_code ec;
  fs::create_directories(path, ec);
  if (ec || !fs::is_directory(path, ec)) {
    return absl::InvalidArgumentError(absl::StrCat(std::string(flag), " = ", path.string(),
                                                   ": cannot make the folder (",
                                                   ec ? ec.message() : "not a folder", ")"));
  }
  if (access(path.c_str(), W_OK) != 0) {
    return absl::InvalidArgumentError(
        absl::StrCat(std::string(flag), " = ", path.string(), ": folder is not writable"));
  }
  return absl::OkStatus();
}

std::vector<std::filesystem::path> PluginDirs(const std::vector<std::string>& flag_values) {
  if (!flag_values.empty()) return {flag_values.begin(), flag_values.end()};
  if (const char* env = std::getenv("PMON_PLUGIN_DIR"); env && *env) return SplitPathList(env);
  return {paths::PluginDir()};
}

std::filesystem::path ConfigFile(const std::string& flag_value) {
  if (flag_value.empty() || flag_value.find('/') != std::string::npos ||
      flag_value.ends_with(".json")) {
    return flag_value;
  }
  return paths::DataFile("eval/configs/" + flag_value + ".json");
}

const CLI::Validator& SeedValidator() {
  static const CLI::Validator v(
      [](std::string& s) -> std::string {
        std::uint64_t x = 0;
        const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), x);
        if (s.empty() || ec != std::errc() || end != s.data() + s.size()) {
          return "seed = " + s + ". Violated constraint: an unsigned integer in [0, 2^64 - 1]";
        }
        return std::string();
      },
      "UINT64");
  return v;
}

Progress::Progress(std::string name, bool quiet)
    : name_(std::move(name)), quiet_(quiet), terminal_(isatty(STDERR_FILENO) == 1), t0_(NowS()) {}

Progress::~Progress() {
  std::lock_guard<std::mutex> l(mu_);
  EndBarLocked();
}

void Progress::EndBarLocked() {
  if (bar_open_) std::fputc('\n', stderr);
  bar_open_ = false;
}

void Progress::Note(std::string_view line) {
  if (!service::LogEnabled(service::LogLevel::kInfo)) return;
  std::lock_guard<std::mutex> l(mu_);
  EndBarLocked();
  std::fflush(stderr);
  service::Log(service::LogLevel::kInfo, "milestone",
               {{"note", line}, {"elapsed_s", RoundedSeconds(NowS() - t0_)}});
}

void Progress::Count(int done, int total, std::string_view unit) {
  if (quiet_ || total <= 0) return;
  std::lock_guard<std::mutex> l(mu_);
  const int tenth = 10 * done / total;
  if (terminal_) {
    const int filled = kBarWidth * done / total;
    std::fprintf(stderr, "\r%s [%s%s] %d/%d %.*s", name_.c_str(), std::string(filled, '#').c_str(),
                 std::string(kBarWidth - filled, '.').c_str(), done, total,
                 static_cast<int>(unit.size()), unit.data());
    bar_open_ = true;
    if (done >= total) EndBarLocked();
  } else if (tenth > last_tenth_) {
    std::fprintf(stderr, "%s: %d/%d %.*s (%.1f s)\n", name_.c_str(), done, total,
                 static_cast<int>(unit.size()), unit.data(), NowS() - t0_);
  }
  last_tenth_ = std::max(last_tenth_, tenth);
  std::fflush(stderr);
}

}  // namespace pmon::cli
