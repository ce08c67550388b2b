#pragma once
// Checks a plugin library as a file, before anything of it runs: dlopen runs a library's
// constructors, and maps its pages so that touching one past the end of a truncated file is a
// SIGBUS in the loading process. The loader (plugin_loader.h) calls this before dlopen, and the
// out-of-process host (services/plugin_host) before it spawns anything, so a library that fails
// here never gets as far as a process of ours running its code.
//
// What is checked, in order, each with its own error (elfutils' libelf reads the file; nothing is
// mapped executable and no code of the library runs):
//   the ELF magic                                   INVALID_ARGUMENT "not a loadable shared library"
//   ELF class, byte order and machine of this host   INVALID_ARGUMENT naming both (e.g. "EM_AARCH64,
//                                                    this host is EM_X86_64")
//   type ET_DYN (a shared object)                    INVALID_ARGUMENT
//   every byte the headers point at is in the file   DATA_LOSS "truncated: ... ends at byte N, the
//   (program headers, loadable segments, section     file has M bytes"
//   headers, sections)
//   a dynamic symbol table defining every required   INVALID_ARGUMENT "not a pmon monitor plugin
//   symbol                                           (no S symbol)"
// Missing or unreadable file: NOT_FOUND.
//
// ReadElfUint32Symbol reads the value of a symbol such as pmon_monitor_api_version from the file's
// data, so a plugin of another API version is refused without being loaded (its constructors never
// run).
//
// Threading: stateless; any thread. Reads the whole file into memory once (plugins are a few MB).
//
//   PMON_RETURN_IF_ERROR(CheckPluginElf(path, {"pmon_monitor_api_version", "pmon_create_monitor"}));
//   PMON_ASSIGN_OR_RETURN(std::uint32_t v, ReadElfUint32Symbol(path, "pmon_monitor_api_version"));

#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <string_view>

#include "absl/status/statusor.h"

namespace pmon {

absl::Status CheckPluginElf(const std::filesystem::path& file,
                            std::initializer_list<std::string_view> required_symbols);

// The uint32 the dynamic symbol `symbol` (an object in the library's data) holds, read from the
// file. INVALID_ARGUMENT when the symbol is absent or not 4 bytes; call CheckPluginElf first.
absl::StatusOr<std::uint32_t> ReadElfUint32Symbol(const std::filesystem::path& file,
                                                  std::string_view symbol);

}  // namespace pmon
