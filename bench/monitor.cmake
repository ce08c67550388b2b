# monitor_load: the monitor server under K concurrent 500 Hz streams (bench/monitor_load.cc).
# Run: build/bin/monitor_load [--streams 50,100,200,300,400] [--seconds 6]
if(TARGET pmon-monitor AND TARGET pmon_eval AND TARGET pmon_demo)
  add_executable(monitor_load ${CMAKE_CURRENT_LIST_DIR}/monitor_load.cc)
  target_link_libraries(monitor_load PRIVATE pmon::bench_stream pmon::grpc_monitor pmon::framework
                        pmon::eval pmon::demo pmon::throwaway_ca pmon::flags CLI11::CLI11)
  target_compile_definitions(monitor_load PRIVATE
    PMON_MONITOR_BIN="$<TARGET_FILE:pmon-monitor>"
    PMON_TEST_PLUGIN_DIR="${CMAKE_BINARY_DIR}/test_plugins"
    PMON_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_dependencies(monitor_load pmon-monitor pmon_test_centroid)
endif()
