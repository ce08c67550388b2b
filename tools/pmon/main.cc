// pmon — process monitor for robotic assembly. See README.md.
#include <algorithm>
#include <iostream>
#include <map>
#include <string>
#include <utility>

#include "commands.h"

namespace pmon::cli {
namespace {
std::map<CLI::App*, Action>& Actions() {
  static std::map<CLI::App*, Action> actions;
  return actions;
}
}  // namespace

void OnRun(CLI::App* sub, Action action) { Actions()[sub] = std::move(action); }

namespace {
std::multimap<int, AddCommands>& Groups() {
  static std::multimap<int, AddCommands> groups;
  return groups;
}
}  // namespace

bool RegisterCommands(AddCommands add, int order) {
  Groups().emplace(order, add);
  return true;
}

// Every command group, then the logging flags of every command that runs (commands.h): the
// servers' --log-level, --log-format and --quiet, added here once for all.
void AddAllCommands(CLI::App& app) {
  for (const auto& [_, add] : Groups()) add(app);
  for (const auto& [sub, _] : Actions()) {
    service::AddLoggingFlags(*sub, &LogOptions());
    service::AddQuietFlag(*sub, &LogOptions());
  }
}

// The command words of argv, followed down the groups: the first word that names no command of
// its group, as {"pmon hmm", "bogus"}; {"", ""} when every word is known. (CLI11 itself would
// only say "A subcommand is required".)
std::pair<std::string, std::string> UnknownCommand(CLI::App& app, int argc, char** argv) {
  CLI::App* group = &app;
  std::string path = "pmon";
  for (int i = 1; i < argc; ++i) {
    const std::string word = argv[i];
    // Named subcommands only (option groups are unnamed subcommands in CLI11).
    const auto subs = group->get_subcommands([](CLI::App* s) { return !s->get_name().empty(); });
    if (subs.empty() || word.empty() || word[0] == '-') break;
    CLI::App* next = nullptr;
    for (CLI::App* s : subs) {
      if (s->check_name(word)) next = s;
    }
    if (next == nullptr) return {path, word};
    path += " " + word;
    group = next;
  }
  return {};
}

}  // namespace pmon::cli

int main(int argc, char** argv) {
  CLI::App app{
      "pmon — process monitor for robotic assembly: recognises contact-state events from wrist\n"
      "force/torque signals with hidden Markov models (Hovland & McCarragher) and other monitors."};
  app.require_subcommand(1);
  app.set_version_flag("--version", "pmon " PMON_VERSION);
  pmon::cli::AddAllCommands(app);
  if (const auto [group, word] = pmon::cli::UnknownCommand(app, argc, argv); !word.empty()) {
    std::cerr << group << ": unknown command '" << word << "' (see " << group << " --help)\n";
    return pmon::cli::kExitUsage;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version are "errors" with exit code 0; every real parse error is a usage
    // error (2), not CLI11's own codes (105 validation, 106 required, 109 extras, …).
    const int cli11 = app.exit(e);
    return cli11 == 0 ? pmon::cli::kExitOk : pmon::cli::kExitUsage;
  }
  // The deepest subcommand that was given and has an action runs, its logger named after it.
  std::string command = "pmon";
  for (CLI::App* sub = &app;;) {
    auto given = sub->get_subcommands();
    if (given.empty()) break;
    sub = given.front();
    command += " " + sub->get_name();
    auto it = pmon::cli::Actions().find(sub);
    if (it != pmon::cli::Actions().end() && sub->get_subcommands().empty()) {
      // The logger is "pmon-hmm-fit" (as the servers' "pmon-monitor"): a text log line is never
      // taken for an error line "pmon hmm fit: message".
      std::string logger = command;
      std::replace(logger.begin(), logger.end(), ' ', '-');
      if (absl::Status st = pmon::cli::BeginRun(logger); !st.ok()) {
        return pmon::cli::Fail(command, st, pmon::cli::kExitUsage);
      }
      return pmon::cli::EndRun(it->second());
    }
  }
  std::cerr << "pmon: nothing to run; see pmon --help\n";
  return pmon::cli::kExitUsage;
}
