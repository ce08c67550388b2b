// pmon task check [FILE | --task FILE] [--json]; the default task is the installed (or source
// tree's) tasks/l_shape_planar.textproto (pmon/paths/paths.h).
#include <iostream>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "pmon/framework/task_model.h"
#include "pmon/paths/paths.h"

namespace pmon::cli {

void AddTaskCommands(CLI::App& app) {
  CLI::App* task = app.add_subcommand("task", "Task files: the contact network and geometry");
  task->require_subcommand(1);
  CLI::App* check = task->add_subcommand(
      "check", "Validate a task file and list its contact states and events (exit 1 if invalid)");
  auto file = std::make_shared<std::string>(paths::DataFile(paths::kDefaultTask).string());
  auto json = std::make_shared<bool>(false);
  check->add_option("FILE", *file, "Task file (protobuf text format)")->capture_default_str();
  check->add_option("--task", *file, "Task file, as FILE (the flag every other command uses)");
  check->add_flag("--json", *json,
                  "Print {\"states\":[…],\"events\":[{\"name\",\"from\",\"to\"},…]} in file order");
  OnRun(check, [file, json]() {
    auto model = TaskModel::FromTextFile(*file);
    if (!model.ok()) {
      if (*json) {
        std::cout << nlohmann::json{{"valid", false}, {"error", model.status().message()}}.dump()
                  << "\n";
      }
      std::cerr << "pmon task check: " << model.status().message() << "\n";
      return 1;
    }
    const TaskModel& m = *model;
    if (*json) {
      nlohmann::ordered_json j;
      j["task"] = m.name();
      j["valid"] = true;
      j["states"] = nlohmann::json::array();
      for (int i = 0; i < m.num_states(); ++i) j["states"].push_back(m.state(i).name());
      j["events"] = nlohmann::json::array();
      for (int k = 0; k < m.num_events(); ++k) {
        j["events"].push_back(
            {{"name", m.event(k).name()}, {"from", m.event(k).from()}, {"to", m.event(k).to()}});
      }
      j["initial_state"] = m.proto().initial_state();
      j["goal_state"] = m.proto().goal_state();
      j["trajectory"] = m.proto().trajectory();
      std::cout << j.dump() << "\n";
      return 0;
    }
    std::cout << "task " << m.name() << ": valid — " << m.num_states() << " states, "
              << m.num_events() << " events\n\n";
    std::printf("%-6s %-10s %s\n", "state", "admissible", "contacts");
    for (int i = 0; i < m.num_states(); ++i) {
      std::string adm, contacts;
      for (int k : m.Admissible(i)) adm += (adm.empty() ? "" : ",") + m.event(k).name();
      for (const auto& c : m.ContactKeys(i)) contacts += (contacts.empty() ? "" : " ") + c;
      std::printf("%-6s %-10s %s\n", m.state(i).name().c_str(), adm.c_str(),
                  contacts.empty() ? "(none)" : contacts.c_str());
    }
    std::printf("\n%-6s %-5s %-5s\n", "event", "from", "to");
    for (int k = 0; k < m.num_events(); ++k) {
      std::printf("%-6s %-5s %-5s\n", m.event(k).name().c_str(), m.event(k).from().c_str(),
                  m.event(k).to().c_str());
    }
    std::string traj;
    for (int k : m.trajectory()) traj += (traj.empty() ? "" : " → ") + m.event(k).name();
    std::cout << "\ntrajectory " << m.proto().initial_state() << " ⇒ " << m.proto().goal_state()
              << ": " << traj << "\n";
    return 0;
  });
}

PMON_REGISTER_COMMANDS(AddTaskCommands, 10)

}  // namespace pmon::cli
