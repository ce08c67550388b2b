# pmon::monitor_server — the monitor server library (host, service, RunServer) and the
# pmon-monitor binary. See docs/monitor.md and include/pmon/monitor/monitor_server.h.
# The status page (status/index.html) is built in as a string.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/status/index.html PMON_STATUS_HTML)
configure_file(src/status_page_html.cc.in ${CMAKE_CURRENT_BINARY_DIR}/status_page_html.cc @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS status/index.html)
add_library(pmon_monitor_server STATIC
  src/host_early.cc
  src/host_fusion.cc
  src/host_metrics.cc
  src/monitor_host.cc
  src/monitor_server.cc
  src/monitor_service.cc
  src/monitor_stream.cc
  src/slice_scheduler.cc
  src/plugin_isolation.cc
  src/plugin_proxy.cc
  src/prefetch_answers.cc
  src/proto_convert.cc
  src/server_config.cc
  src/status_page.cc
  src/verdict_trail.cc
  ${CMAKE_CURRENT_BINARY_DIR}/status_page_html.cc)
add_library(pmon::monitor_server ALIAS pmon_monitor_server)
target_include_directories(pmon_monitor_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pmon_monitor_server
  PUBLIC pmon::framework pmon::belief pmon::novelty pmon::grpc_monitor pmon::service_common
         gRPC::grpc++
  PRIVATE pmon::flags pmon::plugin_wire pmon::paths CLI11::CLI11 nlohmann_json::nlohmann_json)
# With --plugin-isolation process plugins run in pmon-plugin-host (plugin_isolation.h): whatever
# links the server finds it beside itself in bin/.
add_dependencies(pmon_monitor_server pmon-plugin-host)

add_executable(pmon-monitor src/main.cc)
target_link_libraries(pmon-monitor PRIVATE pmon::monitor_server pmon::paths pmon::flags CLI11::CLI11)

if(PMON_BUILD_TESTS)
  add_subdirectory(test)
endif()
