# abuse_bench: issue 17's abusive clients (idle streams after a huge batch; huge batches while a
# normal stream's p99 is measured) against a real pmon-monitor (bench/abuse_bench.cc).
# Run: build/bin/abuse_bench [--server-arg=--max-message-bytes --server-arg=67108864]
if(TARGET pmon-monitor AND TARGET pmon_eval AND TARGET pmon_demo)
  add_executable(abuse_bench ${CMAKE_CURRENT_LIST_DIR}/abuse_bench.cc)
  target_link_libraries(abuse_bench PRIVATE pmon::grpc_monitor pmon::framework pmon::eval
                        pmon::demo pmon::flags CLI11::CLI11)
  target_compile_definitions(abuse_bench PRIVATE
    PMON_MONITOR_BIN="$<TARGET_FILE:pmon-monitor>"
    PMON_TEST_PLUGIN_DIR="${CMAKE_BINARY_DIR}/test_plugins"
    PMON_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_dependencies(abuse_bench pmon-monitor pmon_test_centroid)
endif()
