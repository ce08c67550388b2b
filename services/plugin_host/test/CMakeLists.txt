# The isolation tests' plugins: "crashy" and "steady" (one source, crashy_plugin.cc, faults on
# demand) and "ctor_abort" (its library constructor aborts), in a folder of their own.
set(PMON_ISOLATION_PLUGIN_DIR ${CMAKE_BINARY_DIR}/isolation_test_plugins)
foreach(p crashy steady ctor_abort)
  if(p STREQUAL "ctor_abort")
    add_library(pmon_isolation_${p} MODULE plugins/ctor_abort_plugin.cc)
  else()
    add_library(pmon_isolation_${p} MODULE plugins/crashy_plugin.cc)
    pmon_plugin_options(pmon_isolation_${p} plugins/crashy_options.proto)
    target_compile_definitions(pmon_isolation_${p} PRIVATE PMON_TEST_PLUGIN_NAME="${p}")
  endif()
  set_target_properties(pmon_isolation_${p} PROPERTIES
    OUTPUT_NAME pmon_${p}
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON
    LIBRARY_OUTPUT_DIRECTORY ${PMON_ISOLATION_PLUGIN_DIR})
  target_link_libraries(pmon_isolation_${p} PRIVATE pmon::sdk pmon::flags)
  pmon_plugin_link_options(pmon_isolation_${p})
endforeach()
set(isolation_plugins pmon_isolation_crashy pmon_isolation_steady pmon_isolation_ctor_abort)

# PluginProxy against real plugin host processes, and the wire's decoder.
pmon_add_test(plugin_proxy_test plugin_proxy_test.cc LIBS pmon::monitor_server pmon::plugin_wire)
target_include_directories(plugin_proxy_test PRIVATE ${PROJECT_SOURCE_DIR}/services/monitor/src)
target_compile_definitions(plugin_proxy_test PRIVATE
  PMON_ISOLATION_PLUGIN_DIR="${PMON_ISOLATION_PLUGIN_DIR}"
  PMON_PLUGIN_HOST_BINARY="$<TARGET_FILE:pmon-plugin-host>"
  PMON_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(plugin_proxy_test pmon-plugin-host ${isolation_plugins})

# A live pmon-monitor with a good plugin and a crashing one.
pmon_add_test(isolation_server_test isolation_server_test.cc LIBS pmon::framework pmon::grpc_monitor gRPC::grpc++)
target_compile_definitions(isolation_server_test PRIVATE
  PMON_ISOLATION_PLUGIN_DIR="${PMON_ISOLATION_PLUGIN_DIR}"
  PMON_MONITOR_BINARY="$<TARGET_FILE:pmon-monitor>"
  PMON_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(isolation_server_test pmon-monitor pmon-plugin-host ${isolation_plugins})
