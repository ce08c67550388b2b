# pmon::logs benchmark: `pmon log import`'s library on 1 h of a 200 Hz 6-axis whitespace log
# (720 000 lines, one trial, 120 labelled phases). Target: ≤ 2 s. Run: build/bin/logs_bench
if(TARGET pmon_logs)
  add_executable(logs_bench ${CMAKE_CURRENT_LIST_DIR}/logs_bench.cc)
  target_link_libraries(logs_bench PRIVATE pmon::logs pmon::framework pmon::flags)
endif()
