# pmon::monitor_server — the monitor server library (RunServer and the service), and the
# pmon-monitor binary. See docs/monitor.md.
add_library(pmon_monitor_server STATIC monitor_server.cc)
add_library(pmon::monitor_server ALIAS pmon_monitor_server)
target_include_directories(pmon_monitor_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pmon_monitor_server
  PUBLIC pmon::framework pmon::grpc_monitor gRPC::grpc++
  PRIVATE pmon::flags gRPC::grpc++_reflection nlohmann_json::nlohmann_json)

add_executable(pmon-monitor main.cc)
target_link_libraries(pmon-monitor PRIVATE pmon::monitor_server pmon::paths pmon::flags CLI11::CLI11
                      nlohmann_json::nlohmann_json)

if(PMON_BUILD_TESTS)
  add_subdirectory(test)
endif()
