#pragma once
// Where a pmon binary finds its data — task files, eval configs, plugins — relative to the
// binary itself, never the current folder, so `pmon task check` works from `/` as well as from
// the repository (issue 18). One resolver for pmon, pmon-monitor, pmon-scorbot, pmon-dec and the
// demo library; it depends on the C++ library only.
//
// Search order of a data file (a path relative to the data root, e.g.
// "tasks/l_shape_planar.textproto"):
//   1. an explicit flag: the caller uses the user's value as given and does not call this;
//   2. <exe>/../share/pmon/<relative>  — an installed pmon (`cmake --install`, the .deb), where
//      <exe> is the folder of the running binary (/proc/self/exe, symlinks resolved);
//   3. <source tree>/<relative>         — an uninstalled build (PMON_SOURCE_TREE, fixed at
//      compile time), so build/bin/pmon finds the repository's tasks/ and eval/configs/.
// The current folder is never searched. When no candidate exists, the installed path (2) is
// returned, so the reader's "cannot open" error names where an installed pmon looks.
//
// Plugin folder: <exe>/../lib/pmon/plugins when it exists (installed), else <exe>/../plugins (the
// build tree's <build>/plugins beside <build>/bin). A --plugin-dir flag (or the PMON_PLUGIN_DIR
// variable, which `pmon` reads) comes first and is the caller's.
//
// Threading: every function only reads (the file system, the environment) and may be called from
// any thread. Nothing is cached: each call looks again.
//
//   std::string task = pmon::paths::DataFile(pmon::paths::kDefaultTask).string();
//   app.add_option("--task", task, "task file")->capture_default_str();
#include <filesystem>
#include <string_view>
#include <vector>

namespace pmon::paths {

// The default task file and the validated evaluation configuration, relative to the data root.
inline constexpr std::string_view kDefaultTask = "tasks/l_shape_planar.textproto";
inline constexpr std::string_view kDefaultSimEvalConfig = "eval/configs/sim_default.json";

// The folder of the running executable; empty if /proc/self/exe cannot be read.
std::filesystem::path ExecutableDir();

// The data roots searched, in order: <exe>/../share/pmon, then the source tree (see above).
std::vector<std::filesystem::path> DataRoots();

// The first existing <root>/<relative> over DataRoots(); if none exists, the installed candidate
// (or `relative` itself when the executable's folder is unknown).
std::filesystem::path DataFile(std::string_view relative);

// The default plugin folder (see above); "plugins" when the executable's folder is unknown.
std::filesystem::path PluginDir();

}  // namespace pmon::paths
