# pmon::demo — the closed-loop demo as a library (docs/demo.md): the trial plan and its seeds,
# supervision of the pmon-scorbot / pmon-monitor / pmon-dec child processes, the run (simulate,
# train, calibrate, trials), scoring and the report. `pmon demo` (tools/pmon/demo_commands.cc)
# parses flags and calls it; tests/demo_e2e_test.cc runs it end to end.
if(NOT (TARGET pmon::sim AND TARGET pmon::report AND TARGET pmon::eval
        AND TARGET pmon::grpc_controller AND TARGET pmon::grpc_monitor))
  return()
endif()

add_library(pmon_demo STATIC
  src/plan.cc
  src/report.cc
  src/run.cc
  src/score.cc
  src/supervisor.cc)
add_library(pmon::demo ALIAS pmon_demo)
target_include_directories(pmon_demo PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(pmon_demo
  PUBLIC pmon::framework pmon::paths pmon::report pmon::grpc_controller pmon::grpc_monitor
         pmon::service_common pmon::throwaway_ca gRPC::grpc++
         absl::status absl::statusor
  PRIVATE pmon::sim pmon::eval pmon::flags absl::strings absl::str_format
          nlohmann_json::nlohmann_json)

if(PMON_BUILD_TESTS)
  pmon_add_test(demo_test test/plan_test.cc test/score_test.cc test/report_test.cc
                test/supervisor_test.cc LIBS pmon::demo)
endif()
