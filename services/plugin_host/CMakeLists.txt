# pmon-plugin-host — one monitor plugin in a process of its own, served to the monitor server's
# PluginProxy over a Unix socket (docs/isolation.md). pmon::plugin_wire is the wire both ends use.
add_library(pmon_plugin_wire STATIC src/wire.cc src/address_space.cc)
add_library(pmon::plugin_wire ALIAS pmon_plugin_wire)
target_include_directories(pmon_plugin_wire PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pmon_plugin_wire PUBLIC pmon::sdk PRIVATE pmon::flags)

add_executable(pmon-plugin-host src/main.cc src/syscall_filter.cc)
target_link_libraries(pmon-plugin-host PRIVATE pmon::framework pmon::plugin_wire pmon::flags
                      PkgConfig::LIBSECCOMP Threads::Threads)
target_compile_definitions(pmon-plugin-host PRIVATE PMON_VERSION="${PROJECT_VERSION}")

if(PMON_BUILD_TESTS)
  add_subdirectory(test)
endif()
