# soak: issue 17's soak — churning 500 Hz streams, huge and malformed batches, plugin crashes and
# hangs, Train and PutModel, for N minutes against a real pmon-monitor with process isolation
# (bench/soak.cc, docs/soak.md). Run: build/bin/soak [--minutes 2] [--streams 100] [--json FILE]
if(TARGET pmon-monitor AND TARGET pmon_eval AND TARGET pmon_demo AND TARGET pmon_isolation_crashy
   AND TARGET pmon-plugin-host)
  add_executable(soak ${CMAKE_CURRENT_LIST_DIR}/soak.cc ${CMAKE_CURRENT_LIST_DIR}/soak_parts.cc
                    ${CMAKE_CURRENT_LIST_DIR}/soak_report.cc)
  target_link_libraries(soak PRIVATE pmon::bench_stream pmon::demo pmon::throwaway_ca pmon::flags
                        CLI11::CLI11)
  target_compile_definitions(soak PRIVATE
    PMON_MONITOR_BIN="$<TARGET_FILE:pmon-monitor>"
    PMON_TEST_PLUGIN_DIR="${CMAKE_BINARY_DIR}/test_plugins"
    PMON_ISOLATION_PLUGIN_DIR="${CMAKE_BINARY_DIR}/isolation_test_plugins"
    PMON_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_dependencies(soak pmon-monitor pmon-plugin-host pmon_test_centroid pmon_isolation_crashy
                   pmon_isolation_steady)
  # A ~20 s smoke run: every correctness check, the latency target off (a shared machine's
  # scheduling is not the server's latency; the timed run is the bench, docs/soak.md), and a
  # plugin deadline of 1 s instead of 250 ms, so that a healthy plugin host starved of CPU on a
  # loaded machine is not taken for hung.
  add_test(NAME soak_smoke COMMAND soak --minutes 0.35 --streams 8 --life-min 2 --life-max 6
           --huge-every 6 --malformed-every 2 --fault-every 4 --train-every 2 --no-latency-target
           --server-arg=--plugin-deadline-ms --server-arg=1000)
  set_tests_properties(soak_smoke PROPERTIES TIMEOUT 180 RUN_SERIAL TRUE)
endif()
