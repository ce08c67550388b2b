// Fuzz target: a monitor plugin's LoadModel, loaded through the real Boost.DLL loader — the path
// PutModel and the model store take with bytes a client sent or a disk returned. One binary per
// plugin (PMON_FUZZ_PLUGIN names it at build time); the plugin is configured with its defaults on
// the paper's task once, then every input is offered to LoadModel. A rejected blob must leave the
// plugin as it was (the contract in monitor_plugin.h), so the status is all we look at.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <string_view>

#include "pmon/framework/plugin_loader.h"
#include "pmon/framework/task_model.h"

namespace {

pmon::MonitorPlugin* Plugin() {
  static pmon::LoadedPlugin loaded = [] {
    pmon::PluginLoader loader({PMON_FUZZ_PLUGIN_DIR});
    auto p = loader.LoadByName(PMON_FUZZ_PLUGIN);
    if (!p.ok()) {
      std::cerr << "fuzz: cannot load " << PMON_FUZZ_PLUGIN << ": " << p.status() << "\n";
      std::abort();
    }
    // The plugin may keep a reference to the task: it lives as long as the process.
    static const auto task = pmon::TaskModel::FromTextFile(PMON_FUZZ_TASK);
    if (!task.ok()) {
      std::cerr << "fuzz: " << task.status() << "\n";
      std::abort();
    }
    if (auto st = p->plugin->Configure("{}", *task); !st.ok()) {
      std::cerr << "fuzz: " << PMON_FUZZ_PLUGIN << " Configure: " << st << "\n";
      std::abort();
    }
    return *std::move(p);
  }();
  return loaded.plugin.get();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  (void)Plugin()->LoadModel(std::string_view(reinterpret_cast<const char*>(data), size));
  return 0;
}
