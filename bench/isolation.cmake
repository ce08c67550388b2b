# plugin_ipc_bench: the cost of a plugin out of process (socketpair vs shared memory, proxy vs in
# process) and its recovery after a crash (bench/plugin_ipc_bench.cc, docs/isolation.md).
# Run: build/bin/plugin_ipc_bench [--calls 20000] [--crashes 20]
if(TARGET pmon_isolation_crashy AND TARGET pmon-plugin-host)
  add_executable(plugin_ipc_bench ${CMAKE_CURRENT_LIST_DIR}/plugin_ipc_bench.cc)
  target_link_libraries(plugin_ipc_bench PRIVATE pmon::monitor_server pmon::plugin_wire
                        pmon::flags CLI11::CLI11)
  target_include_directories(plugin_ipc_bench PRIVATE ${PROJECT_SOURCE_DIR}/services/monitor/src)
  target_compile_definitions(plugin_ipc_bench PRIVATE
    PMON_PLUGIN_HOST_BINARY="$<TARGET_FILE:pmon-plugin-host>"
    PMON_ISOLATION_PLUGIN_DIR="${CMAKE_BINARY_DIR}/isolation_test_plugins"
    PMON_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_dependencies(plugin_ipc_bench pmon-plugin-host pmon_isolation_crashy pmon_isolation_steady)
endif()
